"""Placing idle heads: the nearest position that keeps every constraint.

A partial tuple fixes the busy heads at their points; each idle head may sit
anywhere that keeps ``x[b] - x[a] >= sep[b - a]`` for every pair of heads
(the machine's spacing table, :attr:`coverplan.machine.Machine.sep`) and the
y range of all heads within ``window``.  :func:`_place_idle` moves the idle
heads from *desired* positions (typically where they were at the previous
step) to a feasible position close to them, in O(K):

* y: all heads must lie in one window ``[L, L + window]`` that holds the busy
  heads, so ``L`` lies in ``[max busy y - window, min busy y]``; ``L`` is the
  best of five candidates for the largest move of an idle head, and each idle
  y is clamped into the window;
* x: :func:`coverplan.machine.place_idle_x`, the machine's one placement
  routine: each idle head, left to right, is clamped between the bounds the
  heads fixed before it and the busy heads after it leave.

Positions are real-valued (mm); busy heads stay exactly at their points.
"""

from __future__ import annotations

import numpy as np

from coverplan.clock import Clock
from coverplan.jit.compile import njit
from coverplan.machine import place_idle_x


@njit(cache=True, nogil=True)
def _cheb(a, b):
    """Chebyshev distance between two rows."""
    d = 0.0
    for i in range(a.shape[0]):
        v = abs(a[i] - b[i])
        if v > d:
            d = v
    return d


@njit(cache=True, nogil=True)
def _ycost(L, w, desired, busy):
    c = 0.0
    for r in range(busy.shape[0]):
        if not busy[r]:
            d = desired[2 * r + 1]
            if d < L:
                v = L - d
            elif d > L + w:
                v = d - L - w
            else:
                v = 0.0
            if v > c:
                c = v
    return c


@njit(cache=True, nogil=True)
def _place_idle(out, busy, desired, sep, window):
    """Write feasible idle-head positions into ``out`` (2K,), busy entries kept."""
    k = busy.shape[0]
    bmin = np.inf
    bmax = -np.inf
    dmin = np.inf
    dmax = -np.inf
    n_idle = 0
    for r in range(k):
        if busy[r]:
            y = out[2 * r + 1]
            bmin = min(bmin, y)
            bmax = max(bmax, y)
        else:
            n_idle += 1
            y = desired[2 * r + 1]
            dmin = min(dmin, y)
            dmax = max(dmax, y)
    if n_idle == 0:
        return
    lo_l = bmax - window
    hi_l = bmin
    if lo_l > hi_l:  # busy heads already at the limit (quantisation): pin the window
        lo_l = hi_l
    best_l = lo_l
    best_c = _ycost(lo_l, window, desired, busy)
    for c in (hi_l, dmin, dmax - window, 0.5 * (dmin + dmax - window)):
        cl = min(max(c, lo_l), hi_l)
        cc = _ycost(cl, window, desired, busy)
        if cc < best_c:
            best_c = cc
            best_l = cl
    for r in range(k):
        if not busy[r]:
            out[2 * r + 1] = min(max(desired[2 * r + 1], best_l), best_l + window)
    place_idle_x(out, busy, desired, sep)


@njit(cache=True, nogil=True)
def _nominal_positions(pos, busy, sep, window):
    """Idle heads packed next to their nearest busy head (for tuples with no neighbours yet)."""
    k = busy.shape[1]
    desired = np.empty(2 * k)
    for t in range(pos.shape[0]):
        for r in range(k):
            if busy[t, r]:
                desired[2 * r] = pos[t, 2 * r]
                desired[2 * r + 1] = pos[t, 2 * r + 1]
                continue
            best = -1
            for s in range(k):
                if busy[t, s] and (best < 0 or abs(s - r) < abs(best - r)):
                    best = s
            if r > best:
                desired[2 * r] = pos[t, 2 * best] + sep[r - best]
            else:
                desired[2 * r] = pos[t, 2 * best] - sep[best - r]
            desired[2 * r + 1] = pos[t, 2 * best + 1]
        _place_idle(pos[t], busy[t], desired, sep, window)


@njit(cache=True, nogil=True)
def _smooth_idle(seq, pos, busy, sep, window, passes):
    """Re-place the idle heads of partial tuples given their neighbours in ``seq``.

    For each partial tuple the idle heads are placed from three desired
    positions (the previous step's, the next step's, their midpoint) and the
    one with the least ``d(prev, t) + d(t, next)`` is kept.  A singleton may
    also change head (a lone point can be processed by any head; ``busy`` is
    updated).  Never lengthens the tour: the current placement is one of the
    candidates.
    """
    for _ in range(passes):
        _smooth_idle_range(seq, pos, busy, sep, window, 0, seq.shape[0])


@njit(cache=True, nogil=True)
def _smooth_idle_range(seq, pos, busy, sep, window, lo, hi):
    """One pass of :func:`_smooth_idle` over the sequence positions ``lo .. hi - 1``."""
    n = seq.shape[0]
    k2 = pos.shape[1]
    k = busy.shape[1]
    if n < 2:
        return
    cand = np.empty(k2)
    desired = np.empty(k2)
    bk = np.empty(k, dtype=np.bool_)
    for _ in range(1):
        for i in range(lo, min(hi, n)):
            t = seq[i]
            n_busy = 0
            px = 0.0
            py = 0.0
            for r in range(k):
                if busy[t, r]:
                    n_busy += 1
                    px = pos[t, 2 * r]
                    py = pos[t, 2 * r + 1]
            if n_busy == k:
                continue
            p = seq[i - 1]
            q = seq[(i + 1) % n]
            best = _cheb(pos[p], pos[t]) + _cheb(pos[t], pos[q])
            slots = k if n_busy == 1 else 1
            for si in range(slots):
                for mode in range(3):
                    for c in range(k2):
                        if mode == 0:
                            desired[c] = pos[p, c]
                        elif mode == 1:
                            desired[c] = pos[q, c]
                        else:
                            desired[c] = 0.5 * (pos[p, c] + pos[q, c])
                        cand[c] = pos[t, c]
                    if n_busy == 1:
                        for r in range(k):
                            bk[r] = r == si
                        cand[2 * si] = px
                        cand[2 * si + 1] = py
                    else:
                        for r in range(k):
                            bk[r] = busy[t, r]
                    _place_idle(cand, bk, desired, sep, window)
                    cost = _cheb(pos[p], cand) + _cheb(cand, pos[q])
                    if cost < best - 1e-12:
                        best = cost
                        for c in range(k2):
                            pos[t, c] = cand[c]
                        if n_busy == 1:
                            for r in range(k):
                                busy[t, r] = r == si


def smooth_idle(seq, pos, busy, sep, window, passes: int = 2, clock: Clock | None = None) -> bool:
    """:func:`_smooth_idle` in stretches that poll ``clock`` (a :class:`~coverplan.clock.Clock`, None: none).

    Stopping part way is safe (each re-placement keeps the tour as long or
    shorter).  Returns False when a bound cut it short.
    """
    seq = np.ascontiguousarray(seq, dtype=np.int64)
    n = seq.shape[0]
    if n < 2:
        return True
    k = busy.shape[1]
    chunk = max(1024, _SMOOTH_WORK // (k * k))
    for _ in range(passes):
        for lo in range(0, n, chunk):
            if clock is not None and clock.over():
                return False
            _smooth_idle_range(seq, pos, busy, sep, window, lo, lo + chunk)
    return True


_SMOOTH_WORK = 1 << 18  # rows x heads^2 between two polls (about 0.2 s of CPU at most)


def sync_tuples(tuples: np.ndarray, busy: np.ndarray) -> None:
    """Move each singleton's point to the head ``busy`` says processes it (in place)."""
    moved = np.flatnonzero((busy != (tuples >= 0)).any(axis=1))
    if moved.size:
        pid = tuples[moved].max(axis=1)
        tuples[moved] = -1
        tuples[moved, np.argmax(busy[moved], axis=1)] = pid


def tuple_positions(points: np.ndarray, tuples: np.ndarray, sep: np.ndarray, window: float) -> np.ndarray:
    """(T, 2K) positions: busy heads at their points, idle heads packed beside them (``sep`` the spacing table)."""
    t, k = tuples.shape
    busy = tuples >= 0
    pos = np.zeros((t, 2 * k), dtype=np.float64)
    idx = np.where(busy, tuples, 0)
    if points.shape[0]:
        pos[:, 0::2] = np.where(busy, points[idx, 0], 0.0)
        pos[:, 1::2] = np.where(busy, points[idx, 1], 0.0)
    if t and not busy.all():
        _nominal_positions(pos, busy, np.ascontiguousarray(sep, dtype=np.float64), float(window))
    return pos
