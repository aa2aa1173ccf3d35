"""Benchmark of coverplan.tsp with 1 and N threads, side by side.

Runs each instance under each configuration ``THREADS:LIMIT`` (threads,
time limit in s), the configurations alternating within each repeat, every
run in a fresh subprocess (so the peak RSS is that run's), and prints a
Markdown table of medians over the repeats: cost in mm (tour length in µm /
1000, as REFERENCE.md counts), gap to the LKH-3 reference, wall time, CPU
time of the process (all threads) and peak RSS, plus the individual costs.
The load average is printed before and after.

    python benchmarks/bench_threads.py                                  # pla85900 2d/4d, 1:60 2:40 2:60
    python benchmarks/bench_threads.py -i rl11849_2d -c 1:10 2:10 -r 3
    python benchmarks/bench_threads.py -c 1:20 2:20 --deterministic

The numba kernels are compiled (or loaded from cache) before the timer starts.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_tsp import DATA, lkh_reference  # noqa: E402


def _child(path, threads, limit, seed, deterministic):
    import numpy as np

    from coverplan.io.read.tsplib import read_tsplib
    from coverplan.tsp import solve

    name, coords = read_tsplib(path)
    warm = np.random.default_rng(0).random((3000, coords.shape[1]))
    solve(warm, time_limit=0.3, threads=threads, deterministic=deterministic)  # JIT warm-up
    t0 = time.perf_counter()
    c0 = time.process_time()
    tour = solve(coords, time_limit=limit, seed=seed, threads=threads, deterministic=deterministic)
    dt = time.perf_counter() - t0
    cpu = time.process_time() - c0
    c = coords[tour.order]
    length = float(np.abs(c - np.roll(c, -1, axis=0)).max(axis=1).sum())
    assert np.array_equal(np.sort(tour.order), np.arange(len(coords)))
    assert abs(length - tour.length) <= 1e-6 * max(1.0, length)
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(
        json.dumps(
            {"name": name, "nodes": len(coords), "length": length, "seconds": dt, "cpu": cpu, "peak_mb": peak_mb}
        )
    )


def _config(text):
    try:
        th, lim = text.split(":")
        return int(th), float(lim)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected THREADS:LIMIT, got {text!r}") from None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-i", "--instances", nargs="*", default=["pla85900_2d", "pla85900_4d"])
    ap.add_argument(
        "-c", "--configs", nargs="*", type=_config, default=[(1, 60.0), (2, 40.0), (2, 60.0)], help="THREADS:LIMIT ..."
    )
    ap.add_argument("-r", "--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--deterministic", action="store_true")
    ap.add_argument("--data", type=Path, default=DATA)
    ap.add_argument("--child", nargs=5, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        p, th, lim, seed, det = args.child
        _child(p, int(th), float(lim), int(seed), det == "1")
        return 0
    ref = lkh_reference(args.data)
    print(
        f"load average before: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f}", flush=True
    )
    runs = {}
    for rep in range(args.repeats):
        for name in args.instances:
            for th, lim in args.configs:
                cmd = [
                    sys.executable,
                    __file__,
                    "--child",
                    str(args.data / f"{name}.tsp"),
                    str(th),
                    str(lim),
                    str(args.seed),
                    "1" if args.deterministic else "0",
                ]
                out = subprocess.run(cmd, capture_output=True, text=True, check=False)
                if out.returncode != 0:
                    print(f"{name} {th}:{lim:g} FAILED: {out.stderr.strip().splitlines()[-1:]}", flush=True)
                    continue
                r = json.loads(out.stdout.strip().splitlines()[-1])
                r["load"] = os.getloadavg()[0]
                runs.setdefault((name, th, lim), []).append(r)
                print(
                    f"# repeat {rep + 1}: {name} threads={th} limit={lim:g}: "
                    f"{r['length'] / 1000:.1f} mm, {r['seconds']:.1f} s wall, {r['cpu']:.1f} s CPU, "
                    f"load {r['load']:.2f}",
                    file=sys.stderr,
                    flush=True,
                )
    print(f"load average after: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f}")
    print()
    print(
        "| instance | nodes | threads | limit s | median cost mm | LKH-3 mm | gap % | median wall s "
        "| median CPU s | peak RSS MB | costs of the runs mm |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    for name in args.instances:
        for th, lim in args.configs:
            rs = runs.get((name, th, lim))
            if not rs:
                continue
            cost = statistics.median(r["length"] for r in rs) / 1000.0
            lkh = ref.get(name, (None, None))[1]
            gap = f"{100.0 * (cost - lkh) / lkh:+.2f}" if lkh else "–"
            each = ", ".join(f"{r['length'] / 1000:.1f}" for r in rs)
            print(
                f"| {name} | {rs[0]['nodes']} | {th} | {lim:g} | {cost:.1f} | {lkh if lkh else '–'} "
                f"| {gap} | {statistics.median(r['seconds'] for r in rs):.1f} "
                f"| {statistics.median(r['cpu'] for r in rs):.1f} "
                f"| {max(r['peak_mb'] for r in rs):.0f} | {each} |"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
