"""Gap of split-then-order to the joint optimum on random tiny sets.

    python benchmarks/bench_gap.py [--sets 200] [--seed 0] [--board 200x40] [--k3-share 0.25]
                                   [--exact-time 30] [--search joint|none] [--exact 0]

Each set: N uniform in 6..10 points, uniform on a small board (default
200 x 40 mm, so that pairs exist and the constraints bind), K = 2 for most
sets and K = 3 for a share of them; Δ = 8 mm, s_min = 96 mm.  The planner is
``coverplan.solve(points, Machine(K), split="best", seed=0)``; the reference is
:func:`coverplan.optimum.joint_optimum` (fewest steps, then least closed
travel).  ``--search`` and ``--exact`` are passed to ``solve`` (the joint
search after the pipeline, and exact plans up to that many points; ``--exact 0``
is the heuristic alone).  Reported per group: the steps gap (planner − optimum), and over the
sets with equal steps the travel gap ``planner / optimum − 1`` in % — mean,
median, p90, max and the share of sets where the planner is optimal (within
1e-6 relative).  A further column re-places only the idle heads of the
planner's own steps optimally (:func:`coverplan.optimum.sequence_travel`): what
is left is the cost of the planner's pairing, slot choice and order.
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

import coverplan
from coverplan.optimum import joint_optimum, sequence_travel


def run(
    sets: int, seed: int, board: tuple[float, float], k3_share: float, exact_time: float, options: dict | None = None
) -> list[dict]:
    """Plan and solve every set; one record per set."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(sets):
        k = 3 if rng.random() < k3_share else 2
        n = int(rng.integers(6, 11))
        pts = rng.uniform([0.0, 0.0], board, (n, 2))
        m = coverplan.Machine(k)
        t = time.perf_counter()
        e = joint_optimum(pts, m, time_limit=exact_time)
        te = time.perf_counter() - t
        t = time.perf_counter()
        p = coverplan.solve(pts, m, split="best", seed=0, **(options or {})).plan
        ts = time.perf_counter() - t
        lp = sequence_travel(pts, p.steps, m)  # the planner's own sequence, idle heads placed optimally
        out.append(
            {
                "i": i,
                "k": k,
                "n": n,
                "opt_steps": e.n_steps,
                "opt_travel": e.travel,
                "steps": p.n_steps,
                "travel": p.travel,
                "travel_lp": lp[0] if lp else p.travel,
                "optimal": e.optimum.optimal,
                "exact_s": te,
                "solve_s": ts,
            }
        )
    return out


def summary(rows: list[dict]) -> dict:
    """Distribution of the gaps of one group of sets."""
    sg = np.array([r["steps"] - r["opt_steps"] for r in rows])
    eq = [r for r in rows if r["steps"] == r["opt_steps"]]
    tg = np.array([100.0 * (r["travel"] / r["opt_travel"] - 1.0) if r["opt_travel"] > 0 else 0.0 for r in eq])
    tl = np.array([100.0 * (r["travel_lp"] / r["opt_travel"] - 1.0) if r["opt_travel"] > 0 else 0.0 for r in eq])
    opt = np.array([r["travel"] <= r["opt_travel"] * (1 + 1e-6) + 1e-9 for r in eq])
    return {
        "sets": len(rows),
        "steps_equal": int((sg == 0).sum()),
        "steps_gap_max": int(sg.max()) if sg.size else 0,
        "mean": float(tg.mean()) if tg.size else float("nan"),
        "median": float(np.median(tg)) if tg.size else float("nan"),
        "p90": float(np.percentile(tg, 90)) if tg.size else float("nan"),
        "max": float(tg.max()) if tg.size else float("nan"),
        "lp_mean": float(tl.mean()) if tl.size else float("nan"),
        "lp_median": float(np.median(tl)) if tl.size else float("nan"),
        "share_optimal": float(opt.mean()) if opt.size else float("nan"),
        "not_proven": int(sum(not r["optimal"] for r in rows)),
        "exact_s_mean": float(np.mean([r["exact_s"] for r in rows])),
        "exact_s_max": float(np.max([r["exact_s"] for r in rows])),
        "solve_s_mean": float(np.mean([r["solve_s"] for r in rows])),
        "solve_s_max": float(np.max([r["solve_s"] for r in rows])),
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--board", default="200x40", help="board size WxH, mm")
    ap.add_argument("--k3-share", type=float, default=0.25)
    ap.add_argument("--exact-time", type=float, default=30.0, help="seconds per joint optimum")
    ap.add_argument("--search", default=None, help="joint or none (default: solve's default)")
    ap.add_argument("--exact", type=int, default=None, help="plan exactly up to this many points (solve's exact)")
    args = ap.parse_args(argv)
    options = {k: v for k, v in (("search", args.search), ("exact", args.optimum)) if v is not None}
    w, h = (float(v) for v in args.board.lower().split("x"))
    coverplan.solve(np.random.default_rng(1).uniform(0, 200, (50, 2)), coverplan.Machine(2))  # warm the kernels
    coverplan.solve(np.random.default_rng(1).uniform(0, 200, (50, 2)), coverplan.Machine(3))
    t0 = time.perf_counter()
    rows = run(args.sets, args.seed, (w, h), args.k3_share, args.exact_time, options)
    wall = time.perf_counter() - t0
    print(
        f"bench_gap: {args.sets} sets, N 6..10, board {w:g} x {h:g} mm, seed {args.seed}, "
        f"{time.strftime('%Y-%m-%d')}, {platform.machine()}, Python {platform.python_version()}, {wall:.0f} s, "
        f"solve options {options or 'default'}"
    )
    print()
    print(
        "| group | sets | steps = optimum | max steps gap | travel gap % mean | median | p90 | max | "
        "share travel-optimal | gap % mean / median, planner's steps with idle heads re-placed by LP | optimum not proven | exact s mean / max | planner s mean / max |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    groups = [("all", rows)]
    for k in (2, 3):
        groups.append((f"K = {k}", [r for r in rows if r["k"] == k]))
        for lo, hi in ((6, 7), (8, 8), (9, 10)):
            g = [r for r in rows if r["k"] == k and lo <= r["n"] <= hi]
            if g:
                groups.append((f"K = {k}, N = {lo}" + (f"–{hi}" if hi != lo else ""), g))
    for name, g in groups:
        if not g:
            continue
        s = summary(g)
        print(
            f"| {name} | {s['sets']} | {s['steps_equal']} | {s['steps_gap_max']} | {s['mean']:.1f} | {s['median']:.1f} | "
            f"{s['p90']:.1f} | {s['max']:.1f} | {100 * s['share_optimal']:.0f} % | {s['lp_mean']:.1f} / {s['lp_median']:.1f} | {s['not_proven']} | "
            f"{s['exact_s_mean']:.2f} / {s['exact_s_max']:.1f} | {s['solve_s_mean']:.2f} / {s['solve_s_max']:.2f} |"
        )


if __name__ == "__main__":
    main()
