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

Singletons may go to any head (the insertion tries each).  Candidate places: instead of all T edges (O(T) per tuple, the paper's linear
scan), the ``m`` full tuples nearest to ``k`` in the busy heads' coordinates
(a cKDTree, Chebyshev metric) and the edges around each, walking over up to
``walk`` tuples inserted there before.  O(S (m walk K + log T)) for S partial
tuples.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from coverplan.jit.compile import njit
from coverplan.order.idle import _cheb, _place_idle


@njit(cache=True, nogil=True)
def _try_edge(u, v, row, busy_k, pos, sep, window, cand, best_pos):
    """Cost of inserting a tuple (busy heads ``busy_k`` at ``row``) between u and v.

    The idle heads are placed from u's and from v's positions; the better
    placement is left in ``best_pos``.
    """
    base = _cheb(pos[u], pos[v])
    best = np.inf
    for mode in range(2):
        src = u if mode == 0 else v
        for c in range(pos.shape[1]):
            cand[c] = row[c]
        _place_idle(cand, busy_k, pos[src], sep, window)
        cost = _cheb(pos[u], cand) + _cheb(cand, pos[v]) - base
        if cost < best:
            best = cost
            for c in range(pos.shape[1]):
                best_pos[c] = cand[c]
    return best


@njit(cache=True, nogil=True)
def _insert_all(nxt, prv, pos, busy, is_full, order, cands, cslot, sep, window, walk):
    """Insert the tuples of ``order`` one by one at their cheapest candidate edge.

    ``cands[s]`` lists full tuples near ``order[s]`` (-1 padded); ``cslot[s, c]``
    is -1 to keep the tuple's heads, or the head a singleton would move to
    (a lone point can be processed by any head: the others then idle).
    ``nxt``/``prv`` hold the linked tour and are updated in place, and so are
    ``pos`` and ``busy`` of the inserted tuples.  Returns the total cost added.
    """
    k2 = pos.shape[1]
    k = busy.shape[1]
    cand = np.empty(k2)
    tmp = np.empty(k2)
    keep = np.empty(k2)
    row = np.empty(k2)
    bk = np.empty(k, dtype=np.bool_)
    keep_busy = np.empty(k, dtype=np.bool_)
    total = 0.0
    for s in range(order.shape[0]):
        kk = order[s]
        best = np.inf
        best_u = -1
        px = 0.0
        py = 0.0
        for r in range(k):
            if busy[kk, r]:
                px = pos[kk, 2 * r]
                py = pos[kk, 2 * r + 1]
        for c in range(cands.shape[1]):
            t = cands[s, c]
            if t < 0:
                continue
            slot = cslot[s, c]
            for z in range(k2):
                row[z] = pos[kk, z]
            for z in range(k):
                bk[z] = busy[kk, z]
            if slot >= 0:
                for z in range(k):
                    bk[z] = z == slot
                row[2 * slot] = px
                row[2 * slot + 1] = py
            for direction in range(2):
                u = t
                for _ in range(walk):  # over tuples inserted after (before) t
                    if direction == 0:
                        a, b = u, nxt[u]
                    else:
                        a, b = prv[u], u
                    cost = _try_edge(a, b, row, bk, pos, sep, window, cand, tmp)
                    if cost < best:
                        best = cost
                        best_u = a
                        for z in range(k2):
                            keep[z] = tmp[z]
                        for z in range(k):
                            keep_busy[z] = bk[z]
                    nb = b if direction == 0 else a
                    if is_full[nb]:
                        break
                    u = nb
        for z in range(k2):
            pos[kk, z] = keep[z]
        for z in range(k):
            busy[kk, z] = keep_busy[z]
        v = nxt[best_u]
        nxt[best_u] = kk
        prv[kk] = best_u
        nxt[kk] = v
        prv[v] = kk
        total += best
    return total


def cheapest_insertion(
    pos: np.ndarray,
    busy: np.ndarray,
    tour: np.ndarray,
    partial: np.ndarray,
    sep: np.ndarray,
    window: float,
    *,
    m: int = 8,
    walk: int = 6,
) -> np.ndarray:
    """Insert the ``partial`` tuples into ``tour`` (both arrays of tuple ids).

    Parameters
    ----------
    pos
        (T, 2K) positions of all tuples; idle entries of partial tuples are
        rewritten in place to their placement at insertion.
    busy
        (T, K) bool, which heads work in each tuple; a singleton's row is
        rewritten to the head that processes it best.
    tour
        Order of the full tuples (at least one).
    partial
        Ids of the tuples to insert, in the order they are inserted.
    sep, window
        The machine's spacing table (:attr:`~coverplan.machine.Machine.sep`) and y window.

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
    k = busy.shape[1]
    single = busy[partial].sum(axis=1) == 1
    width = m * (k if single.any() and k > 1 else 1)
    cands = np.full((partial.size, width), -1, dtype=np.int64)
    cslot = np.full((partial.size, width), -1, dtype=np.int64)
    trees: dict[bytes, cKDTree] = {}

    def near(rows, pattern, cols_of_point):
        """m nearest full tuples of ``rows`` in the coordinates of the heads of ``pattern``."""
        key = pattern.tobytes()
        cols = np.flatnonzero(np.repeat(pattern, 2))
        if key not in trees:
            trees[key] = cKDTree(pos[np.ix_(tour, cols)])
        _, nn = trees[key].query(cols_of_point, k=m, p=np.inf)
        return tour[np.asarray(nn).reshape(len(rows), m)]

    # tuples of two or more points keep their heads
    multi = np.flatnonzero(~single)
    if multi.size:
        patterns, inverse = np.unique(busy[partial[multi]], axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        for p, pattern in enumerate(patterns):
            rows = multi[inverse == p]
            cols = np.flatnonzero(np.repeat(pattern, 2))
            cands[rows, :m] = near(rows, pattern, pos[np.ix_(partial[rows], cols)])
    # a singleton may go to any head: candidates near it in each head's coordinates
    srows = np.flatnonzero(single)
    if srows.size:
        first = np.argmax(busy[partial[srows]], axis=1)
        xy = np.column_stack([pos[partial[srows], 2 * first], pos[partial[srows], 2 * first + 1]])
        heads = range(k) if k > 1 else [0]
        for j, r in enumerate(heads):
            pattern = np.zeros(k, dtype=bool)
            pattern[r] = True
            cands[srows, j * m : (j + 1) * m] = near(srows, pattern, xy)
            cslot[srows, j * m : (j + 1) * m] = r
    _insert_all(
        nxt,
        prv,
        pos,
        busy,
        is_full,
        partial,
        cands,
        cslot,
        np.ascontiguousarray(sep, dtype=np.float64),
        float(window),
        walk,
    )
    out = np.empty(tour.size + partial.size, dtype=np.int64)
    u = tour[0]
    for i in range(out.size):
        out[i] = u
        u = nxt[u]
    return out
