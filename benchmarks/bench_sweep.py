"""Benchmark of ``coverplan.sweep.run_sweep``: serial vs a 2-worker LocalCluster.

A sweep over real Excellon boards of ``../shared/data/excellon/boards``
(in their own mm, one pass per drill tool) and TSPLIB pcb3038 fitted to
450 mm, over a grid of K, s_min and Δ.  It runs the sweep twice into fresh
folders -- serially in this process, then on a ``LocalCluster`` of
``--workers`` single-threaded processes -- checks that both give the same
table (timing columns aside), and prints Markdown: wall times and scaling
efficiency ``T_serial / (workers * T_cluster)``, and the gain tables.

    python benchmarks/bench_sweep.py                  # the RESULTS.md run
    python benchmarks/bench_sweep.py --quick          # two small boards, K = 1, 2
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

from coverplan.io import read_points, write_points_csv
from coverplan.sweep import TIMING_COLUMNS, run_sweep

BOARDS = Path(__file__).resolve().parents[2] / "shared" / "data" / "excellon" / "boards"
TSPLIB = Path(__file__).resolve().parents[2] / "shared" / "data" / "tsplib"
DEFAULT_BOARDS = ["ulx3s-PTH.drl", "olimex_a64-olinuxino_revG-PTH.drl", "minnowboard-turbot_F200-ThruHolePlated.ncd"]


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _strip(rows):
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--split", default="greedy", choices=["greedy", "best"])
    ap.add_argument("--robots", default="2,4")
    ap.add_argument("--s-min", default="32,64")
    ap.add_argument("--delta", default="8")
    ap.add_argument("--quick", action="store_true", help="two small boards, K = 1, 2, s_min 96")
    ap.add_argument("--keep", type=Path, default=None, help="keep the sweep folders here")
    args = ap.parse_args(argv)

    from distributed import LocalCluster

    from coverplan.sweep import parse_values

    robots = parse_values("1,2" if args.quick else args.robots, kind=int, name="robots")
    s_min = parse_values("96" if args.quick else args.s_min, name="s-min")
    delta = parse_values(args.delta, name="delta")
    base = args.keep or Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    base.mkdir(parents=True, exist_ok=True)
    inputs = [BOARDS / b for b in (DEFAULT_BOARDS[:2] if args.quick else DEFAULT_BOARDS)]
    if not args.quick:  # a large set: pcb3038 on a 450 mm panel, as a CSV in mm
        pcb = base / "pcb3038_450mm.csv"
        write_points_csv(pcb, read_points(TSPLIB / "pcb3038.tsp", fit=450.0).xy)
        inputs.append(pcb)

    t = time.perf_counter()
    serial = run_sweep(
        inputs, heads=robots, s_min=s_min, delta=delta, out=base / "serial", split=args.split, serial=True
    )
    t_serial = time.perf_counter() - t

    t = time.perf_counter()
    cluster = LocalCluster(
        n_workers=args.workers, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    )
    t_start = time.perf_counter() - t
    try:
        t = time.perf_counter()
        dist = run_sweep(
            inputs,
            heads=robots,
            s_min=s_min,
            delta=delta,
            out=base / "cluster",
            split=args.split,
            scheduler=cluster.scheduler_address,
        )
        t_dist = time.perf_counter() - t
    finally:
        cluster.close()
    same = _strip(serial) == _strip(dist)
    task_s = sum(r["seconds"] or 0.0 for r in serial)
    eff = t_serial / (args.workers * t_dist)

    print(
        f"`python benchmarks/bench_sweep.py{' --quick' if args.quick else ''}` "
        f"{datetime.date.today().isoformat()}, {_cpu()} ({os.cpu_count()} vCPU, shared with other "
        f"benchmarks), Python {platform.python_version()}; split={args.split}, seed 0, no time limit."
    )
    print(
        f"{len(inputs)} inputs x K {robots} x s_min {s_min} x Δ {delta} = {len(serial)} tasks; "
        f"tables serial == cluster (timings aside): {'yes' if same else 'NO'}.\n"
    )
    print("| run | wall s | task s (sum) | speed-up | scaling efficiency |")
    print("|---|---:|---:|---:|---:|")
    print(f"| serial (in process) | {t_serial:.1f} | {task_s:.1f} | 1.00 | - |")
    print(
        f"| LocalCluster {args.workers} workers (+{t_start:.1f} s start) | {t_dist:.1f} | "
        f"{sum(r['seconds'] or 0.0 for r in dist):.1f} | {t_serial / t_dist:.2f} | {eff:.0%} |"
    )
    print()
    for metric in ("gain", "steps"):
        cols = [(k, s, d) for k in robots for s in s_min for d in delta]
        head = " | ".join(f"K={k} s={s:g}" + (f" Δ={d:g}" if len(delta) > 1 else "") for k, s, d in cols)
        print(f"{metric} (Eq. 5, w = 0.5)" if metric == "gain" else metric)
        print()
        print(f"| input | N | {head} |")
        print("|---|---:|" + "---:|" * len(cols))
        for name in dict.fromkeys(r["name"] for r in serial):
            rows = {(r["robots"], r["s_min"], r["delta"]): r for r in serial if r["name"] == name}
            n = next((r["points"] for r in rows.values() if r["points"]), "-")
            cells = []
            for c in cols:
                r = rows.get(c)
                v = None if r is None else r[metric]
                cells.append(
                    "err" if r and r["error"] else ("-" if v is None else (f"{v:.3f}" if metric == "gain" else str(v)))
                )
            print(f"| {name} | {n} | " + " | ".join(cells) + " |")
        print()
    errors = [r for r in serial if r["error"]]
    for r in errors:
        print(f"- error: {r['name']} K={r['robots']} s_min={r['s_min']:g}: {r['error']}")
    print(f"(sweep folders: {base})")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
