"""Slow, direct transcriptions used as test oracles (plain Python, O(n^2)).

These follow the paper's pseudocode line by line, with the conventions of
:mod:`coverplan.split.greedy` where the pseudocode is open (half-open bands,
left = x < u_div, ties by (x, y, index)).  They share nothing with the fast
code except :func:`coverplan.machine.quantise`.
"""

from __future__ import annotations

import numpy as np

from coverplan.machine import SCALE, quantise


def algorithm1(points, delta: float, s_min: float, offset: float = 0.0):
    """Algorithm 1 of the paper.  Returns (pairs, left singles, right singles)
    as sets: pairs of (left index, right index) and sets of indices."""
    q = quantise(np.asarray(points, dtype=float).reshape(-1, 2))
    n = len(q)
    pts = [(int(q[i, 0]), int(q[i, 1]), i) for i in range(n)]
    pairs, lefts, rights = set(), set(), set()
    if n == 0:
        return pairs, lefts, rights
    W = max(int(round(2 * delta * SCALE)), 1)
    gap = int(round((s_min - 2 * delta) * SCALE))
    smin = int(round(s_min * SCALE))
    o = int(round(offset * SCALE))
    pts.sort(key=lambda p: p[1])  # ysort
    y_min = min(p[1] for p in pts) - o
    y_max = max(p[1] for p in pts)
    numbands = (y_max - y_min) // W + 1  # half-open bands cover [y_min, y_max]
    for i in range(numbands):
        band = [p for p in pts if y_min + i * W <= p[1] < y_min + (i + 1) * W]
        if not band:
            continue
        band.sort(key=lambda p: (p[0], p[1], p[2]))  # xsort
        xs = [p[0] for p in band]
        m = len(xs)
        if m % 2:
            u_div2 = 2 * xs[m // 2]
        else:
            u_div2 = xs[m // 2 - 1] + xs[m // 2]  # twice the median
        u_min, u_max = xs[0], xs[-1]
        if u_div2 - 2 * u_min < 2 * smin:
            u_div2 = 2 * (u_min + smin)
        left = [p for p in band if 2 * p[0] < u_div2 and p[0] >= u_min]
        right = [p for p in band if 2 * p[0] >= u_div2 and p[0] <= u_max]
        taken = set()
        for pl in left:
            best = None
            for pr in right:
                if pr[2] in taken:
                    continue
                if abs(pr[0] - pl[0]) >= gap and abs(pr[1] - pl[1]) <= W:
                    key = (pr[0], pr[1], pr[2])
                    if best is None or key < best:
                        best = key
            if best is not None:
                taken.add(best[2])
                pairs.add((pl[2], best[2]))
            else:
                lefts.add(pl[2])
        for pr in right:
            if pr[2] not in taken:
                rights.add(pr[2])
    return pairs, lefts, rights


def point_greedy(points, delta: float, s_min: float):
    """Per-point greedy: set of (left, right) pairs."""
    q = quantise(np.asarray(points, dtype=float).reshape(-1, 2))
    n = len(q)
    W = int(round(2 * delta * SCALE))
    gap = int(round((s_min - 2 * delta) * SCALE))
    key = sorted(range(n), key=lambda i: (q[i, 0], q[i, 1], i))
    rank = {p: r for r, p in enumerate(key)}
    done = set()
    pairs = set()
    for p in key:
        if p in done:
            continue
        best = None
        for c in key:
            if c in done or rank[c] <= rank[p]:
                continue
            if q[c, 0] - q[p, 0] >= gap and abs(int(q[c, 1]) - int(q[p, 1])) <= W:
                best = c
                break  # key order = least (x, y, index)
        if best is not None:
            done.update((p, best))
            pairs.add((p, best))
        else:
            done.add(p)
    return pairs


def compatibility_graph(points, delta: float, s_min: float):
    """networkx graph of all compatible pairs (quantised, as the machine)."""
    import networkx as nx

    q = quantise(np.asarray(points, dtype=float).reshape(-1, 2))
    n = len(q)
    W = int(round(2 * delta * SCALE))
    gap = int(round((s_min - 2 * delta) * SCALE))
    G = nx.Graph()
    G.add_nodes_from(range(n))
    for i in range(n):
        for j in range(i + 1, n):
            if abs(int(q[i, 0]) - int(q[j, 0])) >= gap and abs(int(q[i, 1]) - int(q[j, 1])) <= W:
                G.add_edge(i, j)
    return G


def separation(d: int, delta: float, s_min: float, spacing: str = "gantry") -> float:
    """Least x distance of two heads d slots apart: the gantry rule, or the paper's Eq. 6 chained."""
    if spacing == "gantry":
        return d * s_min - 2 * delta
    g = s_min - 2 * delta
    return d * g if g >= 0 else g


def valid_split(
    tuples,
    points,
    robots: int,
    delta: float,
    s_min: float,
    y_rule: str = "range",
    tol: float = 1e-6,
    spacing: str = "gantry",
) -> str | None:
    """Independent validity check on the float coordinates.

    Returns None when valid, else a message.  Checks: shape, every point
    exactly once, no empty tuple, and per tuple: busy heads at slots a < b have
    ``x_b - x_a >= separation(b - a)`` for every pair (room for idle heads between),
    y range <= 2*delta (or Eq. 6 with ``y_rule="mean"``).
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    t = np.asarray(tuples)
    n = len(pts)
    if t.ndim != 2 or t.shape[1] != robots:
        return f"tuples shape {t.shape}, expected (T, {robots})"
    if t.dtype != np.int64:
        return f"tuples dtype {t.dtype}"
    flat = t[t >= 0]
    if np.any(t < -1):
        return "entries below -1"
    if flat.size != n or (n and not np.array_equal(np.sort(flat), np.arange(n))):
        return "points not used exactly once"
    for row in t:
        slots = [r for r in range(robots) if row[r] >= 0]
        if not slots:
            return "empty tuple"
        for i, a in enumerate(slots):
            for b in slots[i + 1 :]:
                if pts[row[b], 0] - pts[row[a], 0] < separation(b - a, delta, s_min, spacing) - tol:
                    return f"x rule broken in {row.tolist()}"
        ys = [pts[row[r], 1] for r in slots]
        if max(ys) - min(ys) > 2 * delta + tol:
            return f"y range broken in {row.tolist()}"
        if y_rule == "mean":
            m = sum(ys) / len(ys)
            if max(abs(v - m) for v in ys) > delta + tol:
                return f"Eq. 6 broken in {row.tolist()}"
    return None


def ktuple(
    points,
    robots: int,
    delta: float,
    s_min: float,
    y_rule: str = "range",
    offset: float = 0.0,
    zones: str = "quantile",
    correction: str = "s_min",
    spacing: str = "gantry",
):
    """Section VI-A greedy, transcribed directly: list of K-lists (-1 = idle)."""
    q = quantise(np.asarray(points, dtype=float).reshape(-1, 2))
    n = len(q)
    K = robots
    W = int(round(2 * delta * SCALE))
    Wb = max(W, 1)
    gap = int(round((s_min - 2 * delta) * SCALE))
    c = {"s_min": int(round(s_min * SCALE)), "gap": gap, "none": 0}[correction]
    o = int(round(offset * SCALE))
    if n == 0:
        return []
    b0 = int(q[:, 1].min()) - o
    bands = {}
    for i in range(n):
        bands.setdefault((int(q[i, 1]) - b0) // Wb, []).append(i)
    out = []

    def key(i):
        return (int(q[i, 0]), int(q[i, 1]), i)

    def ok(tup, i, k):
        busy = [(r, tup[r]) for r in range(K) if tup[r] >= 0] + [(k, i)]
        busy.sort()
        for ia, (a, pa) in enumerate(busy):
            for b, pb in busy[ia + 1 :]:
                if int(q[pb, 0]) - int(q[pa, 0]) < int(round(separation(b - a, delta, s_min, spacing) * SCALE)):
                    return False
        ys = [int(q[p, 1]) for _, p in busy]
        if max(ys) - min(ys) > W:
            return False
        if y_rule == "mean":
            L = len(ys)
            return all(abs(2 * L * v - 2 * sum(ys)) <= L * W for v in ys)
        return True

    for b in sorted(bands):
        pts = sorted(bands[b], key=key)
        m = len(pts)
        xs = [int(q[i, 0]) for i in pts]
        bnd = [xs[0]]
        for j in range(1, K):
            if zones == "chain":
                v = xs[0]
            elif zones == "width":
                span = xs[-1] - xs[0] + 1
                v = xs[0] + -((-(j * span)) // K)
            else:
                v = xs[(j * m) // K]
            bnd.append(v if zones == "chain" else max(v, bnd[-1] + c, bnd[-1]))
        bnd.append(None)
        zone = {i: max(j for j in range(K) if int(q[i, 0]) >= bnd[j]) for i in pts}
        if zones == "chain":
            zone = {i: 0 for i in pts}
        avail = set(pts)
        while avail:
            k0 = min(zone[i] for i in avail)
            p = min((i for i in avail if zone[i] == k0), key=key)
            tup = [-1] * K
            tup[k0] = p
            avail.discard(p)
            for k in range(k0 + 1, K):
                cand = [i for i in avail if (zone[i] == k or zones == "chain") and ok(tup, i, k)]
                if cand:
                    i = min(cand, key=key)
                    tup[k] = i
                    avail.discard(i)
            out.append(tup)
    return out


def positions_short(positions: np.ndarray, sep: np.ndarray, window: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per row of (T, 2K) positions, how far it falls short of the spacing and the y window.

    Returns
    -------
    x_short
        (T,) the largest ``sep[b - a] - (x_b - x_a)`` over pairs ``a < b``
        (``-inf`` for K = 1); the row keeps the spacing where it is <= 0.
    pair
        (T, 2) the heads ``a, b`` of that worst pair (``-1`` for K = 1).
    y_over
        (T,) ``max y - min y - window``; the row keeps the window where <= 0.
    """
    pos = np.asarray(positions, dtype=np.float64)
    t, k = pos.shape[0], pos.shape[1] // 2
    xs, ys = pos[:, 0::2], pos[:, 1::2]
    y_over = (ys.max(axis=1) - ys.min(axis=1) - window) if t and k else np.zeros(t)
    pair = np.full((t, 2), -1, dtype=np.int64)
    x_short = np.full(t, -np.inf)
    rows = np.arange(t)
    for d in range(1, k):
        short = sep[d] - (xs[:, d:] - xs[:, :-d])  # (T, K - d): pairs (a, a + d)
        j = np.argmax(short, axis=1)
        worst = short[rows, j]
        better = worst > x_short
        x_short = np.where(better, worst, x_short)
        pair[better, 0] = j[better]
        pair[better, 1] = j[better] + d
    return x_short, pair, y_over
