"""The bit stops of the joint search's time objective: numba kernels (:mod:`coverplan.order.search` drives them).

With hit limits a head's bit is changed after so many hits, and each step
with a change stops the machine ``bit_change_s`` seconds, less any tool
change of that step (:func:`coverplan.kinematics.bit_stop_seconds`).  The
changes follow :func:`coverplan.drill.bits.bit_changes`: a walk over the
steps that counts each head's hits on its bit of each tool.  That walk is
the state of this module: for the plan's every row its exit state (each
head's tool and its bit's hits of each limited tool), whether the machine
stops there and for how long, and each head's next tool (the rule lets a
head join a change only when it still works the tool after it).

A move is priced exactly (:func:`_stop_delta`): the changed sequence is
walked from the first row whose state can differ (the move's first row, or
an earlier stop at which a head whose next tool the move changes could join)
until its state agrees with the plan's again after the changed rows -- from
there on both stop alike.  The price costs that walk, K x U work a row: the
changed rows (the move's first to its last), then as many as the two walks
take to agree.  A hit moved along one head's run leaves the counts after it
as they were (the walk ends at once); a hit moved between heads shifts both
heads' counts for the rest of their tool's run, every later stop may move by
a step, and the walk goes on to the end of the group (its pass; the whole
plan when all tools are one group).  Where the two walks differ in their
counts only, that rest is crossed from event to event (:func:`_next_event`:
a stop of the plan, a group's first row, or a higher count reaching its
limit, found by binary search in the tables' counts), the rows between them
stepped over.  No estimate, no cut-off.  An accepted
move updates the tables by the same walk (:func:`_stop_update`; when rows
were removed or added the tables after them move first, as the plan's rows
do), and the whole plan is walked again (:func:`_stop_build`) with every full
re-timing of the search.

Tools are counted by group (the passes, when every tool is drilled in one
pass and the passes follow one another; else one group of all tools): a
group's bits are fresh when the walk enters it, and the tables hold the
counts of the row's group only.

The rule's bundle ``bits`` = (on, lim, loc, grp, consts, wcur, wcnt, wmust,
wstop, wnxt, wgrp, glim): ``lim`` (n_tools,) hit limit of each tool (0:
none), ``loc`` (n_tools,) a limited tool's index among its group's limited
tools (-1: no limit), ``grp`` (n_tools,) its group (0 .. G-1), ``consts`` =
(share, bit_change_s, tool_change, machine-wide tool changes 1.0), ``glim``
(G, U) the limit of each group's limited tools; the tables, per row t:
``wcur`` (cap, K) each head's tool after row t (-1: none yet), ``wcnt``
(cap, K, U) the hits on each head's bit of each limited tool of the row's
group after it, ``wmust`` (cap,) the machine stops at row t, ``wstop``
(cap,) the seconds it adds there, ``wnxt`` (cap, K) the tool of head r's
next busy row at or after t (-1: none), ``wgrp`` (cap,) the row's group.
"""

from __future__ import annotations

import numpy as np

from coverplan.jit.compile import njit


@njit(cache=True, nogil=True)
def _step_tool(row, tool):
    """The tool of a step: its first busy head's (-1: no busy head)."""
    for r in range(row.shape[0]):
        if row[r] >= 0:
            return tool[row[r]]
    return -1


@njit(cache=True, nogil=True)
def _bit_row(row, nxt, tool, bits, cur, cnt, pst):
    """One row of the rule, on the state ``cur`` (K,) and ``cnt`` (K, U) in place.

    ``nxt`` (K,) each head's next tool at or after the row, ``pst`` the tool
    of the step before (-1: none).  Returns ``(stop, seconds, step tool)``.
    """
    lim, loc, grp, consts = bits[1], bits[2], bits[3], bits[4]
    k = row.shape[0]
    st = _step_tool(row, tool)
    if st < 0:
        return False, 0.0, pst
    change = False
    for r in range(k):
        p = row[r]
        if p >= 0:
            tl = tool[p]
            if cur[r] >= 0 and tl != cur[r]:
                change = True
            cur[r] = tl
    if consts[3] > 0.0:  # one tool change changes every head's: the step's tool against the step before
        change = pst >= 0 and st != pst
    g = grp[st]
    if pst < 0 or grp[pst] != g:  # a group entered: its bits are fresh
        cnt[:, :] = 0
    stop = False
    for r in range(k):
        p = row[r]
        if p >= 0:
            tl = cur[r]
            if lim[tl] > 0 and cnt[r, loc[tl]] + 1 > lim[tl]:
                stop = True
    secs = 0.0
    if stop:
        share = consts[0]
        for r in range(k):
            tl = cur[r]
            if tl < 0 or lim[tl] <= 0 or grp[tl] != g:
                continue
            u = loc[tl]
            if row[r] >= 0 and cnt[r, u] + 1 > lim[tl]:
                cnt[r, u] = 0  # must change
            elif nxt[r] == tl and cnt[r, u] >= share * lim[tl]:
                cnt[r, u] = 0  # joins the change: still works this tool after the stop
        secs = max(consts[1] - (consts[2] if change else 0.0), 0.0)
    for r in range(k):
        p = row[r]
        if p >= 0:
            tl = cur[r]
            if lim[tl] > 0:
                cnt[r, loc[tl]] += 1
    return stop, secs, st


@njit(cache=True, nogil=True)
def _entry(S, t, tool, bits, cur, cnt):
    """The state before row ``t`` (the exit state of row ``t - 1``) into ``cur``, ``cnt``; returns its step tool."""
    if t == 0:
        cur[:] = -1
        cnt[:, :] = 0
        return np.int64(-1)
    cur[:] = bits[5][t - 1]
    cnt[:, :] = bits[6][t - 1]
    return _step_tool(S[t - 1], tool)


@njit(cache=True, nogil=True)
def _agrees(cur, cnt, pst, S, t, tool, bits):
    """Whether the state ``cur``, ``cnt`` after a row (step tool ``pst``) is the table's exit state of row ``t``."""
    wcur, wcnt = bits[5], bits[6]
    st = _step_tool(S[t], tool)
    if bits[4][3] > 0.0:
        if pst != st:
            return False
    elif (pst < 0) != (st < 0) or (pst >= 0 and bits[3][pst] != bits[3][st]):
        return False
    for r in range(cur.shape[0]):
        if cur[r] != wcur[t, r]:
            return False
        for u in range(cnt.shape[1]):
            if cnt[r, u] != wcnt[t, r, u]:
                return False
    return True


@njit(cache=True, nogil=True)
def _next_tools(S, hi, lo, T, tool, bits):
    """``wnxt`` of rows ``hi`` down to ``lo`` (from row ``hi + 1``'s); below ``lo`` on while a row's value changes.

    Returns the lowest row written.
    """
    wnxt = bits[9]
    k = S.shape[1]
    t = hi
    while t >= 0:
        same = True
        for r in range(k):
            v = tool[S[t, r]] if S[t, r] >= 0 else (wnxt[t + 1, r] if t + 1 < T else -1)
            if v != wnxt[t, r]:
                same = False
                wnxt[t, r] = v
        if t < lo and same:
            return t + 1
        t -= 1
    return 0


@njit(cache=True, nogil=True)
def _walk(S, T, z, tool, bits, cur, cnt, keep):
    """The tables of rows ``z`` on, from row ``z - 1``'s exit state; past row ``keep`` the walk ends where its state
    agrees with the tables' (left as they are from there).  Returns the change of the stop seconds."""
    wcur, wcnt, wmust, wstop, wnxt, wgrp = bits[5], bits[6], bits[7], bits[8], bits[9], bits[10]
    pst = _entry(S, z, tool, bits, cur, cnt)
    d = 0.0
    for t in range(z, T):
        stop, secs, pst = _bit_row(S[t], wnxt[t], tool, bits, cur, cnt, pst)
        if t > keep and stop == wmust[t] and secs == wstop[t] and _agrees(cur, cnt, pst, S, t, tool, bits):
            break
        d += secs - wstop[t]
        wmust[t] = stop
        wstop[t] = secs
        wcur[t] = cur
        wcnt[t] = cnt
        wgrp[t] = bits[3][pst] if pst >= 0 else -1
    return d


@njit(cache=True, nogil=True)
def _stop_build(S, T, tool, bits, cur, cnt):
    """Every table of the plan's first ``T`` rows walked again; returns the plan's stop seconds."""
    if not bits[0] or T <= 0:
        return 0.0
    _next_tools(S, T - 1, 0, T, tool, bits)
    _walk(S, T, 0, tool, bits, cur, cnt, T)
    return bits[8][:T].sum()


@njit(cache=True, nogil=True)
def _stop_scratch(k, u, cap):
    """Work arrays: the changed rows and their next tools (``cap`` rows), the state (tools, counts), the changed
    rows' first next tools, the heads' rows of their last hit before the changed rows, one row's next tools."""
    return (
        np.empty((cap, k), dtype=np.int64),
        np.empty((cap, k), dtype=np.int64),
        np.empty(k, dtype=np.int64),
        np.empty((k, u), dtype=np.int64),
        np.empty(k, dtype=np.int64),
        np.empty(k, dtype=np.int64),
        np.empty(k, dtype=np.int64),
    )


@njit(cache=True, nogil=True)
def _span(move, T):
    """Rows ``a .. b`` of the plan that ``move`` changes (removed, replaced, and those a new row goes between)."""
    hdr, rem, rep_idx = move[0], move[2], move[3]
    a = T
    b = -1
    for z in range(2):
        if rem[z] >= 0:
            a = min(a, rem[z])
            b = max(b, rem[z])
        if rep_idx[z] >= 0:
            a = min(a, rep_idx[z])
            b = max(b, rep_idx[z])
    if hdr[0] >= 0:
        a = min(a, hdr[0])
        b = max(b, hdr[0] - 1)
    return a, b


@njit(cache=True, nogil=True)
def _changed_rows(S, T, move, a, b, tool, bits, NS, NN):
    """Rows ``a .. b`` with ``move`` applied into ``NS`` and their next tools into ``NN``; returns their number."""
    hdr, rem, rep_idx, rep_S, ins_S = move[0], move[2], move[3], move[4], move[5]
    k = S.shape[1]
    m = 0
    for t in range(a, b + 2):
        if t == hdr[0]:
            NS[m] = ins_S
            m += 1
        if t > b:
            break
        if t == rem[0] or t == rem[1]:
            continue
        if t == rep_idx[0]:
            NS[m] = rep_S[0]
        elif t == rep_idx[1]:
            NS[m] = rep_S[1]
        else:
            NS[m] = S[t]
        m += 1
    wnxt = bits[9]
    for x in range(m - 1, -1, -1):
        for r in range(k):
            if NS[x, r] >= 0:
                NN[x, r] = tool[NS[x, r]]
            elif x + 1 < m:
                NN[x, r] = NN[x + 1, r]
            else:
                NN[x, r] = wnxt[b + 1, r] if b + 1 < T else -1
    return m


@njit(cache=True, nogil=True)
def _first_row(S, T, a, b, m, bits, NN, nxt0, last):
    """The first row whose state the move can change: ``a``, or an earlier stop at which a head idle since
    ``last[r]`` (its last hit before ``a``, -1: none) has another next tool (``nxt0``, the changed rows' first)."""
    wnxt, wmust = bits[9], bits[7]
    k = S.shape[1]
    z = a
    for r in range(k):
        nxt0[r] = NN[0, r] if m > 0 else (wnxt[b + 1, r] if b + 1 < T else -1)
        last[r] = a - 1
        if a == 0 or a >= T or nxt0[r] == wnxt[a, r]:
            continue
        t = a - 1
        while t >= 0 and S[t, r] < 0:
            if wmust[t]:
                z = min(z, t)
            t -= 1
        last[r] = t
    return z


@njit(cache=True, nogil=True)
def _stop_delta(plan, T, move, tool, bits, scr):
    """Exact change of the plan's stop seconds by ``move`` (the plan unchanged; see the module notes)."""
    S = plan[0]
    wstop, wnxt = bits[8], bits[9]
    NS, NN, cur, cnt, nxt, last, row_nxt = scr
    a, b = _span(move, T)
    m = _changed_rows(S, T, move, a, b, tool, bits, NS, NN)
    z = _first_row(S, T, a, b, m, bits, NN, nxt, last)
    pst = _entry(S, z, tool, bits, cur, cnt)
    d = 0.0
    k = S.shape[1]
    for t in range(z, a):  # rows as they are, some heads' next tool changed
        for r in range(k):
            row_nxt[r] = nxt[r] if t > last[r] else wnxt[t, r]
        _, secs, pst = _bit_row(S[t], row_nxt, tool, bits, cur, cnt, pst)
        d += secs - wstop[t]
    for x in range(m):
        _, secs, pst = _bit_row(NS[x], NN[x], tool, bits, cur, cnt, pst)
        d += secs
    for t in range(a, b + 1):
        d -= wstop[t]
    t = b + 1
    while t < T:  # rows as they are, until the state agrees with the plan's
        if _agrees(cur, cnt, pst, S, t - 1, tool, bits):
            break
        e = t
        if _counts_differ_only(cur, pst, S, t - 1, tool, bits):
            e = _next_event(t, T, cnt, bits)
            if e >= T:  # no stop from here on, as in the plan
                break
            if e > t:
                _jump(cur, cnt, t, e, bits)
                pst = _step_tool(S[e - 1], tool)
        _, secs, pst = _bit_row(S[e], wnxt[e], tool, bits, cur, cnt, pst)
        d += secs - wstop[e]
        t = e + 1
    return d


@njit(cache=True, nogil=True)
def _counts_differ_only(cur, pst, S, t, tool, bits):
    """Whether the state (``cur``, step tool ``pst``) after row ``t`` has the tables' tools and group there, the
    step's tool too with machine-wide tool changes: then only the hit counts can differ."""
    wcur, wgrp = bits[5], bits[10]
    for r in range(cur.shape[0]):
        if cur[r] != wcur[t, r]:
            return False
    if pst < 0 or bits[3][pst] != wgrp[t]:
        return False
    return bits[4][3] <= 0.0 or pst == _step_tool(S[t], tool)


@njit(cache=True, nogil=True)
def _next_event(t, T, cnt, bits):
    """The first row from ``t`` at which a walk whose counts ``cnt`` differ from the tables' after row ``t - 1`` (and
    nothing else) can stop otherwise: the plan stops there, a group begins, or a head whose count is higher would
    exceed its bit's limit (``T``: none).

    Up to that row neither walk stops, so the counts of both grow alike: the difference stays, and the plan's
    counts (no change resets them) only grow, so a binary search finds where a higher count first exceeds.
    """
    wcnt, wmust, wgrp, glim = bits[6], bits[7], bits[10], bits[11]
    g = wgrp[t - 1]
    e = t
    while e < T and not wmust[e] and wgrp[e] == g:
        e += 1
    for r in range(cnt.shape[0]):
        for u in range(cnt.shape[1]):
            up = cnt[r, u] - wcnt[t - 1, r, u]
            if up <= 0 or e <= t:
                continue
            over = glim[g, u] - up  # the new walk exceeds where the plan's count, after the row, passes this
            if wcnt[e - 1, r, u] <= over:
                continue
            lo, hi = t, e - 1  # the first row whose count passes ``over``
            while lo < hi:
                mid = (lo + hi) // 2
                if wcnt[mid, r, u] > over:
                    hi = mid
                else:
                    lo = mid + 1
            e = lo
    return e


@njit(cache=True, nogil=True)
def _jump(cur, cnt, t, e, bits):
    """The state before row ``e`` of a walk that differs from the tables' after row ``t - 1`` in its counts only,
    and neither stops nor enters a group in between: the tables' state there with the same difference."""
    wcur, wcnt = bits[5], bits[6]
    for r in range(cnt.shape[0]):
        cur[r] = wcur[e - 1, r]
        for u in range(cnt.shape[1]):
            cnt[r, u] += wcnt[e - 1, r, u] - wcnt[t - 1, r, u]


@njit(cache=True, nogil=True)
def _stop_span(plan, T, move, tool, bits, scr):
    """``(a, b, z, shift)`` of ``move`` on the plan before it is applied (for :func:`_stop_update`)."""
    S = plan[0]
    NS, NN, nxt, last = scr[0], scr[1], scr[4], scr[5]
    a, b = _span(move, T)
    m = _changed_rows(S, T, move, a, b, tool, bits, NS, NN)
    z = _first_row(S, T, a, b, m, bits, NN, nxt, last)
    return a, b, z, m - (b - a + 1)


@njit(cache=True, nogil=True)
def _shift_tail(bits, b, T_old, shift):
    """The table rows after ``b`` moved by ``shift`` rows (a move that removed or added rows)."""
    if shift == 0:
        return
    wcur, wcnt, wmust, wstop, wnxt, wgrp = bits[5], bits[6], bits[7], bits[8], bits[9], bits[10]
    if shift > 0:
        rows = range(T_old - 1, b, -1)
    else:
        rows = range(b + 1, T_old)
    for t in rows:
        wcur[t + shift] = wcur[t]
        wcnt[t + shift] = wcnt[t]
        wmust[t + shift] = wmust[t]
        wstop[t + shift] = wstop[t]
        wnxt[t + shift] = wnxt[t]
        wgrp[t + shift] = wgrp[t]


@njit(cache=True, nogil=True)
def _stop_update(plan, T, a, b, z, shift, T_old, tool, bits, scr):
    """The tables of the plan after a move of :func:`_stop_span`'s ``(a, b, z, shift)``; returns the change of its
    stop seconds (the move's :func:`_stop_delta`)."""
    S = plan[0]
    cur, cnt = scr[2], scr[3]
    wstop = bits[8]
    before = wstop[a : b + 1].sum()  # the changed rows' stops
    _shift_tail(bits, b, T_old, shift)
    hi = b + shift  # the last changed row (a move leaves at least one row of those it changes)
    held = wstop[a : hi + 1].sum()  # what the tables hold there now (the walk counts it as the rows' before)
    _next_tools(S, hi, a, T, tool, bits)
    return _walk(S, T, z, tool, bits, cur, cnt, hi) + held - before
