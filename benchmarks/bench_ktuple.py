"""K-tuple split against its lower bound, and whole K = 4 plans against the gantry targets.

    python benchmarks/bench_ktuple.py [--robots 3,4] [--spacing both] [--plans] [--time-limit S]
                                      [--cases NAME,...] [--json OUT]

Split table, per set, K and spacing rule (``Machine(K, spacing=...)``, Δ = 8 mm,
s_min = 96 mm): N, steps of ``split(points, machine)`` ("best"), the lower bound
``info["lower_bound"]`` (:mod:`coverplan.split.bounds`) and which part gives it,
steps / bound, steps / ⌈N/K⌉, the steps of the greedy variants alone
(``ktuple_best`` + merge: the split before the band-exact round-robin) and the
split's seconds (numba compiled before the clock).

Plans (``--plans``, K = 4, gantry rule): ``coverplan.solve(points, Machine(4),
baseline=True, time_limit=--time-limit)``: steps, steps / ⌈N/4⌉, travel ratio
(K-head / single head), gain (Eq. 5, w = 0.5), against the targets:

* ara238025 fitted to 450 mm: gain ≥ 2.0 and steps ≤ 1.25 ⌈N/4⌉;
* the other large VLSI sets fitted to 500 mm: gain ≥ 2.3 (the data holds no other
  10^5-point VLSI set: the five largest, 33–59k points, stand in; the three taller than
  wide are also run turned 90°, long side along x);
* a step-and-repeat panel with a multiple of 4 board columns and pitch ≥ s_min:
  every step full, travel ≤ 0.26 × the single head.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

import coverplan
from coverplan.io import read_points
from coverplan.io.read.panel import panelise
from coverplan.machine import Machine
from coverplan.split import ktuple_best, split
from coverplan.split.merge import merge_partials

SHARED = Path(__file__).resolve().parents[2] / "shared"
DATA = SHARED / "data"
VLSI_LARGE = ["dan59296", "pba38478", "bby34656", "fry33203", "xib32892"]
# (name, loader, kind)
CASES = (
    [("ara238025@450", lambda: read_points(DATA / "vlsi/ara238025.tsp", fit=450).xy, "ara")]
    + [(f"{v}@500", (lambda v=v: read_points(DATA / f"vlsi/{v}.tsp", fit=500).xy), "vlsi") for v in VLSI_LARGE]
    # the tall sets turned 90 degrees (the board's long side along the gantry, x)
    + [
        (f"{v}@500 rotated", (lambda v=v: read_points(DATA / f"vlsi/{v}.tsp", fit=500).xy[:, ::-1]), "vlsi")
        for v in ("dan59296", "fry33203", "xib32892")
    ]
    + [
        (f"{t}@450", (lambda t=t: read_points(DATA / f"tsplib/{t}.tsp", fit=450).xy), "tsplib")
        for t in ("pla85900", "pla33810", "rl11849")
    ]
    + [
        (
            "limesdr-qpcie 8x6 panel",
            lambda: panelise(read_points(DATA / "excellon/boards/limesdr-qpcie_1v2-RoundHoles.TXT"), 8, 6, gap=5.0).xy,
            "panel",
        ),
        (
            "ulx3s-PTH 4x6 panel pitch 96",
            lambda: panelise(read_points(DATA / "excellon/boards/ulx3s-PTH.drl"), 4, 6, pitch=(96.0, 55.0)).xy,
            "panel",
        ),
    ]
)


def _part(bound: dict, lb: int) -> str:
    """The parts of the bound that reach it."""
    names = [k for k in ("count", "window", "drift", "pairs", "pairs_global") if bound.get(k) == lb]
    return "+".join(names) or "sum of group maxima"


def split_row(name: str, pts: np.ndarray, k: int, spacing: str) -> dict:
    m = Machine(k, spacing=spacing)
    t = time.perf_counter()
    s = split(pts, m)
    sec = time.perf_counter() - t
    old = merge_partials(pts, ktuple_best(pts, m), m)
    n = pts.shape[0]
    lb = int(s.info["lower_bound"])
    return {
        "set": name,
        "n": n,
        "k": k,
        "spacing": spacing,
        "steps": int(s.tuples.shape[0]),
        "bound": lb,
        "bound_part": _part(s.info["bound"], lb),
        "steps_over_bound": s.tuples.shape[0] / lb,
        "steps_over_nk": s.tuples.shape[0] / -(-n // k),
        "greedy_steps": int(old.tuples.shape[0]),
        "method": s.method,
        "full": s.full,
        "seconds": sec,
        "bound_parts": s.info["bound"],
    }


def plan_row(name: str, kind: str, pts: np.ndarray, time_limit: float | None) -> dict:
    t = time.perf_counter()
    p = coverplan.solve(pts, Machine(4), baseline=True, time_limit=time_limit, seed=0).plan
    wall = time.perf_counter() - t
    n = pts.shape[0]
    sizes = (p.steps >= 0).sum(axis=1)
    ratio = p.travel / p.metrics.single_robot_travel
    g = p.metrics.gain
    nk = -(-n // 4)
    checks = []
    if kind == "ara":
        checks.append(f"gain ≥ 2.0: {'ok' if g >= 2.0 else f'MISS by {g - 2.0:+.3f}'}")
        checks.append(f"steps ≤ 1.25⌈N/4⌉: {'ok' if p.n_steps <= 1.25 * nk else f'MISS ({p.n_steps / nk:.3f}×)'}")
    elif kind == "vlsi":
        checks.append(f"gain ≥ 2.3: {'ok' if g >= 2.3 else f'MISS by {g - 2.3:+.3f}'}")
    elif kind == "panel":
        full = int((sizes == 4).sum())
        checks.append("all full: " + ("ok" if full == p.n_steps else f"MISS ({p.n_steps - full} partial)"))
        checks.append(f"travel ≤ 0.26: {'ok' if ratio <= 0.26 else f'MISS by {ratio - 0.26:+.3f}'}")
    return {
        "set": name,
        "kind": kind,
        "n": n,
        "steps": p.n_steps,
        "steps_over_nk": p.n_steps / nk,
        "bound": p.split.details.get("lower_bound"),
        "travel": p.travel,
        "single": p.metrics.single_robot_travel,
        "ratio": ratio,
        "gain": g,
        "full": int((sizes == 4).sum()),
        "checks": "; ".join(checks),
        "split_s": p.timings.get("split"),
        "wall": wall,
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default="3,4")
    ap.add_argument("--spacing", default="both", choices=["gantry", "paper", "both"])
    ap.add_argument("--plans", action="store_true", help="also plan the target sets (K = 4, gantry)")
    ap.add_argument("--no-splits", action="store_true", help="skip the split table")
    ap.add_argument("--time-limit", type=float, default=170.0, help="seconds per plan")
    ap.add_argument("--cases", default=None, help="comma-separated names (prefix match)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    ks = [int(k) for k in args.robots.split(",")]
    rules = ["gantry", "paper"] if args.spacing == "both" else [args.spacing]
    cases = CASES
    if args.cases:
        want = args.cases.split(",")
        cases = [c for c in CASES if any(c[0].startswith(w) for w in want)]
    print(
        f"# bench_ktuple {time.strftime('%Y-%m-%d %H:%M')} on {platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}",
        file=sys.stderr,
    )
    warm = np.random.default_rng(0).uniform(0, 400, (400, 2))
    for k in ks:
        for r in rules:
            split(warm, Machine(k, spacing=r))
    if args.plans:
        coverplan.solve(warm, Machine(4), baseline=True)
    rows, plans = [], []
    for name, load, kind in cases:
        pts = np.asarray(load(), dtype=np.float64)
        print(f"{name}: {pts.shape[0]} points", file=sys.stderr, flush=True)
        if not args.no_splits:
            for k in ks:
                for r in rules:
                    rows.append(split_row(name, pts, k, r))
                    print("  ", {a: b for a, b in rows[-1].items() if a != "bound_parts"}, file=sys.stderr, flush=True)
        if args.plans and kind in ("ara", "vlsi", "panel"):
            plans.append(plan_row(name, kind, pts, args.time_limit))
            print("  plan", plans[-1], file=sys.stderr, flush=True)
        if args.json:
            Path(args.json).write_text(json.dumps({"splits": rows, "plans": plans}, default=str, indent=1))
    if rows:
        print(
            "| set | N | K | rule | steps | bound | bound from | steps/bound | steps/⌈N/K⌉ | greedy steps | split s |"
        )
        print("|---|---:|---:|---|---:|---:|---|---:|---:|---:|---:|")
        for r in rows:
            print(
                f"| {r['set']} | {r['n']} | {r['k']} | {r['spacing']} | {r['steps']} | {r['bound']} | {r['bound_part']} | "
                f"{r['steps_over_bound']:.3f} | {r['steps_over_nk']:.3f} | {r['greedy_steps']} | {r['seconds']:.2f} |"
            )
    if plans:
        print()
        print(
            "| set | N | steps | steps/⌈N/4⌉ | bound | full | K-head m | 1-head m | travel ratio | gain | targets | split s | wall s |"
        )
        print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|")
        for p in plans:
            print(
                f"| {p['set']} | {p['n']} | {p['steps']} | {p['steps_over_nk']:.3f} | {p['bound']} | {p['full']} | "
                f"{p['travel'] / 1000:.3f} | {p['single'] / 1000:.3f} | {p['ratio']:.3f} | {p['gain']:.3f} | "
                f"{p['checks']} | {p['split_s']:.2f} | {p['wall']:.0f} |"
            )


if __name__ == "__main__":
    main()
