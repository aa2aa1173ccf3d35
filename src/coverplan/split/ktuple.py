"""Greedy K-head splitting (paper Section VI-A), generalised so every tuple is feasible.

Algorithm (:func:`ktuple_greedy`)
---------------------------------
1. Cut the points into half-open bands of height ``2*delta`` starting at
   ``y_min - offset`` (as :func:`coverplan.split.greedy.band_greedy`).
2. In each band, sorted by (x, y, index), cut K zones by x: zone ``j`` starts
   at the x of the point at position ``floor(j*n/K)`` (the band's K-quantiles,
   ``zones="quantile"``, the paper's "K medians"), or at
   ``u_min + ceil(j*(u_max - u_min + 1)/K)`` (``zones="width"``, equal widths);
   ``zones="chain"`` uses no zones at all (every slot draws from the band).
   Then the analogue of Algorithm 1's ``u_min + s_min`` correction: each
   boundary is moved right to at least ``previous boundary + c`` where ``c``
   is ``s_min`` (``correction="s_min"``, the default; for K = 2 exactly the
   paper's rule), ``s_min - 2*delta`` (``"gap"``) or 0 (``"none"``), with
   ``u_min`` as boundary 0.  Zone ``j`` is the points with
   ``x >= boundary j`` and ``x < boundary j+1``.
3. Let ``k0`` be the lowest zone that still has available points (zone 1 of
   the paper first).  Its leftmost available point starts a tuple at slot
   ``k0`` (0-based; head ``k0``).  For ``k = k0+1 .. K-1`` slot ``k`` gets the
   available point of zone ``k`` of least (x, y, index) that is feasible with
   the tuple so far; if there is none the slot stays idle (``-1``, the
   paper's virtual point).  Repeat until the band is empty.

Feasibility (the machine's spacing rule, idle heads included): busy heads at
slots ``a < b`` need ``x_b - x_a >= sep[b - a]`` (:attr:`Machine.sep`; under
the gantry rule ``(b - a)*s_min - 2*delta``), every pair, so a candidate for
slot ``k`` must lie at or right of ``max_a x_a + sep[k - a]`` over the busy
slots so far (:func:`coverplan.machine.x_threshold_q`, the same compiled
rule every stage uses).  The y range of a
band is below ``2*delta`` by construction, so the range rule always holds;
with ``machine.y_rule == "mean"`` every addition is also checked against the
paper's Eq. 6 (each busy y within ``delta`` of the busy heads' mean), in
integers.  All decisions use the quantised coordinates of
:func:`coverplan.machine.quantise`.

Complexity: one O(N log N) sort; per slot a binary search in the zone and a
"next available point" lookup (union-find with path compression), so
O(N K log N) in all.  Under the mean rule an infeasible candidate is skipped
and the next one tried, which can cost more on adversarial bands.

:func:`ktuple_best` runs several band offsets and zone variants and keeps the
split with the fewest tuples (ties: the most full tuples).
"""

from __future__ import annotations

import numpy as np

from coverplan.clock import Clock
from coverplan.exceptions import InputError
from coverplan.jit.compile import njit
from coverplan.machine import SCALE, Machine, as_points, quantise, x_threshold_q
from coverplan.split._pool import run_ordered
from coverplan.split._types import Split
from coverplan.split.greedy import _band_of, band_order, xy_order

__all__ = ["ktuple_greedy", "ktuple_best"]

_ZONES = ("quantile", "width", "chain")
_CORRECTIONS = ("s_min", "gap", "none")


@njit(cache=True, nogil=True)
def _find(nxt, i):  # pragma: no cover - numba
    """Smallest available position >= i (union-find with path halving)."""
    while nxt[i] != i:
        nxt[i] = nxt[nxt[i]]
        i = nxt[i]
    return i


@njit(cache=True, nogil=True)
def _lower_bound(xs, v, lo, hi):  # pragma: no cover - numba
    """First position in [lo, hi) with xs >= v (hi if none)."""
    while lo < hi:
        mid = (lo + hi) >> 1
        if xs[mid] < v:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True, nogil=True)
def _ktuple_kernel(
    xs, ys, order, starts, K, sep_q, corr_q, window_q, mean_rule, width_zones, chain, out
):  # pragma: no cover - numba
    n_all = xs.size
    nxt = np.arange(n_all + 1)
    z = np.empty(K + 1, dtype=np.int64)
    bnd = np.empty(K, dtype=np.int64)
    slot_x = np.empty(K, dtype=np.int64)  # x of the busy slots of the tuple being built
    slot_busy = np.zeros(K, dtype=np.bool_)
    n_rows = 0
    for b in range(starts.size - 1):
        s = starts[b]
        e = starts[b + 1]
        n = e - s
        u_min = xs[s]
        u_max = xs[e - 1]
        y0 = ys[s]
        for i in range(s + 1, e):
            if ys[i] < y0:
                y0 = ys[i]
        bnd[0] = u_min
        for j in range(1, K):
            if width_zones:
                span = u_max - u_min + 1
                v = u_min + -((-(j * span)) // K)
            else:
                v = xs[s + (j * n) // K]
            c = bnd[j - 1] + corr_q
            if v < c:
                v = c
            if v < bnd[j - 1]:
                v = bnd[j - 1]
            bnd[j] = v
        z[0] = s
        for j in range(1, K):
            z[j] = _lower_bound(xs, bnd[j], z[j - 1], e)
        z[K] = e
        if chain:  # no zones: every slot draws from the whole band
            for j in range(1, K):
                z[j] = s
        k0 = 0
        while k0 < K:
            p = _find(nxt, z[k0])
            if chain:
                if p >= e:
                    break
            elif p >= z[k0 + 1]:
                k0 += 1
                continue
            for r in range(K):
                out[n_rows, r] = -1
            out[n_rows, k0] = order[p]
            nxt[p] = p + 1
            for r in range(K):
                slot_busy[r] = False
            slot_busy[k0] = True
            slot_x[k0] = xs[p]
            cnt = 1
            yr = ys[p] - y0
            ysum = yr
            ymin = yr
            ymax = yr
            for k in range(k0 + 1, K):
                thr = x_threshold_q(slot_x, slot_busy, sep_q, k)
                zhi = e if chain else z[k + 1]
                pos = _lower_bound(xs, thr, z[k], zhi)
                c = _find(nxt, pos)
                if mean_rule:
                    while c < zhi:
                        yc = ys[c] - y0
                        c2 = cnt + 1
                        s2 = ysum + yc
                        hi = ymax if ymax > yc else yc
                        lo = ymin if ymin < yc else yc
                        if 2 * c2 * hi - 2 * s2 <= c2 * window_q and 2 * s2 - 2 * c2 * lo <= c2 * window_q:
                            break
                        c = _find(nxt, c + 1)
                if c < zhi:
                    out[n_rows, k] = order[c]
                    nxt[c] = c + 1
                    slot_busy[k] = True
                    slot_x[k] = xs[c]
                    yc = ys[c] - y0
                    cnt += 1
                    ysum += yc
                    if yc > ymax:
                        ymax = yc
                    if yc < ymin:
                        ymin = yc
            n_rows += 1
    return n_rows


def ktuple_greedy(
    points,
    machine: Machine,
    *,
    offset: float = 0.0,
    zones: str = "quantile",
    correction: str = "s_min",
    mirror: bool = False,
) -> Split:
    """Greedy K-tuple split of the paper's Section VI-A (any K >= 1).

    Parameters
    ----------
    points
        (N, 2) coordinates in mm.
    machine
        The machine; ``machine.y_rule`` chooses the range rule or Eq. 6.
    offset
        Bands start at ``y_min - offset`` (mm, >= 0; 0 is the paper).
    zones
        ``"quantile"`` (K-quantiles of the band's x, the paper) or
        ``"width"`` (equal-width zones) or ``"chain"`` (no zones: slot k takes
        the least feasible available point of the whole band, each tuple
        starts at slot 0 with the band's leftmost available point).
    correction
        Least distance between zone boundaries: ``"s_min"`` (default),
        ``"gap"`` (``s_min - 2*delta``) or ``"none"``.
    mirror
        Run on the mirrored set (x -> -x) and mirror the tuples back (head r
        becomes head K-1-r): the greedy then sweeps from the right.

    Returns
    -------
    Split
        ``tuples`` (T, K), ``-1`` for an idle head, ``method="greedy"``;
        ``info`` holds ``variant="ktuple"``, ``offset``, ``zones``,
        ``correction``, ``bands``.
    """
    if zones not in _ZONES:
        raise InputError(f"zones must be one of {_ZONES}, got {zones!r}")
    if correction not in _CORRECTIONS:
        raise InputError(f"correction must be one of {_CORRECTIONS}, got {correction!r}")
    if offset < 0:
        raise InputError(f"band offset must be >= 0, got {offset}")
    pts = as_points(points)
    K = machine.heads
    n = pts.shape[0]
    info = {
        "variant": "ktuple",
        "offset": float(offset),
        "zones": zones,
        "correction": correction,
        "mirror": bool(mirror),
    }
    if n == 0:
        return Split(np.zeros((0, K), np.int64), "greedy", info=dict(info, bands=0))
    if K == 1:
        return Split(np.arange(n, dtype=np.int64).reshape(n, 1), "single", info=dict(info, bands=0))
    q = quantise(pts)
    x = -q[:, 0] if mirror else q[:, 0]
    return _ktuple(
        x,
        q[:, 1],
        xy_order(x, q[:, 1]),
        machine,
        info,
        offset=offset,
        zones=zones,
        correction=correction,
        mirror=mirror,
    )


def _ktuple(x, y, xorder, machine: Machine, info: dict, *, offset, zones, correction, mirror) -> Split:
    """:func:`ktuple_greedy` of quantised ``x`` (mirrored when ``mirror``) and ``y``, ``xorder`` their
    (x, y, index) order."""
    n = x.size
    K = machine.heads
    band, _ = _band_of(y, machine.window_q, offset)
    order = band_order(band, xorder)
    bs = band[order]
    starts = np.concatenate(([0], np.flatnonzero(np.diff(bs)) + 1, [n])).astype(np.int64)
    corr_q = {"s_min": int(round(machine.s_min * SCALE)), "gap": machine.gap_q, "none": 0}[correction]
    out = np.empty((n, K), dtype=np.int64)
    rows = _ktuple_kernel(
        np.ascontiguousarray(x[order]),
        np.ascontiguousarray(y[order]),
        order,
        starts,
        K,
        np.ascontiguousarray(machine.sep_q),
        corr_q,
        machine.window_q,
        machine.y_rule == "mean",
        zones == "width",
        zones == "chain",
        out,
    )
    t = out[:rows]
    t = t[:, ::-1].copy() if mirror else t.copy()
    return Split(t, "greedy", info=dict(info, bands=int(starts.size - 1)))


def _key(s: Split) -> tuple[int, int]:
    return (int(s.tuples.shape[0]), -s.full)


DEFAULT_VARIANTS = (
    ("quantile", "s_min", False),
    ("quantile", "gap", False),
    ("quantile", "gap", True),
    ("quantile", "none", False),
    ("width", "s_min", False),
    ("chain", "none", False),
)


def ktuple_best(
    points,
    machine: Machine,
    *,
    offsets: int = 4,
    variants=DEFAULT_VARIANTS,
    threads: int = 1,
    clock: Clock | None = None,
) -> Split:
    """The best :func:`ktuple_greedy` over band offsets and zone variants.

    Parameters
    ----------
    points
        (N, 2) coordinates in mm.
    machine
        The machine.
    offsets
        Number of band offsets evenly spaced in ``[0, 2*delta)``.
    variants
        (zones, correction, mirror) triples to try at each offset.
    threads
        The variants run side by side on this many threads (the result does
        not depend on it when every variant runs).
    clock
        A :class:`~coverplan.clock.Clock` (None: no deadline, no stop): after
        the first variant, a variant is only tried when the longest one so
        far still fits before the deadline, none after a stop.

    Returns
    -------
    Split
        The split with the fewest tuples, ties broken by the most full tuples,
        then by the order tried (the paper's setting first).  ``info["tried"]``
        lists (offset, zones, correction, mirror, tuples, full) of every run.
    """
    clock = Clock.of(clock=clock)
    pts = as_points(points)
    n_off = max(int(offsets), 1)
    runs = [(k * machine.window / n_off, *v) for k in range(n_off) for v in variants]
    if machine.heads == 1:
        runs = runs[:1]
    for _, zones, corr, _ in runs:
        if zones not in _ZONES:
            raise InputError(f"zones must be one of {_ZONES}, got {zones!r}")
        if corr not in _CORRECTIONS:
            raise InputError(f"correction must be one of {_CORRECTIONS}, got {corr!r}")
    if pts.shape[0] == 0 or machine.heads == 1:
        o, zones, corr, mirror = runs[0]
        s = ktuple_greedy(pts, machine, offset=o, zones=zones, correction=corr, mirror=mirror)
        s.info = dict(s.info, tried=[(o, zones, corr, bool(mirror), int(s.tuples.shape[0]), s.full)])
        return s
    q = quantise(pts)
    x, y = q[:, 0], q[:, 1]
    orders = {False: xy_order(x, y)}
    if any(r[3] for r in runs):
        orders[True] = xy_order(-x, y)

    def run(r):
        o, zones, corr, mirror = r
        info = {"variant": "ktuple", "offset": float(o), "zones": zones, "correction": corr, "mirror": bool(mirror)}
        return _ktuple(
            -x if mirror else x,
            y,
            orders[bool(mirror)],
            machine,
            info,
            offset=o,
            zones=zones,
            correction=corr,
            mirror=mirror,
        )

    best: Split | None = None
    best_key = None
    tried = []
    done = run_ordered(run, runs, threads, clock if clock.timed() else None)
    for (o, zones, corr, mirror), s in zip(runs, done, strict=True):
        if s is None:
            continue
        key = _key(s)
        tried.append((o, zones, corr, bool(mirror), key[0], -key[1]))
        if best is None or key < best_key:
            best, best_key = s, key
    best.info = dict(best.info, tried=tried)
    return best
