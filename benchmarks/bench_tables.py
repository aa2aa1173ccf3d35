"""The paper's Tables I–V for given inputs, with the paper's figures and the targets set for them.

    python benchmarks/bench_tables.py [DATASET ...] [--fit 450] [--panel 3x4] [--time-limit S]
                                      [--split-time S] [--robots 2,4] [--spacing gantry|paper|both]
                                      [--json OUT]

Δ = 8 mm, s_min = 96 mm, w = 0.5.  TSPLIB/CSV inputs are fitted so that the
larger side spans ``--fit`` mm; Excellon boards are read in their own mm and
step-and-repeated into a ``--panel`` panel (gap 5 mm).

Tables printed:

I    split: greedy (Algorithm 1, ``band_greedy``) vs exact (maximum matching,
     ``split(method="exact")`` within ``--split-time``): pairs, singletons,
     seconds, the Tutte–Berge upper bound and whether the split is certified.
II   tour cost by stage of the K = 2 plan (m): construction only (the TSP
     engine's construction, ``time_limit=0``, over the plan's full tuples),
     ``tour_full`` (construction + the engine's local search over the
     split's full tuples), ``tour_inserted`` (partial tuples inserted),
     ``tour_exchanged`` (after partner exchange / re-pairing, when it moved
     anything) and ``tour_final``.
III  processing cost (steps), K-head travel, single-head travel (m), their
     ratio and the gain of Eq. 5 (w = 0.5), K = 2, against the targets.
IV   K = 4 tuple counts of the final plan (quads, triples, pairs, singles).
V    as III for K = 4.

Every plan is ``coverplan.solve(points, Machine(K, spacing=--spacing), split="best", baseline=True,
time_limit=--time-limit, seed=0)``.  With ``--spacing both`` every K > 2 is planned under the gantry
rule and the paper's rule (Eq. 6; the same for K = 2), Tables I–V show the gantry plans and one more
table puts the two rules side by side.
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
from coverplan.io.read.panel import panelise, parse_panel
from coverplan.split import split as split_points
from coverplan.split.greedy import band_greedy
from coverplan.tsp import solve

SHARED = Path(__file__).resolve().parents[2] / "shared"
DEFAULTS = [
    str(SHARED / "data/tsplib/pla33810.tsp"),
    str(SHARED / "data/tsplib/pla85900.tsp"),
    str(SHARED / "data/vlsi/ara238025.tsp"),
    str(SHARED / "data/tsplib/rl11849.tsp"),
    str(SHARED / "data/excellon/boards/limesdr-qpcie_1v2-RoundHoles.TXT"),
]

# The paper's own figures (text of Tables I–V), for reference.
PAPER_I = [  # points, greedy pairs, singletons, s, matching pairs, singletons, s
    (1396, 695, 6, 0.45, 696, 4, 5),
    (11109, 3029, 5051, 0.97, 4137, 2835, 94),
    (27810, 13840, 130, 5.17, 13905, 0, 1528),
    (135300, 67649, 2, 107, None, None, None),
    (167536, 83739, 58, 172, None, None, None),
    (181758, 90866, 26, 217, None, None, None),
    (198570, 99279, 12, 246, None, None, None),
    (211856, 105845, 166, 288, None, None, None),
]
PAPER_II = [
    (67649, 124.428, 110.343, 103.289),
    (83739, 140.898, 124.091, 115.462),
    (90866, 121.523, 106.434, 100.253),
    (99729, 165.527, 148.353, 140.162),
    (105845, 150.255, 132.048, 121.911),
]  # pairs, Quick-Boruvka, LK, improved (m)
PAPER_III = [
    (135300, 67651, 103.289, 93.535, 1.453),
    (167536, 83797, 115.462, 97.329, 1.42),
    (181758, 90892, 100.253, 86.828, 1.43),
    (198570, 99291, 140.162, 125.365, 1.447),
    (211856, 106011, 121.911, 98.219, 1.40),
]
PAPER_IV = [
    (167536, 41874, 5, 10, 5, 41894),
    (198570, 49632, 6, 9, 6, 49653),
    (211856, 52954, 7, 5, 9, 52975),
    (135300, 33792, 29, 8, 29, 33858),
    (181758, 45398, 5, 57, 37, 45497),
]
PAPER_V = [
    (135300, 33858, 31.482, 93.535, 3.48),
    (167536, 41894, 136.691, 97.329, 2.35),
    (181758, 45497, 54.079, 86.828, 2.8),
    (198570, 49653, 159.197, 125.365, 2.39),
    (211856, 52975, 147.153, 98.219, 2.33),
]

# Targets: (max travel ratio, min gain) by kind, K = 2; min gain at K = 4.
RATIO_TARGET = {"panel": 0.55, "pla": 0.80, "vlsi": 1.0}
GAIN2_TARGET = {"panel": 1.9}
GAIN2_ALL = 1.5
GAIN4_TARGET = {"panel": 3.5}
GAIN4_ALL = 2.8


def kind_of(path: str, panel: bool) -> str:
    """``"panel"``, ``"pla"``, ``"vlsi"`` or ``"other"`` (which targets apply)."""
    p = Path(path)
    if panel:
        return "panel"
    if p.name.lower().startswith("pla"):
        return "pla"
    if "vlsi" in p.parts:
        return "vlsi"
    return "other"


def load(path: str, fit: float, panel: str | None) -> tuple[str, str, np.ndarray]:
    """Read one dataset: (label, kind, (N, 2) points in mm)."""
    is_excellon = Path(path).suffix.lower() not in (".tsp", ".csv", ".txt") or "excellon" in Path(path).parts
    if is_excellon and panel:
        ps = read_points(path)
        nx, ny = parse_panel(panel)
        ps = panelise(ps, nx, ny, gap=(5.0, 5.0))
        label = f"{Path(path).stem} {nx}x{ny}"
        return label, "panel", np.asarray(ps.xy, dtype=np.float64)
    ps = read_points(path, fit=fit) if not is_excellon else read_points(path)
    return Path(path).stem, kind_of(path, False), np.asarray(ps.xy, dtype=np.float64)


def table1(pts: np.ndarray, split_time: float) -> dict:
    """Greedy vs exact split for K = 2."""
    m = coverplan.Machine(2)
    t = time.perf_counter()
    g = band_greedy(pts, m)
    tg = time.perf_counter() - t
    t = time.perf_counter()
    e = split_points(pts, m, "exact", time_limit=split_time)
    te = time.perf_counter() - t
    return {
        "greedy_pairs": g.pairs,
        "greedy_singletons": g.singletons,
        "greedy_s": tg,
        "exact_pairs": e.pairs,
        "exact_singletons": e.singletons,
        "exact_s": te,
        "upper_bound": e.upper_bound,
        "certified": e.certified,
    }


def run_plan(pts: np.ndarray, k: int, time_limit: float | None, spacing: str = "gantry") -> dict:
    """One plan with baseline; the figures of Tables II–V."""
    t = time.perf_counter()
    p = coverplan.solve(
        pts,
        coverplan.Machine(k, spacing=spacing),
        split="best",
        seed=0,
        time_limit=time_limit,
        baseline=True,
        weight=0.5,
    ).plan
    wall = time.perf_counter() - t
    m = p.metrics
    sizes = (p.steps >= 0).sum(axis=1)
    full = p.steps[sizes == k]
    coords = np.hstack([pts[full[:, r]] for r in range(k)]) if full.shape[0] > 2 else None
    construct = float(solve(coords, time_limit=0).length) if coords is not None else float("nan")
    return {
        "k": k,
        "spacing": spacing,
        "points": p.n_points,
        "steps": p.n_steps,
        "travel": m.travel,
        "single": m.single_robot_travel,
        "gain": m.gain,
        "stages": m.tour_stages or {},
        "construct": construct,
        "exchange_moves": m.exchange_moves or 0,
        "by_size": {int(s): int((sizes == s).sum()) for s in range(1, k + 1)},
        "split": p.split.to_dict(k),
        "timings": p.timings,
        "wall": wall,
    }


def _m(v) -> str:
    return "–" if v is None or (isinstance(v, float) and not np.isfinite(v)) else f"{v / 1000:.3f}"


def verdict(kind: str, k: int, ratio: float, g: float) -> str:
    """Which targets hold and by how much they are missed."""
    out = []
    if k == 2:
        rt = RATIO_TARGET.get(kind)
        if rt is not None:
            out.append(f"ratio ≤ {rt}: " + ("ok" if ratio <= rt else f"MISS by {ratio - rt:+.3f}"))
        gt = GAIN2_TARGET.get(kind, GAIN2_ALL)
    else:
        gt = GAIN4_TARGET.get(kind, GAIN4_ALL)
    out.append(f"gain ≥ {gt}: " + ("ok" if g >= gt else f"MISS by {g - gt:+.3f}"))
    return "; ".join(out)


def print_tables(rows: list[dict], out=sys.stdout) -> None:
    """Markdown Tables I–V of the measured rows, then the paper's figures."""
    pr = lambda s="": print(s, file=out)  # noqa: E731
    pr("### Table I — split, K = 2 (greedy vs exact)")
    pr()
    pr(
        "| set | N | greedy pairs | greedy singletons | greedy s | exact pairs | exact singletons | exact s | upper bound | certified |"
    )
    pr("|---|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    for r in rows:
        t = r.get("t1")
        if t:
            pr(
                f"| {r['label']} | {r['n']} | {t['greedy_pairs']} | {t['greedy_singletons']} | {t['greedy_s']:.2f} | "
                f"{t['exact_pairs']} | {t['exact_singletons']} | {t['exact_s']:.1f} | {t['upper_bound']} | {t['certified']} |"
            )
    pr()
    pr("### Table II — tour cost by stage, K = 2 (m)")
    pr()
    pr(
        "| set | full pairs | construction only | TSP over full pairs (tour_full) | after insertion | after re-pairing | final | exchange moves | final / tour_full |"
    )
    pr("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        p = r.get(2)
        if p:
            s = p["stages"]
            tf = s.get("tour_full")
            ratio = f"{s['tour_final'] / tf:.3f}" if tf else "–"
            pr(
                f"| {r['label']} | {p['by_size'].get(2, 0)} | {_m(p['construct'])} | {_m(tf)} | {_m(s.get('tour_inserted'))} | "
                f"{_m(s.get('tour_exchanged'))} | {_m(s.get('tour_final'))} | {p['exchange_moves']} | {ratio} |"
            )
    for k, name in ((2, "III"), (4, "V")):
        pr()
        pr(f"### Table {name} — processing cost, travel and gain, K = {k} (w = 0.5)")
        pr()
        pr(
            f"| set | N | processing cost (steps) | {k}-head travel (m) | 1-head travel (m) | travel ratio | gain | targets | plan s |"
        )
        pr("|---|---:|---:|---:|---:|---:|---:|---|---:|")
        for r in rows:
            p = r.get(k)
            if p:
                ratio = p["travel"] / p["single"] if p["single"] else float("nan")
                pr(
                    f"| {r['label']} | {p['points']} | {p['steps']} | {_m(p['travel'])} | {_m(p['single'])} | {ratio:.3f} | "
                    f"{p['gain']:.3f} | {verdict(r['kind'], k, ratio, p['gain'])} | {p['wall']:.0f} |"
                )
        if k == 2:
            pr()
            pr("### Table IV — tuple counts, K = 4 (final plan)")
            pr()
            pr("| set | N | quads | triples | pairs | singles | total |")
            pr("|---|---:|---:|---:|---:|---:|---:|")
            for r in rows:
                p = r.get(4)
                if p:
                    b = p["by_size"]
                    pr(
                        f"| {r['label']} | {p['points']} | {b.get(4, 0)} | {b.get(3, 0)} | {b.get(2, 0)} | {b.get(1, 0)} | {p['steps']} |"
                    )
    both = [r for r in rows if len(r.get("spacing", {})) > 1]
    if both:
        pr()
        pr("### K-head plans under the gantry rule and the paper's rule (w = 0.5)")
        pr()
        pr(
            "| set | N | K | steps gantry | steps paper | travel gantry (m) | travel paper (m) | "
            "ratio gantry | ratio paper | gain gantry | gain paper |"
        )
        pr("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for r in both:
            g, pa = r["spacing"]["gantry"], r["spacing"]["paper"]
            for k in sorted(set(g) & set(pa)):
                a, b = g[k], pa[k]
                pr(
                    f"| {r['label']} | {a['points']} | {k} | {a['steps']} | {b['steps']} | {_m(a['travel'])} | "
                    f"{_m(b['travel'])} | {a['travel'] / a['single']:.3f} | {b['travel'] / b['single']:.3f} | "
                    f"{a['gain']:.3f} | {b['gain']:.3f} |"
                )
    pr()
    pr("### The paper's figures (its industrial data sets)")
    pr()
    pr(
        "Table I: "
        + "; ".join(
            f"N={a}: greedy {b} pairs/{c} single/{d} s" + (f", matching {e}/{f}/{g} s" if e else "")
            for a, b, c, d, e, f, g in PAPER_I
        )
    )
    pr(
        "Table II (pairs: Quick-Boruvka / LK / improved, m): "
        + "; ".join(f"{a}: {b} / {c} / {d}" for a, b, c, d in PAPER_II)
    )
    pr(
        "Table III (N: steps, 2-head m, 1-head m, gain): "
        + "; ".join(f"{a}: {b}, {c}, {d}, {e}" for a, b, c, d, e in PAPER_III)
    )
    pr(
        "Table IV (N: quads/triples/pairs/singles/total): "
        + "; ".join(f"{a}: {b}/{c}/{d}/{e}/{f}" for a, b, c, d, e, f in PAPER_IV)
    )
    pr(
        "Table V (N: steps, 4-head m, 1-head m, gain): "
        + "; ".join(f"{a}: {b}, {c}, {d}, {e}" for a, b, c, d, e in PAPER_V)
    )
    pr()
    pr(
        "Targets: K = 2 travel ratio ≤ 0.55 panels, ≤ 0.80 PLA, ≤ 1.0 VLSI; gain ≥ 1.9 panels, ≥ 1.5 everywhere; "
        "K = 4 gain ≥ 3.5 panels, ≥ 2.8 everywhere."
    )


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("datasets", nargs="*", default=DEFAULTS)
    ap.add_argument("--fit", type=float, default=450.0, help="larger side of TSPLIB/CSV sets, mm")
    ap.add_argument("--panel", default="3x4", help="panel layout for Excellon boards ('' for none)")
    ap.add_argument("--time-limit", type=float, default=None, help="seconds per plan")
    ap.add_argument("--split-time", type=float, default=60.0, help="seconds for Table I's exact split")
    ap.add_argument("--robots", default="2,4")
    ap.add_argument(
        "--spacing",
        default="gantry",
        choices=["gantry", "paper", "both"],
        help="spacing rule of the K-head machines (both: K > 2 planned under each)",
    )
    ap.add_argument("--json", default=None, help="also write the measured rows as JSON here")
    args = ap.parse_args(argv)
    ks = [int(k) for k in args.robots.split(",")]
    rules = ["gantry", "paper"] if args.spacing == "both" else [args.spacing]
    print(
        f"# bench_tables {time.strftime('%Y-%m-%d %H:%M')} on {platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}, time limit {args.time_limit} s per plan",
        file=sys.stderr,
    )
    # compile the numba kernels outside the clock
    warm = np.random.default_rng(0).uniform(0, 300, (300, 2))
    for k in ks:
        for r in rules:
            coverplan.solve(warm, coverplan.Machine(k, spacing=r), baseline=True)
    rows = []
    for path in args.datasets:
        label, kind, pts = load(path, args.fit, args.panel or None)
        row = {"label": label, "kind": kind, "n": int(pts.shape[0]), "path": path}
        print(f"{label}: {pts.shape[0]} points ({kind})", file=sys.stderr, flush=True)
        if 2 in ks:
            row["t1"] = table1(pts, args.split_time)
            print(f"  table I {row['t1']}", file=sys.stderr, flush=True)
        row["spacing"] = {r: {} for r in rules}
        for k in ks:
            for r in rules if k > 2 else rules[:1]:
                p = row["spacing"][r][k] = run_plan(pts, k, args.time_limit, r)
                if r == rules[0]:
                    row[k] = p
                print(
                    f"  K={k} {r}: steps {p['steps']} travel {p['travel']:.0f} single {p['single']:.0f} gain {p['gain']:.3f} "
                    f"({p['wall']:.0f} s)",
                    file=sys.stderr,
                    flush=True,
                )
        rows.append(row)
        if args.json:
            Path(args.json).write_text(json.dumps(rows, default=str, indent=1))
    print_tables(rows)


if __name__ == "__main__":
    main()
