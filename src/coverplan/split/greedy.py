"""Greedy two-head splitting: the paper's Algorithm 1 and its variants.

Algorithms
----------
:func:`band_greedy`
    Algorithm 1 of the paper (Section IV-B).  Points are cut into horizontal
    bands of height ``2*delta``; each band is split at the median of its x
    coordinates (moved to ``u_min + s_min`` when the median is closer than
    ``s_min`` to the band's leftmost point); each left point, leftmost first,
    takes the unassigned right point of least x (ties: least y) that is
    compatible with it.  Left points without partner are singletons on head 0,
    right points left over are singletons on head 1.
:func:`point_greedy`
    The paper's alternative: each point, leftmost first, takes among *all*
    unassigned compatible points to its right the one of least x (ties: least
    y).  The result is a maximal matching of the compatibility graph, hence at
    least half the optimum number of pairs.
:func:`best_greedy`
    The best of :func:`band_greedy` over several band offsets in
    ``[0, 2*delta)`` and of :func:`point_greedy` (the paper's "run both and
    take the best").

Conventions (where the paper's pseudocode is open)
--------------------------------------------------
All decisions are taken on the quantised integer coordinates of
:func:`coverplan.machine.quantise` (1 quantum = 1e-7 mm), so the result is
exact and agrees with every other part of the planner.

* **Bands** are half-open: band ``i`` holds the points with
  ``b0 + i*W <= y < b0 + (i+1)*W`` where ``W = window_q`` (``2*delta``) and
  ``b0 = y_min - offset``.  Every point is in exactly one band, and two points
  of one band differ in y by at most ``W - 1`` quanta, so the y rule holds for
  every pair formed inside a band.  (If ``2*delta`` quantises to 0 the bands
  are 1 quantum high, which again makes every in-band pair compatible.)
* **Median**: ``u_div`` is the ordinary median of the band's x values (the
  mean of the two middle values when the band has an even count), rounded up
  to the next quantum; it does not change which integer x fall below it.
* **Correction**: ``if u_div - u_min < s_min: u_div = u_min + s_min``, with
  ``s_min`` as in the paper (not ``s_min - 2*delta``).
* **Halves**: left = ``x < u_div`` (this includes ``u_min`` itself, which the
  paper's open interval would drop), right = ``x >= u_div``.  So every point
  of a band is on exactly one side.
* **Order and ties**: left points are visited in increasing (x, y, index);
  the partner is the unassigned compatible right point of least
  (x, y, index).

Complexity
----------
Band greedy: one sort, O(N log N), then a linear two-pointer pass per band
(left points come in increasing x, so the least admissible x of a partner only
grows; the first unassigned right point at or past it is the partner).
Point greedy: O(N log N) with a segment tree over the y-sorted points that
holds the x rank of each point still available.
"""

from __future__ import annotations

import numpy as np

from coverplan.clock import Clock
from coverplan.exceptions import InputError
from coverplan.jit.compile import njit
from coverplan.machine import SCALE, Machine, as_points, quantise
from coverplan.split._pool import run_ordered
from coverplan.split._types import Split

__all__ = ["band_greedy", "point_greedy", "best_greedy"]

_BIG = np.iinfo(np.int64).max


def _check_k2(machine: Machine, name: str) -> None:
    if machine.heads != 2:
        raise InputError(f"{name} is for K = 2 heads, machine has {machine.heads}")


def _band_of(yq: np.ndarray, window_q: int, offset: float) -> tuple[np.ndarray, int]:
    """Half-open band index of every point and the band height used."""
    w = max(int(window_q), 1)
    o = int(round(float(offset) * SCALE))
    b0 = int(yq.min()) - o
    return (yq - b0) // w, w


def xy_order(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The points (integer ``x``, ``y``) in increasing (x, y, index) order.

    When the box of the points has at most 2^64 cells (450 x 300 mm is 1.4e19
    quanta) one stable sort of the key ``(x - x_min) * (y span + 1) + y - y_min``
    gives it, about 3x faster than the lexicographic sort of the two.
    """
    if x.size == 0:
        return np.zeros(0, np.int64)
    x0, y0 = int(x.min()), int(y.min())
    w, h = int(x.max()) - x0 + 1, int(y.max()) - y0 + 1
    if w * h > 2**64:
        return np.lexsort((np.arange(x.size), y, x)).astype(np.int64)
    key = (x - x0).astype(np.uint64) * np.uint64(h) + (y - y0).astype(np.uint64)
    return np.argsort(key, kind="stable").astype(np.int64)


def band_order(band: np.ndarray, xorder: np.ndarray) -> np.ndarray:
    """``xorder`` (a sort of the points) stably sorted by ``band``: ``np.lexsort((..., band))`` in one pass.

    The bands are small non-negative integers, so the stable sort is a radix
    sort when they fit in 16 bits.
    """
    b = band[xorder]
    if b.size and 0 <= int(b.min()) and int(b.max()) < 65536:
        b = b.astype(np.uint16)
    return xorder[np.argsort(b, kind="stable")]


# ---------------------------------------------------------------------------
# Algorithm 1
# ---------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def _band_kernel(xs, order, starts, s_min_q, gap_q, out):  # pragma: no cover - numba
    """Algorithm 1 on points already sorted by (band, x, y, index).

    ``xs[j]`` is the x of the j-th point in that order, ``order[j]`` its index,
    bands are ``starts[b]:starts[b+1]``.  Writes rows into ``out`` (N, 2) and
    returns the number of rows.
    """
    n_rows = 0
    picked = np.zeros(xs.size, dtype=np.bool_)
    for b in range(starts.size - 1):
        s = starts[b]
        e = starts[b + 1]
        n = e - s
        lo = s + (n - 1) // 2
        hi = s + n // 2
        tot = xs[lo] + xs[hi]
        u_div = -((-tot) // 2)  # ceil(tot / 2): same integer split as the median
        u_min = xs[s]
        if u_div - u_min < s_min_q:
            u_div = u_min + s_min_q
        m = s
        while m < e and xs[m] < u_div:
            m += 1
        # left = [s, m), right = [m, e)
        p = m  # first right point with x >= threshold
        c = m  # every right point in [p, c) is picked
        for j in range(s, m):
            thr = xs[j] + gap_q
            while p < e and xs[p] < thr:
                p += 1
            k = p if p > c else c
            if k < e:
                picked[k] = True
                out[n_rows, 0] = order[j]
                out[n_rows, 1] = order[k]
                c = k + 1
            else:
                out[n_rows, 0] = order[j]
                out[n_rows, 1] = -1
            n_rows += 1
        for k in range(m, e):
            if not picked[k]:
                out[n_rows, 0] = -1
                out[n_rows, 1] = order[k]
                n_rows += 1
    return n_rows


def band_greedy(points, machine: Machine, *, offset: float = 0.0) -> Split:
    """Algorithm 1 of the paper: band-wise median split and leftmost partner.

    Parameters
    ----------
    points
        (N, 2) coordinates in mm.
    machine
        A two-head :class:`~coverplan.machine.Machine`.
    offset
        Bands start at ``y_min - offset`` (mm); 0 is the paper.  Meant for
        values in ``[0, 2*delta)``; any value >= 0 works.

    Returns
    -------
    Split
        ``method="greedy"``, pairs oriented ``[left, right]``; left singletons
        on head 0, right ones on head 1.  ``info`` holds ``variant="band"``,
        ``offset`` and ``bands``.
    """
    _check_k2(machine, "band_greedy")
    pts = as_points(points)
    if offset < 0:
        raise InputError(f"band offset must be >= 0, got {offset}")
    n = pts.shape[0]
    if n == 0:
        return Split(
            np.zeros((0, 2), np.int64), "greedy", info={"variant": "band", "offset": float(offset), "bands": 0}
        )
    q = quantise(pts)
    return _band_greedy(q, xy_order(q[:, 0], q[:, 1]), machine, offset)


def _band_greedy(q: np.ndarray, xorder: np.ndarray, machine: Machine, offset: float) -> Split:
    """:func:`band_greedy` of quantised points ``q`` given in (x, y, index) order ``xorder``."""
    n = q.shape[0]
    x, y = q[:, 0], q[:, 1]
    band, _ = _band_of(y, machine.window_q, offset)
    order = band_order(band, xorder)
    bs = band[order]
    starts = np.concatenate(([0], np.flatnonzero(np.diff(bs)) + 1, [n])).astype(np.int64)
    s_min_q = int(round(machine.s_min * SCALE))
    out = np.empty((n, 2), dtype=np.int64)
    rows = _band_kernel(np.ascontiguousarray(x[order]), order, starts, s_min_q, machine.gap_q, out)
    return Split(
        out[:rows].copy(), "greedy", info={"variant": "band", "offset": float(offset), "bands": int(starts.size - 1)}
    )


# ---------------------------------------------------------------------------
# Per-point greedy (maximal matching, ratio 2)
# ---------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def _point_kernel(order_x, start, ypos, ylo, yhi, out):  # pragma: no cover - numba
    """Per-point greedy in x-rank order.

    ``order_x[r]`` is the point of x rank r; candidates of rank r are the
    available points of rank >= ``start[r]`` whose y position (rank in the
    y-sorted order) is in ``[ylo[r], yhi[r])``.  A min segment tree over y
    positions holds the x rank of each available point.  Returns the number of
    pairs written into ``out`` and marks singletons with ``out`` untouched.
    """
    n = order_x.size
    size = 1
    while size < n:
        size *= 2
    big = np.iinfo(np.int64).max
    tree = np.full(2 * size, big, dtype=np.int64)
    for r in range(n):
        tree[size + ypos[order_x[r]]] = r
    for i in range(size - 1, 0, -1):
        a = tree[2 * i]
        b = tree[2 * i + 1]
        tree[i] = a if a < b else b
    assigned = np.zeros(n, dtype=np.bool_)
    deact = 0
    n_pairs = 0
    for r in range(n):
        p = order_x[r]
        # ranks below start[r] can never be partners again (start is monotone)
        while deact < start[r]:
            i = size + ypos[order_x[deact]]
            tree[i] = big
            i //= 2
            while i >= 1:
                a = tree[2 * i]
                b = tree[2 * i + 1]
                tree[i] = a if a < b else b
                i //= 2
            deact += 1
        if assigned[p]:
            continue
        lo = ylo[r] + size
        hi = yhi[r] + size
        best = big
        while lo < hi:
            if lo & 1:
                if tree[lo] < best:
                    best = tree[lo]
                lo += 1
            if hi & 1:
                hi -= 1
                if tree[hi] < best:
                    best = tree[hi]
            lo //= 2
            hi //= 2
        if best == big:
            continue
        qpt = order_x[best]
        assigned[p] = True
        assigned[qpt] = True
        out[n_pairs, 0] = p
        out[n_pairs, 1] = qpt
        n_pairs += 1
        i = size + ypos[qpt]
        tree[i] = big
        i //= 2
        while i >= 1:
            a = tree[2 * i]
            b = tree[2 * i + 1]
            tree[i] = a if a < b else b
            i //= 2
    return n_pairs


def _singletons_by_median(x: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Rows for unpaired points: left of the median x on head 0, else head 1."""
    rows = np.full((idx.size, 2), -1, dtype=np.int64)
    if idx.size:
        med = np.median(x)
        right = x[idx] >= med
        rows[~right, 0] = idx[~right]
        rows[right, 1] = idx[right]
    return rows


def point_greedy(points, machine: Machine) -> Split:
    """Per-point greedy over all unassigned partners (paper IV-B, last part).

    Each point, in increasing (x, y, index), if still unassigned, is paired with
    the unassigned compatible point to its right of least (x, y, index).  The
    pairs form a maximal matching of the compatibility graph, so there are at
    least half as many as in a maximum matching.

    Parameters
    ----------
    points
        (N, 2) coordinates in mm.
    machine
        A two-head machine.

    Returns
    -------
    Split
        ``method="greedy"``, ``info["variant"] == "point"``.  Unpaired points
        left of the median x go to head 0, the others to head 1 (Section IV-A).

    Notes
    -----
    O(N log N): a segment tree over the y-sorted points holds the x rank of
    every point still available; a point's candidates have x rank at least
    that of the first point with ``x >= x_p + max(gap, 0)`` (monotone, so
    points below it are removed for good) and y within ``2*delta``.
    """
    _check_k2(machine, "point_greedy")
    pts = as_points(points)
    n = pts.shape[0]
    if n == 0:
        return Split(np.zeros((0, 2), np.int64), "greedy", info={"variant": "point"})
    q = quantise(pts)
    return _point_greedy(pts, q, xy_order(q[:, 0], q[:, 1]), machine)


def _point_greedy(pts: np.ndarray, q: np.ndarray, order_x: np.ndarray, machine: Machine) -> Split:
    """:func:`point_greedy` of the points ``pts`` (quantised ``q``, in (x, y, index) order ``order_x``)."""
    n = q.shape[0]
    x, y = q[:, 0], q[:, 1]
    idx = np.arange(n)
    order_y = xy_order(y, x)  # (y, x, index)
    ypos = np.empty(n, np.int64)
    ypos[order_y] = idx
    xs = x[order_x]
    ysorted = y[order_y]
    g = max(machine.gap_q, 0)
    if g > 0:
        start = np.searchsorted(xs, xs + g, side="left").astype(np.int64)
    else:
        start = idx + 1  # later in (x, y, index) order; x difference >= 0 >= gap
    yp = y[order_x]
    w = machine.window_q
    ylo = np.searchsorted(ysorted, yp - w, side="left").astype(np.int64)
    yhi = np.searchsorted(ysorted, yp + w, side="right").astype(np.int64)
    out = np.empty((n // 2 + 1, 2), np.int64)
    npairs = _point_kernel(order_x, start, ypos, ylo, yhi, out)
    pairs = out[:npairs]
    used = np.zeros(n, bool)
    used[pairs.ravel()] = True
    singles = _singletons_by_median(pts[:, 0], np.flatnonzero(~used))
    return Split(np.concatenate([pairs, singles]), "greedy", info={"variant": "point"})


# ---------------------------------------------------------------------------
# Best of several
# ---------------------------------------------------------------------------
def best_greedy(
    points,
    machine: Machine,
    *,
    offsets: int = 8,
    threads: int = 1,
    clock: Clock | None = None,
) -> Split:
    """The best of band greedy at ``offsets`` band offsets and point greedy.

    Parameters
    ----------
    points
        (N, 2) coordinates in mm.
    machine
        A two-head machine.
    offsets
        Number of band offsets, evenly spaced in ``[0, 2*delta)``
        (``k * 2*delta / offsets``); offset 0 (the paper) is always included.
    threads
        The variants run side by side on this many threads (the result does
        not depend on it when every variant runs).
    clock
        A :class:`~coverplan.clock.Clock` (None: no deadline, no stop): after
        the paper's variant, a variant is only tried when the longest one so
        far still fits before the deadline, and none after a stop.

    Returns
    -------
    Split
        The candidate with the most pairs (ties: the earliest, i.e. the paper's
        offset 0 first, point greedy last).  ``info`` holds the chosen
        ``variant``/``offset`` and ``tried``: a list of (variant, offset,
        pairs).
    """
    _check_k2(machine, "best_greedy")
    clock = Clock.of(clock=clock)
    pts = as_points(points)
    offsets = max(int(offsets), 1)
    q = quantise(pts)
    xorder = xy_order(q[:, 0], q[:, 1])
    # the point greedy last: it is the slowest, and the one left out first when time is short
    variants = [k * machine.window / offsets for k in range(offsets)] + [None]

    def run(o):
        if pts.shape[0] == 0:
            return point_greedy(pts, machine) if o is None else band_greedy(pts, machine, offset=o)
        return _point_greedy(pts, q, xorder, machine) if o is None else _band_greedy(q, xorder, machine, o)

    def counted(o):  # the pairs counted on the variant's own thread
        s = run(o)
        return s, s.pairs

    best: Split | None = None
    best_pairs = -1
    tried = []
    early = [] if clock.deadline is not None else [len(variants) - 1]  # no limit: the longest starts early
    done = run_ordered(counted, variants, threads, clock if clock.timed() else None, early=early)
    for o, got in zip(variants, done, strict=True):
        if got is None:
            continue
        s, pairs = got
        tried.append(("band", o, pairs) if o is not None else ("point", None, pairs))
        if pairs > best_pairs:
            best, best_pairs = s, pairs
    best.info = dict(best.info, tried=tried)
    return best
