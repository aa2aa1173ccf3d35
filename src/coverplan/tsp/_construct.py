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

import numpy as np
from scipy.spatial import cKDTree

from ._kernels import _adj_to_tour, _greedy_add, _quadrant_pick, _tour_length


def _knn(tree, pts, k):
    """kNN (Chebyshev) of ``pts`` in ``tree`` with ``k`` neighbours, as (dist, idx)."""
    k = min(k, tree.n)
    dd, ii = tree.query(pts, k=k, p=np.inf)
    if k == 1:
        dd = dd[:, None]
        ii = ii[:, None]
    return dd, ii


def _drop_self(ii, dd, n):
    """Remove each row's own index (not necessarily first with duplicates)."""
    rows = np.arange(ii.shape[0])[:, None]
    keep = ii != rows
    keep &= ii < n
    # rows keep k or k-1 entries; compact to k-1 columns
    k = ii.shape[1]
    out_i = np.full((ii.shape[0], k - 1), -1, np.int64)
    out_d = np.full((ii.shape[0], k - 1), np.inf)
    # stable compaction
    order = np.argsort(~keep, axis=1, kind="stable")
    si = np.take_along_axis(ii, order, axis=1)[:, : k - 1]
    sd = np.take_along_axis(dd, order, axis=1)[:, : k - 1]
    sk = np.take_along_axis(keep, order, axis=1)[:, : k - 1]
    out_i[sk] = si[sk]
    out_d[sk] = sd[sk]
    return out_i, out_d


def coordinate_pairs(d):
    """Coordinate pairs used for the quadrant rule in dimension ``d``."""
    if d < 2:
        return np.zeros((0, 2), np.int64)
    pairs = [(2 * i, 2 * i + 1) for i in range(d // 2)]
    if d % 2:
        pairs.append((d - 1, 0))
    return np.array(pairs, np.int64)


def candidates(coords, k=8, pool=24, max_quadrant_pairs=4):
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

    Returns
    -------
    (n, m) int32 array, rows sorted by distance then id, padded with -1.
    """
    n, d = coords.shape
    tree = cKDTree(coords)
    kp = min(n, max(pool, k) + 1)
    dd, ii = _knn(tree, coords, kp)
    ii, dd = _drop_self(ii, dd, n)
    pairs = coordinate_pairs(d)[:max_quadrant_pairs]
    nq = 4 * pairs.shape[0]
    quad = np.full((n, max(nq, 1)), -1, np.int64)
    if nq:
        _quadrant_pick(coords, ii, dd, pairs, quad)
        # points with an empty quadrant: search a larger pool (bounded)
        missing = np.nonzero((quad[:, :nq] < 0).any(axis=1))[0]
        kbig = min(n, 8 * kp)
        if missing.size and kbig > kp:
            d2, i2 = _knn(tree, coords[missing], kbig)
            i2 = np.where(i2 >= n, missing[:, None], i2)
            i2 = np.where(i2 == missing[:, None], -1, i2)
            # push -1 entries to the end keeping order
            order = np.argsort(i2 < 0, axis=1, kind="stable")
            i2 = np.take_along_axis(i2, order, axis=1)
            d2 = np.take_along_axis(d2, order, axis=1)
            q2 = _quadrant_rows(coords, missing, i2, pairs)
            quad[missing] = np.where(quad[missing] >= 0, quad[missing], q2)
    near = ii[:, : min(k, ii.shape[1])]
    allc = np.concatenate([near, quad[:, :nq]], axis=1) if nq else near.copy()
    return _sort_unique_rows(coords, allc)


def _quadrant_rows(coords, rows, idx, pairs):
    """Quadrant neighbours for selected ``rows`` from pool ``idx``."""
    nq = 4 * pairs.shape[0]
    out = np.full((rows.size, nq), -1, np.int64)
    for p in range(pairs.shape[0]):
        a, b = pairs[p]
        safe = np.where(idx >= 0, idx, 0)
        dx = coords[safe, a] - coords[rows, a][:, None]
        dy = coords[safe, b] - coords[rows, b][:, None]
        qd = np.full(idx.shape, -1, np.int64)
        qd[(dx < 0) & (dy >= 0)] = 1
        qd[(dx <= 0) & (dy < 0)] = 2
        qd[(dx > 0) & (dy <= 0)] = 3
        qd[(dx >= 0) & (dy > 0)] = 0
        qd[(dx == 0) & (dy == 0)] = 0
        qd[idx < 0] = -1
        for q in range(4):
            hit = qd == q
            first = np.argmax(hit, axis=1)
            ok = hit[np.arange(rows.size), first]
            out[ok, 4 * p + q] = idx[np.arange(rows.size), first][ok]
    return out


def _sort_unique_rows(coords, allc):
    """Deduplicate each row, sort by (distance, id), pad with -1."""
    n, w = allc.shape
    rows = np.arange(n)[:, None]
    valid = allc >= 0
    safe = np.where(valid, allc, 0)
    dist = np.abs(coords[safe] - coords[rows[:, 0]][:, None, :]).max(axis=2)
    dist = np.where(valid, dist, np.inf)
    key_id = np.where(valid, allc, np.iinfo(np.int64).max)
    # sort by id first then stable by distance -> (distance, id) order
    o = np.argsort(key_id, axis=1, kind="stable")
    key_id = np.take_along_axis(key_id, o, axis=1)
    dist = np.take_along_axis(dist, o, axis=1)
    o = np.argsort(dist, axis=1, kind="stable")
    key_id = np.take_along_axis(key_id, o, axis=1)
    dist = np.take_along_axis(dist, o, axis=1)
    # drop duplicates (equal ids are adjacent within equal distances)
    dup = np.zeros_like(valid)
    dup[:, 1:] = key_id[:, 1:] == key_id[:, :-1]
    key_id = np.where(dup, np.iinfo(np.int64).max, key_id)
    dist = np.where(dup, np.inf, dist)
    o = np.argsort(dist, axis=1, kind="stable")
    key_id = np.take_along_axis(key_id, o, axis=1)
    cnt = (key_id != np.iinfo(np.int64).max).sum(axis=1)
    m = max(int(cnt.max()) if n else 1, 1)
    out = key_id[:, :m]
    out = np.where(out == np.iinfo(np.int64).max, -1, out).astype(np.int32)
    return np.ascontiguousarray(out)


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
