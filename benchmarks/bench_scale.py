"""Time and peak memory against N: split, order, whole plan, K = 2 and 4.

Random points on a 450 x 300 mm panel (density grows with N, as on denser boards),
each size in its own subprocess so ru_maxrss is its own. Prints a Markdown table, the
fitted growth exponent of each column (least squares on log-log), and writes a log-log
plot to benchmarks/out/scale.png.

    python benchmarks/bench_scale.py [--sizes 1000,10000,100000,1000000] [--robots 2,4]
                                     [--time-limit 600] [--split best]

With ``--threads 1,2``: the thread table instead.  For each input (random points on
450 x 300 mm of each ``--random`` size, and the step-and-repeat ``--panel`` of
``--board``; K = 2, baseline on, default settings, no time limit) the plan at each
thread count side by side: wall time, the stage times, the joint search's moves,
travel against a one-thread plan at ``--reference-limit`` seconds (the 600-s plan;
``--no-reference`` skips it), peak memory; each run in its own subprocess.

    python benchmarks/bench_scale.py --threads 1,2                     # 2*10^5, 10^6 and the panel
    python benchmarks/bench_scale.py --threads 1,2 --random 20000 --panel 3x5 --no-reference   # a try

``--plan-limit S`` gives the thread table's plans a time limit of S seconds (the wall time then shows
how much of the limit the planning uses), ``--no-baseline`` plans them without the baseline:

    python benchmarks/bench_scale.py --threads 2 --random 1000000 --panel "" --no-reference \
        --plan-limit 120 --no-baseline
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent

CHILD = r"""
import json, resource, sys, time
import numpy as np
import coverplan
n, k, split, tl = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4]
tl = None if tl == "none" else float(tl)
rng = np.random.default_rng(n)
pts = np.column_stack([rng.uniform(0, 450, n), rng.uniform(0, 300, n)])
coverplan.solve(pts[:200], coverplan.Machine(k), split=split, baseline=True)  # compile outside the clock
t0 = time.perf_counter()
p = coverplan.solve(pts, coverplan.Machine(k), split=split, baseline=True, time_limit=tl).plan
wall = time.perf_counter() - t0
print(json.dumps({"n": n, "k": k, "steps": p.n_steps, "travel": p.metrics.travel,
  "gain": p.metrics.gain, "t": p.timings, "wall": wall,
  "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


BOARD = HERE.parents[1] / "shared" / "data" / "excellon" / "boards" / "ulx3s-PTH.drl"

THREADS_CHILD = r"""
import json, os, resource, sys, time
import numpy as np
import coverplan
from coverplan.io import read_points
from coverplan.io.read.panel import panel_of
what, threads, tl, baseline = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4] == "1"
tl = None if tl == "none" else float(tl)
if what.startswith("random:"):
    n = int(what.split(":")[1])
    rng = np.random.default_rng(n)
    pts = np.column_stack([rng.uniform(0, 450, n), rng.uniform(0, 300, n)])
else:
    board, panel, gap = what.split(":", 1)[1].rsplit(":", 2)
    pts = panel_of(read_points(board), panel, gap=gap).xy
coverplan.solve(pts[:300], coverplan.Machine(2), baseline=baseline, threads=threads)  # load the kernels
t0 = time.perf_counter()
p = coverplan.solve(pts, coverplan.Machine(2), baseline=baseline, threads=threads, time_limit=tl).plan
wall = time.perf_counter() - t0
js = p.metrics.joint_search
print(json.dumps({"n": int(pts.shape[0]), "threads": threads, "steps": p.n_steps, "travel": p.metrics.travel,
  "t": p.timings, "wall": wall, "moves": js.moves if js else 0, "load": os.getloadavg()[0],
  "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def _child(what: str, threads: int, limit: str, baseline: bool = True) -> dict | str:
    """One plan in its own process: its figures, or the last line of its error."""
    args = [sys.executable, "-c", THREADS_CHILD, what, str(threads), limit, "1" if baseline else "0"]
    r = subprocess.run(args, capture_output=True, text=True)
    if r.returncode != 0:
        return (r.stderr.strip().splitlines() or ["?"])[-1]
    return json.loads(r.stdout.strip().splitlines()[-1])


def thread_table(a) -> None:
    """The plan of each input at each thread count side by side, against the one-thread reference plan."""
    import os
    import platform
    import time

    threads = [int(t) for t in a.threads.split(",")]
    limit = "none" if a.plan_limit is None else f"{a.plan_limit:g}"
    baseline = not a.no_baseline
    inputs = [(f"{int(n)} random", f"random:{int(n)}") for n in a.random.split(",") if n]
    if a.panel:
        inputs.append((f"{Path(a.board).name} {a.panel} panel", f"panel:{a.board}:{a.panel}:{a.gap}"))
    print(
        f"date {time.strftime('%Y-%m-%d %H:%M')} UTC, {platform.machine()}, {os.cpu_count()} cores, "
        f"load {os.getloadavg()[0]:.2f}; K = 2, {'baseline' if baseline else 'no baseline'}, defaults, "
        f"{'no limit' if limit == 'none' else f'time_limit={limit} s'}; reference: "
        f"{'none' if a.no_reference else f'one thread at {a.reference_limit:g} s'}\n"
    )
    print(
        "| input | N | threads | wall s | split s | order s | search s | polish s | baseline s | moves | travel | "
        "vs reference | peak MB | load |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, what in inputs:
        ref = None if a.no_reference else _child(what, 1, f"{a.reference_limit:g}")
        rows = [(t, _child(what, t, limit, baseline)) for t in threads]
        if ref is not None:
            rows.append((f"1 at {a.reference_limit:g} s", ref))
        base = {t: d for t, d in rows if isinstance(d, dict)}
        for t, d in rows:
            if not isinstance(d, dict):
                print(f"| {name} | | {t} | failed: {d} |", flush=True)
                continue
            tt = d["t"]
            versus = f"{d['travel'] / ref['travel']:.4f}" if isinstance(ref, dict) else "-"
            print(
                f"| {name} | {d['n']} | {t} | {d['wall']:.1f} | {tt.get('split', 0):.1f} | "
                f"{tt.get('order', 0) + tt.get('insert', 0):.1f} | {tt.get('search', 0):.1f} | {tt.get('polish', 0):.1f} | "
                f"{tt.get('baseline', 0):.1f} | {d['moves']} | {d['travel']:.1f} | {versus} | {d['peak_mb']:.0f} | "
                f"{d['load']:.2f} |",
                flush=True,
            )
        if 1 in base and len(threads) > 1:
            for t in threads[1:]:
                if t in base:
                    w = base[t]["wall"] / base[1]["wall"]
                    spl, srch = (
                        base[t]["t"].get(s, 0) / max(1e-9, base[1]["t"].get(s, 0)) for s in ("split", "search")
                    )
                    print(
                        f"| {name}: {t} threads / 1 | | | {w:.2f}x | {spl:.2f}x | | {srch:.2f}x | | | | | | | |",
                        flush=True,
                    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,10000,100000,1000000")
    ap.add_argument("--robots", default="2,4")
    ap.add_argument("--time-limit", default="600")
    ap.add_argument("--split", default="best")
    ap.add_argument("--threads", default=None, help="e.g. 1,2: the thread table instead (see above)")
    ap.add_argument("--random", default="200000,1000000", help="thread table: sizes of the random inputs")
    ap.add_argument("--board", default=str(BOARD), help="thread table: the board of the panel")
    ap.add_argument("--panel", default="28x54", help="thread table: NXxNY of the board ('' for none)")
    ap.add_argument("--gap", default="2", help="thread table: mm between the board copies of the panel")
    ap.add_argument("--reference-limit", type=float, default=600.0)
    ap.add_argument("--no-reference", action="store_true", help="thread table: no reference plan")
    ap.add_argument("--plan-limit", type=float, default=None, help="thread table: the plans' time limit (s)")
    ap.add_argument("--no-baseline", action="store_true", help="thread table: plans without the baseline")
    a = ap.parse_args()
    if a.threads:
        thread_table(a)
        return
    rows = []
    print(f"split={a.split} time_limit={a.time_limit}\n")
    print("| N | K | steps | gain | split s | order s | baseline s | wall s | peak MB |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for k in map(int, a.robots.split(",")):
        for n in map(int, a.sizes.split(",")):
            r = subprocess.run(
                [sys.executable, "-c", CHILD, str(n), str(k), a.split, a.time_limit], capture_output=True, text=True
            )
            if r.returncode != 0:
                print(f"| {n} | {k} | failed: {(r.stderr.strip().splitlines() or ['?'])[-1]} |", flush=True)
                continue
            d = json.loads(r.stdout.strip().splitlines()[-1])
            rows.append(d)
            t = d["t"]
            print(
                f"| {n} | {k} | {d['steps']} | {d['gain']:.3f} | {t['split']:.2f} | {t['order'] + t['insert']:.1f} | "
                f"{t['baseline']:.1f} | {d['wall']:.1f} | {d['peak_mb']:.0f} |",
                flush=True,
            )
    print()
    for k in sorted({d["k"] for d in rows}):
        sel = [d for d in rows if d["k"] == k]
        if len(sel) < 2:
            continue
        ln = np.log([d["n"] for d in sel])
        for name, vals in (
            ("split", [d["t"]["split"] for d in sel]),
            ("order", [d["t"]["order"] + d["t"]["insert"] for d in sel]),
            ("whole plan", [d["wall"] for d in sel]),
            ("peak memory", [d["peak_mb"] for d in sel]),
        ):
            slope = np.polyfit(ln, np.log(np.maximum(vals, 1e-4)), 1)[0]
            print(f"K = {k}: {name} grows as N^{slope:.2f}")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        for k in sorted({d["k"] for d in rows}):
            sel = [d for d in rows if d["k"] == k]
            ns = [d["n"] for d in sel]
            ax[0].loglog(ns, [d["wall"] for d in sel], "o-", label=f"whole plan, K={k}")
            ax[0].loglog(ns, [d["t"]["split"] for d in sel], "s--", label=f"split, K={k}")
            ax[1].loglog(ns, [d["peak_mb"] for d in sel], "o-", label=f"K={k}")
        ax[0].set_xlabel("N"), ax[0].set_ylabel("seconds"), ax[0].legend(fontsize=8)
        ax[1].set_xlabel("N"), ax[1].set_ylabel("peak MB"), ax[1].legend(fontsize=8)
        (HERE / "out").mkdir(exist_ok=True)
        fig.tight_layout()
        fig.savefig(HERE / "out" / "scale.png", dpi=100)
    except Exception as e:  # noqa: BLE001 - the table is the result; the plot is a convenience
        print(f"(no plot: {e})")


if __name__ == "__main__":
    main()
