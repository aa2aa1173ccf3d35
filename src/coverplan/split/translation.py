"""Partners that repeat: the pairs of a step-and-repeat translation along the gantry.

A panel of identical boards side by side holds the same hole pattern again
and again, shifted along x by the board pitch.  When the two heads work a
board and its copy, one pitch to the right, at the same time, their tours are
parallel: a move of the left head is the same move of the right head, and the
pair tour costs what one head's tour of the left board costs.  A maximum
matching found without looking at this picks its partners anywhere and
loses most of that (on a 3 x 4 panel of one board the pair tour travelled
0.93 x a single head, where parallel tours reach about 0.6 x).

:func:`dominant_translation` finds the shift ``d`` along x (``d >= s_min - 2
delta``, so the pair is admissible) that maps the most points exactly onto
points, and calls it dominant only when it stands out: at least twice as many
coincidences as any shift that is not a whole multiple of it, and a fifth of
the points at least.  A grid (a PLA, a connector field) repeats under many
shifts nearly equally often; there no shift is dominant and nothing changes.

:func:`translation_pairs` walks the chains ``p, p + d, p + 2d, ...`` and pairs
their points two by two from the left.  The split then completes these pairs
to a maximum matching (:func:`coverplan.split.matching.exact_split` started
from them), so the number of steps is the same as without them.

Complexity: the shift histogram is O(S log N) for a sample of S points (a
sorted scan by y), the coincidence count one k-d tree query per point,
O(N log N); the chain walk O(N).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from coverplan.jit.compile import njit
from coverplan.machine import Machine, as_points

__all__ = ["dominant_shift", "dominant_translation", "successors", "translation_pairs", "walk_chains"]

#: Coordinates closer than this (mm) are the same hole of two copies.
TOLERANCE_MM = 1e-3
#: Points drawn to build the histogram of shifts.
SAMPLE = 4000
#: Most (sample point, same-row point) pairs the histogram looks at.
PAIRS = 4_000_000
#: The dominant shift must map at least this share of the points onto points.
MIN_SHARE = 0.2
#: ... and at least this many times as many as any shift that is not a multiple of it.
DOMINANCE = 2.0


def _shift_counts(pts: np.ndarray, gap: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Shifts along x (>= ``gap``, on the same y within the tolerance) in a sample, and their counts."""
    rng = np.random.default_rng(seed)
    n = pts.shape[0]
    sample = rng.choice(n, min(SAMPLE, n), replace=False) if n > SAMPLE else np.arange(n)
    order = np.argsort(pts[:, 1], kind="stable")
    ys = pts[order, 1]
    lo = np.searchsorted(ys, pts[sample, 1] - TOLERANCE_MM, side="left")
    hi = np.searchsorted(ys, pts[sample, 1] + TOLERANCE_MM, side="right")
    sizes = hi - lo
    if sizes.sum() == 0:
        return np.zeros(0), np.zeros(0, np.int64)
    # at most PAIRS pairs: a row holding many points (10^5 copies of one point: 4 * 10^8 pairs, minutes
    # and gigabytes) is read at evenly spaced points of its window, which keeps its histogram's shape
    m = np.minimum(sizes, max(64, PAIRS // sample.size))
    owner = np.repeat(np.arange(sample.size), m)
    j = np.arange(m.sum()) - np.repeat(np.cumsum(m) - m, m)
    pos = np.repeat(lo, m) + (j * np.repeat(sizes, m)) // np.repeat(np.maximum(m, 1), m)
    dx = pts[order[pos], 0] - pts[sample[owner], 0]
    dx = dx[dx >= gap]
    q = np.round(dx / TOLERANCE_MM).astype(np.int64)
    vals, counts = np.unique(q, return_counts=True)
    return vals * TOLERANCE_MM, counts


def _is_multiple(d: np.ndarray, base: float) -> np.ndarray:
    ratio = d / base
    return np.abs(ratio - np.round(ratio)) * base <= 2 * TOLERANCE_MM


def dominant_shift(points, machine: Machine, *, seed: int = 0) -> tuple[float, np.ndarray] | None:
    """The shift along x that makes the most admissible exact partners, when it stands out.

    Parameters
    ----------
    points
        (N, 2) coordinates in mm.
    machine
        A two-head machine: shifts below its pair spacing ``sep[1]`` are not
        admissible.
    seed
        Seed of the sample the shift histogram is built from.

    Returns
    -------
    tuple or None
        ``(d, successors)``: the shift in mm and, for every point ``p``, the
        point at ``p + (d, 0)`` (within :data:`TOLERANCE_MM`) or -1; None when
        no shift is dominant (see the module notes).
    """
    pts = as_points(points)
    n = pts.shape[0]
    if n < 4:
        return None
    gap = float(machine.sep[1])
    shifts, counts = _shift_counts(pts, max(gap, TOLERANCE_MM), seed)
    if counts.size == 0:
        return None
    top = int(np.argmax(counts))
    d = float(shifts[top])
    others = counts[~_is_multiple(shifts, d)]
    if others.size and counts[top] < DOMINANCE * others.max():
        return None
    succ = successors(pts, d)
    if (succ >= 0).sum() < MIN_SHARE * n:
        return None
    return d, succ


def successors(pts: np.ndarray, shift: float) -> np.ndarray:
    """For every point, the point at ``p + (shift, 0)`` within :data:`TOLERANCE_MM`, or -1."""
    dist, j = cKDTree(pts).query(pts + np.array([shift, 0.0]), distance_upper_bound=TOLERANCE_MM, p=np.inf)
    succ = np.where(np.isfinite(dist), j, -1).astype(np.int64)
    succ[succ == np.arange(pts.shape[0])] = -1
    return succ


def dominant_translation(points, machine: Machine, *, seed: int = 0) -> tuple[float, int] | None:
    """:func:`dominant_shift` as ``(d, partners)``: the number of points with a point one shift along."""
    found = dominant_shift(points, machine, seed=seed)
    return None if found is None else (found[0], int((found[1] >= 0).sum()))


@njit(cache=True, nogil=True)
def walk_chains(succ):  # pragma: no cover - compiled
    n = succ.shape[0]
    has_pred = np.zeros(n, np.bool_)
    for a in range(n):
        if succ[a] >= 0:
            has_pred[succ[a]] = True
    used = np.zeros(n, np.bool_)
    pairs = np.empty((n // 2, 2), np.int64)
    m = 0
    for s in range(n):
        if has_pred[s]:
            continue
        a = s
        while a >= 0 and succ[a] >= 0 and not used[a] and not used[succ[a]]:
            b = succ[a]
            used[a] = True
            used[b] = True
            pairs[m, 0] = a
            pairs[m, 1] = b
            m += 1
            a = succ[b]
    return pairs[:m]


def translation_pairs(points, shift: float) -> np.ndarray:
    """Pairs ``[p, p + (shift, 0)]`` along the chains of the shift, two by two from the left.

    Parameters
    ----------
    points
        (N, 2) coordinates in mm.
    shift
        The shift along x, mm (> 0).

    Returns
    -------
    numpy.ndarray
        (P, 2) int64 point indices, left point first; every point in at most
        one pair.  A chain of odd length leaves its last point out.
    """
    return walk_chains(successors(as_points(points), shift))
