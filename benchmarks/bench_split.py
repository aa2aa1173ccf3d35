"""Benchmark of the two-head split: greedy vs exact (Table I of the paper, redone).

Usage::

    python benchmarks/bench_split.py                # all cases, table to stdout
    python benchmarks/bench_split.py --quick        # small cases only
    python benchmarks/bench_split.py --cases pcb3038,full-200k --nx-cap 60
    python benchmarks/bench_split.py --threads 1 2 --robots 2 4 8   # the split of 10^6 random points

``--threads``: the whole split (:func:`coverplan.split.split`, method
``"best"``, CLI defaults delta 8, s_min 96) of ``--points`` uniform random
points on 450 x 300 mm, for each K of ``--robots`` at each thread count, each
in a fresh subprocess: wall and CPU seconds (CPU / wall above 1 is the work
done side by side), steps, and whether the splits of all thread counts are
the same.

Each case runs in a fresh subprocess so that its peak memory (``ru_maxrss``)
is its own: the worker loads the points, warms the numba kernels up on a tiny
set (compiled code comes from the on-disk cache), notes the resident set,
then times the greedy splits and :func:`coverplan.split.matching.exact_split`.
"peak MB" is the process high-water mark, "+MB" its growth during the
solve over the baseline after imports and warm-up.

networkx ``max_weight_matching(maxcardinality=True)`` runs on the full
compatibility graph (built brute force) for the small cases only
(N <= 3100), in its own subprocess; ``--nx-cap`` seconds cap graph building
and matching together.

Cases
-----
* TSPLIB pcb3038, rl11849, pla33810, pla85900 and VLSI ara238025 from
  ``../shared/data``, shifted to the origin and scaled so that the larger
  side spans 450 mm.
* Generated panels ``full-*`` (450 x 300 mm) and ``narrow-*`` (120 x 300 mm,
  the paper's Fig. 4 situation): half the points are pins of rectangular
  footprints (pitch 1.27 / 2.54 mm, 4-64 pins), half are vias spread
  uniformly; coordinates rounded to 0.01 mm, so boundary distances
  (|dx| = 80, |dy| = 16 exactly) occur.  Seeded, reproducible.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("COVERPLAN_SHARED", ROOT.parent / "shared")) / "data"

FILES = {
    "pcb3038": DATA / "tsplib" / "pcb3038.tsp",
    "rl11849": DATA / "tsplib" / "rl11849.tsp",
    "pla33810": DATA / "tsplib" / "pla33810.tsp",
    "pla85900": DATA / "tsplib" / "pla85900.tsp",
    "ara238025": DATA / "vlsi" / "ara238025.tsp",
}
SIZES = {"1.4k": 1396, "11k": 11109, "28k": 27810, "135k": 135300, "200k": 198570}
PANELS = {"full": (450.0, 300.0), "narrow": (120.0, 300.0)}
ALL_CASES = list(FILES) + [f"{k}-{s}" for k in PANELS for s in SIZES]
QUICK = ["pcb3038", "rl11849", "full-1.4k", "narrow-1.4k", "full-11k", "narrow-11k"]
NX_MAX_N = 3100


# ----------------------------------------------------------------------------
# points
# ----------------------------------------------------------------------------
def read_tsplib(path: Path) -> np.ndarray:
    """Coordinates of a TSPLIB file's NODE_COORD_SECTION (tiny local parser)."""
    xy = []
    inside = False
    with open(path) as f:
        for line in f:
            s = line.strip()
            if not inside:
                inside = s.startswith("NODE_COORD_SECTION")
                continue
            if not s or s == "EOF":
                break
            parts = s.split()
            xy.append((float(parts[1]), float(parts[2])))
    return np.asarray(xy, dtype=np.float64)


def scaled(p: np.ndarray, span: float = 450.0) -> np.ndarray:
    p = p - p.min(axis=0)
    return p * (span / max(float(p.max()), 1e-12))


def panel(n: int, width: float, height: float, seed: int) -> np.ndarray:
    """PCB-like panel: footprints of pins and uniformly spread vias."""
    rng = np.random.default_rng(seed)
    pins = []
    n_pins = n // 2
    got = 0
    while got < n_pins:
        pitch = rng.choice([1.27, 2.54])
        rows = int(rng.choice([1, 2, 2, 4, 8]))
        cols = int(rng.integers(2, 17))
        ox = rng.random() * max(width - cols * pitch, 1.0)
        oy = rng.random() * max(height - rows * pitch, 1.0)
        gx, gy = np.meshgrid(np.arange(cols) * pitch, np.arange(rows) * pitch)
        fp = np.column_stack([ox + gx.ravel(), oy + gy.ravel()])
        if rng.random() < 0.5:
            fp = fp[:, ::-1] - fp[:, ::-1].min(axis=0) + fp.min(axis=0)  # rotated footprint
        pins.append(fp)
        got += len(fp)
    pins = np.concatenate(pins)[:n_pins]
    vias = rng.random((n - n_pins, 2)) * [width, height]
    p = np.concatenate([pins, vias])
    p[:, 0] = np.clip(p[:, 0], 0.0, width)
    p[:, 1] = np.clip(p[:, 1], 0.0, height)
    return np.round(p, 2)


def load_case(name: str) -> np.ndarray:
    if name in FILES:
        return scaled(read_tsplib(FILES[name]))
    kind, size = name.split("-")
    w, h = PANELS[kind]
    return panel(SIZES[size], w, h, seed=hash_seed(name))


def hash_seed(name: str) -> int:
    return sum((i + 1) * ord(c) for i, c in enumerate(name))


# ----------------------------------------------------------------------------
# workers
# ----------------------------------------------------------------------------
def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _valid(points, machine, tuples) -> bool:
    from coverplan.machine import quantise

    n = len(points)
    used = tuples[tuples >= 0]
    if not np.array_equal(np.sort(used), np.arange(n)):
        return False
    pr = tuples[(tuples[:, 0] >= 0) & (tuples[:, 1] >= 0)]
    q = quantise(points)
    dx = q[pr[:, 1], 0] - q[pr[:, 0], 0]
    dy = np.abs(q[pr[:, 1], 1] - q[pr[:, 0], 1])
    return bool(np.all(dx >= max(machine.gap_q, 0)) and np.all(dy <= machine.window_q))


def worker(name: str) -> dict:
    from coverplan.machine import Machine
    from coverplan.split.matching import exact_split

    try:
        from coverplan.split import greedy as gmod
    except ImportError:  # pragma: no cover - the greedy module is another engineer's
        gmod = None
    m = Machine()
    pts = load_case(name)
    warm = np.random.default_rng(0).random((300, 2)) * [450.0, 60.0]
    exact_split(warm, m)
    if gmod is not None:
        gmod.band_greedy(warm, m)
        gmod.best_greedy(warm, m)
    out = {"case": name, "n": int(len(pts))}
    if gmod is not None:
        t = time.perf_counter()
        g = gmod.band_greedy(pts, m)
        out["band_s"] = time.perf_counter() - t
        out["band_pairs"] = g.pairs
        t = time.perf_counter()
        g = gmod.best_greedy(pts, m)
        out["best_s"] = time.perf_counter() - t
        out["best_pairs"] = g.pairs
    base = _rss_mb()
    t = time.perf_counter()
    s = exact_split(pts, m)
    out["exact_s"] = time.perf_counter() - t
    out["peak_mb"] = _rss_mb()
    out["grow_mb"] = out["peak_mb"] - base
    out.update(
        pairs=s.pairs,
        singletons=s.singletons,
        bound=s.upper_bound,
        certified=s.certified,
        valid=_valid(pts, m, s.tuples),
        rounds=s.info["rounds"],
        edges=s.info["candidate_edges"],
        start=s.info["start_pairs"],
        phases=s.info.get("forest_phases"),
    )
    return out


def nx_worker(name: str) -> dict:
    import networkx as nx

    from coverplan.machine import Machine, quantise

    m = Machine()
    q = quantise(load_case(name))
    n = len(q)
    G = nx.Graph()
    G.add_nodes_from(range(n))
    for i in range(n):
        dx = np.abs(q[i + 1 :, 0] - q[i, 0])
        dy = np.abs(q[i + 1 :, 1] - q[i, 1])
        js = np.flatnonzero((dx >= max(m.gap_q, 0)) & (dy <= m.window_q)) + i + 1
        G.add_edges_from((i, int(j)) for j in js)
    t = time.perf_counter()
    mm = nx.max_weight_matching(G, maxcardinality=True)
    return {"nx_s": time.perf_counter() - t, "nx_pairs": len(mm), "nx_edges": G.number_of_edges()}


def run_sub(flag: str, name: str, timeout: float | None) -> dict | None:
    try:
        r = subprocess.run([sys.executable, __file__, flag, name], capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None
    if r.returncode != 0:
        sys.stderr.write(r.stderr)
        return {"error": r.stderr.strip().splitlines()[-1] if r.stderr.strip() else "failed"}
    return json.loads(r.stdout.strip().splitlines()[-1])


# ----------------------------------------------------------------------------
# table
# ----------------------------------------------------------------------------
def row(r: dict, nx_cap: float) -> str:
    def f(v, fmt="{:.2f}"):
        return "–" if v is None else fmt.format(v)

    nx_cell = "–"
    if "nx_s" in r:
        nx_cell = f"{r['nx_s']:.1f} s ({r['nx_pairs']})"
    elif r.get("nx_skipped"):
        nx_cell = r["nx_skipped"]
    return (
        f"| {r['case']} | {r['n']} | {f(r.get('band_pairs'), '{}')} | {f(r.get('band_s'))} | "
        f"{f(r.get('best_pairs'), '{}')} | {f(r.get('best_s'))} | {r['pairs']} | {r['singletons']} | "
        f"{r['bound']} | {'yes' if r['certified'] else 'NO'} | {r['exact_s']:.2f} | "
        f"{r['peak_mb']:.0f} (+{r['grow_mb']:.0f}) | {r['rounds']} | {r['edges']} | {nx_cell} |"
    )


HEADER = (
    "| set | N | band greedy pairs | s | best greedy pairs | s | exact pairs | singletons | "
    "upper bound | certified | exact s | peak MB (+solve) | rounds | candidate edges | networkx |\n"
    "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|"
)


def threads_worker(spec: str) -> dict:
    """One whole split of ``spec`` = ``N,K,THREADS`` random points, timed (kernels warmed up first)."""
    import hashlib

    sys.path.insert(0, str(ROOT / "src"))
    from coverplan.machine import Machine
    from coverplan.split import split

    n, k, threads = (int(v) for v in spec.split(","))
    rng = np.random.default_rng(0)
    xy = np.column_stack([rng.uniform(0, 450, n), rng.uniform(0, 300, n)])
    m = Machine(k, 8.0, 96.0)
    split(xy[:30000], m, threads=threads)  # load the compiled kernels, start the threads once
    t, c = time.perf_counter(), time.process_time()
    s = split(xy, m, threads=threads)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    return {
        "n": n,
        "k": k,
        "threads": threads,
        "wall": wall,
        "cpu": cpu,
        "steps": int(s.tuples.shape[0]),
        "certified": s.certified,
        "lower_bound": s.info.get("lower_bound"),
        "digest": hashlib.sha1(np.ascontiguousarray(s.tuples).tobytes()).hexdigest()[:12],
        "peak_mb": _rss_mb(),
    }


def threads_table(points: int, robots: list[int], threads: list[int]) -> None:
    print(
        f"date {time.strftime('%Y-%m-%d %H:%M')} UTC, {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}, "
        f"{points} random points on 450 x 300 mm"
    )
    print(
        "| K | threads | split s | CPU s | CPU / wall | x one thread | steps | certified | lower bound | same | peak MB |"
    )
    print("| ---: | ---: | ---: | ---: | ---: | ---: | ---: | :---: | ---: | :---: | ---: |")
    for k in robots:
        first = None
        for t in threads:
            r = run_sub("--threads-worker", f"{points},{k},{t}", None)
            if r is None or "error" in r:
                print(f"| {k} | {t} | failed: {r} |", flush=True)
                continue
            first = first or r
            print(
                f"| {k} | {t} | {r['wall']:.1f} | {r['cpu']:.1f} | {r['cpu'] / r['wall']:.2f} | "
                f"{r['wall'] / first['wall']:.2f} | {r['steps']} | {r['certified']} | {r['lower_bound']} | "
                f"{'yes' if r['digest'] == first['digest'] else 'NO'} | {r['peak_mb']:.0f} |",
                flush=True,
            )
    print(f"load at the end {os.getloadavg()[0]:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads-worker")
    ap.add_argument("--threads", type=int, nargs="*", help="the whole split of random points at these thread counts")
    ap.add_argument("--robots", type=int, nargs="*", default=[2, 4, 8])
    ap.add_argument("--points", type=int, default=10**6)
    ap.add_argument("--worker")
    ap.add_argument("--nx")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--cases", help="comma-separated subset of: " + ",".join(ALL_CASES))
    ap.add_argument("--nx-cap", type=float, default=120.0, help="seconds allowed to networkx")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "out" / "bench_split.md"))
    a = ap.parse_args()
    if a.worker:
        print(json.dumps(worker(a.worker)))
        return
    if a.nx:
        print(json.dumps(nx_worker(a.nx)))
        return
    if a.threads_worker:
        print(json.dumps(threads_worker(a.threads_worker)))
        return
    if a.threads:
        threads_table(a.points, a.robots, a.threads)
        return
    cases = a.cases.split(",") if a.cases else (QUICK if a.quick else ALL_CASES)
    lines = [HEADER]
    print(HEADER, flush=True)
    for name in cases:
        r = run_sub("--worker", name, None)
        if r is None or "error" in r:
            print(f"| {name} | failed: {r} |", flush=True)
            continue
        if r["n"] <= NX_MAX_N and a.nx_cap > 0:
            x = run_sub("--nx", name, a.nx_cap)
            if x is None:
                r["nx_skipped"] = f"> {a.nx_cap:.0f} s"
            elif "error" in x:
                r["nx_skipped"] = "failed"
            else:
                r.update(x)
                if x["nx_pairs"] != r["pairs"]:
                    r["nx_skipped"] = f"DISAGREES: {x['nx_pairs']}"
                    r.pop("nx_s")
        else:
            r["nx_skipped"] = "not run"
        line = row(r, a.nx_cap)
        lines.append(line)
        print(line, flush=True)
        if not r["valid"]:
            print(f"  !! {name}: split INVALID", flush=True)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
