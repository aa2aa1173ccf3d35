"""Joint local search in plan space: partners and order changed together, judged by one objective.

The pipeline fixes the partners (the split) and orders them afterwards.  This
search takes an ordered plan and changes both at once.  Its moves, for a point
``p`` at step ``i`` and a nearby point ``c`` (Chebyshev neighbours) at step ``j``
of the same pass:

* **relocate**: ``p`` into an idle slot of step ``j``; step ``i`` disappears when
  ``p`` was alone there (two partial steps merged);
* **swap**: ``p`` and ``c`` exchange their places (one head's points swapped
  between steps -- the partner exchange of :mod:`.repair` -- and, between a full
  and a partial step, re-pairing along an alternating path of length two: the
  matching stays as large);
* **split** (objectives that can trade steps): ``p`` leaves its step and becomes
  a step of its own next to ``j``;
* **other heads**: a point of a partial step moves to an idle head of its step
  (a lone point across heads), or the points of a partial step shift together
  by one or more heads (K > 2);
* **merge**: two partial steps with disjoint busy heads become one;
* **Or-opt**: step ``i`` moves next to step ``j``.

On the travel objectives, plans of at most ``_TWO_OPT_ROWS`` steps then get
2-opt of their steps (rows kept as placed, so a reversal changes two edges)
in turn with the point moves, and an iterated local search: about
``_KICK_WORK / N`` times (none above that many points, so large inputs cost
what the descent costs) the best plan so far is perturbed by one or two
random kicks (:func:`_kick`: the lone points of a stretch onto one head, a
reversal, a double bridge, a head's points exchanged between two steps, a
step split into lone steps, a partial step shifted across heads), descended
again, and kept when better.  The kicks are drawn from ``seed``: same seed,
same plan.  The time objective, and plans of several passes (whose steps
go pass by pass), run the descent only.

Feasibility is the machine's one predicate,
:func:`coverplan.machine.row_feasible_q`; idle heads of a changed step are
placed by :func:`coverplan.order.idle._place_idle` from the step before it.

Objectives (``objective``): ``"steps-then-travel"`` (fewest steps, then the
least closed travel in the 2K-dim Chebyshev metric), ``"gain"`` (Eq. 5 with its
``w``, needs the single-head travel) and ``"time"`` (the synchronous makespan
of the kinematic model).  A move is judged by the change of the objective over
the touched stretch of the sequence.  For steps and travel that change is exact
(the edges around the touched steps).  For time, a stretch of ``window`` steps
on either side of each touched step is re-timed between the fixed states (head
centres, table offset) of its outer neighbours -- the machine places the
table over the whole sequence and the centres greedily, so this is an
estimate; after every sweep the whole plan is re-timed (same model, compiled)
and a sweep that made the plan slower is undone.  The caller confirms the
result with :func:`coverplan.kinematics.time_plan`.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from ..machine import Machine, quantise, row_feasible_q
from .idle import _cheb, _place_idle, _smooth_idle

OBJECTIVES = ("steps-then-travel", "gain", "time")
_OBJ = {name: i for i, name in enumerate(OBJECTIVES)}

# kinematic parameter vector: delta, s_min, vx, ax, jx, vy, ay, jy, settle, tool_change (jerk <= 0: none)
_KIN = 10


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
    vx, ax, jx, vy, ay, jy, settle, tchange = kin[2], kin[3], kin[4], kin[5], kin[6], kin[7], kin[8], kin[9]
    s0 = 1 if has_l else 0
    s1 = m - 1 if has_r else m
    n = s1 - s0
    cost = 0.0
    if n <= 0:
        if has_l and has_r:
            dx = 0.0
            for r in range(k):
                dx = max(dx, abs(cr[r] - cl[r]))
            mv = max(_mt(dx, vx, ax, jx), _mt(abs(yr - yl), vy, ay, jy))
            cost = mv + (settle if mv > 0 else 0.0)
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
        if has_l or t > 0:
            dx = 0.0
            for r in range(k):
                dx = max(dx, abs(ct[r] - prev[r]))
            mv = max(_mt(dx, vx, ax, jx), _mt(abs(ys[t] - yp), vy, ay, jy))
        dw = 0.0
        change = False
        for r in range(k):
            p = row[r]
            if p >= 0:
                dw = max(dw, dwell[p])
                if lt[r] >= 0 and tool[p] != lt[r]:
                    change = True
                lt[r] = tool[p]
        cost += mv + (settle if mv > 0 else 0.0) + (tchange if change else 0.0) + dw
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
        mv = max(_mt(dx, vx, ax, jx), _mt(abs(yr - yp), vy, ay, jy))
        cost += mv + (settle if mv > 0 else 0.0)
    return cost


@njit(cache=True, nogil=True)
def _retime(S, P, T, pts, dwell, tool, kin, C, Y):
    """Synchronous makespan of the plan's first ``T`` rows; centres to ``C``, table offsets to ``Y``."""
    k = S.shape[1]
    lt = np.full(k, -1, dtype=np.int64)
    return _chain_time(S, P, T, False, False, C[0], 0.0, C[0], 0.0, lt, pts, dwell, tool, kin, True, C, Y)


@njit(cache=True, nogil=True)
def _chain_travel(CP, m):
    c = 0.0
    for t in range(m - 1):
        c += _cheb(CP[t], CP[t + 1])
    return c


@njit(cache=True, nogil=True)
def _place_row(S_row, P_out, prev, pts, sep, window):
    """Busy heads at their points, idle heads placed from ``prev``."""
    k = S_row.shape[0]
    busy = np.empty(k, dtype=np.bool_)
    full = True
    for r in range(k):
        busy[r] = S_row[r] >= 0
        if busy[r]:
            P_out[2 * r] = pts[S_row[r], 0]
            P_out[2 * r + 1] = pts[S_row[r], 1]
        else:
            full = False
    if not full:
        _place_idle(P_out, busy, prev, sep, window)


@njit(cache=True, nogil=True)
def _between(CS, CP, t, pts, sep, window):
    """Re-place the idle heads of chain row ``t`` for its two chain neighbours (best of three wishes)."""
    k = CS.shape[1]
    busy = np.empty(k, dtype=np.bool_)
    full = True
    for r in range(k):
        busy[r] = CS[t, r] >= 0
        if not busy[r]:
            full = False
    if full:
        return
    best = _cheb(CP[t - 1], CP[t]) + _cheb(CP[t], CP[t + 1])
    cand = CP[t].copy()
    desired = np.empty(2 * k)
    for mode in range(3):
        for c in range(2 * k):
            if mode == 0:
                desired[c] = CP[t - 1, c]
            elif mode == 1:
                desired[c] = CP[t + 1, c]
            else:
                desired[c] = 0.5 * (CP[t - 1, c] + CP[t + 1, c])
        _place_idle(cand, busy, desired, sep, window)
        cost = _cheb(CP[t - 1], cand) + _cheb(cand, CP[t + 1])
        if cost < best - 1e-12:
            best = cost
            for c in range(2 * k):
                CP[t, c] = cand[c]


@njit(cache=True, nogil=True)
def _emit(S, P, T, lo, hi, rem, rep_idx, rep_S, ins_b, ins_S, pts, sep, window, CS, CP):
    """Rows ``lo..hi`` of the plan with a move applied, framed by their outer neighbours.

    ``rem`` (2,) rows removed, ``rep_idx`` (2,) rows replaced by ``rep_S``,
    ``ins_b``: a new row ``ins_S`` goes before row ``ins_b`` (``T``: at the end;
    -1: none).  Changed rows get their idle heads placed from the row emitted
    before them.  Returns ``(m, has_l, has_r)``.
    """
    k = S.shape[1]
    m = 0
    nchg = 0
    chg = np.empty(8, dtype=np.int64)
    has_l = lo > 0
    if has_l:
        for c in range(k):
            CS[m, c] = S[lo - 1, c]
        for c in range(2 * k):
            CP[m, c] = P[lo - 1, c]
        m += 1
    for t in range(lo, hi + 2):
        if t == ins_b and (t <= hi or t == T):
            for c in range(k):
                CS[m, c] = ins_S[c]
            ref = CP[m - 1] if m > 0 else P[min(t, T - 1)]
            _place_row(CS[m], CP[m], ref, pts, sep, window)
            chg[nchg] = m
            nchg += 1
            m += 1
        if t > hi:
            break
        if t == rem[0] or t == rem[1]:
            continue
        z = -1
        if t == rep_idx[0]:
            z = 0
        elif t == rep_idx[1]:
            z = 1
        if z >= 0:
            for c in range(k):
                CS[m, c] = rep_S[z, c]
            ref = CP[m - 1] if m > 0 else P[t]
            _place_row(CS[m], CP[m], ref, pts, sep, window)
            chg[nchg] = m
            nchg += 1
        else:
            for c in range(k):
                CS[m, c] = S[t, c]
            for c in range(2 * k):
                CP[m, c] = P[t, c]
        m += 1
    has_r = hi < T - 1
    if has_r:
        for c in range(k):
            CS[m, c] = S[hi + 1, c]
        for c in range(2 * k):
            CP[m, c] = P[hi + 1, c]
        m += 1
    for z in range(nchg):
        if 0 < chg[z] < m - 1:
            _between(CS, CP, chg[z], pts, sep, window)
    return m, has_l, has_r


@njit(cache=True, nogil=True)
def _last_tools(S, lo, tool, scan):
    k = S.shape[1]
    out = np.full(k, -1, dtype=np.int64)
    for r in range(k):
        t = lo - 1
        stop = max(-1, lo - 1 - scan)
        while t > stop:
            if S[t, r] >= 0:
                out[r] = tool[S[t, r]]
                break
            t -= 1
    return out


@njit(cache=True, nogil=True)
def _windows(touched, nt, W, T, wlo, whi):
    """Group touched rows into disjoint windows ``[t - W, t + W]``; returns their number."""
    ts = np.sort(touched[:nt])
    nw = 0
    for q in range(nt):
        t = ts[q]
        lo = max(0, t - W)
        hi = min(T - 1, t + W)
        if nw > 0 and lo < whi[nw - 1] + 2:  # would share an edge or a boundary row: one window
            whi[nw - 1] = max(whi[nw - 1], hi)
        else:
            wlo[nw] = lo
            whi[nw] = hi
            nw += 1
    return nw


@njit(cache=True, nogil=True)
def _objective(obj, steps, travel, seconds, alpha, w, n_pts, single):
    if obj == 0:
        return steps * alpha + travel
    if obj == 1:
        g = w * n_pts / steps
        if travel > 0:
            g += (1.0 - w) * single / travel
        else:
            g += 1e18
        return -g
    return seconds


@njit(cache=True, nogil=True)
def _evaluate(plan, T, move, model, scratch):
    """Change of (travel, seconds) of ``move`` over its windows (after - before).

    ``plan`` = (S, P, C, Y, at, slot), ``move`` = (hdr, touched, rem, rep_idx,
    rep_S, ins_S) with ``hdr`` = (row inserted before, touched rows, change of
    steps), ``model`` = (pts, dwell, tool, sep, window, obj, W, kin, scan),
    ``scratch`` from :func:`_scratch`.
    """
    S, P, C, Y = plan[0], plan[1], plan[2], plan[3]
    hdr, touched, rem, rep_idx, rep_S, ins_S = move
    pts, dwell, tool, sep, window, obj, W, kin, scan = model
    CS, CP, wlo, whi = scratch[0], scratch[1], scratch[2], scratch[3]
    nw = _windows(touched, hdr[1], W, T, wlo, whi)
    d_trav = 0.0
    d_sec = 0.0
    none2 = np.full(2, -1, dtype=np.int64)
    k = S.shape[1]
    first_after = np.empty(2 * k)
    last_after = np.empty(2 * k)
    for c in range(2 * k):
        first_after[c] = P[0, c]
        last_after[c] = P[T - 1, c]
    dummy_c = np.zeros(k)
    for q in range(nw):
        lo, hi = wlo[q], whi[q]
        for phase in range(2):
            if phase == 0:
                m, hl, hr = _emit(S, P, T, lo, hi, none2, none2, rep_S, -1, ins_S, pts, sep, window, CS, CP)
            else:
                m, hl, hr = _emit(S, P, T, lo, hi, rem, rep_idx, rep_S, hdr[0], ins_S, pts, sep, window, CS, CP)
                if lo == 0 and m > 0:
                    for c in range(2 * k):
                        first_after[c] = CP[0, c]
                if hi == T - 1 and m > 0:
                    for c in range(2 * k):
                        last_after[c] = CP[m - 1, c]
            sign = -1.0 if phase == 0 else 1.0
            if obj == 2:
                lt = _last_tools(S, lo, tool, scan)
                cl = C[lo - 1] if hl else dummy_c
                yl = Y[lo - 1] if hl else 0.0
                cr = C[hi + 1] if hr else dummy_c
                yr = Y[hi + 1] if hr else 0.0
                d_sec += sign * _chain_time(CS, CP, m, hl, hr, cl, yl, cr, yr, lt, pts, dwell, tool, kin, False, C, Y)
            else:
                d_trav += sign * _chain_travel(CP, m)
    if obj != 2:
        d_trav += _cheb(last_after, first_after) - _cheb(P[T - 1], P[0])
    return d_trav, d_sec


@njit(cache=True, nogil=True)
def _apply(plan, T, move, pts, sep, window, CS, CP):
    """Apply ``move`` to the plan arrays (rows shift when a row goes or comes); returns the new T."""
    S, P, C, Y, at, slot = plan
    hdr, rem, rep_idx, rep_S, ins_S = move[0], move[2], move[3], move[4], move[5]
    ins_b = hdr[0]
    k = S.shape[1]
    lo = T
    for z in range(2):
        if rem[z] >= 0:
            lo = min(lo, rem[z])
        if rep_idx[z] >= 0:
            lo = min(lo, rep_idx[z])
    if ins_b >= 0:
        lo = min(lo, max(ins_b - 1, 0))
    shifts = ins_b >= 0 or rem[0] >= 0 or rem[1] >= 0
    hi = T - 1
    if not shifts:
        hi = max(rep_idx[0], rep_idx[1])
    m, hl, hr = _emit(S, P, T, lo, hi, rem, rep_idx, rep_S, ins_b, ins_S, pts, sep, window, CS, CP)
    s0 = 1 if hl else 0
    s1 = m - 1 if hr else m
    nT = lo + (s1 - s0) + (T - 1 - hi)
    if shifts:
        # the tail after hi is empty here (hi = T - 1): rows lo.. are the emitted ones
        for t in range(s1 - s0):
            for c in range(k):
                S[lo + t, c] = CS[s0 + t, c]
            for c in range(2 * k):
                P[lo + t, c] = CP[s0 + t, c]
        # centres and table offsets move with their rows (new rows: refreshed by the caller's re-timing)
        Ct = C[lo:T].copy()
        Yt = Y[lo:T].copy()
        for t in range(lo, T):
            if t == rem[0] or t == rem[1]:
                continue
            nt_ = t
            for z in range(2):
                if 0 <= rem[z] < t:
                    nt_ -= 1
            if 0 <= ins_b <= t:
                nt_ += 1
            for c in range(k):
                C[nt_, c] = Ct[t - lo, c]
            Y[nt_] = Yt[t - lo]
        for t in range(lo, nT):
            for c in range(k):
                p = S[t, c]
                if p >= 0:
                    at[p] = t
                    slot[p] = c
    else:
        for t in range(s1 - s0):
            row = lo + t
            for c in range(k):
                S[row, c] = CS[s0 + t, c]
            for c in range(2 * k):
                P[row, c] = CP[s0 + t, c]
            for c in range(k):
                p = S[row, c]
                if p >= 0:
                    at[p] = row
                    slot[p] = c
    return nT


@njit(cache=True, nogil=True)
def _refresh(plan, T, rows, nr, model, scratch):
    """Re-time the windows around ``rows`` in place (centres and table offsets of their rows)."""
    S, P, C, Y = plan[0], plan[1], plan[2], plan[3]
    pts, dwell, tool, sep, window, _, W, kin, scan = model
    CS, CP, wlo, whi, OC, OY = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4], scratch[5]
    none2 = np.full(2, -1, dtype=np.int64)
    k = S.shape[1]
    dummy = np.zeros((2, k), dtype=np.int64)
    nw = _windows(rows, nr, W, T, wlo, whi)
    dummy_c = np.zeros(k)
    for q in range(nw):
        lo, hi = wlo[q], whi[q]
        m, hl, hr = _emit(S, P, T, lo, hi, none2, none2, dummy, -1, dummy[0], pts, sep, window, CS, CP)
        lt = _last_tools(S, lo, tool, scan)
        cl = C[lo - 1] if hl else dummy_c
        yl = Y[lo - 1] if hl else 0.0
        cr = C[hi + 1] if hr else dummy_c
        yr = Y[hi + 1] if hr else 0.0
        _chain_time(CS, CP, m, hl, hr, cl, yl, cr, yr, lt, pts, dwell, tool, kin, True, OC, OY)
        for t in range(hi - lo + 1):
            for c in range(k):
                C[lo + t, c] = OC[t, c]
            Y[lo + t] = OY[t]


@njit(cache=True, nogil=True)
def _scratch(k, W, cap):
    """Work arrays of the kernels: chain rows and positions, windows, re-timed rows, whole-plan rows."""
    return (
        np.empty((8 * W + 16, k), dtype=np.int64),
        np.empty((8 * W + 16, 2 * k)),
        np.empty(4, dtype=np.int64),
        np.empty(4, dtype=np.int64),
        np.empty((8 * W + 16, k)),
        np.empty(8 * W + 16),
        np.empty((cap + 2, k), dtype=np.int64),
        np.empty((cap + 2, 2 * k)),
    )


@njit(cache=True, nogil=True)
def _propose(kind, sub, p, c, i, j, r, nb_i, S, T, slot, rules, allow_split, allow_oropt, row, move):
    """Write move ``kind`` of point ``p`` (step ``i``, head ``r``) towards ``c`` (step ``j``) into ``move``.

    Kinds: 0 relocate into idle slot ``sub`` of step ``j``, 1 swap, 2 / 3 ``p``
    alone before / after ``j``, 4 / 5 step ``i`` moved before / after ``j``,
    6 merge of two partial steps, 7 ``p`` to the idle head ``sub`` of its own
    step, 8 the points of a partial step shifted by ``sub - (K - 1)`` heads.  Returns False
    when the move does not exist here (occupied slot, infeasible step, a
    no-op or a kind switched off).
    """
    hdr, touched, rem, rep_idx, rep_S, ins_S = move
    q, sep_q, window_q, mean_rule = rules
    k = S.shape[1]
    rem[0] = -1
    rem[1] = -1
    rep_idx[0] = -1
    rep_idx[1] = -1
    hdr[0] = -1
    hdr[1] = 0
    hdr[2] = 0
    if kind == 0:
        if S[j, sub] >= 0:
            return False
        for z in range(k):
            row[z] = S[j, z]
        row[sub] = p
        if not row_feasible_q(row, q, sep_q, window_q, mean_rule):
            return False
        rep_idx[0] = j
        for z in range(k):
            rep_S[0, z] = row[z]
        touched[0] = j
        if nb_i == 1:
            rem[0] = i
            hdr[2] = -1
        else:
            rep_idx[1] = i
            for z in range(k):
                rep_S[1, z] = S[i, z]
            rep_S[1, r] = -1
        touched[1] = i
        hdr[1] = 2
    elif kind == 1:
        sc = slot[c]
        for z in range(k):
            row[z] = S[j, z]
        row[sc] = p
        if not row_feasible_q(row, q, sep_q, window_q, mean_rule):
            return False
        for z in range(k):
            rep_S[0, z] = row[z]
        for z in range(k):
            row[z] = S[i, z]
        row[r] = c
        if not row_feasible_q(row, q, sep_q, window_q, mean_rule):
            return False
        for z in range(k):
            rep_S[1, z] = row[z]
        rep_idx[0] = j
        rep_idx[1] = i
        touched[0] = j
        touched[1] = i
        hdr[1] = 2
    elif kind == 2 or kind == 3:
        if not allow_split or nb_i < 2 or T + 1 >= S.shape[0]:
            return False
        rep_idx[0] = i
        for z in range(k):
            rep_S[0, z] = S[i, z]
            ins_S[z] = -1
        rep_S[0, r] = -1
        ins_S[r] = p
        ins_b = j if kind == 2 else j + 1
        if ins_b == i or ins_b == i + 1:
            return False
        hdr[0] = ins_b
        _touch_insert(touched, hdr, i, ins_b, T)
        hdr[2] = 1
    elif kind == 4 or kind == 5:
        if not allow_oropt:
            return False
        ins_b = j if kind == 4 else j + 1
        if ins_b == i or ins_b == i + 1:
            return False
        for z in range(k):
            ins_S[z] = S[i, z]
        rem[0] = i
        hdr[0] = ins_b
        _touch_insert(touched, hdr, i, ins_b, T)
    elif kind == 6:
        full_j = True
        for z in range(k):
            if S[i, z] >= 0 and S[j, z] >= 0:
                return False
            if S[j, z] < 0:
                full_j = False
            row[z] = S[j, z] if S[j, z] >= 0 else S[i, z]
        if full_j or nb_i < 2:  # one point: a relocation did it
            return False
        if not row_feasible_q(row, q, sep_q, window_q, mean_rule):
            return False
        rep_idx[0] = j
        for z in range(k):
            rep_S[0, z] = row[z]
        rem[0] = i
        touched[0] = j
        touched[1] = i
        hdr[1] = 2
        hdr[2] = -1
    elif kind == 7:
        if S[i, sub] >= 0:
            return False
        for z in range(k):
            row[z] = S[i, z]
        row[r] = -1
        row[sub] = p
        if nb_i > 1 and not row_feasible_q(row, q, sep_q, window_q, mean_rule):
            return False
        _replace_row(row, i, move)
    else:
        d = sub - (k - 1)
        if d == 0:
            return False
        for z in range(k):
            row[z] = -1
        for z in range(k):
            if S[i, z] >= 0:
                if z + d < 0 or z + d >= k:
                    return False
                row[z + d] = S[i, z]
        if not row_feasible_q(row, q, sep_q, window_q, mean_rule):
            return False
        _replace_row(row, i, move)
    return True


@njit(cache=True, nogil=True)
def _replace_row(row, i, move):
    """The move that replaces step ``i`` by ``row`` (same points, other heads)."""
    hdr, touched, rep_idx, rep_S = move[0], move[1], move[3], move[4]
    rep_idx[0] = i
    for z in range(row.shape[0]):
        rep_S[0, z] = row[z]
    touched[0] = i
    hdr[1] = 1


@njit(cache=True, nogil=True)
def _touch_insert(touched, hdr, i, ins_b, T):
    """Touched rows of a move that takes a row from step ``i`` and inserts one before ``ins_b``."""
    touched[0] = i
    touched[1] = min(ins_b, T - 1)
    hdr[1] = 2
    if ins_b > 0 and ins_b < T:
        touched[2] = ins_b - 1
        hdr[1] = 3


@njit(cache=True, nogil=True)
def _wake(S, T, touched, nt, active):
    """Mark the points of the touched steps and of their neighbours in the sequence for another look."""
    k = S.shape[1]
    for z in range(nt):
        t0 = min(touched[z], T - 1)
        for dt in range(-1, 2):
            tt = t0 + dt
            if 0 <= tt < T:
                for zz in range(k):
                    if S[tt, zz] >= 0:
                        active[S[tt, zz]] = True


@njit(cache=True, nogil=True)
def _sweep(plan, T, cur, search, model, rules, start, max_evals):
    """One pass over the points (from ``order[start]``), applying every improving move found.

    ``plan`` = (S, P, C, Y, at, slot) is changed in place, ``cur`` (3,) =
    (steps, travel, seconds) too; ``search`` = (passes, neighbours, active,
    order, alpha, w, single, allow_split, allow_oropt); ``model`` as in
    :func:`_evaluate`; ``rules`` = (quantised points, sep_q, window_q,
    mean rule).  Returns ``(next start, T, evaluations, moves)``; next start
    == len(order) when the sweep is done.
    """
    S, at, slot = plan[0], plan[4], plan[5]
    pas, nbr, active, order, alpha, w, single, allow_split, allow_oropt = search
    pts, obj, W = model[0], model[5], model[6]
    n_pts = pts.shape[0]
    k = S.shape[1]
    scratch = _scratch(k, W, S.shape[0])
    hdr = np.zeros(3, dtype=np.int64)
    touched = np.empty(4, dtype=np.int64)
    move = (
        hdr,
        touched,
        np.full(2, -1, dtype=np.int64),
        np.full(2, -1, dtype=np.int64),
        np.full((2, k), -1, dtype=np.int64),
        np.full(k, -1, dtype=np.int64),
    )
    row = np.empty(k, dtype=np.int64)
    evals = 0
    moves = 0
    f0 = _objective(obj, cur[0], cur[1], cur[2], alpha, w, n_pts, single)
    idx = start
    while idx < order.shape[0]:
        if evals >= max_evals:
            return idx, T, evals, moves
        p = order[idx]
        idx += 1
        if not active[p]:
            continue
        active[p] = False
        done = False
        for cand in range(nbr.shape[1] + 1):
            if done:
                break
            i = at[p]
            r = slot[p]
            nb_i = 0
            for z in range(k):
                if S[i, z] >= 0:
                    nb_i += 1
            if cand == nbr.shape[1]:  # a partial step on other heads (kinds 7 and 8)
                if nb_i == k or k < 2:
                    continue
                kinds_lo, kinds_hi = 7, 8 if nb_i == 1 else 9
                j = i
                c = p
            else:
                c = nbr[p, cand]
                if c < 0 or c == p:
                    continue
                j = at[c]
                if j == i or pas[c] != pas[p]:
                    continue
                kinds_lo, kinds_hi = 0, 7
            for kind in range(kinds_lo, kinds_hi):
                if done:
                    break
                nsub = k if kind == 0 or kind == 7 else (2 * k - 1 if kind == 8 else 1)
                for sub in range(nsub):
                    if not _propose(
                        kind, sub, p, c, i, j, r, nb_i, S, T, slot, rules, allow_split, allow_oropt, row, move
                    ):
                        continue
                    dsteps = hdr[2]
                    if obj == 0 and dsteps > 0:
                        continue
                    evals += 1
                    d_trav, d_sec = _evaluate(plan, T, move, model, scratch)
                    f1 = _objective(obj, cur[0] + dsteps, cur[1] + d_trav, cur[2] + d_sec, alpha, w, n_pts, single)
                    if f1 < f0 - 1e-9 * max(1.0, abs(f0)):
                        T = _apply(plan, T, move, pts, model[3], model[4], scratch[6], scratch[7])
                        cur[0] += dsteps
                        cur[1] += d_trav
                        cur[2] += d_sec
                        f0 = f1
                        moves += 1
                        _wake(S, T, touched, hdr[1], active)
                        active[p] = True
                        active[c] = True
                        if obj == 2:
                            touched[0] = at[p]
                            touched[1] = at[c]
                            touched[2] = min(i, T - 1)
                            touched[3] = min(j, T - 1)
                            _refresh(plan, T, touched, 4, model, scratch)
                        done = True
                        break
    return idx, T, evals, moves


_TWO_OPT_PASSES = 100  # passes of 2-opt at most (each O(T^2))


@njit(cache=True, nogil=True)
def _two_opt(S, P, T):
    """2-opt of the steps of a closed sequence, rows kept as placed; returns the number of reversals.

    At most :data:`_TWO_OPT_PASSES` passes.

    A step's positions are feasible whatever its neighbours, and the metric is
    symmetric, so reversing rows ``i + 1 .. j`` changes two edges only.
    First improvement, until no reversal shortens the tour.  O(T^2) a pass:
    for small plans.
    """
    moves = 0
    improved = True
    passes = 0
    while improved and passes < _TWO_OPT_PASSES:
        improved = False
        passes += 1
        for i in range(T - 2):
            for j in range(i + 2, T if i > 0 else T - 1):
                a, b, c, d = i, i + 1, j, (j + 1) % T
                old = _cheb(P[a], P[b]) + _cheb(P[c], P[d])
                gain = old - _cheb(P[a], P[c]) - _cheb(P[b], P[d])
                if gain > 1e-9 * max(1.0, old):  # relative: rounding at large coordinates is no gain
                    _reverse(S, P, b, c)
                    moves += 1
                    improved = True
    return moves


@njit(cache=True, nogil=True)
def _reverse(S, P, lo, hi):
    """Reverse rows ``lo .. hi`` of the sequence in place."""
    while lo < hi:
        for c in range(S.shape[1]):
            S[lo, c], S[hi, c] = S[hi, c], S[lo, c]
        for c in range(P.shape[1]):
            P[lo, c], P[hi, c] = P[hi, c], P[lo, c]
        lo += 1
        hi -= 1


@njit(cache=True, nogil=True)
def _kick(S, P, T, kind, a, b, c, h, rules, pts, sep, window):
    """Perturb the first ``T`` rows in place (a random move the descent would not make); returns the new T.

    ``a <= b <= c`` are rows, ``h`` a head.  Kinds: 0 every lone point of rows
    ``a .. b`` to head ``h`` (lone points on one head, the idle heads out of
    the way); 1 rows ``a .. b`` reversed; 2 rows ``a .. b`` and ``b + 1 .. c``
    exchanged (double bridge); 3 the points of head ``h`` at rows ``a`` and
    ``c`` exchanged (re-pairing); 4 the step at row ``a`` split into lone
    steps (the descent pairs them again, perhaps otherwise); 5 the points of
    row ``a`` shifted by ``h - (K - 1)`` heads (``h - (K - 2)`` from
    ``h = K - 1`` on: never by 0).  Idle heads of
    every partial step are placed again from their new neighbours.
    """
    q, sep_q, window_q, mean_rule = rules
    k = S.shape[1]
    row = np.empty(k, dtype=np.int64)
    if kind == 0:
        for t in range(a, b + 1):
            _lone_to_head(S, t, h, row, q, sep_q, window_q, mean_rule)
    elif kind == 1:
        _reverse(S, P, a, b)
    elif kind == 2 and b < c:
        _reverse(S, P, a, b)
        _reverse(S, P, b + 1, c)
        _reverse(S, P, a, c)
    elif kind == 3 and a != c:
        _swap_head(S, a, c, h, row, q, sep_q, window_q, mean_rule)
    elif kind == 4 and T + k <= S.shape[0]:
        T = _split_row(S, T, a)
    elif kind == 5:
        _shift_row(S, a, h - (k - 1) if h < k - 1 else h - (k - 2), row, q, sep_q, window_q, mean_rule)
    _place_all(S, P, T, pts, sep, window)
    return T


@njit(cache=True, nogil=True)
def _lone_to_head(S, t, h, row, q, sep_q, window_q, mean_rule):
    """Move the point of row ``t`` to head ``h`` if the row has one point and stays feasible."""
    k = S.shape[1]
    p = -1
    nb = 0
    for r in range(k):
        if S[t, r] >= 0:
            p = S[t, r]
            nb += 1
    if nb != 1 or S[t, h] == p:
        return
    for r in range(k):
        row[r] = -1
    row[h] = p
    if row_feasible_q(row, q, sep_q, window_q, mean_rule):
        for r in range(k):
            S[t, r] = row[r]


@njit(cache=True, nogil=True)
def _swap_head(S, a, c, h, row, q, sep_q, window_q, mean_rule):
    """Exchange the points (or idleness) of head ``h`` between rows ``a`` and ``c`` when both stay steps."""
    k = S.shape[1]
    if S[a, h] == S[c, h]:
        return
    for src, dst in ((a, c), (c, a)):
        busy = 0
        for r in range(k):
            row[r] = S[dst, r]
        row[h] = S[src, h]
        for r in range(k):
            if row[r] >= 0:
                busy += 1
        if busy == 0 or not row_feasible_q(row, q, sep_q, window_q, mean_rule):
            return
    v = S[a, h]
    S[a, h] = S[c, h]
    S[c, h] = v


@njit(cache=True, nogil=True)
def _shift_row(S, t, d, row, q, sep_q, window_q, mean_rule):
    """Shift the points of row ``t`` by ``d`` heads if they stay on the machine and the row feasible."""
    k = S.shape[1]
    for r in range(k):
        row[r] = -1
    for r in range(k):
        if S[t, r] >= 0:
            if r + d < 0 or r + d >= k:
                return
            row[r + d] = S[t, r]
    if row_feasible_q(row, q, sep_q, window_q, mean_rule):
        for r in range(k):
            S[t, r] = row[r]


@njit(cache=True, nogil=True)
def _split_row(S, T, a):
    """Split the step at row ``a`` into lone steps, in place after it; returns the new T."""
    k = S.shape[1]
    first = True
    for r in range(k):
        p = S[a, r]
        if p < 0:
            continue
        if first:
            first = False
            continue
        for t in range(T, a, -1):  # open a row after a
            for c in range(k):
                S[t, c] = S[t - 1, c]
        for c in range(k):
            S[a + 1, c] = -1
        S[a + 1, r] = p
        S[a, r] = -1
        T += 1
    return T


@njit(cache=True, nogil=True)
def _place_all(S, P, T, pts, sep, window):
    """Positions of the first ``T`` rows: busy heads at their points, idle heads from the row before."""
    for t in range(T):
        _place_row(S[t], P[t], P[t - 1] if t > 0 else P[T - 1], pts, sep, window)


@njit(cache=True, nogil=True)
def _smooth(S, P, T, at, slot, sep, window):
    """Idle heads re-placed between both neighbours (a lone point may change head); ``at``/``slot`` follow."""
    k = S.shape[1]
    busy = S[:T] >= 0
    _smooth_idle(np.arange(T), P, busy, sep, window, 2)
    for t in range(T):
        nb = 0
        p = -1
        for r in range(k):
            if S[t, r] >= 0:
                nb += 1
                p = S[t, r]
        if nb == 1:
            for r in range(k):
                S[t, r] = p if busy[t, r] else -1
        for r in range(k):
            if S[t, r] >= 0:
                at[S[t, r]] = t
                slot[S[t, r]] = r


def _kin_vector(spec, machine: Machine) -> np.ndarray:
    if spec is None:
        return np.zeros(_KIN)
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


def _check_objective(objective: str, spec, single_travel) -> int:
    """The objective's code; raises when it is unknown or lacks what it needs."""
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    obj = _OBJ[objective]
    if obj == 2 and spec is None:
        raise ValueError("the time objective needs the machine's kinematics (spec)")
    if obj == 1 and single_travel is None:
        raise ValueError("the gain objective needs the single-head travel")
    return obj


def _closed_travel(P: np.ndarray) -> float:
    """Closed travel of positions (T, 2K) in the 2K-dim Chebyshev metric."""
    return float(np.abs(np.diff(np.vstack([P, P[:1]]), axis=0)).max(axis=1).sum())


def _neighbour_table(coords: np.ndarray, neighbours: int, deadline=None, stop=None) -> np.ndarray | None:
    """(N, neighbours) nearest other points of each point (Chebyshev), -1 padded; None when a bound bites.

    A k-d tree over many copies of one point cannot split them and every
    query then scans them all (quadratic: minutes at 10^5 copies).  With
    copies, the tree holds the distinct coordinates: a point's candidates are
    some copies of its own coordinate (the next ones in input order, half of
    the slots at most when other coordinates are near) and one copy of each
    nearest other coordinate (which copy rotates with the point).  The
    queries run in chunks that poll ``deadline`` and ``stop``.
    """
    from ..neighbours import _distinct

    n = coords.shape[0]
    out = np.full((n, neighbours), -1, dtype=np.int64)
    if n <= 1 or neighbours <= 0:
        return out[:, :0] if n <= 1 else out
    uniq, inv = _distinct(coords)
    u = uniq.shape[0]
    if u == n:  # no copies: the tree over the points themselves
        m = min(neighbours + 1, n)
        if m <= 1:
            return out[:, :0]
        tree = cKDTree(coords)
        for lo in range(0, n, _QUERY_CHUNK):
            if _bounds_bit(deadline, stop):
                return None
            _, got = tree.query(coords[lo : lo + _QUERY_CHUNK], k=m, p=np.inf)
            out[lo : lo + _QUERY_CHUNK, : m - 1] = np.asarray(got, dtype=np.int64).reshape(-1, m)[:, 1:]
        return out[:, : m - 1] if m - 1 < neighbours else out
    members = np.argsort(inv, kind="stable")  # points grouped by coordinate, input order inside a group
    cnt = np.bincount(inv, minlength=u)
    start = np.concatenate([[0], np.cumsum(cnt)[:-1]])
    rank = np.empty(n, dtype=np.int64)
    rank[members] = np.arange(n) - start[inv[members]]
    mu = min(neighbours + 1, u)
    nb = np.empty((u, mu), dtype=np.int64)
    tree = cKDTree(uniq)
    for lo in range(0, u, _QUERY_CHUNK):
        if _bounds_bit(deadline, stop):
            return None
        _, got = tree.query(uniq[lo : lo + _QUERY_CHUNK], k=mu, p=np.inf)
        nb[lo : lo + _QUERY_CHUNK] = np.asarray(got, dtype=np.int64).reshape(-1, mu)
    others = mu - 1  # nearest other coordinates of each coordinate (column 0 is the coordinate itself)
    g = inv
    ncopy = np.minimum(cnt[g] - 1, max(neighbours - others, neighbours // 2))
    nother = np.minimum(others, neighbours - ncopy)
    pts_idx = np.arange(n, dtype=np.int64)
    for t in range(neighbours):
        use = ncopy > t
        if use.any():
            q = pts_idx[use]
            out[q, t] = members[start[g[q]] + (rank[q] + 1 + t) % cnt[g[q]]]
    for t in range(others):
        use = nother > t
        if not use.any():
            continue
        q = pts_idx[use]
        h = nb[g[q], 1 + t]
        out[q, ncopy[q] + t] = members[start[h] + q % cnt[h]]
    return out


_QUERY_CHUNK = 1 << 15  # neighbour queries between two polls of the bounds
#: Seconds per point of the search's set-up (neighbour table, arrays): it starts only when that fits.
SETUP_S_PER_POINT = 3e-6


def _per_point(values, n: int, dtype) -> np.ndarray:
    return np.zeros(n, dtype=dtype) if values is None else np.ascontiguousarray(values, dtype=dtype)


class _Search:
    """One search: the plan arrays the kernels change in place, and the constants they read.

    ``plan`` = (S, P, C, Y, at, slot) with room for ``cap`` rows, ``T`` rows in
    use; ``cur`` = (steps, travel, seconds) of the plan; ``search``, ``model``
    and ``rules`` are the argument bundles of :func:`_sweep`.
    """

    def __init__(self, pts, S0, P0, machine, obj, kin, passes, dwell, tool, nbr, weight, single, window, seed):
        n = pts.shape[0]
        T, k = S0.shape
        cap = T + n + 2
        S = np.full((cap, k), -1, dtype=np.int64)
        P = np.zeros((cap, 2 * k))
        S[:T], P[:T] = S0, P0
        at = np.full(n, -1, dtype=np.int64)
        slot = np.full(n, -1, dtype=np.int64)
        for r in range(k):
            sel = np.flatnonzero(S0[:, r] >= 0)
            at[S0[sel, r]] = sel
            slot[S0[sel, r]] = r
        self.plan = (S, P, np.zeros((cap, k)), np.zeros(cap), at, slot)
        self.T, self.n, self.obj = T, n, obj
        span = float(np.ptp(pts, axis=0).max()) if n else 0.0
        self.alpha = 8.0 * (span + 1.0) * max(1, k)  # one step outweighs any travel change of one move
        self.weight, self.single = float(weight), float(single or 0.0)
        scan = 512 if kin[9] > 0 else 0  # tool changes: look this far back for a head's last tool
        W = int(window) if obj == 2 else 0
        self.model = (pts, dwell, tool, np.ascontiguousarray(machine.sep, dtype=np.float64), float(machine.window))
        self.model += (obj, W, kin, scan)
        self.rules = (quantise(pts), np.ascontiguousarray(machine.sep_q), machine.window_q, machine.y_rule == "mean")
        self.active = np.ones(n, dtype=np.bool_)
        order = np.random.default_rng(seed).permutation(n).astype(np.int64)
        self.search = (passes, nbr, self.active, order, self.alpha, self.weight, self.single, obj != 0, True)
        self.cur = np.array([float(T), _closed_travel(P0), self.retime() if obj == 2 else 0.0])

    def f(self, cur=None) -> float:
        """The objective of ``cur`` (default: the plan's): steps * alpha + travel, -gain or seconds."""
        c = self.cur if cur is None else cur
        return float(_objective(self.obj, c[0], c[1], c[2], self.alpha, self.weight, self.n, self.single))

    def retime(self) -> float:
        """Makespan of the whole plan by the compiled model; its centres and table offsets refreshed."""
        S, P, C, Y = self.plan[:4]
        pts, dwell, tool, kin = self.model[0], self.model[1], self.model[2], self.model[7]
        return float(_retime(S, P, self.T, pts, dwell, tool, kin, C, Y))

    def rows(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the plan's steps and positions."""
        return self.plan[0][: self.T].copy(), self.plan[1][: self.T].copy()

    def snapshot(self) -> tuple:
        T = self.T
        return tuple(a[:T].copy() for a in self.plan[:4]) + (
            self.plan[4].copy(),
            self.plan[5].copy(),
            self.cur.copy(),
            T,
        )

    def restore(self, snap: tuple) -> None:
        T = snap[7]
        for a, b in zip(self.plan[:4], snap[:4], strict=True):
            a[:T] = b
        self.plan[4][:], self.plan[5][:], self.cur[:] = snap[4], snap[5], snap[6]
        self.T = T

    def sweep(self, deadline, stop, info) -> tuple[int, bool]:
        """One sweep over every point, in chunks so that the bounds are polled; (moves, interrupted)."""
        start, moves = 0, 0
        while start < self.n:
            start, self.T, ev, mv = _sweep(
                self.plan, self.T, self.cur, self.search, self.model, self.rules, start, _CHUNK
            )
            info["evaluations"] += int(ev)
            moves += int(mv)
            if (deadline is not None and time.perf_counter() > deadline) or (stop is not None and stop()):
                return moves, True
        return moves, False


_CHUNK = 20000  # evaluations between two polls of the time limit and of ``stop``


def _descend(st: _Search, max_sweeps: int, deadline, stop, info: dict) -> tuple:
    """Sweeps until none improves (or a bound bites); returns the best (steps, positions, cur) seen."""
    best = st.rows() + (st.cur.copy(),)
    sweeps = 0
    while sweeps < max_sweeps:
        snap = st.snapshot()
        moves, interrupted = st.sweep(deadline, stop, info)
        sweeps += 1
        if st.obj == 2:  # confirm the estimate: the whole plan re-timed by the same model
            true = st.retime()
            if true > snap[6][2] + 1e-9:
                st.restore(snap)
                info["undone_sweeps"] = info.get("undone_sweeps", 0) + 1
                break
            st.cur[2] = true
        else:
            st.cur[1] = _closed_travel(st.plan[1][: st.T])
        if st.f() < st.f(best[2]):
            best = st.rows() + (st.cur.copy(),)
        info["moves"] += moves
        if interrupted or moves == 0:
            break
    info["sweeps"] += sweeps
    return best


_TWO_OPT_ROWS = 500  # plans of at most this many steps also get 2-opt of their steps (O(T^2) a pass)
_KICK_WORK = 1000  # the iterated search of a plan of N points makes about this / N kicks (none from N > 1000)
_MAX_KICKS = 200


def _bounds_bit(deadline, stop) -> bool:
    return (deadline is not None and time.perf_counter() > deadline) or (stop is not None and stop())


def _two_opt_smooth(st: _Search) -> int:
    """2-opt of the steps, then idle heads re-placed between their new neighbours; the number of reversals."""
    S, P, at, slot = st.plan[0], st.plan[1], st.plan[4], st.plan[5]
    moves = int(_two_opt(S, P, st.T))
    if moves:
        _smooth(S, P, st.T, at, slot, st.model[3], st.model[4])
        st.cur[1] = _closed_travel(P[: st.T])
    return moves


def _local_optimum(st: _Search, max_sweeps: int, deadline, stop, info: dict) -> None:
    """Descent of the point moves and 2-opt of the steps in turn, until neither improves (travel objectives)."""
    while True:
        f0 = st.f()
        st.active[:] = True
        _descend(st, max_sweeps, deadline, stop, info)
        info["two_opt"] = info.get("two_opt", 0) + _two_opt_smooth(st)
        if not st.f() < f0 - 1e-9 * max(1.0, abs(f0)) or _bounds_bit(deadline, stop):
            return


def _kick_once(st: _Search, rng: np.random.Generator) -> None:
    """One or two random perturbations of the plan (see :func:`_kick`), its travel and step count recomputed."""
    S, P, at, slot = st.plan[0], st.plan[1], st.plan[4], st.plan[5]
    pts, sep, window = st.model[0], st.model[3], st.model[4]
    k = S.shape[1]
    for _ in range(int(rng.integers(1, 3))):
        a, b, c = np.sort(rng.integers(0, st.T, 3))
        kind = int(rng.integers(0, 6 if k > 2 else 5))
        h = int(rng.integers(0, 2 * k - 2 if kind == 5 else k))
        st.T = int(_kick(S, P, st.T, kind, int(a), int(b), int(c), h, st.rules, pts, sep, window))
    _smooth(S, P, st.T, at, slot, sep, window)
    st.cur[0], st.cur[1] = float(st.T), _closed_travel(P[: st.T])


def _iterate(st: _Search, kicks: int, seed: int, max_sweeps: int, deadline, stop, info: dict) -> tuple:
    """Iterated local search on a travel objective: kick the best plan, descend, keep the result if better.

    Returns the best (steps, positions, cur).
    """
    rng = np.random.default_rng(seed)
    _local_optimum(st, max_sweeps, deadline, stop, info)
    best = st.snapshot()
    for _ in range(kicks):
        if _bounds_bit(deadline, stop):
            break
        st.restore(best)
        _kick_once(st, rng)
        _local_optimum(st, max_sweeps, deadline, stop, info)
        info["kicks"] = info.get("kicks", 0) + 1
        if st.f() < st.f(best[6]) - 1e-9 * max(1.0, abs(st.f(best[6]))):
            best = st.snapshot()
            info["kicks_improving"] = info.get("kicks_improving", 0) + 1
    st.restore(best)
    return st.rows() + (st.cur.copy(),)


def joint_search(
    points,
    steps,
    positions,
    machine: Machine,
    *,
    objective: str = "steps-then-travel",
    spec=None,
    dwell=None,
    tool=None,
    passes=None,
    weight: float = 0.5,
    single_travel: float | None = None,
    neighbours: int = 8,
    window: int = 3,
    max_sweeps: int = 30,
    time_limit: float | None = None,
    stop=None,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray, dict]:
    """Improve an ordered plan by changing partners and order together.

    Parameters
    ----------
    points
        (N, 2) mm.
    steps, positions
        The ordered plan (T, K) and (T, 2K) (a closed tour); not modified.
    machine
        The one feasibility predicate and spacing table.
    objective
        ``"steps-then-travel"``, ``"gain"`` (needs ``single_travel``) or
        ``"time"`` (needs ``spec``).
    spec, dwell, tool
        For ``"time"``: the :class:`~coverplan.kinematics.MachineSpec`, the
        seconds per point (N,) and each point's tool (N,) (tool changes).
    passes
        (N,) pass of each point; points only move between steps of one pass.
    weight, single_travel
        w and the single-head travel of Eq. 5 (``"gain"``).
    neighbours, window
        Candidate points per point; steps re-timed on either side of a touched step (``"time"``).
    max_sweeps, time_limit, stop
        Bounds: sweeps over all points, seconds, a ``stop() -> bool`` poll.
        The best plan so far is returned when one bites.
    seed
        Order in which the points are visited.

    Returns
    -------
    steps, positions, info
        ``info``: ``moves``, ``sweeps``, ``evaluations``, ``objective_before`` /
        ``objective_after`` (the search's own measure: steps * alpha + travel,
        -gain or seconds), ``seconds``.  Never worse than the input on that measure.
    """
    obj = _check_objective(objective, spec, single_travel)
    t0 = time.perf_counter()
    deadline = None if time_limit is None else t0 + float(time_limit)
    pts = np.ascontiguousarray(points, dtype=np.float64)
    n = pts.shape[0]
    S0 = np.ascontiguousarray(steps, dtype=np.int64)
    P0 = np.ascontiguousarray(positions, dtype=np.float64)
    info = {"moves": 0, "sweeps": 0, "evaluations": 0, "seconds": 0.0}
    if S0.shape[0] < 3 or n < 2:
        return S0.copy(), P0.copy(), info
    coords = pts if obj != 2 else pts / np.array([spec.x.vmax, spec.y.vmax])
    if deadline is not None and deadline - time.perf_counter() < SETUP_S_PER_POINT * n:
        info["seconds"] = time.perf_counter() - t0  # no time for the set-up: the plan as it came
        return S0.copy(), P0.copy(), info
    nbr = _neighbour_table(coords, neighbours, deadline, stop)
    if nbr is None:  # a bound bit before the search could start: the plan as it came
        info["seconds"] = time.perf_counter() - t0
        return S0.copy(), P0.copy(), info
    st = _Search(
        pts,
        S0,
        P0,
        machine,
        obj,
        _kin_vector(spec, machine),
        _per_point(passes, n, np.int64),
        _per_point(dwell, n, np.float64),
        _per_point(tool, n, np.int64),
        nbr,
        weight,
        single_travel,
        window,
        seed,
    )
    info["objective_before"] = st.f()
    S, P, cur = _descend(st, max_sweeps, deadline, stop, info)
    one_pass = passes is None or bool(np.all(st.search[0] == st.search[0][0]))  # kicks and 2-opt mix passes
    if obj != 2 and one_pass and st.T <= _TWO_OPT_ROWS and not _bounds_bit(deadline, stop):
        kicks = min(_MAX_KICKS, _KICK_WORK // n)
        S2, P2, cur2 = _iterate(st, kicks, seed, max_sweeps, deadline, stop, info)
        if st.f(cur2) < st.f(cur):
            S, P, cur = S2, P2, cur2
    info["objective_after"] = st.f(cur)
    info["seconds"] = time.perf_counter() - t0
    return S, P, info
