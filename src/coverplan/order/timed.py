"""Time-aware local search: the order improved on true move times (``--objective time``).

The axis-scaled Chebyshev metric (x / vmax_x, y / vmax_y) is the cruise time of
long moves but ignores acceleration, which dominates short moves.  This pass
takes the ordered plan and applies 2-opt moves judged by the synchronous move
time between steps,

    t(a, b) = max( f_x(max_r |x_a,r - x_b,r|), f_y(max_r |y_a,r - y_b,r|) ),

``f`` the trapezoid time of an axis (``2 sqrt(d / a)`` below ``v^2 / a``, else
``d / v + v / a``; jerk is not modelled here — the makespan reported by
:mod:`coverplan.kinematics` is), the time counterpart of Eq. 4 and a metric.
Candidates: the ``m`` nearest steps in the scaled metric (cKDTree); don't-look
bits; reversal of the shorter side of the closed tour.  Any order of the steps
is a valid plan, so every move keeps the plan valid.  With per-point dwell the
same pass runs partner exchange on time (:func:`partner_exchange` with the
scaled coordinates and the dwell of each point), which prefers partners of
similar dwell: a step lasts as long as its longest dwell.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from coverplan.clock import Clock
from coverplan.jit.compile import njit


@njit(cache=True, nogil=True)
def _axis_time(d, v, a):
    if d <= 0.0:
        return 0.0
    if d <= v * v / a:
        return 2.0 * np.sqrt(d / a)
    return d / v + v / a


@njit(cache=True, nogil=True)
def _move_time(P, i, j, vx, ax, vy, ay):
    dx = 0.0
    dy = 0.0
    for c in range(0, P.shape[1], 2):
        u = abs(P[i, c] - P[j, c])
        w = abs(P[i, c + 1] - P[j, c + 1])
        if u > dx:
            dx = u
        if w > dy:
            dy = w
    return max(_axis_time(dx, vx, ax), _axis_time(dy, vy, ay))


@njit(cache=True, nogil=True)
def _reverse(order, pos_of, i, j):
    """Reverse order[i..j] (positions in a closed tour, i <= j)."""
    while i < j:
        a = order[i]
        b = order[j]
        order[i] = b
        order[j] = a
        pos_of[b] = i
        pos_of[a] = j
        i += 1
        j -= 1


@njit(cache=True, nogil=True)
def _two_opt_time(P, order, pos_of, nbr, vx, ax, vy, ay, max_moves):
    """2-opt on move times over the node order; returns (moves, seconds saved)."""
    n = order.shape[0]
    active = np.ones(n, dtype=np.bool_)
    queue = order.copy()
    head = 0
    moves = 0
    saved = 0.0
    while head < queue.shape[0] and moves < max_moves:
        a = queue[head]
        head += 1
        if not active[a]:
            continue
        active[a] = False
        improved = False
        for direction in range(2):
            ia = pos_of[a]
            b = order[(ia + 1) % n] if direction == 0 else order[(ia - 1) % n]
            dab = _move_time(P, a, b, vx, ax, vy, ay)
            for k in range(nbr.shape[1]):
                c = nbr[a, k]
                if c < 0 or c == a or c == b:
                    continue
                dac = _move_time(P, a, c, vx, ax, vy, ay)
                ic = pos_of[c]
                d = order[(ic + 1) % n] if direction == 0 else order[(ic - 1) % n]
                if d == a:
                    continue
                delta = dab + _move_time(P, c, d, vx, ax, vy, ay) - dac - _move_time(P, b, d, vx, ax, vy, ay)
                if delta > 1e-12:
                    # succ-direction: tour ... a b ... c d ... -> ... a c ... b d ...
                    if direction == 0:
                        i, j = (ia + 1) % n, ic
                    else:
                        i, j = ic, (ia - 1) % n
                    if i > j:
                        i, j = j + 1, i - 1
                        if i > j:
                            continue
                    _reverse(order, pos_of, i, j)
                    moves += 1
                    saved += delta
                    for z in (a, b, c, d):
                        if not active[z]:
                            active[z] = True
                            if head > 0:
                                head -= 1
                                queue[head] = z
                    improved = True
                    break
            if improved:
                break
    return moves, saved


def time_two_opt(
    steps: np.ndarray,
    positions: np.ndarray,
    spec,
    *,
    neighbours: int = 10,
    time_limit: float | None = None,
    clock: Clock | None = None,
) -> tuple[np.ndarray, np.ndarray, dict]:
    """Reorder the steps of a plan to shorten its synchronous move time.

    Rounds of moves go on until one finds fewer than its budget or the time
    is up (``time_limit`` seconds, or a :class:`~coverplan.clock.Clock` in its
    place: its stop ends it too).  Returns new steps, positions and
    ``{"moves", "seconds_saved"}`` (the estimated move time saved, trapezoid
    profiles without settle).
    """
    clock = Clock.of(time_limit, clock=clock)
    P = np.ascontiguousarray(positions, dtype=np.float64)
    n = P.shape[0]
    if n < 5:
        return steps, positions, {"moves": 0, "seconds_saved": 0.0}
    scaled = P.copy()
    scaled[:, 0::2] /= spec.x.vmax
    scaled[:, 1::2] /= spec.y.vmax
    m = min(neighbours + 1, n)
    _, nbr = cKDTree(scaled).query(scaled, k=m, p=np.inf)
    nbr = np.ascontiguousarray(np.asarray(nbr, dtype=np.int64).reshape(n, m))
    order = np.arange(n, dtype=np.int64)
    pos_of = np.arange(n, dtype=np.int64)
    moves, saved = 0, 0.0
    budget = 20 * n
    while True:
        mv, sv = _two_opt_time(P, order, pos_of, nbr, spec.x.vmax, spec.x.amax, spec.y.vmax, spec.y.amax, budget)
        moves += mv
        saved += sv
        if mv < budget or clock.over():
            break
    return steps[order], P[order], {"moves": int(moves), "seconds_saved": float(saved)}
