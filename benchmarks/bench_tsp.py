"""Benchmark of coverplan.tsp against the LKH-3 reference costs.

Runs every instance of ../shared/data/tsp (or those chosen) at the given
time limits, each run in a fresh subprocess (so the peak RSS is that run's),
and prints a Markdown table: nodes, cost in mm (tour length in µm / 1000, as
REFERENCE.md counts), LKH-3 cost, gap %, solver wall time, peak RSS.

    python benchmarks/bench_tsp.py                       # all instances, 10 s and 60 s
    python benchmarks/bench_tsp.py -i pla_r1k_2d -l 5    # one instance, 5 s
    python benchmarks/bench_tsp.py -l 10 --seed 1

The numba kernels are compiled (or loaded from cache) before the timer starts.
"""

from __future__ import annotations

import argparse
import json
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "tsp"


def lkh_reference(data=DATA):
    """{instance: LKH-3 cost mm} parsed from REFERENCE.md."""
    ref = {}
    text = (data / "REFERENCE.md").read_text()
    for line in text.splitlines():
        m = re.match(r"^\|\s*(\w+)\s*\|\s*(\d+)\s*\|\s*([\d.]+)\s*\|", line)
        if m:
            ref[m.group(1)] = (int(m.group(2)), float(m.group(3)))
    return ref


def _child(path, limit, seed):
    import numpy as np

    from coverplan.io.read.tsplib import read_tsplib
    from coverplan.tsp import solve

    name, coords = read_tsplib(path)
    solve(np.random.default_rng(0).random((200, coords.shape[1])), time_limit=0.05)  # JIT warm-up
    t0 = time.perf_counter()
    tour = solve(coords, time_limit=limit, seed=seed)
    dt = time.perf_counter() - t0
    # independent length check
    c = coords[tour.order]
    length = float(np.abs(c - np.roll(c, -1, axis=0)).max(axis=1).sum())
    assert np.array_equal(np.sort(tour.order), np.arange(len(coords)))
    assert abs(length - tour.length) <= 1e-6 * max(1.0, length)
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(json.dumps({"name": name, "nodes": len(coords), "length": length, "seconds": dt, "peak_mb": peak_mb}))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-i", "--instances", nargs="*", help="instance stems (default: all)")
    ap.add_argument("-l", "--limits", nargs="*", type=float, default=[10.0, 60.0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--data", type=Path, default=DATA)
    ap.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        _child(args.child[0], float(args.child[1]), int(args.child[2]))
        return 0
    ref = lkh_reference(args.data)
    names = args.instances or sorted(ref, key=lambda s: ref[s][0])
    print("| instance | nodes | limit s | cost mm | LKH-3 mm | gap % | wall s | peak RSS MB |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|", flush=True)
    for limit in args.limits:
        for name in names:
            path = args.data / f"{name}.tsp"
            out = subprocess.run(
                [sys.executable, __file__, "--child", str(path), str(limit), str(args.seed)],
                capture_output=True,
                text=True,
                check=False,
            )
            if out.returncode != 0:
                print(f"| {name} | – | {limit:g} | FAILED: {out.stderr.strip().splitlines()[-1:]} |", flush=True)
                continue
            r = json.loads(out.stdout.strip().splitlines()[-1])
            cost = r["length"] / 1000.0
            lkh = ref.get(name, (None, None))[1]
            gap = f"{100.0 * (cost - lkh) / lkh:+.2f}" if lkh else "–"
            print(
                f"| {name} | {r['nodes']} | {limit:g} | {cost:.1f} | {lkh if lkh else '–'} | {gap} "
                f"| {r['seconds']:.1f} | {r['peak_mb']:.0f} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
