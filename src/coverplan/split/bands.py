"""K-tuple split that is exact inside each band: round-robin on x ranks, bands chosen by a DP.

One band (points whose y range is at most ``2*delta``)
-------------------------------------------------------
Inside a band the y rule (range) always holds, so a set of points is one step
exactly when, sorted by x and put on consecutive heads, every pair keeps the
spacing: ``x_(i+j) - x_i >= sep[j]`` for chain positions ``i < i + j``
(consecutive heads are the best slots because ``sep`` is non-decreasing).
Let ``x_0 <= ... <= x_(n-1)`` be the band's x and

    T = max( ceil(n / K),  max_j max_i ceil(c_j(i) / j) ),  j = 1 .. K-1,

where ``c_j(i)`` counts the points with ``x_i <= x < x_i + sep[j]``.

*No split of the band has fewer than T steps*: those ``c_j(i)`` points have
extent below ``sep[j]`` and so at most ``j`` of them share a step
(:mod:`coverplan.split.bounds`, Fact A).

*Round-robin reaches T*: step ``t`` takes the points of ranks
``t, t + T, t + 2T, ...`` (at most K of them since ``n <= K T``), rank ``r``
on head ``r // T``.  Two points of one step at chain positions ``j`` apart
are ranks ``i`` and ``i + jT``; if ``x_(i+jT) - x_i < sep[j]`` the ``jT + 1``
points of ranks ``i .. i+jT`` would lie in ``[x_i, x_i + sep[j])``, so
``c_j(i) >= jT + 1`` and ``T >= ceil((jT + 1)/j) = T + 1``, a contradiction.
So every step is feasible and the band's split is optimal.

Choosing the bands
------------------
The plane is cut into slabs of height ``2*delta / SUB`` (half-open, from
``y_min - offset``); a band is a run of at most ``SUB`` consecutive slabs (y
range below ``2*delta``).  A dynamic programme over the slab boundaries picks
the bands that minimise the sum of the band optima ``T`` (O(S * SUB)
band evaluations of O(n log n) each, S slabs).  With ``SUB = 1`` and one
offset this is the fixed bands of Algorithm 1.  Several offsets are tried
and the best kept.  The split is optimal among splits whose steps each lie
inside one of the chosen bands; steps across bands are left to
:func:`coverplan.split.merge.merge_partials`.

Under ``y_rule="mean"`` (the paper's Eq. 6) a band's steps may break the mean
rule; every step is checked (:func:`coverplan.machine.row_feasible_q`) and
the function returns None when one fails.

Deterministic; O(N log N * SUB) per offset.
"""

from __future__ import annotations

import numpy as np

from coverplan.clock import Clock
from coverplan.jit.compile import njit
from coverplan.machine import SCALE, Machine, as_points, quantise, row_feasible_q
from coverplan.split._pool import run_ordered
from coverplan.split._types import Split
from coverplan.split.greedy import band_order, xy_order

__all__ = ["band_rr", "band_rr_best"]

SUB = 4
OFFSETS = 4
#: rows re-ordered by y this many at a time (1: plain round-robin)
CHUNK = 16


@njit(cache=True, nogil=True)
def _band_opt(xs, sep_q, K):  # pragma: no cover - numba
    """The optimum number of steps of one band with sorted x ``xs`` (module docstring)."""
    n = xs.size
    if n == 0:
        return 0
    best = (n + K - 1) // K
    for j in range(1, K):
        w = sep_q[j]
        if w <= 0:
            continue
        hi = 0
        c = 0
        for i in range(n):
            if hi < i:
                hi = i
            while hi < n and xs[hi] < xs[i] + w:
                hi += 1
            if hi - i > c:
                c = hi - i
        v = (c + j - 1) // j
        if v > best:
            best = v
    return best


@njit(cache=True, nogil=True)
def _band_dp(xs, starts, slab_id, sub, sep_q, K):  # pragma: no cover - numba
    """Bands (runs of slabs spanning at most ``sub`` slab heights) minimising the sum of band optima.

    ``xs`` sorted by (slab, x); the ``s``-th non-empty slab is ``xs[starts[s]:starts[s+1]]`` with
    slab number ``slab_id[s]`` (increasing).  Returns (total, number of slabs of the band ending at
    each boundary).
    """
    ns = starts.size - 1
    f = np.full(ns + 1, np.int64(1) << 60)
    f[0] = 0
    take = np.zeros(ns + 1, np.int64)
    for c in range(1, ns + 1):
        a = c - 1
        while a >= 0 and slab_id[c - 1] - slab_id[a] < sub:
            seg = np.sort(xs[starts[a] : starts[c]])
            v = f[a] + _band_opt(seg, sep_q, K)
            if v < f[c]:
                f[c] = v
                take[c] = c - a
            a -= 1
    return f[ns], take


@njit(cache=True, nogil=True)
def _round_robin(xs, ys, idx, q, T, K, chunk, sep_q, window_q, out, row0):  # pragma: no cover - numba
    """Rank r of the band (sorted by x, y, index) to row ``row0 + r % T``, head ``r // T``.

    With ``chunk > 1`` the rows are taken ``chunk`` at a time: rows ``c*chunk .. c*chunk + chunk - 1``
    hold, at head ``j``, the points of ranks ``j*T + c*chunk ..`` re-ordered by y, so the points of one
    step have about the same y rank in their narrow x ranges (heads move alike from step to step).
    A chunk whose rows are not all feasible keeps the plain rank order (always feasible).
    """
    n = xs.size
    for r in range(n):
        out[row0 + r % T, r // T] = idx[r]
    if chunk <= 1:
        return
    seg = np.empty(chunk, np.int64)
    key = np.empty(chunk, np.int64)
    saved = np.empty((chunk, K), np.int64)
    for c0 in range(0, T, chunk):
        c1 = c0 + chunk if c0 + chunk < T else T
        for t in range(c0, c1):
            for j in range(K):
                saved[t - c0, j] = out[row0 + t, j]
        for j in range(K):
            m = 0
            for t in range(c0, c1):
                r = j * T + t
                if r < n:
                    seg[m] = r
                    key[m] = ys[r]
                    m += 1
            o = np.argsort(key[:m], kind="mergesort")
            for k in range(m):
                out[row0 + c0 + k, j] = idx[seg[o[k]]]
        ok = True
        for t in range(c0, c1):
            if not row_feasible_q(out[row0 + t], q, sep_q, window_q, False):
                ok = False
                break
        if not ok:
            for t in range(c0, c1):
                for j in range(K):
                    out[row0 + t, j] = saved[t - c0, j]


def band_rr(points, machine: Machine, *, offset: float = 0.0, sub: int = SUB, chunk: int = CHUNK) -> Split | None:
    """The band-exact round-robin split for one slab offset (see the module docstring).

    Returns None when ``machine.y_rule == "mean"`` and a step breaks the mean rule.
    """
    pts = as_points(points)
    K = machine.heads
    n = pts.shape[0]
    if n == 0 or K == 1:
        info = {"variant": "bands", "offset": float(offset), "sub": int(sub), "chunk": int(chunk)}
        t = np.arange(n, dtype=np.int64).reshape(n, 1) if K == 1 else np.zeros((0, K), np.int64)
        return Split(t, "bands", info=dict(info, bands=0))
    return _Sorted(pts).band_rr(machine, offset=offset, sub=sub, chunk=chunk)


class _Sorted:
    """Quantised points and their x orders, shared by the offsets of :func:`band_rr_best`."""

    def __init__(self, pts: np.ndarray) -> None:
        self.q = quantise(pts)
        x, y = self.q[:, 0], self.q[:, 1]
        self.by_x = np.argsort(x, kind="stable")  # (x, index)
        self.by_xy = xy_order(x, y)  # (x, y, index)

    def band_rr(self, machine: Machine, *, offset: float, sub: int, chunk: int) -> Split | None:
        q = self.q
        K = machine.heads
        n = q.shape[0]
        info = {"variant": "bands", "offset": float(offset), "sub": int(sub), "chunk": int(chunk)}
        x, y = q[:, 0], q[:, 1]
        h = max(int(machine.window_q) // max(int(sub), 1), 1)
        o = int(round(float(offset) * SCALE)) % h
        slab = (y - (int(y.min()) - o)) // h
        order = band_order(slab, self.by_x)  # (slab, x, index)
        ss = slab[order]
        first = np.concatenate(([0], np.flatnonzero(np.diff(ss)) + 1))
        starts = np.concatenate((first, [n])).astype(np.int64)  # the non-empty slabs only
        sep_q = np.ascontiguousarray(machine.sep_q)
        xs_all = np.ascontiguousarray(x[order])
        total, take = _band_dp(xs_all, starts, np.ascontiguousarray(ss[first]), int(sub), sep_q, K)
        # the chosen bands, from the top
        cuts = []
        c = starts.size - 1
        while c > 0:
            a = c - int(take[c])
            cuts.append((a, c))
            c = a
        cuts.reverse()
        # every point's band, and the points of each band in (x, y, index) order
        label = np.empty(n, np.int64)
        for b, (a, c) in enumerate(cuts):
            label[order[starts[a] : starts[c]]] = b
        by_band = band_order(label, self.by_xy)
        out = np.full((int(total), K), -1, dtype=np.int64)
        row = 0
        bands = 0
        for a, c in cuts:
            if starts[c] == starts[a]:
                continue
            o2 = by_band[starts[a] : starts[c]]  # the bands are consecutive runs of the slabs, in order
            xs = np.ascontiguousarray(x[o2])
            T = int(_band_opt(xs, sep_q, K))
            _round_robin(
                xs, np.ascontiguousarray(y[o2]), o2, q, T, K, int(chunk), sep_q, int(machine.window_q), out, row
            )
            row += T
            bands += 1
        assert row == total
        if machine.y_rule == "mean":
            for r in out:
                if not row_feasible_q(r, q, sep_q, machine.window_q, True):
                    return None
        return Split(out, "bands", info=dict(info, bands=bands))


def band_rr_best(
    points,
    machine: Machine,
    *,
    offsets: int = OFFSETS,
    sub: int = SUB,
    chunk: int = CHUNK,
    threads: int = 1,
    clock: Clock | None = None,
) -> Split | None:
    """The best :func:`band_rr` over ``offsets`` slab offsets in ``[0, 2*delta / sub)``.

    With a ``clock`` (a deadline, a stop or both) an offset after the first
    is tried only when the longest one so far still fits before the
    deadline, none after a stop.  The
    offsets run side by side on ``threads`` threads (the result does not
    depend on it when every offset runs).
    """
    clock = Clock.of(clock=clock)
    pts = as_points(points)
    K = machine.heads
    h = machine.window / max(int(sub), 1)
    offs = [k * h / max(int(offsets), 1) for k in range(max(int(offsets), 1))]
    if pts.shape[0] == 0 or K == 1:
        offs = offs[:1]
        done = [(band_rr(pts, machine, offset=offs[0], sub=sub, chunk=chunk),)]
    else:
        srt = _Sorted(pts)
        done = run_ordered(  # (split,) of each offset, None for an offset left out
            lambda o: (srt.band_rr(machine, offset=o, sub=sub, chunk=chunk),),
            offs,
            threads,
            clock if clock.timed() else None,
        )
    best = None
    best_key = None
    tried = []
    for d in done:
        if d is None:
            continue
        s = d[0]
        if s is None:
            return None  # a step broke the mean rule
        key = (int(s.tuples.shape[0]), -s.full)
        tried.append((s.info["offset"], key[0], -key[1]))
        if best is None or key < best_key:
            best, best_key = s, key
    best.info = dict(best.info, tried=tried)
    return best
