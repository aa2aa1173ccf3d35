"""Candidate neighbour lists and tour construction (private).

Candidates
----------
``candidates(coords)`` returns an ``(n, m)`` int32 array of neighbour ids
sorted by Chebyshev distance, padded with -1.  It is the union of

* the ``k`` nearest points (``scipy.spatial.cKDTree.query(p=inf)``), and
* direction-diverse neighbours: for each coordinate pair ``(0, 1), (2, 3), ...``
  (an odd last coordinate is paired with coordinate 0) the nearest point in
  each of the four quadrants around the point, taken from a larger kNN pool
  (a second, larger pool for the points whose quadrants are still empty).

In 2-D this is the classical "quadrant neighbours" rule; in 2K-D it keeps, for
every head, neighbours in every direction of that head's plane, so clustered
and grid data keep useful candidates.  Memory and time are ``O(n k log n)``.

Construction
------------
* greedy edge: candidate edges sorted by length (ties by ids) are added when
  both ends have degree < 2 and they join two fragments (union-find); the
  remaining fragments are joined the same way over kNN edges between fragment
  endpoints, repeated, and finally by a nearest-endpoint walk;
* a space-filling-curve tour: Hilbert order on the first two coordinates.

The shorter of the two is used.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
from scipy.spatial import cKDTree

from coverplan.tsp._kernels import _adj_to_tour, _cand_merge, _cand_pick, _greedy_add, _tour_length


def _knn(tree, pts, k, workers=1):
    """kNN (Chebyshev) of ``pts`` in ``tree``: int64 ids ``(len(pts), k)``."""
    k = min(k, tree.n)
    _, ii = tree.query(pts, k=k, p=np.inf, workers=workers)
    if k == 1:
        ii = ii[:, None]
    return np.ascontiguousarray(ii, dtype=np.int64)


def coordinate_pairs(d):
    """Coordinate pairs used for the quadrant rule in dimension ``d``."""
    if d < 2:
        return np.zeros((0, 2), np.int64)
    pairs = [(2 * i, 2 * i + 1) for i in range(d // 2)]
    if d % 2:
        pairs.append((d - 1, 0))
    return np.array(pairs, np.int64)


def candidates(coords, k=8, pool=24, max_quadrant_pairs=4, big_pool=96, chunk=20000, workers=2):
    """Candidate neighbour lists.

    Parameters
    ----------
    coords : (n, d) float64 array
    k : int
        Number of nearest neighbours always kept.
    pool : int
        Size of the kNN pool in which quadrant neighbours are searched first.
    max_quadrant_pairs : int
        At most this many coordinate pairs get the quadrant rule (cost control
        for large d).
    big_pool : int
        Pool size of the second search, for nodes with an empty quadrant slot.
        Slots still empty after it stay empty (no neighbour close enough).
    chunk : int
        kd-tree queries are made this many points at a time (memory bound).
    workers : int
        Threads (the result does not depend on it): chunks of rows are
        queried and scanned in parallel.

    Returns
    -------
    (n, m) int32 array, rows sorted by distance then id, padded with -1.
    """
    n, d = coords.shape
    tree = cKDTree(coords)
    pairs = coordinate_pairs(d)[:max_quadrant_pairs]
    nq = 4 * pairs.shape[0]
    k = min(k, n - 1)
    near = np.full((n, k), -1, np.int64)
    quad = np.full((n, max(nq, 1)), -1, np.int64)
    pairs_used = pairs if nq else np.zeros((0, 2), np.int64)
    kp = min(n, max(pool, k) + 1)
    workers = max(1, int(workers))
    if workers > 1:  # rows are independent: chunks of rows in parallel, each query on one thread
        chunk = max(1000, min(chunk, -(-n // (2 * workers))))
    qw = 1 if workers > 1 else workers

    def pick(rows, kk, kn):
        _cand_pick(coords, rows, _knn(tree, coords[rows], kk, qw), kn, pairs_used, near, quad)

    starts = range(0, n, chunk)
    _each(workers, pick, [(np.arange(s, min(n, s + chunk), dtype=np.int64), kp, k) for s in starts])
    if nq:
        missing = np.nonzero((quad[:, :nq] < 0).any(axis=1))[0].astype(np.int64)
        kb = min(n, big_pool + 1)
        if missing.size and kb > kp:
            step = max(1, chunk // 4)
            _each(workers, pick, [(missing[s : s + step], kb, 0) for s in range(0, missing.size, step)])
    out = np.full((n, k + nq), -1, np.int64)
    qq = quad[:, :nq] if nq else quad[:, :0]
    sizes = _each(workers, _cand_merge, [(coords, near, qq, out, s, min(n, s + chunk)) for s in starts])
    mx = max(sizes) if sizes else 0
    return np.ascontiguousarray(out[:, : max(mx, 1)], dtype=np.int32)


def _each(workers, fn, calls):
    """``[fn(*a) for a in calls]``, on ``workers`` threads."""
    if workers <= 1 or len(calls) <= 1:
        return [fn(*a) for a in calls]
    with ThreadPoolExecutor(max_workers=min(workers, len(calls))) as pool:
        return [f.result() for f in [pool.submit(fn, *a) for a in calls]]


# ---------------------------------------------------------------- construction


def hilbert_order(coords):
    """Tour visiting points in Hilbert-curve order of their first two
    coordinates (ties by id).  ``O(n log n)``."""
    n, d = coords.shape
    if d == 1:
        return np.argsort(coords[:, 0], kind="stable").astype(np.int64)
    x = coords[:, 0]
    y = coords[:, 1]
    bits = 16
    side = (1 << bits) - 1

    def q(v):
        lo, hi = v.min(), v.max()
        if hi <= lo:
            return np.zeros(v.shape, np.int64)
        return np.minimum(((v - lo) / (hi - lo) * side).astype(np.int64), side)

    xi = q(x)
    yi = q(y)
    h = np.zeros(n, np.int64)
    s = 1 << (bits - 1)
    while s > 0:
        rx = (xi & s) > 0
        ry = (yi & s) > 0
        h += s * s * ((3 * rx) ^ ry)
        # rotate
        flip = ~ry
        swap_x = np.where(flip & rx, side - xi, xi)
        swap_y = np.where(flip & rx, side - yi, yi)
        xi = np.where(flip, swap_y, swap_x)
        yi = np.where(flip, swap_x, swap_y)
        s >>= 1
    return np.lexsort((np.arange(n), h)).astype(np.int64)


def greedy_tour(coords, cand):
    """Greedy-edge tour over candidate edges; fragments joined over endpoint kNN.

    Parameters
    ----------
    coords : (n, d) float64
    cand : (n, m) int32 candidate lists

    Returns
    -------
    int64 permutation (n >= 3).
    """
    n = coords.shape[0]
    m = cand.shape[1]
    ei = np.repeat(np.arange(n, dtype=np.int64), m)
    ej = cand.reshape(-1).astype(np.int64)
    ok = (ej >= 0) & (ei < ej)
    ei = ei[ok]
    ej = ej[ok]
    # symmetric duplicates: an edge may be listed from both sides only once (ei < ej)
    # but j may list i without i listing j: add those too
    ei2 = np.repeat(np.arange(n, dtype=np.int64), m)
    ej2 = cand.reshape(-1).astype(np.int64)
    ok2 = (ej2 >= 0) & (ei2 > ej2)
    a = np.concatenate([ei, ej2[ok2]])
    b = np.concatenate([ej, ei2[ok2]])
    key = a * n + b
    key, first = np.unique(key, return_index=True)
    a = a[first]
    b = b[first]
    w = np.abs(coords[a] - coords[b]).max(axis=1)
    order = np.lexsort((b, a, w)).astype(np.int64)
    deg = np.zeros(n, np.int64)
    adj = np.full((n, 2), -1, np.int64)
    parent = np.arange(n, dtype=np.int64)
    _greedy_add(a, b, order, deg, adj, parent)

    # join fragments: greedy over kNN among free endpoints, a few rounds
    for _ in range(6):
        free = np.nonzero(deg < 2)[0]
        if free.size <= 2:
            break
        kk = min(free.size, 9)
        tree = cKDTree(coords[free])
        dd, ii = tree.query(coords[free], k=kk, p=np.inf)
        fa = np.repeat(free, kk)
        fb = free[ii.reshape(-1)]
        wd = dd.reshape(-1)
        keep = fa != fb
        fa, fb, wd = fa[keep], fb[keep], wd[keep]
        o = np.lexsort((fb, fa, wd)).astype(np.int64)
        if _greedy_add(fa, fb, o, deg, adj, parent) == 0:
            break
    free = np.nonzero(deg < 2)[0]
    if free.size > 2:
        _join_walk(coords, deg, adj, parent, free)
    # close the single remaining path
    free = np.nonzero(deg < 2)[0]
    if free.size == 2:
        i, j = free
        adj[i, deg[i]] = j
        deg[i] += 1
        adj[j, deg[j]] = i
        deg[j] += 1
    elif free.size == 1:  # cannot happen for n >= 3 unless a single isolated node
        raise RuntimeError("greedy construction failed")
    return _adj_to_tour(adj, deg)


def _join_walk(coords, deg, adj, parent, free):
    """Join the remaining fragments by a nearest-free-endpoint walk."""
    # fragment ends: map each free node to the other end of its fragment
    n = coords.shape[0]
    other = _fragment_other_ends(adj, deg, free, n)
    alive = np.ones(n, bool)
    tree = cKDTree(coords[free])
    cur_start = free[0]
    cur = other[cur_start]
    alive[cur_start] = False
    alive[cur] = False
    remaining = set(int(v) for v in free) - {int(cur_start), int(cur)}
    while remaining:
        k = 8
        nxt = -1
        while nxt < 0:
            k = min(k, free.size)
            _, ii = tree.query(coords[cur], k=k, p=np.inf)
            ii = np.atleast_1d(ii)
            for t in ii:
                v = free[t] if t < free.size else -1
                if v >= 0 and alive[v]:
                    nxt = v
                    break
            if nxt < 0:
                if k >= free.size:
                    nxt = min(remaining)
                    break
                k *= 4
        adj[cur, deg[cur]] = nxt
        deg[cur] += 1
        adj[nxt, deg[nxt]] = cur
        deg[nxt] += 1
        o = other[nxt]
        alive[nxt] = False
        alive[o] = False
        remaining.discard(int(nxt))
        remaining.discard(int(o))
        cur = o


def _fragment_other_ends(adj, deg, free, n):
    other = np.full(n, -1, np.int64)
    for s in free:
        if other[s] >= 0:
            continue
        if deg[s] == 0:
            other[s] = s
            continue
        prev = s
        cur = adj[s, 0]
        while deg[cur] == 2:
            a, b = adj[cur]
            nxt = a if a != prev else b
            prev, cur = cur, nxt
        other[s] = cur
        other[cur] = s
    return other


def construct(coords, cand):
    """Best of greedy-edge and Hilbert tours; returns (order, length, name)."""
    g = greedy_tour(coords, cand)
    h = hilbert_order(coords)
    lg = _tour_length(coords, g)
    lh = _tour_length(coords, h)
    if lh < lg:
        return h, lh, "hilbert"
    return g, lg, "greedy"
