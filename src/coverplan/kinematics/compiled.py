"""The compiled time model: the synchronous makespan of an ordered plan, in numba, for the searches.

:func:`plan_seconds` is the twin of :func:`coverplan.kinematics.time_plan`
(synchronous policy, trapezoidal profiles, gantry spacing): the joint search
re-times stretches of a plan with its kernels (:func:`_chain_time`), and the
planner judges plans on time with it.  The tests hold it equal to
``time_plan``; a change of the kinematic model is made in both.
"""

from __future__ import annotations

import numpy as np

from coverplan.jit.compile import njit
from coverplan.machine import Machine

__all__ = ["plan_seconds"]

# kinematic parameter vector: delta, s_min, vx, ax, jx, vy, ay, jy, settle, tool_change (jerk <= 0: none),
# then the controller's: step_s, head_s, move_s, coordinated (1.0: one coordinated line),
# machine-wide tool changes (1.0: one M6 changes every head's tool, when the step's tool differs from the last)
_KIN = 15


@njit(cache=True, nogil=True)
def _mt(d, v, a, j):
    """Rest-to-rest move time over ``d`` (trapezoid, or S-curve with jerk ``j > 0``)."""
    if d <= 0.0:
        return 0.0
    if j <= 0.0:
        if d * a < v * v:
            return 2.0 * np.sqrt(d / a)
        return d / v + v / a
    ap = min(a, np.sqrt(v * j))
    if d >= v * (v / ap + ap / j):
        return d / v + v / ap + ap / j
    b = a / j
    vp = 0.5 * a * (-b + np.sqrt(b * b + 4.0 * d / a))
    if vp >= a * a / j:
        return 2.0 * (vp / a + a / j)
    return 4.0 * np.cbrt(d / (2.0 * j))


@njit(cache=True, nogil=True)
def _move(dx, dy, kin):
    """Seconds of one step's move: the heads' largest ``dx`` and the table's ``dy`` (the model of ``kin``)."""
    if kin[13] > 0.0:  # one coordinated line: path limits of the tightest axis (trapezoid)
        v = np.inf
        a = np.inf
        if dx > 0.0:
            v = min(v, kin[2] / dx)
            a = min(a, kin[3] / dx)
        if dy > 0.0:
            v = min(v, kin[5] / dy)
            a = min(a, kin[6] / dy)
        if v == np.inf:
            return 0.0
        if a < v * v:
            return 2.0 * np.sqrt(1.0 / a)
        return 1.0 / v + v / a
    return max(_mt(dx, kin[2], kin[3], kin[4]), _mt(dy, kin[5], kin[6], kin[7]))


@njit(cache=True, nogil=True)
def _centre_step(prev, row, pts, delta, s_min, out, work):
    """Head centres of one step from the previous ones: least largest displacement, then stay put.

    The compiled twin of :func:`coverplan.kinematics._centres` for one step.
    """
    k = row.shape[0]
    lt = work[0]
    ut = work[1]
    for r in range(k):
        if row[r] >= 0:
            lt[r] = pts[row[r], 0] - delta
            ut[r] = pts[row[r], 0] + delta
        else:
            lt[r] = -np.inf
            ut[r] = np.inf
    if k == 1:
        out[0] = min(max(prev[0], lt[0]), ut[0])
        return
    lam = 0.0
    for a in range(k):
        for b in range(a, k):
            g = (b - a) * s_min
            v = (prev[a] - prev[b] + g) / 2.0
            if v > lam:
                lam = v
            v = lt[a] + g - prev[b]
            if v > lam:
                lam = v
            v = prev[a] + g - ut[b]
            if v > lam:
                lam = v
    left = work[2]
    right = work[3]
    for r in range(k):
        left[r] = max(prev[r] - lam, lt[r])
        right[r] = min(prev[r] + lam, ut[r])
    for r in range(1, k):
        left[r] = max(left[r], left[r - 1] + s_min)
    for r in range(k - 2, -1, -1):
        right[r] = min(right[r], right[r + 1] - s_min)
    for r in range(k):
        if right[r] < left[r]:
            right[r] = left[r]
        out[r] = min(max(prev[r], left[r]), right[r])
    for r in range(1, k):
        out[r] = max(out[r], out[r - 1] + s_min)


@njit(cache=True, nogil=True)
def _chain_time(CS, CP, m, has_l, has_r, cl, yl, cr, yr, last_tool, pts, dwell, tool, kin, write, oc, oy):
    """Synchronous seconds of the rows of a chain between fixed outer states.

    ``CS[:m]``/``CP[:m]`` hold the chain; with ``has_l`` its first row is the
    fixed left neighbour (centres ``cl``, table ``yl``), with ``has_r`` its last
    row the fixed right one (``cr``, ``yr``).  Without a left neighbour the
    first row is the plan's first step (no move before it).  ``last_tool`` (K,)
    is each head's tool before the chain (-1: none yet).  Counts every window
    row's move, settle, tool change and longest dwell, and the move into the
    right neighbour.  With ``write`` the centres and table offsets of the window
    rows go to ``oc`` / ``oy``.
    """
    k = CS.shape[1]
    delta, s_min = kin[0], kin[1]
    settle, tchange = kin[8], kin[9]
    step_s, head_s, move_s = kin[10], kin[11], kin[12]
    nbusy_r = 0
    tool_r = -1
    if has_r:
        for r in range(k - 1, -1, -1):  # the step's tool: its first busy head's
            if CS[m - 1, r] >= 0:
                nbusy_r += 1
                tool_r = tool[CS[m - 1, r]]
    machine_wide = kin[14] > 0.0
    mt = -1  # the machine's tool (machine-wide changes): the left neighbour's, its first busy head's
    if has_l:
        for r in range(k - 1, -1, -1):
            if CS[0, r] >= 0:
                mt = tool[CS[0, r]]
    s0 = 1 if has_l else 0
    s1 = m - 1 if has_r else m
    n = s1 - s0
    cost = 0.0
    if n <= 0:
        if has_l and has_r:
            dx = 0.0
            for r in range(k):
                dx = max(dx, abs(cr[r] - cl[r]))
            mv = _move(dx, abs(yr - yl), kin)
            cost = mv + (settle + kin[12] if mv > 0 else 0.0) + kin[10] + kin[11] * nbusy_r
            if machine_wide and mt >= 0 and tool_r != mt:
                cost += tchange
        return cost
    ja = np.empty(n)
    jb = np.empty(n)
    a = 0.0
    b = 0.0
    for t in range(n):
        lo = -np.inf
        hi = np.inf
        for r in range(k):
            p = CS[s0 + t, r]
            if p >= 0:
                lo = max(lo, pts[p, 1] - delta)
                hi = min(hi, pts[p, 1] + delta)
        if hi < lo:
            hi = lo
        if t == 0:
            if has_l:
                a = yl
                b = yl
            else:
                a = lo
                b = hi
        if lo <= b and a <= hi:
            a = max(a, lo)
            b = min(b, hi)
        elif hi < a:
            a = hi
            b = hi
        else:
            a = lo
            b = lo
        ja[t] = a
        jb[t] = b
    ys = np.empty(n)
    if has_r:
        ys[n - 1] = min(max(yr, ja[n - 1]), jb[n - 1])
    else:
        ys[n - 1] = 0.5 * (ja[n - 1] + jb[n - 1])
    for t in range(n - 2, -1, -1):
        ys[t] = min(max(ys[t + 1], ja[t]), jb[t])
    prev = np.empty(k)
    ct = np.empty(k)
    work = np.empty((4, k))
    lt = last_tool.copy()
    if has_l:
        for r in range(k):
            prev[r] = cl[r]
    else:
        for r in range(k):
            prev[r] = CP[s0, 2 * r]
    yp = yl if has_l else ys[0]
    for t in range(n):
        row = CS[s0 + t]
        _centre_step(prev, row, pts, delta, s_min, ct, work)
        mv = 0.0
        ctl = 0.0
        if has_l or t > 0:
            dx = 0.0
            for r in range(k):
                dx = max(dx, abs(ct[r] - prev[r]))
            mv = _move(dx, abs(ys[t] - yp), kin)
            ctl = step_s + (move_s if mv > 0 else 0.0)
        dw = 0.0
        change = False
        first_tool = -1
        for r in range(k):
            p = row[r]
            if p >= 0:
                dw = max(dw, dwell[p])
                if first_tool < 0:
                    first_tool = tool[p]
                if not machine_wide and lt[r] >= 0 and tool[p] != lt[r]:
                    change = True
                lt[r] = tool[p]
                if has_l or t > 0:
                    ctl += head_s
        if machine_wide:
            change = mt >= 0 and first_tool != mt
            mt = first_tool
        cost += mv + (settle if mv > 0 else 0.0) + (tchange if change else 0.0) + dw + ctl
        if write:
            for r in range(k):
                oc[t, r] = ct[r]
            oy[t] = ys[t]
        for r in range(k):
            prev[r] = ct[r]
        yp = ys[t]
    if has_r:
        dx = 0.0
        for r in range(k):
            dx = max(dx, abs(cr[r] - prev[r]))
        mv = _move(dx, abs(yr - yp), kin)
        cost += mv + (settle + move_s if mv > 0 else 0.0) + step_s + head_s * nbusy_r
        if machine_wide and mt >= 0 and tool_r != mt:
            cost += tchange
    return cost


@njit(cache=True, nogil=True)
def _retime(S, P, T, pts, dwell, tool, kin, C, Y):
    """Synchronous makespan of the plan's first ``T`` rows; centres to ``C``, table offsets to ``Y``."""
    k = S.shape[1]
    lt = np.full(k, -1, dtype=np.int64)
    return _chain_time(
        S, P, T, np.bool_(False), np.bool_(False), C[0], 0.0, C[0], 0.0, lt, pts, dwell, tool, kin, np.bool_(True), C, Y
    )


def _kin_vector(spec, machine: Machine) -> np.ndarray:
    if spec is None:
        return np.zeros(_KIN)
    ctl = getattr(spec, "controller", None)
    delta = machine.delta if spec.delta is None else spec.delta
    s_min = machine.s_min if spec.s_min is None else spec.s_min
    return np.array(
        [
            delta,
            s_min,
            spec.x.vmax,
            spec.x.amax,
            spec.x.jerk or 0.0,
            spec.y.vmax,
            spec.y.amax,
            spec.y.jerk or 0.0,
            spec.settle,
            spec.tool_change,
            0.0 if ctl is None else ctl.step_s,
            0.0 if ctl is None else ctl.head_s,
            0.0 if ctl is None else ctl.move_s,
            1.0 if ctl is not None and ctl.coordinated else 0.0,
            1.0 if ctl is not None else 0.0,
        ],
        dtype=np.float64,
    )


def plan_seconds(points, steps, positions, machine: Machine, spec, dwell, tool) -> float:
    """Synchronous makespan of an ordered plan by the compiled model the search uses (seconds)."""
    S = np.ascontiguousarray(steps, dtype=np.int64)
    P = np.ascontiguousarray(positions, dtype=np.float64)
    C = np.zeros((S.shape[0], S.shape[1]))
    Y = np.zeros(S.shape[0])
    return float(
        _retime(
            S,
            P,
            S.shape[0],
            np.ascontiguousarray(points, dtype=np.float64),
            np.ascontiguousarray(dwell, dtype=np.float64),
            np.ascontiguousarray(tool, dtype=np.int64),
            _kin_vector(spec, machine),
            C,
            Y,
        )
    )
