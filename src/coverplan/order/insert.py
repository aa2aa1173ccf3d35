"""Cheapest insertion of partial tuples (paper Section V-C, generalised to K heads).

The tour over the full tuples is kept as a doubly linked list.  A partial
tuple ``k`` (some heads idle) is inserted between consecutive tuples ``i`` and
``j`` where the cost change

    d(i, k) + d(k, j) - d(i, j)

is least, ``d`` the 2K-dimensional Chebyshev distance of the contract.  The
idle heads of ``k`` are placed at the nearest feasible position to where they
were at ``i`` (the paper's rule: "the second robot stays, or makes the
minimum distance move to a compatible point") or, when cheaper, to where they
will be at ``j``.  The paper writes the change as
``C(i1,k1) + max(C(k1,j1), C(k2,j2)) - max(C(i1,j1), C(i2,j2))``; the exact
form above also counts the idle head's own move ``i2 -> k2``, which the
contract's travel counts.

Candidate places: instead of all T edges (O(T) per tuple, the paper's linear
scan), the ``m`` full tuples nearest to ``k`` in the busy heads' coordinates
(a cKDTree, Chebyshev metric) and the edges around each, walking over up to
``walk`` tuples inserted there before.  O(S (m walk K + log T)) for S partial
tuples.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from .idle import _cheb, _place_idle


@njit(cache=True)
def _try_edge(u, v, kk, pos, busy_k, gap, window, cand, best_pos):
    """Cost of inserting kk between u and v, best idle placement left in best_pos."""
    base = _cheb(pos[u], pos[v])
    best = np.inf
    for mode in range(2):
        src = u if mode == 0 else v
        for c in range(pos.shape[1]):
            cand[c] = pos[kk, c]
        _place_idle(cand, busy_k, pos[src], gap, window)
        cost = _cheb(pos[u], cand) + _cheb(cand, pos[v]) - base
        if cost < best:
            best = cost
            for c in range(pos.shape[1]):
                best_pos[c] = cand[c]
    return best


@njit(cache=True)
def _insert_all(nxt, prv, pos, busy, is_full, order, cands, gap, window, walk):
    """Insert the tuples of ``order`` one by one at their cheapest candidate edge.

    ``cands[s]`` lists full tuples near ``order[s]`` (-1 padded).  ``nxt``/``prv``
    hold the linked tour and are updated in place, and so are the idle
    positions in ``pos``.  Returns the total cost added.
    """
    k2 = pos.shape[1]
    cand = np.empty(k2)
    tmp = np.empty(k2)
    keep = np.empty(k2)
    total = 0.0
    for s in range(order.shape[0]):
        kk = order[s]
        best = np.inf
        best_u = -1
        for c in range(cands.shape[1]):
            t = cands[s, c]
            if t < 0:
                continue
            u = t
            for _ in range(walk):  # forward over tuples inserted after t
                v = nxt[u]
                cost = _try_edge(u, v, kk, pos, busy[kk], gap, window, cand, tmp)
                if cost < best:
                    best = cost
                    best_u = u
                    for z in range(k2):
                        keep[z] = tmp[z]
                if is_full[v]:
                    break
                u = v
            u = t
            for _ in range(walk):  # backward over tuples inserted before t
                w = prv[u]
                cost = _try_edge(w, u, kk, pos, busy[kk], gap, window, cand, tmp)
                if cost < best:
                    best = cost
                    best_u = w
                    for z in range(k2):
                        keep[z] = tmp[z]
                if is_full[w]:
                    break
                u = w
        for z in range(k2):
            pos[kk, z] = keep[z]
        v = nxt[best_u]
        nxt[best_u] = kk
        prv[kk] = best_u
        nxt[kk] = v
        prv[v] = kk
        total += best
    return total


def cheapest_insertion(pos: np.ndarray, busy: np.ndarray, tour: np.ndarray, partial: np.ndarray,
                       gap: float, window: float, *, m: int = 8, walk: int = 6) -> np.ndarray:
    """Insert the ``partial`` tuples into ``tour`` (both arrays of tuple ids).

    Parameters
    ----------
    pos
        (T, 2K) positions of all tuples; idle entries of partial tuples are
        rewritten in place to their placement at insertion.
    busy
        (T, K) bool, which heads work in each tuple.
    tour
        Order of the full tuples (at least one).
    partial
        Ids of the tuples to insert, in the order they are inserted.

    Returns
    -------
    The new order of all tuples, starting at ``tour[0]``.
    """
    t_all = pos.shape[0]
    tour = np.asarray(tour, dtype=np.int64)
    partial = np.asarray(partial, dtype=np.int64)
    if partial.size == 0:
        return tour.copy()
    if tour.size == 0:
        raise ValueError("cheapest insertion needs a tour of at least one tuple")
    nxt = np.full(t_all, -1, dtype=np.int64)
    prv = np.full(t_all, -1, dtype=np.int64)
    nxt[tour] = np.roll(tour, -1)
    prv[tour] = np.roll(tour, 1)
    is_full = np.zeros(t_all, dtype=np.bool_)
    is_full[tour] = True
    m = min(m, tour.size)
    cands = np.full((partial.size, m), -1, dtype=np.int64)
    # one kd-tree per pattern of busy heads, over the full tuples' coordinates of those heads
    patterns, inverse = np.unique(busy[partial], axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    for p, pattern in enumerate(patterns):
        cols = np.flatnonzero(np.repeat(pattern, 2))
        tree = cKDTree(pos[np.ix_(tour, cols)])
        rows = np.flatnonzero(inverse == p)
        _, nn = tree.query(pos[np.ix_(partial[rows], cols)], k=m, p=np.inf)
        cands[rows] = tour[np.asarray(nn).reshape(rows.size, m)]
    _insert_all(nxt, prv, pos, busy, is_full, partial, cands, float(gap), float(window), walk)
    out = np.empty(tour.size + partial.size, dtype=np.int64)
    u = tour[0]
    for i in range(out.size):
        out[i] = u
        u = nxt[u]
    return out
