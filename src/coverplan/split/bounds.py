"""Lower bounds on the number of steps of any plan, each one checkable by hand.

Every bound below holds for every valid plan of the contract (any split, any
order): a step is a set of 1..K points on head slots ``s_1 < ... < s_L`` whose
busy heads keep ``x_b - x_a >= sep[b - a]`` (:attr:`Machine.sep`) and whose y
range is at most ``2*delta`` (``W``).  ``sep`` is non-decreasing in ``d`` under
both spacing rules, and decisions are made on the quantised coordinates of
:func:`coverplan.machine.quantise`, as everywhere in the planner.

Fact A (extent).  A step of ``L >= 2`` points has x extent at least
``sep[L - 1]``: its leftmost and rightmost points sit on slots at least
``L - 1`` apart, and ``sep`` is non-decreasing.  Hence points whose x extent
is below ``sep[j]`` hold at most ``j`` points of any one step.

Fact B (groups).  Sort the points by y and cut wherever two consecutive y
differ by more than ``W``: no step has points of two groups (its y range
would exceed ``W``), so every plan is a union of plans of the groups and
``T >= sum over groups of T_g``; each bound below is taken per group and the
per-group maxima are summed.

Bounds of one group of ``n`` points
-----------------------------------
count
    ``ceil(n / K')`` with ``K' = machine.max_busy(x extent of the group)``:
    by Fact A no step holds more than ``K'`` of them.
window
    For ``j = 1 .. K'-1`` and every point ``i``, the points with
    ``x_i <= x < x_i + sep[j]`` have extent below ``sep[j]`` and so at most
    ``j`` of them share a step (Fact A): ``T >= ceil(c / j)`` for the largest
    such count ``c``.  (In one band of height ``W`` this is the exact optimum,
    see :mod:`coverplan.split.bands`.)
drift
    The window bound made y-aware.  Cut the group into slabs of height ``W``
    (half-open, from ``y_min - offset``); a step's y range is at most ``W``,
    so it meets at most two *consecutive* slabs.  Give every slab ``s`` its
    own window ``[a_s, a_s + sep[j] - d)`` with ``|a_s - a_{s+1}| <= d`` for
    consecutive slabs.  The points of the windows of two consecutive slabs
    together have x extent below ``|a_s - a_{s+1}| + sep[j] - d <= sep[j]``,
    so a step holds at most ``j`` window points (Fact A), and
    ``T >= ceil(sum_s |window_s| / j)``.  The windows are chosen on a grid by
    a dynamic programme that maximises the sum (any choice is a valid bound;
    the DP only makes it large).  ``d = 0`` is the plain window bound with a
    grid start; several ``d``, ``j`` and slab offsets are tried.
pairs
    From ``nu``, the largest number of disjoint compatible pairs (the K = 2
    maximum matching).  A step of ``L`` points holds ``floor(L/2)`` disjoint
    compatible pairs (consecutive busy heads of a step are a compatible pair
    for two heads: ``x_b - x_a >= sep[b - a] >= sep[1]`` and the y range), so
    with ``c_L`` steps of size ``L``: ``sum_L L c_L = n`` and
    ``sum_L floor(L/2) c_L <= nu``.  ``T = sum_L c_L`` is then at least the
    optimum of that linear programme (two constraints: an optimal basic
    solution uses at most two sizes, all of which are enumerated, in exact
    rational arithmetic).  It contains ``T >= n - 2 nu`` (every odd step holds
    an unpaired point; for K = 4 it is ``max(n/4, (n - nu)/2, n - 2 nu)``).
    ``nu`` is replaced by any *upper* bound (the Tutte-Berge bound of the
    exact matching); per group only when the matching is certified (then the
    pairs it has inside a group are a maximum matching of that group).

The reported ``lower_bound`` is the largest of: the sum over groups of the
group maxima, and the pair bound on the whole set from an uncertified upper
bound on ``nu``.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

from coverplan.jit.compile import njit
from coverplan.machine import SCALE, Machine, as_points, quantise

__all__ = ["step_lower_bound", "pair_bound", "groups_by_y"]

#: drift bound: grid step as a fraction of sep[j], drifts tried (grid steps), slab offsets
DRIFT_GRID = 64
DRIFTS = (0, 1, 2, 4, 8)
DRIFT_OFFSETS = 4
MAX_GRID = 4096
#: groups below this many points skip the drift bound (the window bound is as good there)
DRIFT_MIN_POINTS = 32


def pair_bound(n: int, nu: int, kmax: int) -> int:
    """Least number of steps of at most ``kmax`` points covering ``n`` points with at most ``nu`` pairs.

    The optimum of ``min sum c_L`` s.t. ``sum L c_L = n``, ``sum floor(L/2) c_L <= nu``,
    ``c >= 0`` (L = 1..kmax), rounded up; exact (rationals).  See the module docstring.
    """
    n, nu, kmax = int(n), max(int(nu), 0), max(int(kmax), 1)
    if n <= 0:
        return 0
    best: Fraction | None = None
    sizes = range(1, kmax + 1)
    for a in sizes:  # one size, pair constraint slack or tight
        if (a // 2) * n <= nu * a:
            v = Fraction(n, a)
            best = v if best is None or v < best else best
    for a in sizes:  # two sizes, both constraints tight
        for b in sizes:
            if b <= a:
                continue
            pa, pb = a // 2, b // 2
            det = a * pb - b * pa
            if det == 0:
                continue
            ca = Fraction(n * pb - b * nu, det)
            cb = Fraction(a * nu - n * pa, det)
            if ca >= 0 and cb >= 0:
                v = ca + cb
                best = v if best is None or v < best else best
    assert best is not None  # size 1 is always feasible
    return int(-((-best.numerator) // best.denominator))


def groups_by_y(yq: np.ndarray, window_q: int) -> np.ndarray:
    """(N,) group id of every point: y-sorted runs cut where consecutive y differ by more than ``window_q``."""
    n = yq.size
    if n == 0:
        return np.zeros(0, np.int64)
    o = np.argsort(yq, kind="stable")
    cut = np.concatenate(([0], (np.diff(yq[o]) > window_q).astype(np.int64)))
    g = np.empty(n, np.int64)
    g[o] = np.cumsum(cut)
    return g


@njit(cache=True, nogil=True)
def _window_counts(xs, sep_q, kmax):  # pragma: no cover - numba
    """Per j = 1..kmax-1 the most sorted ``xs`` in a half-open window ``[x_i, x_i + sep_q[j])``."""
    n = xs.size
    out = np.zeros(kmax, np.int64)
    for j in range(1, kmax):
        w = sep_q[j]
        if w <= 0:
            continue
        hi = 0
        best = 0
        for i in range(n):
            if hi < i:
                hi = i
            while hi < n and xs[hi] < xs[i] + w:
                hi += 1
            if hi - i > best:
                best = hi - i
        out[j] = best
    return out


@njit(cache=True, nogil=True)
def _drift_sum(xs, starts, x0, step, npos, width, drift):  # pragma: no cover - numba
    """Largest sum over slabs of window counts, windows ``[x0 + k*step, + width)``, |k_s - k_{s+1}| <= drift.

    ``xs`` sorted by (slab, x); slab ``s`` is ``xs[starts[s]:starts[s+1]]``.  A slab may also take no
    window (state ``none``, count 0), which frees its neighbours of each other; so does an empty slab.
    """
    ns = starts.size - 1
    f = np.zeros(npos, np.int64)
    g = np.zeros(npos, np.int64)
    cnt = np.zeros(npos, np.int64)
    fnone = 0
    for s in range(ns):
        a = starts[s]
        b = starts[s + 1]
        m_all = fnone
        for k in range(npos):
            if f[k] > m_all:
                m_all = f[k]
        lo = a
        hi = a
        for k in range(npos):  # window counts by two pointers (positions increase)
            left = x0 + k * step
            while lo < b and xs[lo] < left:
                lo += 1
            if hi < lo:
                hi = lo
            while hi < b and xs[hi] < left + width:
                hi += 1
            cnt[k] = hi - lo
        for k in range(npos):
            m = fnone
            k1 = k - drift if k - drift > 0 else 0
            k2 = k + drift if k + drift < npos - 1 else npos - 1
            for kk in range(k1, k2 + 1):
                if f[kk] > m:
                    m = f[kk]
            g[k] = m + cnt[k]
        for k in range(npos):
            f[k] = g[k]
        fnone = m_all
    m = fnone
    for k in range(npos):
        if f[k] > m:
            m = f[k]
    return m


def _drift_bound(xq: np.ndarray, yq: np.ndarray, machine: Machine, kmax: int) -> int:
    """The drift bound of one group (see the module docstring); 0 when it does not apply."""
    W = max(int(machine.window_q), 1)
    best = 0
    xlo, xhi = int(xq.min()), int(xq.max())
    ymin = int(yq.min())
    prepared = []
    for o in range(DRIFT_OFFSETS):
        slab = (yq - (ymin - (o * W) // DRIFT_OFFSETS)) // W
        order = np.lexsort((xq, slab))
        s_sorted = slab[order]
        starts = np.searchsorted(s_sorted, np.arange(int(s_sorted[-1]) + 2)).astype(np.int64)
        prepared.append((np.ascontiguousarray(xq[order]), starts))
    for j in range(1, kmax):
        L = int(machine.sep_q[j])
        if L <= 0:
            continue
        step = max(L // DRIFT_GRID, 1, -(-(xhi - xlo + L) // MAX_GRID))
        x0 = xlo - L
        npos = (xhi - x0) // step + 2
        for d in DRIFTS:
            width = L - d * step
            if width <= 0:
                continue
            for xs, starts in prepared:
                c = int(_drift_sum(xs, starts, x0, step, npos, width, d))
                best = max(best, -(-c // j))
    return best


def step_lower_bound(points, machine: Machine, *, matching=None, drift: bool = True) -> dict:
    """A lower bound on the number of steps of every plan of ``points`` on ``machine``.

    Parameters
    ----------
    points
        (N, 2) coordinates in mm.
    machine
        The machine (its spacing rule and K).
    matching
        Optional two-head :class:`~coverplan.split.Split` of the same points
        with ``upper_bound`` (the exact matching): adds the pair bound.  When
        ``certified``, its pairs inside each group give that group's ``nu``.
    drift
        Also compute the y-aware drift bound (O(N log N + groups * grid)).

    Returns
    -------
    dict
        ``lower_bound`` (int) and the parts: ``groups``, ``count``, ``window``,
        ``drift``, ``pairs`` (sums over groups of each bound alone; ``pairs``
        None without a matching), ``pairs_global`` (from an uncertified
        upper bound) and ``nu_upper``.  See the module docstring for the proofs.
    """
    pts = as_points(points)
    K = machine.heads
    n = pts.shape[0]
    out = {
        "lower_bound": 0,
        "groups": 0,
        "count": 0,
        "window": 0,
        "drift": 0 if drift else None,
        "pairs": None,
        "pairs_global": None,
        "nu_upper": None,
    }
    if n == 0:
        return out
    q = quantise(pts)
    xq, yq = q[:, 0], q[:, 1]
    grp = groups_by_y(yq, int(machine.window_q))
    ng = int(grp.max()) + 1
    order = np.lexsort((xq, grp))
    gs = grp[order]
    starts = np.searchsorted(gs, np.arange(ng + 1))
    nu_g = None
    if matching is not None and matching.upper_bound is not None:
        t = np.asarray(matching.tuples)
        pr = t[(t >= 0).all(axis=1)] if t.size else np.zeros((0, 2), np.int64)
        out["nu_upper"] = int(matching.upper_bound)
        if matching.certified:
            nu_g = np.bincount(grp[pr[:, 0]], minlength=ng) if pr.size else np.zeros(ng, np.int64)
            out["pairs"] = 0
        out["pairs_global"] = pair_bound(n, int(matching.upper_bound), machine.max_busy((xq.max() - xq.min()) / SCALE))
    total = 0
    for g in range(ng):
        idx = order[starts[g] : starts[g + 1]]
        xs = xq[idx]  # sorted
        m = idx.size
        kmax = machine.max_busy(float(xs[-1] - xs[0]) / SCALE) if K > 1 else 1
        c = -(-m // kmax)
        wc = _window_counts(np.ascontiguousarray(xs), np.ascontiguousarray(machine.sep_q), kmax)
        w = max([-(-int(wc[j]) // j) for j in range(1, kmax)] + [0])
        best = max(c, w)
        out["count"] += c
        out["window"] += w
        if drift and kmax > 1 and m >= DRIFT_MIN_POINTS:
            dv = _drift_bound(xs, yq[idx], machine, kmax)
            out["drift"] += dv
            best = max(best, dv)
        if nu_g is not None:
            pv = pair_bound(m, int(nu_g[g]), kmax)
            out["pairs"] += pv
            best = max(best, pv)
        total += best
    out["groups"] = ng
    out["lower_bound"] = int(max(total, out["pairs_global"] or 0))
    return out
