"""The split and the joint search alone, on 1 and N threads, side by side.

    python benchmarks/bench_stages.py [--points 1000000] [--threads 1,2] [--repeats 2] [--stages split,search]

For uniform random points on a 450 x 300 mm plate (K = 2, the command line's
machine, seed = the number of points): :func:`coverplan.split.split`
(method ``"best"``, no limit) and :func:`coverplan.order.search.joint_search`
(steps then travel, no limit) of the pipeline's ordered plan of those points
(made once, before the clock, with ``search="none"`` on 2 threads, kept in a
temporary file).  Every run is a fresh process whose kernels are loaded
before its clock starts; the thread counts alternate within each repeat.
Printed: wall and CPU seconds (CPU / wall above 1 is the work done side by
side), the ratio of the N-thread to the one-thread wall time (medians),
whether the result is the same array at every thread count, and the load
average beside each run: the machine's other work takes cores from the
N-thread runs.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHILD = r"""
import hashlib, json, os, sys, time
import numpy as np
import coverplan
stage, n, threads, plan = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
rng = np.random.default_rng(n)
pts = np.column_stack([rng.uniform(0, 450, n), rng.uniform(0, 300, n)])
m = coverplan.Machine(2)
if stage == "split":
    from coverplan.split import split
    split(pts[:30000], m, threads=threads)  # the kernels and the side-by-side paths loaded
    run = lambda: split(pts, m, threads=threads).tuples
else:
    from coverplan.order.search import joint_search
    d = np.load(plan)
    small = coverplan.solve(pts[:2000], m, search="none").plan
    joint_search(pts[:2000], small.steps, small.positions, m, threads=threads, scan_from=0)
    run = lambda: np.concatenate(joint_search(pts, d["S"], d["P"], m, threads=threads)[:2], axis=1)
t0, c0 = time.perf_counter(), time.process_time()
out = run()
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
print(json.dumps({"wall": wall, "cpu": cpu, "load": os.getloadavg()[0],
                  "hash": hashlib.sha1(np.ascontiguousarray(out).tobytes()).hexdigest()[:12]}))
"""

PLAN = r"""
import sys
import numpy as np
import coverplan
n, path = int(sys.argv[1]), sys.argv[2]
rng = np.random.default_rng(n)
pts = np.column_stack([rng.uniform(0, 450, n), rng.uniform(0, 300, n)])
p = coverplan.solve(pts, coverplan.Machine(2), search="none", threads=2).plan
np.savez(path, S=p.steps, P=p.positions)
"""


def _run(code: str, *args) -> dict | str:
    r = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True)
    if r.returncode != 0:
        return (r.stderr.strip().splitlines() or ["?"])[-1]
    line = r.stdout.strip().splitlines()[-1] if r.stdout.strip() else "{}"
    return json.loads(line)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--stages", default="split,search")
    a = ap.parse_args()
    threads = [int(t) for t in a.threads.split(",")]
    stages = [s for s in a.stages.split(",") if s]
    print(
        f"date {time.strftime('%Y-%m-%d %H:%M', time.gmtime())} UTC, {platform.machine()}, {os.cpu_count()} cores, "
        f"load {os.getloadavg()[0]:.2f}; {a.points} random points, K = 2, no limit\n"
    )
    with tempfile.TemporaryDirectory() as tmp:
        plan = str(Path(tmp) / "plan.npz")
        if "search" in stages:
            made = _run(PLAN, a.points, plan)
            if isinstance(made, str):
                sys.exit(f"the ordered plan failed: {made}")
        print("| stage | threads | wall s | CPU s | CPU / wall | load | same |")
        print("|---|---:|---:|---:|---:|---:|:---:|")
        for stage in stages:
            runs: dict[int, list[dict]] = {t: [] for t in threads}
            for _ in range(a.repeats):
                for t in threads:
                    d = _run(CHILD, stage, a.points, t, plan)
                    if isinstance(d, str):
                        print(f"| {stage} | {t} | failed: {d} |", flush=True)
                        continue
                    runs[t].append(d)
                    same = d["hash"] == (runs[threads[0]] or [d])[0]["hash"]
                    print(
                        f"| {stage} | {t} | {d['wall']:.2f} | {d['cpu']:.2f} | {d['cpu'] / d['wall']:.2f} | "
                        f"{d['load']:.2f} | {'yes' if same else 'NO'} |",
                        flush=True,
                    )
            med = {t: statistics.median(r["wall"] for r in rs) for t, rs in runs.items() if rs}
            for t in threads[1:]:
                if t in med and threads[0] in med:
                    print(
                        f"| {stage}: {t} / {threads[0]} threads (medians) | | {med[t] / med[threads[0]]:.2f}x | | | | |"
                    )


if __name__ == "__main__":
    main()
