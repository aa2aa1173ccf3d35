"""Whole plans on 1 and N threads, side by side: wall time, quality and peak memory.

    python benchmarks/bench_parallel.py [--points 200000] [--robots 2] [--threads 1,2] [--repeats 3]
                                        [--time-limit SEC | --time-limit 1:600,2:360] [--objective travel|time]
                                        [--board excellon/boards/FILE [--panel 3x4]]

Each run is a fresh process (``coverplan.solve`` with ``baseline=True`` on
random points on a 450 x 300 mm plate, the given seed; or with ``--board`` a
drill file of ``../shared/data``, each tool its own pass), the thread counts
measured alternately, ``--repeats`` times each; the table gives medians of
wall seconds, the K-head travel, the single-head travel and the peak RSS, and
a second table the medians of each stage's seconds.
``--time-limit`` is one limit for every thread count, or ``threads:seconds``
pairs (``1:600,2:360`` gives one thread 600 s and two threads 360 s).
With 2 or more threads the baseline runs beside the K-head work and the
K-head ordering's TSP improves segments of its tour on every thread, so the
plans of 1 and N threads differ (``deterministic=True`` would make them the
same); the travel columns say by how much.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

CHILD = r"""
import json, resource, sys, time
import numpy as np
import coverplan
from coverplan.io import read_points
from coverplan.io.read.panel import panelise, parse_panel
n, k, threads, limit, objective = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5]
board, panel = sys.argv[6], sys.argv[7]
if board == "none":
    pts = np.random.default_rng(0).uniform(0, [450.0, 300.0], (n, 2))
    coverplan.solve(pts[:300], coverplan.Machine(k), baseline=True)  # compile outside the clock
else:  # a PointSet: each drill tool its own pass
    pts = read_points(board)
    if panel != "none":
        pts = panelise(pts, *parse_panel(panel), gap=(5.0, 5.0))
    coverplan.solve(pts.xy[:300], coverplan.Machine(k), baseline=True)
t = time.perf_counter()
p = coverplan.solve(pts, coverplan.Machine(k), baseline=True, threads=threads,
                    time_limit=None if limit == "none" else float(limit), objective=objective,
                    kinematics="laser" if objective == "time" else None).plan
wall = time.perf_counter() - t
print(json.dumps({"wall": wall, "travel": p.travel, "single": p.metrics.single_robot_travel,
                  "steps": p.n_steps, "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "timings": p.timings}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, default=200_000)
    ap.add_argument("--robots", type=int, default=2)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--time-limit", default="none")
    ap.add_argument("--objective", default="travel", choices=["travel", "time"])
    ap.add_argument("--board", default=None, help="a drill file under ../shared/data (instead of random points)")
    ap.add_argument("--panel", default=None, help="with --board: step and repeat it, e.g. 3x4")
    a = ap.parse_args()
    board = "none" if a.board is None else str(HERE.parents[1] / "shared" / "data" / a.board)
    counts = [int(t) for t in a.threads.split(",")]
    if ":" in a.time_limit:
        limits = {int(t): sec for t, sec in (pair.split(":") for pair in a.time_limit.split(","))}
        counts = sorted(limits)
    else:
        limits = dict.fromkeys(counts, a.time_limit)
    env = dict(os.environ, PYTHONPATH=str(HERE.parent / "src"))
    runs: dict[int, list[dict]] = {t: [] for t in counts}
    for _ in range(a.repeats):
        for t in counts:
            out = subprocess.run(
                [sys.executable, "-c", CHILD, str(a.points), str(a.robots), str(t), limits[t], a.objective]
                + [board, a.panel or "none"],
                capture_output=True,
                text=True,
                env=env,
                check=True,
            )
            runs[t].append(json.loads(out.stdout.strip().splitlines()[-1]))
            print(f"  threads {t}: {runs[t][-1]}", file=sys.stderr)
    print(
        f"# {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} CPUs, load {os.getloadavg()[0]:.1f}; "
        f"{'N = ' + str(a.points) if a.board is None else a.board + ' ' + (a.panel or '')}, K = {a.robots}, "
        f"limit {a.time_limit}, objective {a.objective}, {a.repeats} repeats (medians)"
    )
    print("| threads | limit s | wall s | travel mm | single-head mm | steps | peak RSS MB |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for t in counts:
        r = runs[t]
        med = {key: statistics.median(x[key] for x in r) for key in ("wall", "travel", "single", "steps", "rss_mb")}
        print(
            f"| {t} | {limits[t]} | {med['wall']:.1f} | {med['travel']:.1f} | {med['single']:.1f} | {med['steps']:.0f} | "
            f"{med['rss_mb']:.0f} |"
        )
    stages = ("split", "order", "search", "baseline")
    print("\nStage seconds (medians of `Plan.timings`; the baseline runs beside the K-head work on 2+ threads):\n")
    print("| threads | " + " | ".join(f"{st} s" for st in stages) + " |")
    print("|---:|" + "---:|" * len(stages))
    for t in counts:
        cells = [statistics.median(x["timings"].get(st, 0.0) for x in runs[t]) for st in stages]
        print(f"| {t} | " + " | ".join(f"{c:.1f}" for c in cells) + " |")


if __name__ == "__main__":
    main()
