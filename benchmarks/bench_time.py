"""Benchmark of the time model: makespans on the two preset machines.

For a few real point sets, plans K = 1, 2, 4 heads with :func:`coverplan.plan`
(Δ = 8 mm, s_min = 96 mm) and times each plan with
:func:`coverplan.kinematics.time_plan` on the ``laser`` and ``mechanical``
presets: synchronous and overlapped makespans, the gain over one head, the
mean head utilisation, and whether :func:`~coverplan.kinematics.check_motion`
passes.  It also previews ``--objective time``: the same steps re-ordered by
the TSP engine on :func:`~coverplan.kinematics.axis_scaled_coords` (the
per-axis scaled Chebyshev metric) instead of millimetres.

    python benchmarks/bench_time.py                 # default sets, 10 s per plan
    python benchmarks/bench_time.py -d pcb442 -l 5

Prints a Markdown table to stdout.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

import coverplan
from coverplan import kinematics as km
from coverplan.exceptions import InputError
from coverplan.io import read_points
from coverplan.plan import Plan
from coverplan.tsp import solve

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"
SETS = {
    "pcb442": (SHARED / "tsplib" / "pcb442.tsp", 450.0),
    "pcb1173": (SHARED / "tsplib" / "pcb1173.tsp", 450.0),
    "minnowboard-turbot": (SHARED / "excellon" / "csv" / "minnowboard-turbot_F200-ThruHolePlated.ncd.csv", None),
}


def reorder_for_time(plan: Plan, spec: km.MachineSpec, limit: float) -> Plan:
    """The plan's steps re-ordered by a TSP on axis-scaled positions (seconds)."""
    tour = solve(km.axis_scaled_coords(plan.positions, spec), time_limit=limit, seed=0)
    o = np.asarray(tour.order)
    return Plan(plan.machine, plan.n_points, plan.steps[o], plan.positions[o])


def timed(plan, spec):
    """(synchronous, overlapped) reports and the geometry used."""
    for geometry in ("strict", "contract"):
        try:
            s = km.time_plan(plan, spec, policy="synchronous", geometry=geometry)
            o = km.time_plan(plan, spec, policy="overlapped", geometry=geometry)
        except InputError:
            continue
        ok = not km.check_motion(plan, spec, report=s, geometry=geometry, samples=2) and not km.check_motion(
            plan, spec, report=o, geometry=geometry, samples=2
        )
        return s, o, geometry, ok
    raise RuntimeError("plan cannot be timed")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-d", "--dataset", action="append", choices=sorted(SETS))
    ap.add_argument("-l", "--limit", type=float, default=10.0, help="planner seconds per plan")
    ap.add_argument("-k", "--robots", type=int, action="append")
    args = ap.parse_args(argv)
    names = args.dataset or list(SETS)
    ks = args.robots or [1, 2, 4]
    specs = {n: km.preset(n) for n in km.PRESETS}
    rows, orows = [], []
    for name in names:
        path, fit = SETS[name]
        pts = read_points(path, fit=fit).xy
        plans = {}
        for k in ks:
            t0 = time.perf_counter()
            plans[k] = coverplan.solve(pts, coverplan.Machine(k), time_limit=args.limit, seed=0).plan
            print(f"{name} K={k}: {plans[k].n_steps} steps in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
        for mname, spec in specs.items():
            single = km.time_plan(plans[min(ks)], spec).makespan if 1 in ks else None
            for k in ks:
                s, o, geometry, ok = timed(plans[k], spec)
                util = float(np.mean(o.utilisation))
                gain = f"{single / s.makespan:.3f} / {single / o.makespan:.3f}" if single else "-"
                rows.append(
                    f"| {name} | {len(pts)} | {mname} | {k} | {plans[k].n_steps} | {s.makespan:.2f} | "
                    f"{o.makespan:.2f} | {100 * (1 - o.makespan / s.makespan):.1f} | {gain} | {100 * util:.1f} | "
                    f"{geometry} | {'ok' if ok else 'FAIL'} |"
                )
            if 2 in ks:
                base = plans[2]
                s_travel = km.time_plan(base, spec).makespan
                tp = reorder_for_time(base, spec, args.limit)
                s_time = km.time_plan(tp, spec).makespan
                orows.append(
                    f"| {name} | {mname} | {base.travel:.0f} | {tp.travel:.0f} | {s_travel:.2f} | {s_time:.2f} | "
                    f"{100 * (1 - s_time / s_travel):.1f} |"
                )
    print(
        f"Run {datetime.date.today().isoformat()} on {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, Python {platform.python_version()}; planner limit {args.limit:g} s per plan; "
        "Δ = 8 mm, s_min = 96 mm; TSPLIB sets fitted to 450 mm.\n"
    )
    print(
        "| set | N | machine | K | steps | sync s | overlapped s | overlap saves % | gain vs K=1 (sync / overl.) | "
        "mean head util. % | geometry | check_motion |"
    )
    print("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---|---|")
    print("\n".join(rows))
    if orows:
        print(
            "\nK = 2, synchronous: the same steps ordered on mm (the planner's `travel` objective) vs on "
            "axis-scaled seconds (`axis_scaled_coords`, a preview of `--objective time`).\n"
        )
        print(
            "| set | machine | travel mm (travel order) | travel mm (time order) | makespan s (travel order) | "
            "makespan s (time order) | time order saves % |"
        )
        print("|---|---|---:|---:|---:|---:|---:|")
        print("\n".join(orows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
