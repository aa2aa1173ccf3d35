"""Is ``time_limit`` held?  Wall time of ``coverplan.solve(...)`` (planning only) on degenerate inputs.

Inputs: 10^5 copies of one point, 10^6 random points on 450 x 300 mm, one
column, one row, one band (all points within one footprint band), and the
VLSI set ara238025 fitted to 450 mm, 10^5 of its points drawn at random.  Each is
planned with K in {2, 4, 8} under a time limit; the table gives the wall time,
``overrun = wall / limit`` and whether the run kept ``wall <= 1.1 * limit + 2 s``.
Numba's compiled kernels are loaded first by a small plan of each K (loading
them is start-up, not planning).

    python benchmarks/bench_limits.py                 # the whole table (about 15 minutes)
    python benchmarks/bench_limits.py --quick         # 10x fewer points, 2 s limits
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np

import coverplan

VLSI = Path(__file__).resolve().parents[2] / "shared" / "data" / "vlsi" / "ara238025.tsp"


def inputs(scale: int, rng) -> list[tuple[str, np.ndarray]]:
    n5, n6 = 10**5 // scale, 10**6 // scale
    out = [
        ("10^5 copies of one point" if scale == 1 else f"{n5} copies of one point", np.tile([[10.0, 20.0]], (n5, 1))),
        (f"{n6} random 450x300", np.column_stack([rng.uniform(0, 450, n6), rng.uniform(0, 300, n6)])),
        (f"{n5} in one column", np.column_stack([np.full(n5, 5.0), rng.uniform(0, 300, n5)])),
        (f"{n5} in one row", np.column_stack([rng.uniform(0, 450, n5), np.full(n5, 5.0)])),
        (f"{n5} in one band (y in 0..16)", np.column_stack([rng.uniform(0, 450, n5), rng.uniform(0, 16, n5)])),
    ]
    if VLSI.exists():
        xy = coverplan.read_points(VLSI, fit=450.0).xy  # the whole chip on 450 mm, then 10^5 of its points
        xy = xy[np.sort(rng.choice(xy.shape[0], n5, replace=False))]
        out.append((f"ara238025 on 450 mm, {n5} of its points", xy))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--robots", type=int, nargs="*", default=[2, 4, 8])
    ap.add_argument("--limit", type=float, default=None, help="one limit for every input (default 10 s; 2 s quick)")
    ap.add_argument("--long", type=float, default=60.0, help="also plan the 10^6 random set under this limit")
    a = ap.parse_args()
    scale = 10 if a.quick else 1
    limit = a.limit or (2.0 if a.quick else 10.0)
    rng = np.random.default_rng(0)
    print(
        f"date {time.strftime('%Y-%m-%d %H:%M')}, {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}, python {platform.python_version()}, "
        f"numpy {np.__version__}"
    )
    for k in a.robots:  # load the compiled kernels of every stage
        for warm in (np.tile([[1.0, 1.0]], (300, 1)), rng.uniform(0, 300, (300, 2))):
            coverplan.solve(warm, coverplan.Machine(robots=k), time_limit=0.5)
    rows = []
    print("| input | K | limit s | wall s | overrun | held | steps | split |")
    print("| --- | ---: | ---: | ---: | ---: | :---: | ---: | --- |")
    for name, xy in inputs(scale, rng):
        for k in a.robots:
            lims = [limit] + ([a.long] if "random" in name and not a.quick and a.long else [])
            for lim in lims:
                t = time.perf_counter()
                p = coverplan.solve(xy, coverplan.Machine(robots=k), time_limit=lim)
                wall = time.perf_counter() - t
                held = wall <= 1.1 * lim + 2.0
                rows.append(held)
                print(
                    f"| {name} | {k} | {lim:g} | {wall:.1f} | {wall / lim:.2f} | {'yes' if held else 'NO'} | "
                    f"{p.n_steps} | {p.split.method} |",
                    flush=True,
                )
    print(f"\nheld in {sum(rows)} of {len(rows)} runs; load at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
