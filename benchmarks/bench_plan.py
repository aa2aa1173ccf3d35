"""Whole-plan benchmark: real data sets, K = 2 and K = 4, with the single-head baseline.

Each case runs in its own subprocess so that its peak memory (ru_maxrss) is its own.
Prints a Markdown table: points, steps, pairs/full tuples, singletons, travel, single-head
travel, travel ratio, gain (w = 0.5), seconds per stage, wall time, peak memory.

    python benchmarks/bench_plan.py [--cases pla85900,ara238025] [--robots 2,4] [--split best]
                                    [--time-limit S] [--search joint|none] [--translation on|off]
                                    [--shared ../shared]

``--search none`` plans without the joint search; ``--translation off`` without the pairs of a
dominant step-and-repeat shift (``coverplan.split.translation``): both together are the pipeline
of the paper with the exact split.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
CASES = {
    "rl11849": ("tsplib/rl11849.tsp", None),
    "pla85900": ("tsplib/pla85900.tsp", None),
    "ara238025": ("vlsi/ara238025.tsp", None),
    "limesdr-qpcie 6x8 panel": ("excellon/boards/limesdr-qpcie_1v2-RoundHoles.TXT", "6x8"),
    "limesdr-qpcie 3x4 panel": ("excellon/boards/limesdr-qpcie_1v2-RoundHoles.TXT", "3x4"),
}

CHILD = r"""
import json, resource, sys, time
import numpy as np
import coverplan
from coverplan.io import read_points
from coverplan.io.read.panel import panelise, parse_panel
path, panel, k, split, tl, search, translation = sys.argv[1:3] + [int(sys.argv[3])] + sys.argv[4:8]
if translation == "off":
    import coverplan.split
    coverplan.split.dominant_shift = lambda *a, **kw: None
tl = None if tl == "none" else float(tl)
t0 = time.perf_counter()
if panel != "none":
    ps = read_points(path)
    nx, ny = parse_panel(panel)
    ps = panelise(ps, nx, ny, gap=(5.0, 5.0))
else:
    ps = read_points(path, fit=450.0)
read_s = time.perf_counter() - t0
# compile the numba kernels outside the clock (a warm cache makes this instant)
coverplan.solve(ps.xy[:200], coverplan.Machine(k), split=split, baseline=True)
t0 = time.perf_counter()
p = coverplan.solve(ps.xy, coverplan.Machine(k), split=split, baseline=True, time_limit=tl, search=search).plan
wall = time.perf_counter() - t0
m, s = p.metrics, p.split
print(json.dumps({"points": p.n_points, "steps": p.n_steps, "full": s.full,
  "singletons": s.singletons, "certified": s.certified, "travel": m.travel,
  "single": m.single_robot_travel, "gain": m.gain, "timings": p.timings, "read": read_s,
  "wall": wall, "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--robots", default="2,4")
    ap.add_argument("--split", default="best")
    ap.add_argument("--time-limit", default="none")
    ap.add_argument("--search", default="joint", choices=["joint", "none"])
    ap.add_argument("--translation", default="on", choices=["on", "off"])
    ap.add_argument("--shared", default=str(HERE.parent.parent / "shared"))
    a = ap.parse_args()
    data = Path(a.shared) / "data"
    print(
        f"split={a.split} time_limit={a.time_limit} search={a.search} translation={a.translation}"
        f"  ({time.strftime('%Y-%m-%d %H:%M')}, load {os.getloadavg()[0]:.1f})\n"
    )
    print(
        "| set | K | points | steps | full | singletons | certified | travel mm | 1-head mm | ratio | gain "
        "| split s | order s | insert s | baseline s | wall s | peak MB |"
    )
    print("|---|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name in a.cases.split(","):
        rel, panel = CASES[name]
        for k in map(int, a.robots.split(",")):
            split = a.split if k == 2 or a.split != "exact" else "best"
            r = subprocess.run(
                [
                    sys.executable,
                    "-c",
                    CHILD,
                    str(data / rel),
                    panel or "none",
                    str(k),
                    split,
                    a.time_limit,
                    a.search,
                    a.translation,
                ],
                capture_output=True,
                text=True,
            )
            if r.returncode != 0:
                print(
                    f"| {name} | {k} | failed: {r.stderr.strip().splitlines()[-1] if r.stderr.strip() else r.returncode} |"
                )
                continue
            d = json.loads(r.stdout.strip().splitlines()[-1])
            t = d["timings"]
            print(
                f"| {name} | {k} | {d['points']} | {d['steps']} | {d['full']} | {d['singletons']} | "
                f"{d['certified'] if d['certified'] is not None else '-'} | {d['travel']:.1f} | {d['single']:.1f} | "
                f"{d['travel'] / d['single']:.3f} | {d['gain']:.3f} | {t.get('split', 0):.2f} | {t.get('order', 0):.1f} | "
                f"{t.get('insert', 0):.2f} | {t.get('baseline', 0):.1f} | {d['wall']:.1f} | {d['peak_mb']:.0f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
