"""Where the heads and the table stand at every step of a plan.

Choosing the table offsets (optimal for table travel)
-----------------------------------------------------
At step ``t`` the busy heads' points need ``y_t`` in
``I_t = [max_busy y - delta, min_busy y + delta]``.  Minimising the total
table travel ``sum |y_t - y_{t-1}|`` over a sequence of intervals is solved
exactly in 1-D: the least cost of the prefix ending anywhere, ``H_t(y)``, is
always ``a_t + dist(y, J_t)`` for an interval ``J_t`` (forward pass:
``J_t = J_{t-1} & I_t`` when they meet, else the end of ``I_t`` nearest to
``J_{t-1}``, paying the gap), and an optimal sequence is recovered backwards
by ``y_t = clamp(y_{t+1}, J_t)``.  (With a fixed start, the familiar lazy
greedy ``y_t = clamp(y_{t-1}, I_t)`` is also optimal by the same argument;
the free start lets the first step sit where later steps need it.)  This is
optimal for table *distance*; the time of a step is a max over axes, so it is
a very good proxy for time, not a proof of least time.

Choosing the head centres (heuristic)
-------------------------------------
Step by step, every busy head's centre must lie in ``[x - delta, x + delta]``
of its point, idle heads anywhere, with the chain ``c_{r+1} - c_r >= s_min``.
From the previous centres (at step 0: the plan positions) we pick the
centres that minimise the *largest* displacement ``lam`` -- hence the
synchronous x-move time -- exactly: ``lam`` is the largest of the O(K^2)
lower bounds that the chain imposes between heads ``a <= b``.  Among those,
every head stays as close to its previous centre as the chain allows (clamp
into the leftmost/rightmost feasible chains, then one forward push).  This
is greedy per step, not optimal over the whole sequence; compiled
(:func:`_centres_kernel`, O(K^2) a step), since it walks every step of a plan.
"""

from __future__ import annotations

import numpy as np

from coverplan.exceptions import InputError
from coverplan.jit.compile import njit
from coverplan.kinematics.spec import TOL


def _table_offsets(ys: np.ndarray, busy: np.ndarray, delta: float) -> np.ndarray:
    """Table offsets least in total travel (exact, free start; see module notes)."""
    big = np.where(busy, ys, -np.inf).max(axis=1)
    small = np.where(busy, ys, np.inf).min(axis=1)
    lo, hi = big - delta, small + delta
    bad = lo > hi + TOL
    if bad.any():
        t = int(np.argmax(bad))
        raise InputError(
            f"step {t}: the busy heads' y span {big[t] - small[t]:.6g} mm, more than the footprint 2*delta = {2 * delta:g} mm"
        )
    hi = np.maximum(hi, lo)
    n = len(lo)
    jl, jh = np.empty(n), np.empty(n)
    a, b = lo[0], hi[0]
    for t in range(n):
        if lo[t] <= b and a <= hi[t]:
            a, b = max(a, lo[t]), min(b, hi[t])
        elif hi[t] < a:
            a = b = hi[t]
        else:
            a = b = lo[t]
        jl[t], jh[t] = a, b
    y = np.empty(n)
    y[-1] = 0.5 * (jl[-1] + jh[-1])
    for t in range(n - 2, -1, -1):
        y[t] = min(max(y[t + 1], jl[t]), jh[t])
    return y


def _centres(xs: np.ndarray, busy: np.ndarray, delta: float, s_min: float) -> np.ndarray:
    """Head centres per step: least largest displacement, then stay put (see module notes).

    The steps are walked by the compiled :func:`_centres_kernel`; a step whose busy heads cannot keep
    ``s_min`` between their centres is refused here with one line.
    """
    xs = np.ascontiguousarray(xs, dtype=np.float64)
    busy = np.ascontiguousarray(busy, dtype=np.bool_)
    c, t, a, b, short = _centres_kernel(xs, busy, float(delta), float(s_min), float(TOL))
    if t >= 0:
        raise InputError(
            f"step {t}: heads {a} and {b} cannot keep s_min = {s_min:g} mm between all centres "
            f"(short by {short:.6g} mm): with {b - a - 1} head(s) between them their points "
            f"need x_b - x_a >= {b - a}*s_min - 2*delta = {(b - a) * s_min - 2 * delta:g} mm "
            f"(the gantry spacing rule; a plan made under spacing='paper' is timed with geometry='paper')"
        )
    return c


@njit(cache=True, nogil=True)
def _centres_kernel(xs, busy, delta, s_min, tol):  # pragma: no cover - numba
    """The centres of every step, from the previous ones (at step 0 the plan positions).

    Returns ``(c, t, a, b, short)``: the (T, K) centres, and ``t = -1``, or the first step whose heads
    ``a < b`` cannot keep ``s_min`` (short by ``short`` mm; ``c`` is then filled up to it only).
    Step by step: ``lam``, the largest displacement, is the largest of the chain's lower bounds between
    heads ``a <= b``; each head then stays as close to its previous centre as the chain allows.
    """
    n, k = xs.shape
    c = np.empty((n, k))
    prev = xs[0].copy()
    lt = np.empty(k)
    ut = np.empty(k)
    left = np.empty(k)
    right = np.empty(k)
    for t in range(n):
        for r in range(k):
            if busy[t, r]:
                lt[r] = xs[t, r] - delta
                ut[r] = xs[t, r] + delta
            else:
                lt[r] = -np.inf
                ut[r] = np.inf
        if k == 1:
            v = prev[0] if prev[0] >= lt[0] else lt[0]
            v = v if v <= ut[0] else ut[0]
            c[t, 0] = v
            prev[0] = v
            continue
        lam = 0.0
        worst = -np.inf
        wa, wb = -1, -1
        for a in range(k):
            for b in range(a, k):
                g = (b - a) * s_min
                m = (prev[a] - prev[b] + g) / 2.0
                v = lt[a] + g - prev[b]
                if v > m:
                    m = v
                v = prev[a] + g - ut[b]
                if v > m:
                    m = v
                if m > lam:
                    lam = m
                if b > a:
                    v = lt[a] + g - ut[b]
                    if v > worst:
                        worst, wa, wb = v, a, b
        if worst > tol:
            return c, t, wa, wb, worst
        for r in range(k):
            lo = prev[r] - lam
            left[r] = lo if lo >= lt[r] else lt[r]
            hi = prev[r] + lam
            right[r] = hi if hi <= ut[r] else ut[r]
        for r in range(1, k):
            v = left[r - 1] + s_min
            if v > left[r]:
                left[r] = v
        for r in range(k - 2, -1, -1):
            v = right[r + 1] - s_min
            if v < right[r]:
                right[r] = v
        for r in range(k):
            if left[r] > right[r]:
                right[r] = left[r]
            v = prev[r] if prev[r] >= left[r] else left[r]
            c[t, r] = v if v <= right[r] else right[r]
        for r in range(1, k):
            v = c[t, r - 1] + s_min
            if v > c[t, r]:
                c[t, r] = v
        for r in range(k):
            prev[r] = c[t, r]
    return c, -1, -1, -1, 0.0


def head_placement(plan) -> tuple[np.ndarray, np.ndarray]:
    """Where the machine puts its heads and table at every step of ``plan``.

    Parameters
    ----------
    plan
        A :class:`coverplan.plan.Plan`; its machine gives ``delta`` and ``s_min``.

    Returns
    -------
    centres : numpy.ndarray
        (T, K) head centres along x, mm: at least ``s_min`` apart, each busy
        centre within ``delta`` of its point (:func:`_centres`).
    table_y : numpy.ndarray
        (T,) table offsets, mm: every busy point's y within ``delta`` of it
        (:func:`_table_offsets`).

    Raises
    ------
    InputError
        If a step cannot be placed on the machine (see :func:`~coverplan.kinematics.time_plan`).
    """
    k = plan.machine.heads
    steps = np.asarray(plan.steps, dtype=np.int64).reshape(-1, k)
    pos = np.asarray(plan.positions, dtype=np.float64).reshape(-1, 2 * k)
    if steps.shape[0] == 0:
        raise InputError("the plan has no steps")
    busy = steps >= 0
    delta, s_min = float(plan.machine.delta), float(plan.machine.s_min)
    return _centres(pos[:, 0::2], busy, delta, s_min), _table_offsets(pos[:, 1::2], busy, delta)
