"""The numba kernels of the joint local search (:mod:`coverplan.order.search` is their driver).

Moves proposed, evaluated and applied on the plan's arrays; 2-opt, kicks and
idle-head smoothing.  Time is judged with the kernels of the compiled time
model, :mod:`coverplan.kinematics.compiled`, and the bit stops with those of
:mod:`coverplan.order._stop_kernels` (``bits``: their bundle, off but for the
time objective with hit limits).
"""

from __future__ import annotations

import numpy as np

from coverplan.jit.compile import njit
from coverplan.kinematics.compiled import _chain_time
from coverplan.machine import row_feasible_q
from coverplan.order._stop_kernels import _stop_delta, _stop_scratch, _stop_span, _stop_update
from coverplan.order.idle import _cheb, _place_idle, _smooth_idle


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
    """Group touched rows into disjoint windows ``[t - W, t + W]``; returns their number.

    The few touched rows are sorted by insertion (numba's ``np.sort`` would
    compile a quicksort into every kernel that evaluates a move).
    """
    ts = touched[:nt].copy()
    for q in range(1, nt):
        v = ts[q]
        u = q - 1
        while u >= 0 and ts[u] > v:
            ts[u + 1] = ts[u]
            u -= 1
        ts[u + 1] = v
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
                m, hl, hr = _emit(S, P, T, lo, hi, none2, none2, rep_S, np.int64(-1), ins_S, pts, sep, window, CS, CP)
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
                d_sec += sign * _chain_time(
                    CS, CP, m, hl, hr, cl, yl, cr, yr, lt, pts, dwell, tool, kin, np.bool_(False), C, Y
                )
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
        m, hl, hr = _emit(S, P, T, lo, hi, none2, none2, dummy, np.int64(-1), dummy[0], pts, sep, window, CS, CP)
        lt = _last_tools(S, lo, tool, scan)
        cl = C[lo - 1] if hl else dummy_c
        yl = Y[lo - 1] if hl else 0.0
        cr = C[hi + 1] if hr else dummy_c
        yr = Y[hi + 1] if hr else 0.0
        _chain_time(CS, CP, m, hl, hr, cl, yl, cr, yr, lt, pts, dwell, tool, kin, np.bool_(True), OC, OY)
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


#: a move that shifts rows copies the plan's tail; 2**this rows copied count as one evaluation (the polls)
_SHIFT_ROWS_PER_EVAL = 6


@njit(cache=True, nogil=True)
def _move_arrays(k):
    """The arrays of one proposed move: (hdr, touched, rem, rep_idx, rep_S, ins_S) (see :func:`_evaluate`)."""
    return (
        np.zeros(3, dtype=np.int64),
        np.empty(4, dtype=np.int64),
        np.full(2, -1, dtype=np.int64),
        np.full(2, -1, dtype=np.int64),
        np.full((2, k), -1, dtype=np.int64),
        np.full(k, -1, dtype=np.int64),
    )


@njit(cache=True, nogil=True)
def _first_move(p, plan, T, cur, f0, search, model, rules, scratch, move, row, bits, bscr):
    """The first move of point ``p`` that improves the objective ``f0`` of the plan, left in ``move``.

    Returns ``(found, c, evaluations, kind, d_steps, d_travel, d_seconds)``; the plan is not changed.
    ``d_seconds`` holds the change of the bit stops (exact) when ``bits`` is on.
    """
    S, at, slot = plan[0], plan[4], plan[5]
    pas, nbr, _, _, alpha, w, single, allow_split, allow_oropt, kind_on, tally = search
    pts, obj = model[0], model[5]
    n_pts = pts.shape[0]
    k = S.shape[1]
    hdr = move[0]
    evals = 0
    i = at[p]
    r = slot[p]
    nb_i = np.int64(0)
    for z in range(k):
        if S[i, z] >= 0:
            nb_i += 1
    for cand in range(nbr.shape[1] + 1):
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
            if not kind_on[kind]:
                continue
            nsub = k if kind == 0 or kind == 7 else (2 * k - 1 if kind == 8 else 1)
            for sub in range(nsub):
                if not _propose(kind, sub, p, c, i, j, r, nb_i, S, T, slot, rules, allow_split, allow_oropt, row, move):
                    continue
                dsteps = hdr[2]
                if obj == 0 and dsteps > 0:
                    continue
                evals += 1
                tally[0, kind] += 1
                d_trav, d_sec = _evaluate(plan, T, move, model, scratch)
                if bits[0]:
                    d_sec += _stop_delta(plan, T, move, model[2], bits, bscr)
                f1 = _objective(obj, cur[0] + dsteps, cur[1] + d_trav, cur[2] + d_sec, alpha, w, n_pts, single)
                if f1 < f0 - 1e-9 * max(1.0, abs(f0)):
                    return True, c, evals, kind, dsteps, d_trav, d_sec
    return False, -1, evals, -1, 0, 0.0, 0.0


@njit(cache=True, nogil=True)
def _sweep(plan, T, cur, search, model, rules, bits, start, max_evals):
    """One pass over the points (from ``order[start]``), applying every improving move found.

    ``plan`` = (S, P, C, Y, at, slot) is changed in place, ``cur`` (3,) =
    (steps, travel, seconds) too; ``search`` = (passes, neighbours, active,
    order, alpha, w, single, allow_split, allow_oropt, kind_on, tally):
    ``kind_on`` (9,) the move kinds tried, ``tally`` (2, 9) counts per kind of
    the moves evaluated and accepted (added to); ``model`` as in
    :func:`_evaluate`; ``rules`` = (quantised points, sep_q, window_q,
    mean rule); ``bits`` the bit stops' bundle (its tables follow every
    move made).  Returns ``(next start, T, evaluations, moves)``; next start
    == len(order) when the sweep is done.
    """
    S, at = plan[0], plan[4]
    active, order, alpha, w, single, tally = search[2], search[3], search[4], search[5], search[6], search[10]
    pts, obj, W = model[0], model[5], model[6]
    n_pts = pts.shape[0]
    k = S.shape[1]
    scratch = _scratch(k, W, S.shape[0])
    bscr = _stop_scratch(k, bits[6].shape[2], S.shape[0] if bits[0] else 1)
    move = _move_arrays(k)
    hdr, touched = move[0], move[1]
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
        i = at[p]
        found, c, ev, kind, dsteps, d_trav, d_sec = _first_move(
            p, plan, T, cur, f0, search, model, rules, scratch, move, row, bits, bscr
        )
        evals += ev
        if not found:
            continue
        j = at[c]
        if hdr[0] >= 0 or move[2][0] >= 0:  # rows shift: the tail is copied, counted as work
            evals += (T - min(i, j)) >> _SHIFT_ROWS_PER_EVAL
        ba, bb, bz, bsh = _stop_span(plan, T, move, model[2], bits, bscr) if bits[0] else (0, 0, 0, 0)
        T_old = T
        T = _apply(plan, T, move, pts, model[3], model[4], scratch[6], scratch[7])
        if bits[0]:
            _stop_update(plan, T, ba, bb, bz, bsh, T_old, model[2], bits, bscr)
        cur[0] += dsteps
        cur[1] += d_trav
        cur[2] += d_sec
        f0 = _objective(obj, cur[0], cur[1], cur[2], alpha, w, n_pts, single)
        moves += 1
        tally[1, kind] += 1
        _wake(S, T, touched, hdr[1], active)
        active[p] = True
        active[c] = True
        if obj == 2:
            touched[0] = at[p]
            touched[1] = at[c]
            touched[2] = min(i, T - 1)
            touched[3] = min(j, T - 1)
            _refresh(plan, T, touched, np.int64(4), model, scratch)
    return idx, T, evals, moves


@njit(cache=True, nogil=True)
def _scan(plan, T, cur, search, model, rules, bits, lo, hi, found):
    """The points ``order[lo:hi]`` looked at on the plan as it is, nothing changed: ``found[idx]`` set where
    point ``order[idx]`` has an improving move; the others lose their ``active`` flag.

    Read-only on the plan, so that stretches of the order can be scanned on
    several threads at once (each its own ``tally``); the moves found are made
    by :func:`_sweep` over those points afterwards.  Returns the evaluations.
    """
    S = plan[0]
    active, order, alpha, w, single = search[2], search[3], search[4], search[5], search[6]
    pts, obj, W = model[0], model[5], model[6]
    k = S.shape[1]
    scratch = _scratch(k, W, 1)
    bscr = _stop_scratch(k, bits[6].shape[2], S.shape[0] if bits[0] else 1)
    move = _move_arrays(k)
    row = np.empty(k, dtype=np.int64)
    evals = 0
    f0 = _objective(obj, cur[0], cur[1], cur[2], alpha, w, pts.shape[0], single)
    for idx in range(lo, hi):
        p = order[idx]
        if not active[p]:
            continue
        ok, _, ev, _, _, _, _ = _first_move(p, plan, T, cur, f0, search, model, rules, scratch, move, row, bits, bscr)
        evals += ev
        if ok:
            found[idx] = True
        else:
            active[p] = False
    return evals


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
