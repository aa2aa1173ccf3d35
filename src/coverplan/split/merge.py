"""Merging partial tuples: two tuples that fit together become one step.

A greedy split leaves partial tuples (some heads idle).  Two of them whose
points together are at most K and form a feasible chain — sorted by x and
put on consecutive heads, every pair keeping the machine's spacing
(:func:`coverplan.machine.row_feasible_q`), the y rule on all of them — can
be processed in one step, which saves a step.  (For K = 2 a
maximum matching leaves no two compatible singletons, so this only matters
for K > 2 and for the greedy splits.)

:func:`merge_partials` tries, for each partial tuple (fullest first), its
nearest partial tuples (a cKDTree on their mean points, Chebyshev metric) and
merges it with the one that gives the fullest feasible union; repeated until
a sweep merges nothing.  Merged points take heads 0, 1, ... from the left
(idle heads to the right).  Decided on quantised coordinates like every
split.
"""

from __future__ import annotations

import numpy as np

from coverplan.clock import Clock
from coverplan.jit.compile import njit
from coverplan.machine import Machine, quantise, row_feasible_q
from coverplan.neighbours import knn
from coverplan.split._types import Split


@njit(cache=True, nogil=True)
def _sorted_union(ga, na, gb, nb, q, buf):  # pragma: no cover - numba
    """The points of two groups in ``buf``, sorted by (x, y, index) (insertion sort, <= K items)."""
    m = 0
    for i in range(na + nb):
        v = ga[i] if i < na else gb[i - na]
        j = m
        while j > 0:
            u = buf[j - 1]
            if q[u, 0] < q[v, 0] or (q[u, 0] == q[v, 0] and (q[u, 1] < q[v, 1] or (q[u, 1] == q[v, 1] and u < v))):
                break
            buf[j] = u
            j -= 1
        buf[j] = v
        m += 1
    return m


@njit(cache=True, nogil=True)
def _merge_sweep(G, size, alive, ids, nn, q, sep_q, window_q, mean_rule, k):  # pragma: no cover - numba
    """One sweep of :func:`merge_partials` over the groups in ``ids`` order; returns the merges made.

    ``G`` (P, K) the groups' points (-1 padded), ``size`` their sizes, ``nn[i]`` the nearest groups
    of ``ids[i]`` as positions in ``ids``.
    """
    buf = np.empty(k, np.int64)
    best_row = np.empty(k, np.int64)
    row = np.full(k, -1, np.int64)
    merged = 0
    for ai in range(ids.size):
        a = ids[ai]
        if not alive[a] or size[a] >= k:
            continue
        best_b = -1
        best_n = 0
        for bi in nn[ai]:
            if bi < 0:  # fewer distinct neighbours than asked for
                continue
            b = ids[bi]
            if b == a or not alive[b] or size[a] + size[b] > k:
                continue
            m = _sorted_union(G[a], size[a], G[b], size[b], q, buf)
            for r in range(k):
                row[r] = buf[r] if r < m else -1
            if row_feasible_q(row, q, sep_q, window_q, mean_rule) and (best_b < 0 or m > best_n):
                best_b = b
                best_n = m
                for r in range(m):
                    best_row[r] = buf[r]
                if m == k:
                    break
        if best_b >= 0:
            for r in range(k):
                G[a, r] = best_row[r] if r < best_n else -1
            size[a] = best_n
            alive[best_b] = False
            merged += 1
    return merged


def merge_partials(
    points: np.ndarray,
    split: Split,
    machine: Machine,
    *,
    neighbours: int = 12,
    max_sweeps: int = 4,
    clock: Clock | None = None,
) -> Split:
    """Merge partial tuples of ``split`` that fit together; returns a new Split (fewer or equal tuples).

    ``clock`` (a :class:`~coverplan.clock.Clock`, None: none): no new sweep starts once it is over.
    """
    clock = Clock.of(clock=clock)
    pts = np.asarray(points, dtype=np.float64)
    k = machine.heads
    tuples = split.tuples
    size0 = (tuples >= 0).sum(axis=1)
    partial = np.flatnonzero(size0 < k)
    if k < 2 or partial.size < 2:
        return split
    q = quantise(pts)
    P = partial.size
    G = np.full((P, k), -1, dtype=np.int64)
    rows = tuples[partial]
    # each group's points in row order (heads left to right), as the dict version kept them
    srt = np.argsort(rows < 0, axis=1, kind="stable")
    G[:] = np.take_along_axis(rows, srt, axis=1)
    size = size0[partial].astype(np.int64)
    alive = np.ones(P, dtype=np.bool_)
    merged = 0
    sep_q = np.ascontiguousarray(machine.sep_q)
    for _ in range(max_sweeps):
        if clock.over():
            break
        live = np.flatnonzero(alive)
        ids = live[np.lexsort((partial[live], -size[live]))].astype(np.int64)
        if ids.size < 2:
            break
        g = G[ids]
        valid = g >= 0
        gi = np.where(valid, g, 0)
        centre = np.stack([(pts[gi, c] * valid).sum(axis=1) / size[ids] for c in (0, 1)], axis=1)
        m = min(neighbours + 1, ids.size)
        nn = knn(centre, m, deadline=clock.deadline)  # duplicate-safe: a k-d tree of equal centres is quadratic
        if nn is None:
            break
        nn = np.ascontiguousarray(np.asarray(nn, dtype=np.int64).reshape(ids.size, m))
        done = _merge_sweep(G, size, alive, ids, nn, q, sep_q, int(machine.window_q), machine.y_rule == "mean", k)
        merged += int(done)
        if done == 0:
            break
    keep = np.flatnonzero(size0 == k)
    out = [tuples[keep]]
    live = np.flatnonzero(alive)
    many = size[live] > 1
    extra = tuples[partial[live]]  # a singleton keeps its head
    extra[many] = G[live[many]]
    out.append(extra)
    info = dict(split.info, merged_partials=merged)
    return Split(np.vstack(out), split.method, split.upper_bound, split.certified, info)
