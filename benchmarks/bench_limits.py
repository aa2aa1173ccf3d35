"""Is ``--time-limit`` held?  ``coverplan plan`` with its default options on degenerate inputs.

Inputs: 10^5 and 10^6 copies of one point, 10^5 points in clusters within
1 mm, one column, one row, one band (all points within one footprint band),
10^6 random points on 450 x 300 mm and the VLSI set ara238025 fitted to 450 mm
(10^5 of its points drawn at random).  Each is written as an ``x,y`` CSV and
planned by the command line (``coverplan plan IN.csv -o OUT.json -k K
--time-limit L --force --quiet``, every other option at its default) with K
in {2, 4, 8} and each limit.  The table gives the process's wall time, the
planning seconds (the wall time of the ``coverplan.solve`` call the command
makes: no start-up, reading or writing), ``overrun = planning / limit`` and
whether planning kept ``<= 1.1 * limit + 2 s``.
Numba's compiled kernels are loaded first by a small plan of each K (compiling
them is the first run's start-up, not planning).

Then the job report's case: the narrow Olimex A64 board (PTH and NPTH files,
88.5 mm against s_min - 2*delta = 80 mm), whose report runs the what-if splits
of a 2 x 1 panel and of another head spacing, planned with ``--report
--baseline --time-limit L`` (L in ``--report-limits``, default 5 s); its row is
held when the whole process (start-up, reading, planning, the report, writing)
ends within ``L + 2 s``, and says whether the what-if estimates were computed
or left out with the report's note.

``--calls`` times, in this process, the library calls with a time limit that
the unit tests make (``tests/``: there the limit runs on the process's CPU
seconds, which the machine's load does not move); here on the wall clock,
each against the bound its test holds on CPU seconds: the whole plan
(20 000 random points, K = 2 and its baseline), passes ordered side by side,
the degenerate shapes at K = 2 and 8, the polish stage, the joint search
over copies of one point and the TSP engine on one and two threads.

    python benchmarks/bench_limits.py                      # limits 10 s and 60 s (about 50 minutes)
    python benchmarks/bench_limits.py --limits 10          # one limit
    python benchmarks/bench_limits.py --quick              # 10x fewer points, 2 s limits
    python benchmarks/bench_limits.py --only report --repeats 5   # the job report's case alone, five times
    python benchmarks/bench_limits.py --calls              # the unit tests' limited calls (a few minutes)
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

VLSI = Path(__file__).resolve().parents[2] / "shared" / "data" / "vlsi" / "ara238025.tsp"
BOARDS = Path(__file__).resolve().parents[2] / "shared" / "data" / "excellon" / "boards"
#: a board narrower than 2 (s_min - 2*delta): its job report estimates what a panel or another spacing gives
NARROW = [BOARDS / "olimex_a64-olinuxino_revG-PTH.drl", BOARDS / "olimex_a64-olinuxino_revG-NPTH.drl"]
REPORT_CASE = "olimex A64 PTH + NPTH, --report --baseline"


def inputs(scale: int, rng) -> list[tuple[str, np.ndarray]]:
    n5, n6 = 10**5 // scale, 10**6 // scale
    centres = np.column_stack([rng.uniform(0, 450, 200), rng.uniform(0, 300, 200)])
    out = [
        (f"{n5} copies of one point", np.tile([[10.0, 20.0]], (n5, 1))),
        (f"{n6} copies of one point", np.tile([[10.0, 20.0]], (n6, 1))),
        (f"{n5} in 200 clusters within 1 mm", centres[rng.integers(0, 200, n5)] + rng.uniform(0, 1, (n5, 2))),
        (f"{n5} in one column", np.column_stack([np.full(n5, 5.0), rng.uniform(0, 300, n5)])),
        (f"{n5} in one row", np.column_stack([rng.uniform(0, 450, n5), np.full(n5, 5.0)])),
        (f"{n5} in one band (y in 0..16)", np.column_stack([rng.uniform(0, 450, n5), rng.uniform(0, 16, n5)])),
        (f"{n6} random 450x300", np.column_stack([rng.uniform(0, 450, n6), rng.uniform(0, 300, n6)])),
    ]
    if VLSI.exists():
        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
        import coverplan

        xy = coverplan.read_points(VLSI, fit=450.0).xy  # the whole chip on 450 mm, then 10^5 of its points
        xy = xy[np.sort(rng.choice(xy.shape[0], n5, replace=False))]
        out.append((f"ara238025 on 450 mm, {n5} of its points", xy))
    return out


#: runs the command line with ``coverplan.planner.solve`` timed (the planning, without reading and writing)
_TIMED_CLI = """
import sys, time
import coverplan.planner as planner
solve, where = planner.solve, sys.argv[1]
def timed(*a, **kw):
    t = time.perf_counter()
    try:
        return solve(*a, **kw)
    finally:
        with open(where, "w") as f:
            f.write(repr(time.perf_counter() - t))
planner.solve = timed
sys.argv = ["coverplan"] + sys.argv[2:]
from coverplan.cli.entry import main
main()
"""


def _plan(csv, out: Path, k: int, limit: float, extra=()) -> tuple[float, float, dict]:
    """The command line's run, timed: (process wall s, planning wall s, the plan file)."""
    timing = out.parent / "planning-seconds.txt"
    inputs = [str(c) for c in csv] if isinstance(csv, list) else [str(csv)]
    cmd = [sys.executable, "-c", _TIMED_CLI, str(timing), "plan", *inputs, "-o", str(out), "-k", str(k)]
    cmd += ["--time-limit", f"{limit:g}", "--force", "--quiet", *extra]
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if r.returncode != 0:
        print(f"{' '.join(cmd[4:])}: exit {r.returncode}: {r.stderr.strip()[-300:]}", flush=True)
        return wall, float("inf"), {"metrics": {"steps": "-"}}
    return wall, float(timing.read_text()), json.loads(out.read_text())


def _shape(name: str, n: int, rng) -> np.ndarray:
    """The degenerate shapes of ``tests/planner/test_solve.py``."""
    if name == "copies":
        return np.tile([[10.0, 20.0]], (n, 1))
    if name == "clusters":  # 50 clusters, each within 1 mm
        centres = np.column_stack([rng.uniform(0, 450, 50), rng.uniform(0, 300, 50)])
        return centres[rng.integers(0, 50, n)] + rng.uniform(0, 1, (n, 2))
    if name == "column":
        return np.column_stack([np.full(n, 5.0), rng.uniform(0, 300, n)])
    if name == "row":
        return np.column_stack([rng.uniform(0, 450, n), np.full(n, 5.0)])
    return np.column_stack([rng.uniform(0, 450, n), rng.uniform(0, 16, n)])  # one band


def library_calls() -> list[tuple[str, float, float, object, object]]:
    """``(name, limit, bound, warm, call)`` of the unit tests' limited calls; ``warm()`` loads the kernels."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
    import coverplan
    from coverplan import Machine, SolveParams
    from coverplan.order.idle import tuple_positions
    from coverplan.order.search import joint_search
    from coverplan.planner.run import Run
    from coverplan.planner.sequence import with_sequence
    from coverplan.planner.stages import polish_stage
    from coverplan.tsp import solve as tsp_solve

    rng = np.random.default_rng(5)
    cases = []
    pts = rng.uniform(0, 450, (20000, 2))
    cases.append(
        (
            "solve: 20000 random, K=2, baseline",
            4.0,
            4.0 * 1.5 + 1.0,
            lambda: coverplan.solve(pts[:100], Machine(2), baseline=True),
            lambda: coverplan.solve(pts, Machine(2), baseline=True, time_limit=4.0),
        )
    )
    side = np.random.default_rng(11).uniform(0, [400, 200], (6000, 2))
    passes = np.repeat(np.arange(5), [1900, 1500, 1200, 800, 600])
    cases.append(
        (
            "solve: 6000 in 5 passes side by side, 2 threads, baseline",
            1.0,
            1.0 + 2.0,
            lambda: coverplan.solve(side[:400], Machine(2), passes=passes[:400] % 2, threads=2),
            lambda: coverplan.solve(side, Machine(2), passes=passes, baseline=True, threads=2, time_limit=1.0),
        )
    )
    for shape in ("copies", "clusters", "column", "row", "band"):
        for k in (2, 8):
            xy = _shape(shape, 30000, np.random.default_rng(5))
            cases.append(
                (
                    f"solve: 30000 {shape}, K={k}",
                    2.0,
                    1.1 * 2.0 + 2.0,
                    lambda xy=xy, k=k: coverplan.solve(xy[:200], Machine(k), time_limit=0.5),
                    lambda xy=xy, k=k: coverplan.solve(xy, Machine(k), SolveParams(time_limit=2.0)),
                )
            )
    board = np.column_stack([rng.uniform(0, 450, 4000), rng.uniform(0, 300, 4000)])
    for k in (2, 3):
        run = Run.of(board, Machine(k), SolveParams(baseline=False, search="none"))
        p = coverplan.solve(board, Machine(k), baseline=False, search="none").plan
        shuffled = rng.permutation(p.n_steps)
        poor = with_sequence(p, p.steps[shuffled], p.positions[shuffled], run.passes)
        cases.append(
            (
                f"polish_stage: 4000 points shuffled, K={k}",
                1.0,
                1.0 + 1.0,
                lambda run=run, poor=poor: polish_stage(run, poor, 0.2, None),
                lambda run=run, poor=poor: polish_stage(run, poor, 1.0, None),
            )
        )
    copies, m2 = np.tile([[10.0, 20.0]], (40000, 1)), Machine(2)
    steps = np.full((copies.shape[0], 2), -1, dtype=np.int64)
    steps[:, 0] = np.arange(copies.shape[0])
    pos = tuple_positions(copies, steps, m2.sep, m2.window)
    cases.append(
        (
            "joint_search: 40000 copies of one point, K=2",
            1.0,
            1.1 * 1.0 + 2.0,
            lambda: joint_search(copies[:400], steps[:400], pos[:400], m2, time_limit=0.2),
            lambda: joint_search(copies, steps, pos, m2, time_limit=1.0),
        )
    )
    nodes = np.random.default_rng(9).random((20000, 2))
    cases.append(
        (
            "tsp.solve: 20000 nodes",
            0.5,
            3.0,
            lambda: tsp_solve(nodes[:2000], time_limit=0.2),
            lambda: tsp_solve(nodes, time_limit=0.5),
        )
    )
    more = np.random.default_rng(19).random((30000, 2))
    for tl in (0.0, 0.3, 1.5):
        cases.append(
            (
                "tsp.solve: 30000 nodes, 2 threads",
                tl,
                tl + 1.0,
                lambda: tsp_solve(more[:3000], time_limit=0.2, threads=2),
                lambda tl=tl: tsp_solve(more, time_limit=tl, threads=2),
            )
        )
    return cases


def main_calls() -> None:
    """The table of :func:`library_calls`, each timed on the wall clock and on the process's CPU seconds."""
    print(
        f"date {time.strftime('%Y-%m-%d %H:%M')}, {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}, python {platform.python_version()}"
    )
    print("| call | limit s | wall s | CPU s | bound s | held (wall) |")
    print("| --- | ---: | ---: | ---: | ---: | :---: |")
    held = []
    for name, limit, bound, warm, call in library_calls():
        warm()
        t, c = time.perf_counter(), time.process_time()
        call()
        wall, cpu = time.perf_counter() - t, time.process_time() - c
        held.append(wall <= bound)
        print(
            f"| {name} | {limit:g} | {wall:.2f} | {cpu:.2f} | {bound:g} | {'yes' if held[-1] else 'NO'} |", flush=True
        )
    print(f"\nheld in {sum(held)} of {len(held)} calls; load at the end {os.getloadavg()[0]:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--calls", action="store_true", help="only the unit tests' limited library calls")
    ap.add_argument("--robots", type=int, nargs="*", default=[2, 4, 8])
    ap.add_argument("--limits", type=float, nargs="*", default=None, help="default 10 60 (2 with --quick)")
    ap.add_argument("--only", default=None, help="only the inputs whose name contains this ('report': its case)")
    ap.add_argument("--report-limits", type=float, nargs="*", default=[5.0], help="limits of the job report's case")
    ap.add_argument("--repeats", type=int, default=1, help="runs of the job report's case at each limit")
    a = ap.parse_args()
    if a.calls:
        main_calls()
        return
    scale = 10 if a.quick else 1
    limits = a.limits or ([2.0] if a.quick else [10.0, 60.0])
    rng = np.random.default_rng(0)
    print(
        f"date {time.strftime('%Y-%m-%d %H:%M')}, {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}, python {platform.python_version()}, "
        f"numpy {np.__version__}"
    )
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        warm = tmp / "warm.csv"
        np.savetxt(warm, np.vstack([np.tile([[1.0, 1.0]], (300, 1)), rng.uniform(0, 300, (300, 2))]), delimiter=",")
        for k in a.robots:  # compile / load the kernels of every stage
            _plan(warm, tmp / "warm.json", k, 1.0)
        print("| input | K | limit s | wall s | planning s | overrun | held | steps |")
        print("| --- | ---: | ---: | ---: | ---: | ---: | :---: | ---: |")
        for name, xy in inputs(scale, rng):
            if a.only and a.only not in name:
                continue
            csv = tmp / "in.csv"
            np.savetxt(csv, xy, delimiter=",", fmt="%.6f", header="x,y", comments="")
            for k in a.robots:
                for lim in limits:
                    wall, planning, d = _plan(csv, tmp / "out.json", k, lim)
                    held = planning <= 1.1 * lim + 2.0
                    rows.append(held)
                    print(
                        f"| {name} | {k} | {lim:g} | {wall:.1f} | {planning:.1f} | {planning / lim:.2f} | "
                        f"{'yes' if held else 'NO'} | {d['metrics']['steps']} |",
                        flush=True,
                    )
        if NARROW[0].exists() and (not a.only or a.only in REPORT_CASE or a.only == "report"):
            rows += _report_case(tmp, a.report_limits, a.repeats)
    print(f"\nheld in {sum(rows)} of {len(rows)} runs; load at the end {os.getloadavg()[0]:.2f}")


def _report_case(tmp: Path, limits, repeats: int) -> list[bool]:
    """The narrow board with its job report: held when the process ends within the limit + 2 s."""
    out, report = tmp / "board.json", tmp / "report.md"
    _plan(NARROW, out, 2, 1.0, ["--report", str(report), "--baseline"])  # the report's kernels loaded
    held_rows = []
    for lim in limits:
        for _ in range(max(1, repeats)):
            load = os.getloadavg()[0]
            wall, planning, d = _plan(NARROW, out, 2, lim, ["--report", str(report), "--baseline"])
            text = report.read_text() if report.exists() else ""
            what_if = "left out" if "not computed" in text else "computed" if "2 x 1 panel" in text else "none"
            held = wall <= lim + 2.0
            held_rows.append(held)
            print(
                f"| {REPORT_CASE} (what-if {what_if}, load {load:.1f}) | 2 | {lim:g} | {wall:.1f} | {planning:.1f} | "
                f"{planning / lim:.2f} | {'yes' if held else 'NO'} (wall) | {d['metrics']['steps']} |",
                flush=True,
            )
    return held_rows


if __name__ == "__main__":
    main()
