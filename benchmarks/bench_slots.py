"""Is ``--time-limit`` held with many drilled slots?  ``coverplan plan`` on generated Excellon files.

Inputs (made by :func:`board`, seeded): a 450 x 300 mm panel with holes of
0.8 and 1.0 mm and ``G85`` slots of 1.0 mm (in the pass of the 1.0 mm holes)
and 2.0 mm (a pass of slots only), 1 to 4 mm long, across or along the
gantry:

* ``g85-5k``: 5 000 slots and 5 000 holes, the default cusp (0.01 mm);
* ``g85-20k``: 20 000 slots and 10 000 holes;
* ``long-4k``: 4 000 slots of 1.0 mm, 4.97 mm long, at ``--slot-cusp
  0.0001`` (250 hits each: 10^6 hits), and 2 000 holes.

Each is planned by the command line (``coverplan plan IN.drl -o OUT.json
--time-limit L --force --quiet --points-out P.csv``, every other option at
its default).  The table gives the slots, the hits, the limit, the planning
seconds (the wall time of the ``coverplan.solve`` call the command makes: no
start-up, reading or writing), the process's wall seconds, whether planning
kept ``<= 1.1 * limit + 2 s``, the plan's steps and travel, and the verdict of
``../shared/contract/verify_plan.py`` on the written plan.  Numba's kernels
are loaded first by a small plan with slots.

``--signal`` sends SIGINT to the command line (no limit) as its slot stage
starts and gives the seconds from the signal to the return of
``coverplan.solve`` (the stage answers: every slot left goes in by the quick
rule) and to the end of the process (the plan written, exit 130); then two
signals 0.05 s apart (exit 130, nothing written, no internal error).

``--panel`` plans three real PTH files with slots (A64, Teres-A64,
STM32MP157) as one job in a 3 x 3 panel (``--panel 3x3``), in the same table.

``--boards`` plans the real boards with slots (``../shared/data/excellon/
boards``, default options, no limit; K = 2 and K = 3 at ``s_min`` 40 mm)
with and without the idle heads of a slot's run taking sparse steps (the
second by the stage's ``_fill`` made a no-op here) and gives the steps and
travel of each and what the first gains.

    python benchmarks/bench_slots.py                        # every input at 5 s and 10 s
    python benchmarks/bench_slots.py --only g85-5k --limits 5
    python benchmarks/bench_slots.py --signal --only g85-20k
    python benchmarks/bench_slots.py --boards
    python benchmarks/bench_slots.py --panel --limits 1 5 10
    python benchmarks/bench_slots.py --write DIR            # only write the inputs into DIR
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

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_limits import _TIMED_CLI  # noqa: E402  (the command line with its planning timed)

ROOT = Path(__file__).resolve().parents[1]
VERIFY = ROOT.parent / "shared" / "contract" / "verify_plan.py"

#: ``--panel``: three real PTH files with slots, planned as one job in a 3 x 3 panel
PANEL_FILES = [
    ROOT.parent / "shared" / "data" / "excellon" / "boards" / name
    for name in (
        "olimex_a64-olinuxino_revG-PTH.drl",
        "olimex_teres-a64-main_revB-PTH.drl",
        "olimex_stm32mp157-olinuxino-lime2_revB1-PTH.drl",
    )
]

#: name -> (slots, holes, slot length range mm or a fixed length, cusp or None for the default)
CASES: dict[str, tuple[int, int, tuple[float, float], float | None]] = {
    "g85-5k": (5_000, 5_000, (1.0, 4.0), None),
    "g85-20k": (20_000, 10_000, (1.0, 4.0), None),
    "long-4k": (4_000, 2_000, (4.97, 4.97), 0.0001),
}


def board(slots: int, holes: int, length: tuple[float, float], seed: int = 0, *, long_only: bool = False) -> str:
    """An Excellon file (METRIC, decimal points) with ``holes`` holes and ``slots`` G85 slots on 450 x 300 mm."""
    rng = np.random.default_rng(seed)
    w, h = 450.0, 300.0
    hx, hy = rng.uniform(2, w - 2, holes), rng.uniform(2, h - 2, holes)
    htool = rng.integers(1, 3, holes)  # T1 0.8 mm, T2 1.0 mm
    sx, sy = rng.uniform(5, w - 5, slots), rng.uniform(5, h - 5, slots)
    sl = rng.uniform(length[0], length[1], slots)
    along = rng.random(slots) < 0.5  # along x (the gantry) or along y (the table)
    ex, ey = np.where(along, sx + sl, sx), np.where(along, sy, sy + sl)
    stool = np.full(slots, 2) if long_only else rng.integers(2, 4, slots)  # T2 1.0 mm (with holes), T3 2.0 mm
    out = ["M48", "METRIC,TZ", "T1C0.800", "T2C1.000", "T3C2.000", "%", "G90", "G05"]
    for t in (1, 2, 3):
        out.append(f"T{t}")
        out += [f"X{x:.3f}Y{y:.3f}" for x, y in zip(hx[htool == t], hy[htool == t], strict=True)]
        m = stool == t
        out += [f"X{a:.3f}Y{b:.3f}G85X{c:.3f}Y{d:.3f}" for a, b, c, d in zip(sx[m], sy[m], ex[m], ey[m], strict=True)]
    out.append("M30")
    return "\n".join(out) + "\n"


def _plan(drl, out: Path, limit: float, cusp: float | None, extra=()) -> tuple[float, float, dict, str]:
    """The command line's run on ``drl`` (a file or a list of them) with the options ``extra``, timed: (process
    wall s, planning wall s, the plan file, the verdict)."""
    timing, points = out.parent / "planning-seconds.txt", out.parent / "points.csv"
    files = [str(f) for f in (drl if isinstance(drl, list) else [drl])]
    cmd = [sys.executable, "-c", _TIMED_CLI, str(timing), "plan", *files, "-o", str(out), "--points-out", str(points)]
    cmd += ["--time-limit", f"{limit:g}", "--force", "--quiet"] + ([] if cusp is None else ["--slot-cusp", f"{cusp:g}"])
    cmd += list(extra)
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if r.returncode != 0:
        print(f"{' '.join(cmd[4:])}: exit {r.returncode}: {r.stderr.strip()[-300:]}", flush=True)
        return wall, float("inf"), {"metrics": {"steps": "-", "travel": float("nan")}, "input": {}}, "-"
    v = subprocess.run([sys.executable, str(VERIFY), str(points), str(out)], capture_output=True, text=True)
    verdict = "ok" if v.returncode == 0 else f"exit {v.returncode}: {v.stdout.strip()[:120]}"
    return wall, float(timing.read_text()), json.loads(out.read_text()), verdict


#: the command line, with the moment its slot stage starts and the moment ``solve`` returns written to files
_MARKED_CLI = """
import sys, time
import coverplan.planner as planner
import coverplan.planner.flows as flows
stage, solve, mark, done = flows.slot_stage, planner.solve, sys.argv[1], sys.argv[2]
def marked(*a, **kw):
    open(mark, "w").write(repr(time.time()))
    return stage(*a, **kw)
def timed(*a, **kw):
    try:
        return solve(*a, **kw)
    finally:
        open(done, "w").write(repr(time.time()))
flows.slot_stage, planner.solve = marked, timed
sys.argv = ["coverplan"] + sys.argv[3:]
from coverplan.cli.entry import main
main()
"""


def _signalled(drl: Path, tmp: Path, cusp: float | None, signals: int) -> str:
    """One row: SIGINT(s) as the slot stage starts; seconds to ``solve``'s return and to the exit, the exit code."""
    import signal

    mark, done, out = tmp / "mark", tmp / "done", tmp / "sig.json"
    for f in (mark, done, out):
        f.unlink(missing_ok=True)
    cmd = [sys.executable, "-c", _MARKED_CLI, str(mark), str(done), "plan", str(drl), "-o", str(out), "--force", "-q"]
    cmd += [] if cusp is None else ["--slot-cusp", f"{cusp:g}"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    while not mark.exists() and proc.poll() is None:
        time.sleep(0.002)
    sent = time.time()
    proc.send_signal(signal.SIGINT)
    if signals == 2:
        time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
    _, err = proc.communicate()
    ended = time.time()
    answered = float(done.read_text()) - sent if done.exists() else float("nan")
    plan = "written, interrupted" if out.exists() and json.loads(out.read_text()).get("interrupted") else "none"
    bad = "internal error" in err or "Traceback" in err
    return (
        f"| {signals} | {answered:.2f} | {ended - sent:.2f} | {proc.returncode} | {plan} | "
        f"{'INTERNAL ERROR' if bad else 'no'} |"
    )


def boards() -> None:
    """The real boards with slots, the idle heads of a slot's run taking sparse steps or not."""
    import coverplan
    from coverplan.order import slots

    data = ROOT.parent / "shared" / "data" / "excellon" / "boards"
    names = [
        "olimex_a64-olinuxino_revG-PTH.drl",
        "olimex_teres-a64-main_revB-PTH.drl",
        "opencellular_power-unit_revA-PTH.drl",
        "olimex_stm32mp157-olinuxino-lime2_revB1-PTH.drl",
    ]
    fill = slots._fill
    print(
        "| board | slots | hits | K, s_min | steps without | steps with | gained | travel without mm | travel with mm |"
    )
    print("| --- | ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: |")
    for name in names:
        ps = coverplan.read_points(data / name)
        for k, s_min in ((2, 96.0), (3, 40.0)):
            got = []
            for on in (False, True):
                slots._fill = fill if on else (lambda xy, steps, pos, spass, run_of, *a: (steps, pos, spass, run_of))
                try:
                    p = coverplan.solve(ps, coverplan.Machine(heads=k, s_min=s_min), seed=0).plan
                finally:
                    slots._fill = fill
                assert coverplan.check_plan(ps.xy, p.to_dict()) == []
                got.append(p)
            a, b = got
            print(
                f"| {name.split('-PTH')[0]} | {len(ps.slots)} | {sum(map(len, ps.slots))} | {k}, {s_min:g} | "
                f"{a.n_steps} | {b.n_steps} | {a.n_steps - b.n_steps} | {a.travel:.1f} | {b.travel:.1f} |",
                flush=True,
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--limits", type=float, nargs="*", default=[5.0, 10.0])
    ap.add_argument("--only", default=None, help="only the inputs whose name contains this")
    ap.add_argument("--write", type=Path, default=None, help="write the inputs into this folder and stop")
    ap.add_argument("--signal", action="store_true", help="signals as the slot stage starts (see above)")
    ap.add_argument("--boards", action="store_true", help="the real boards with slots (see above)")
    ap.add_argument("--panel", action="store_true", help="three real files with slots in a 3 x 3 panel (see above)")
    a = ap.parse_args()
    cases = {k: v for k, v in CASES.items() if not a.only or a.only in k}
    if a.boards:
        boards()
        return
    if a.write is not None:
        a.write.mkdir(parents=True, exist_ok=True)
        for name, (s, n_holes, length, _) in cases.items():
            (a.write / f"{name}.drl").write_text(board(s, n_holes, length, long_only=name.startswith("long")))
        return
    print(
        f"date {time.strftime('%Y-%m-%d %H:%M')}, {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}, python {platform.python_version()}"
    )
    held_all = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        warm = tmp / "warm.drl"
        warm.write_text(board(40, 200, (1.0, 4.0), seed=1))
        _plan(warm, tmp / "warm.json", 1.0, None)  # compile / load the kernels
        if a.panel:
            cases = {"3 boards, 3 x 3 panel": PANEL_FILES}
        if a.signal:
            print("| input | signals | solve returned s | process ended s | exit | plan | internal error |")
            print("| --- | ---: | ---: | ---: | ---: | --- | --- |")
            for name, (s, n_holes, length, cusp) in cases.items():
                drl = tmp / f"{name}.drl"
                drl.write_text(board(s, n_holes, length, long_only=name.startswith("long")))
                for signals in (1, 2):
                    print(f"| {name} " + _signalled(drl, tmp, cusp, signals), flush=True)
            return
        print("| input | slots | hits | points | limit s | planning s | wall s | held | steps | travel mm | verify |")
        print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | :---: | ---: | ---: | :---: |")
        for name, case in cases.items():
            if a.panel:
                drl, s, cusp, extra = case, "-", None, ["--panel", "3x3"]
            else:
                s, n_holes, length, cusp = case
                drl, extra = tmp / f"{name}.drl", []
                drl.write_text(board(s, n_holes, length, long_only=name.startswith("long")))
            for lim in a.limits:
                wall, planning, d, verdict = _plan(drl, tmp / "out.json", lim, cusp, extra)
                held = planning <= 1.1 * lim + 2.0
                held_all.append(held)
                inp = d.get("input", {})
                print(
                    f"| {name} | {len(d.get('slots') or []) or inp.get('slots', s)} | "
                    f"{sum(map(len, d.get('slots') or [])) or inp.get('slot_hits', '-')} | {d.get('n_points', '-')} | "
                    f"{lim:g} | {planning:.1f} | {wall:.1f} | {'yes' if held else 'NO'} | "
                    f"{d['metrics']['steps']} | {d['metrics']['travel']:.0f} | {verdict} |",
                    flush=True,
                )
    print(f"\nheld in {sum(held_all)} of {len(held_all)} runs; load at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
