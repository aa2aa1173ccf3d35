"""Brute-force oracle for the Chebyshev TSP (tiny n only).

Independent of ``coverplan.tsp``: plain Python/numpy, every permutation with
node 0 fixed first.  ``O((n-1)!)`` -- use n <= 9.
"""

from __future__ import annotations

import itertools

import numpy as np


def cheb_length(coords, order) -> float:
    """Closed Chebyshev tour length, recomputed with numpy."""
    c = np.asarray(coords, dtype=float)[np.asarray(order, dtype=int)]
    if len(c) < 2:
        return 0.0
    return float(np.abs(c - np.roll(c, -1, axis=0)).max(axis=1).sum())


def brute_force_tsp(coords):
    """Optimal closed tour by enumeration; returns (length, order)."""
    c = np.asarray(coords, dtype=float)
    n = len(c)
    if n <= 3:
        order = list(range(n))
        return cheb_length(c, order), order
    dm = np.abs(c[:, None, :] - c[None, :, :]).max(axis=2)
    best = float("inf")
    best_o = None
    for perm in itertools.permutations(range(1, n)):
        if perm[0] > perm[-1]:  # each cycle once (orientation)
            continue
        s = dm[0, perm[0]] + dm[perm[-1], 0]
        for a, b in zip(perm, perm[1:], strict=False):
            s += dm[a, b]
        if s < best:
            best = s
            best_o = (0,) + perm
    return float(best), list(best_o)
