"""Drilled slots in a plan: each slot's hits by one head in consecutive steps.

A slot (an Excellon ``G85`` slot, or a routed oval hole read as hits, see
:func:`coverplan.io.read.excellon.slot_hits`) is a row of overlapping hits that one
head drills one after the other, in the listed order or reversed (the
contract's ``slots`` block).  This stage runs after the other points are
planned (split, ordering, joint search, time ordering: all of them move
points between steps freely, so the slots' hits are kept out of them):

* **pairs**: two slots of one pass that two neighbouring heads can drill side
  by side, hit ``i`` of one beside hit ``i`` of the other, at every step the
  machine rule allows, are paired greedily (the longest slots first, each
  with the partner that saves the most steps, then the nearest in y); a pair
  takes ``max(len)`` steps instead of ``len_a + len_b``;
* **insertion**: each run (a pair, or a slot on its own) goes into the closed
  tour at its cheapest gap among those its pass allows (passes stay in
  increasing order), forwards or reversed, on the head (or the two
  neighbouring heads) that is cheapest; the heads that do not drill are placed
  by the machine's placement routine (:func:`coverplan.order.idle._place_idle`)
  from where they were at the step before, so every step is feasible.

:func:`split_off_slots` gives the points in no slot, to be planned as always;
:func:`with_slot_runs` maps their plan back to the input's indices and
inserts the slots into a new plan (steps, travel, passes and gain
recomputed); :func:`coverplan.planner.flows.with_slots` puts the two around a
whole flow.  Without slots none of it is used.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from coverplan.io import PointSet
from coverplan.jit.compile import njit
from coverplan.machine import Machine, quantise
from coverplan.metrics import closed_travel
from coverplan.order.idle import _cheb, _place_idle, tuple_positions
from coverplan.plan import PassRecord, Plan
from coverplan.plan.sequence import with_sequence

__all__ = [
    "split_off_slots",
    "with_slot_runs",
    "insert_slots",
    "pair_slots",
    "slot_summary_rows",
]


@njit(cache=True, nogil=True)
def _run_rows(start, block, busy, reverse, sep, window):
    """The positions of ``block``'s rows (reversed when ``reverse``), idle heads placed from ``start`` on."""
    n = block.shape[0]
    out = np.empty_like(block)
    prev = start.copy()
    for i in range(n):
        j = n - 1 - i if reverse else i
        out[i] = block[j]
        _place_idle(out[i], busy[j], prev, sep, window)
        prev = out[i]
    return out


@njit(cache=True, nogil=True)
def _gap_costs(pos, allowed, block, busy, sep, window):
    """Added closed-tour travel of inserting ``block`` after each step ``t`` (forwards, reversed); inf where not allowed."""
    t_n = pos.shape[0]
    n = block.shape[0]
    fwd = np.full(t_n, np.inf)
    rev = np.full(t_n, np.inf)
    row = np.empty(pos.shape[1])
    prev = np.empty(pos.shape[1])
    for t in range(t_n):
        if not allowed[t]:
            continue
        q = t + 1 if t + 1 < t_n else 0
        base = _cheb(pos[t], pos[q])
        for d in range(2):
            prev[:] = pos[t]
            c = 0.0
            for i in range(n):
                j = n - 1 - i if d == 1 else i
                row[:] = block[j]
                _place_idle(row, busy[j], prev, sep, window)
                c += _cheb(prev, row)
                prev[:] = row
            c += _cheb(prev, pos[q]) - base
            if d == 0:
                fwd[t] = c
            else:
                rev[t] = c
    return fwd, rev


def _allowed_gaps(step_pass, q, t_n: int) -> np.ndarray:
    """Gaps (after step t) where a run of pass ``q`` may go: passes stay in increasing order."""
    if step_pass is None or t_n == 0:
        return np.ones(t_n, dtype=np.bool_)
    sp = np.asarray(step_pass, dtype=np.int64)
    nxt = np.roll(sp, -1)
    ok = (sp <= q) & (q <= nxt)
    ok[-1] = q >= sp[-1] or q <= sp[0]
    return ok


def _lanes_block(xy: np.ndarray, lanes, k: int):
    """Steps, busy mask and positions (idle entries 0) of slots drilled side by side: lanes of (head, hits)."""
    n = max(len(h) for _, h in lanes)
    steps = np.full((n, k), -1, dtype=np.int64)
    for r, hits in lanes:
        steps[: len(hits), r] = hits
    busy = steps >= 0
    block = np.zeros((n, 2 * k), dtype=np.float64)
    idx = np.where(busy, steps, 0)
    block[:, 0::2] = np.where(busy, xy[idx, 0], 0.0)
    block[:, 1::2] = np.where(busy, xy[idx, 1], 0.0)
    return steps, busy, block


def _side_by_side(xy: np.ndarray, left, right, machine: Machine) -> bool:
    """Hit i of ``left`` and hit i of ``right`` can be drilled together by neighbouring heads, for every i."""
    m = min(len(left), len(right))
    a = quantise(xy[np.asarray(left[:m])])
    b = quantise(xy[np.asarray(right[:m])])
    return bool(((b[:, 0] - a[:, 0]) >= machine.gap_q).all() and (np.abs(b[:, 1] - a[:, 1]) <= machine.window_q).all())


def pair_slots(xy: np.ndarray, slots: list, slot_pass, machine: Machine) -> list:
    """Greedy pairs of slots two neighbouring heads can drill side by side.

    Returns
    -------
    list
        Runs in the slots' order: ``[(i,), ...]`` for a slot on its own,
        ``(i, j, left, right)`` for slots ``i`` and ``j`` drilled together,
        ``left`` and ``right`` their hits (each in its own order or reversed)
        on the left and the right head.
    """
    s_n = len(slots)
    if machine.heads < 2 or s_n < 2:
        return [(i,) for i in range(s_n)]
    xy = np.asarray(xy, dtype=np.float64)
    lo = np.array([xy[s].min(axis=0) for s in slots])
    hi = np.array([xy[s].max(axis=0) for s in slots])
    mid = 0.5 * (lo + hi)
    length = np.array([len(s) for s in slots])
    sp = np.asarray(slot_pass, dtype=np.int64)
    gap, window = machine.gap, machine.window
    partner: dict[int, tuple] = {}
    for i in sorted(range(s_n), key=lambda i: (-length[i], i)):
        if i in partner:
            continue
        # necessary for either side: some hit of one at least gap right of a hit of the other, y ranges close
        ok = (sp == sp[i]) & (
            np.abs(mid[:, 1] - mid[i, 1]) <= window + 0.5 * (hi[:, 1] - lo[:, 1] + hi[i, 1] - lo[i, 1])
        )
        ok &= (hi[:, 0] - lo[i, 0] >= gap - 1e-9) | (hi[i, 0] - lo[:, 0] >= gap - 1e-9)
        ok[i] = False
        best = None
        for j in np.flatnonzero(ok).tolist():
            if j in partner:
                continue
            for a, b in ((i, j), (j, i)):
                found = None
                for ra in (False, True):
                    for rb in (False, True):
                        left = slots[a][::-1] if ra else list(slots[a])
                        right = slots[b][::-1] if rb else list(slots[b])
                        if _side_by_side(xy, left, right, machine):
                            found = (left, right)
                            break
                    if found:
                        break
                if found:
                    key = (-min(length[i], length[j]), abs(mid[j, 1] - mid[i, 1]), j)
                    if best is None or key < best[0]:
                        best = (key, j, a == i, found)
                    break
        if best is not None:
            _, j, i_left, (left, right) = best
            partner[i] = (j, i_left, left, right)
            partner[j] = (i,)
    runs = []
    for i in range(s_n):
        got = partner.get(i)
        if got is None:
            runs.append((i,))
        elif len(got) == 4:
            j, _, left, right = got
            runs.append((i, j, left, right))
    return runs


def insert_slots(steps, positions, step_pass, xy, slots, slot_pass, machine: Machine, *, pairs: bool = True):
    """Insert every slot's run of hits into a closed tour of steps.

    Parameters
    ----------
    steps, positions
        ``(T, K)`` and ``(T, 2K)``: the plan of the other points (T may be 0).
    step_pass
        ``(T,)`` pass of each step, or None for a plan of one pass.
    xy
        ``(N, 2)`` all points.
    slots
        Each slot's hits (point indices) in drilling order.
    slot_pass
        Pass of each slot (ignored when ``step_pass`` is None).
    pairs
        Drill two slots side by side where the machine allows (:func:`pair_slots`).

    Returns
    -------
    tuple
        ``(steps, positions, step_pass)`` with every slot's hits in
        consecutive steps of one head (``step_pass`` None when given None).
    """
    k = machine.heads
    xy = np.asarray(xy, dtype=np.float64)
    sep = np.ascontiguousarray(machine.sep, dtype=np.float64)
    window = float(machine.window)
    S = np.asarray(steps, dtype=np.int64).reshape(-1, k)
    P = np.asarray(positions, dtype=np.float64).reshape(-1, 2 * k)
    has_pass = step_pass is not None
    SP = np.asarray(step_pass, dtype=np.int64).reshape(-1) if has_pass else None
    slot_pass = np.zeros(len(slots), dtype=np.int64) if slot_pass is None else np.asarray(slot_pass, dtype=np.int64)
    runs = pair_slots(xy, slots, slot_pass, machine) if pairs else [(i,) for i in range(len(slots))]
    run_of = np.full(S.shape[0], -1, dtype=np.int64)  # the run each step belongs to (-1: none)
    for n_run, run in enumerate(runs):
        q = int(slot_pass[run[0]])
        if len(run) == 1:
            cands = [_lanes_block(xy, [(r, list(slots[run[0]]))], k) for r in range(k)]
        else:
            left, right = run[2], run[3]
            cands = [_lanes_block(xy, [(r, left), (r + 1, right)], k) for r in range(k - 1)]
        t_n = S.shape[0]
        if t_n == 0:
            st, _, _ = cands[0]
            S = st
            P = tuple_positions(xy, st, sep, window)
            SP = np.full(st.shape[0], q, dtype=np.int64) if has_pass else None
            run_of = np.full(st.shape[0], n_run, dtype=np.int64)
            continue
        allowed = _allowed_gaps(SP, q, t_n)
        inside = (run_of >= 0) & (run_of == np.roll(run_of, -1))
        inside[-1] = False  # the tour's wrap gap: appended or prepended, no run is split
        allowed &= ~inside  # never inside another run
        best = None
        for c, (_, busy, block) in enumerate(cands):
            fwd, rev = _gap_costs(P, allowed, block, busy, sep, window)
            for d, costs in ((0, fwd), (1, rev)):
                t = int(np.argmin(costs))
                if best is None or costs[t] < best[0] - 1e-12:
                    best = (float(costs[t]), c, d, t)
        _, c, d, t = best
        st, busy, block = cands[c]
        rows = _run_rows(P[t].copy(), block, busy, d == 1, sep, window)
        st = st[::-1] if d == 1 else st
        # the wrap gap of a tour whose last pass is later than the run's: the run opens the tour
        at = 0 if has_pass and t == t_n - 1 and q < SP[-1] else t + 1
        S = np.concatenate([S[:at], st, S[at:]])
        run_of = np.concatenate([run_of[:at], np.full(st.shape[0], n_run, dtype=np.int64), run_of[at:]])
        P = np.concatenate([P[:at], rows, P[at:]])
        if has_pass:
            SP = np.concatenate([SP[:at], np.full(st.shape[0], q, dtype=np.int64), SP[at:]])
    return np.ascontiguousarray(S), np.ascontiguousarray(P), SP


def _insert_in_order(order: np.ndarray, xy: np.ndarray, slots, slot_pass, point_pass) -> np.ndarray:
    """A single-head order with each slot's hits inserted as a run at its cheapest place (passes kept in order)."""
    order = [int(i) for i in order]
    for s, q in zip(slots, slot_pass, strict=True):
        s = list(s)
        if not order:
            order = s
            continue
        a = xy[np.asarray(order)]
        b = np.roll(a, -1, axis=0)
        base = np.abs(a - b).max(axis=1)
        first, last = xy[s[0]], xy[s[-1]]
        fwd = np.abs(a - first).max(axis=1) + np.abs(b - last).max(axis=1) - base
        rev = np.abs(a - last).max(axis=1) + np.abs(b - first).max(axis=1) - base
        pp = point_pass[np.asarray(order)]
        ok = _allowed_gaps(pp, int(q), len(order))
        fwd[~ok] = np.inf
        rev[~ok] = np.inf
        t_f, t_r = int(np.argmin(fwd)), int(np.argmin(rev))
        t, run = (t_f, s) if fwd[t_f] <= rev[t_r] else (t_r, s[::-1])
        at = 0 if (t == len(order) - 1 and int(q) < pp[-1]) else t + 1
        order[at:at] = run
    return np.asarray(order, dtype=np.int64)


def split_off_slots(ps, passes):
    """The points of ``ps`` in no slot, to be planned as always: ``(sub, sub_passes, keep)``.

    ``sub`` is a :class:`~coverplan.io.PointSet` of those points (None when
    every point is a slot's hit), ``keep`` their indices in ``ps``, and
    ``sub_passes`` their passes numbered 0.. in the same order (None for one
    pass).  ``passes``: ``(N,)`` pass of each point of ``ps``, or None.
    """
    n = len(ps)
    in_slot = np.zeros(n, dtype=bool)
    for s in ps.slots:
        in_slot[list(map(int, s))] = True
    keep = np.flatnonzero(~in_slot)
    if not keep.size:
        return None, None, keep
    sub_passes = None
    if passes is not None:
        _, sub_passes = np.unique(np.asarray(passes, dtype=np.int64).reshape(-1)[keep], return_inverse=True)
        sub_passes = sub_passes.astype(np.int64) if np.unique(sub_passes).size > 1 else None
    sub = PointSet(
        xy=np.ascontiguousarray(np.asarray(ps.xy, dtype=np.float64)[keep]),
        tool=np.asarray(ps.tool, dtype=np.int64)[keep],
        tools=ps.tools,
        dwell=None if ps.dwell is None else np.asarray(ps.dwell)[keep],
        source=ps.source,
        fmt=ps.fmt,
        meta=ps.meta,
    )
    return sub, sub_passes, keep


def with_slot_runs(ps, machine: Machine, passes, others, keep, *, weight: float):
    """A new plan of all of ``ps``: the plan ``others`` of the points ``keep`` with each slot's run inserted.

    Parameters
    ----------
    ps
        The :class:`~coverplan.io.PointSet`, with ``slots``.
    machine
        The machine.
    passes
        ``(N,)`` pass of each point of ``ps``, or None.
    others
        The :class:`~coverplan.plan.Plan` of the points in no slot (indices
        into ``ps[keep]``, as :func:`split_off_slots` gave them), or None when
        there are none; it is not changed.
    keep
        The indices in ``ps`` of the points ``others`` plans.
    weight
        ``w`` of Eq. 5, the run's parameter.

    Returns
    -------
    Plan
        For all of ``ps``'s points, with ``slots`` set; steps, travel,
        passes, single-head travel and gain recomputed.
    """
    n = len(ps)
    xy = np.asarray(ps.xy, dtype=np.float64)
    slots = [list(map(int, s)) for s in ps.slots]
    full_pass = None if passes is None else np.asarray(passes, dtype=np.int64).reshape(-1)
    keep = np.asarray(keep, dtype=np.int64)
    if others is not None:
        steps = np.where(others.steps >= 0, keep[np.maximum(others.steps, 0)], -1)
        single = None if others.single_order is None else keep[others.single_order]
        p = replace(others, metrics=replace(others.metrics))
    else:
        k = machine.heads
        p = Plan(machine=machine, n_points=0, steps=np.zeros((0, k), dtype=np.int64), positions=np.zeros((0, 2 * k)))
        steps, single = p.steps, None
    step_pass = None if full_pass is None else full_pass[steps.max(axis=1)]
    slot_pass = None if full_pass is None else np.array([full_pass[s[0]] for s in slots], dtype=np.int64)
    S, P, SP = insert_slots(steps, p.positions, step_pass, xy, slots, slot_pass, machine)
    met = replace(p.metrics)
    changes = {"n_points": n, "slots": slots}
    if isinstance(p.input, dict) and p.input.get("points") == len(keep):
        changes["input"] = dict(p.input, points=n)
    if full_pass is not None:
        changes["step_pass"] = SP
        changes["passes"] = [
            PassRecord(
                int(q),
                int((full_pass == q).sum()),
                int((SP == q).sum()),
                int(((S >= 0).all(axis=1) & (SP == q)).sum()),
            )
            for q in np.unique(full_pass).tolist()
        ]
    if single is not None:
        pp = full_pass if full_pass is not None else np.zeros(n, dtype=np.int64)
        single = _insert_in_order(single, xy, slots, pp[[s[0] for s in slots]], pp)
        met.single_robot_travel = closed_travel(xy[single])
    changes["single_order"] = single
    return with_sequence(p, S, P, full_pass, weight, metrics=met, **changes)


def slot_summary_rows(plan) -> list[tuple[str, str]]:
    """Summary rows about the plan's slots and what the reader left out (none for a plan without either)."""
    rows = []
    if plan.slots:
        busy = (plan.steps >= 0).sum(axis=1)
        t_of = np.full(plan.n_points, -1, dtype=np.int64)
        tt, hh = np.nonzero(plan.steps >= 0)
        t_of[plan.steps[tt, hh]] = tt
        together = sum(int((busy[t_of[np.asarray(s)]] > 1).all()) for s in plan.slots)
        hits = sum(len(s) for s in plan.slots)
        cusp = plan.input.get("slot_cusp")
        rows.append(
            (
                "slots",
                f"{len(plan.slots)} as {hits} hits"
                + (f" (cusp {cusp:g} mm)" if isinstance(cusp, (int, float)) else "")
                + f", {together} beside another head's work",
            )
        )
    left = plan.input.get("left_out") or []
    if left:
        rows.append(("left out", f"{len(left)} rout{'' if len(left) == 1 else 's'} (--skip-routes), e.g. {left[0]}"))
    return rows
