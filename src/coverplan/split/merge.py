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

import time

import numpy as np

from ..machine import Machine, quantise, row_feasible_q
from ..neighbours import knn
from ._types import Split


def _chain_ok(q: np.ndarray, ids: np.ndarray, machine: Machine) -> np.ndarray | None:
    """The ids sorted into a feasible chain, or None."""
    o = ids[np.lexsort((ids, q[ids, 1], q[ids, 0]))].astype(np.int64)
    if not row_feasible_q(o, q, machine.sep_q, machine.window_q, machine.y_rule == "mean"):
        return None
    return o


def merge_partials(points: np.ndarray, split: Split, machine: Machine, *, neighbours: int = 12,
                   max_sweeps: int = 4, deadline: float | None = None) -> Split:
    """Merge partial tuples of ``split`` that fit together; returns a new Split (fewer or equal tuples).

    ``deadline`` (a ``time.perf_counter()`` value): stop merging then, keeping the merges made.
    """
    pts = np.asarray(points, dtype=np.float64)
    k = machine.robots
    tuples = split.tuples
    size = (tuples >= 0).sum(axis=1)
    partial = np.flatnonzero(size < k)
    if k < 2 or partial.size < 2:
        return split
    q = quantise(pts)
    groups = {int(t): tuples[t][tuples[t] >= 0].copy() for t in partial}
    merged = 0
    for _ in range(max_sweeps):
        if deadline is not None and time.perf_counter() >= deadline:
            break
        ids = np.array(sorted(groups, key=lambda t: (-groups[t].size, t)), dtype=np.int64)
        if ids.size < 2:
            break
        centre = np.array([pts[groups[t]].mean(axis=0) for t in ids])
        m = min(neighbours + 1, ids.size)
        nn = knn(centre, m)  # duplicate-safe: a k-d tree of equal centres is quadratic
        alive = dict.fromkeys(groups, True)
        changed = False
        for a_i, a in enumerate(ids):
            if deadline is not None and a_i % 64 == 0 and time.perf_counter() >= deadline:
                break
            a = int(a)
            if not alive.get(a) or groups[a].size >= k:
                continue
            best = None
            for b_i in nn[a_i]:
                if b_i < 0:
                    continue
                b = int(ids[b_i])
                if b == a or not alive.get(b) or groups[a].size + groups[b].size > k:
                    continue
                chain = _chain_ok(q, np.concatenate([groups[a], groups[b]]), machine)
                if chain is not None and (best is None or chain.size > best[1].size):
                    best = (b, chain)
                    if chain.size == k:
                        break
            if best is not None:
                b, chain = best
                groups[a] = chain
                alive[b] = False
                del groups[b]
                merged += 1
                changed = True
        if not changed:
            break
    keep = np.flatnonzero(size == k)
    rows = [tuples[keep]]
    extra = np.full((len(groups), k), -1, dtype=np.int64)
    for i, t in enumerate(sorted(groups)):
        g = groups[t]
        if g.size > 1:
            extra[i, :g.size] = g
        else:
            extra[i] = tuples[t]  # a singleton keeps its head
    rows.append(extra)
    info = dict(split.info, merged_partials=merged)
    return Split(np.vstack(rows), split.method, split.upper_bound, split.certified, info)
