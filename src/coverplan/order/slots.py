"""Drilled slots in a plan: each slot's hits by one head in consecutive steps, near-linear, under a clock.

A slot (an Excellon ``G85`` slot, or a routed oval hole read as hits, see
:func:`coverplan.io.read.excellon.slot_hits`) is a row of overlapping hits that one
head drills one after the other, in the listed order or reversed (the
contract's ``slots`` block, whose rules :func:`coverplan.plan.check_plan`
checks).  This stage runs after the other points are planned (split,
ordering, joint search, time ordering: all of them move points between steps
freely, so the slots' hits are kept out of them), in three parts:

* **pairs** (:func:`pair_slots`): two slots of one pass that two neighbouring
  heads can drill side by side, hit ``i`` of one beside hit ``i`` of the
  other, at every step (the machine's predicate
  :func:`coverplan.machine.row_feasible_q`), are paired greedily: the
  longest slots first, each with the partner of the longest common length,
  then the nearest in y.  The partners tried are the slots nearest to where
  a neighbouring head stands (``s_min`` to either side) and nearest in
  length: a KD-tree of the slots' midpoints and lengths (Chebyshev; x counted
  at a tenth, a hit of length as 8 mm), 16 to each side, then 32 for the
  slots left alone.  A pair takes ``max(len)`` steps instead of
  ``len_a + len_b``.
* **insertion** (:func:`insert_slots`): each run (a pair, or a slot on its
  own) goes into the closed tour at the cheapest gap beside the elements of
  its pass nearest to its ends (a grid of the tour's poses per head, the
  runs inserted before included), forwards or reversed, on the head (or the
  two neighbouring heads) that is cheapest; the passes stay in increasing
  order, no run goes inside another, and the heads that do not drill are
  placed by the machine's placement routine from the step before.
* **beside other heads** (the ``fill`` step of :func:`insert_slots`): in the
  steps of a run, a head that would idle takes the point of a step where one
  head works alone (of the same pass, among those nearest to where the idle
  head is) when the step stays feasible, and that step goes away: one step
  fewer for each, the slot's hits still consecutive on its head and in order.
  A point is moved when the travel it adds is at most what a step is worth
  on the objective (``worth`` mm: any for fewest steps first, none for time).

Costs: O(S log S) for the pairs and O(R K^2 + H K) for the insertion of R
runs with H hits in all; the parts poll a :class:`~coverplan.clock.Clock`
(its deadline and the stop) between chunks of work.  When the time is up the
pairing ends, the runs still to go in are inserted by the quick rule (beside
the nearest element of one end, on the first head) and no more points are
moved, so the plan is always complete and valid.

:func:`split_off_slots` gives the points in no slot, to be planned as always;
:func:`with_slot_runs` maps their plan back to the input's indices and
inserts the slots into a new plan (steps, travel, passes and gain recomputed
by :func:`coverplan.plan.sequence.with_sequence`);
:func:`coverplan.planner.flows.with_slots` puts the two around a whole flow.
Without slots none of it is used.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy.spatial import cKDTree

from coverplan.clock import Clock
from coverplan.io import PointSet
from coverplan.jit.compile import cached
from coverplan.machine import Machine, quantise
from coverplan.metrics import closed_travel
from coverplan.order import _slot_kernels as _k
from coverplan.order.idle import tuple_positions
from coverplan.plan import PassRecord, Plan
from coverplan.plan.sequence import with_sequence

__all__ = [
    "compile_kernels",
    "insert_slots",
    "pair_slots",
    "slot_summary_rows",
    "split_off_slots",
    "with_slot_runs",
]

#: Partners tried for a slot on each side (nearest to where a neighbouring head stands).
PAIR_CANDIDATES = 16
#: x counts at this part of y when the partners nearest to a neighbouring head are looked for.
PAIR_X_WEIGHT = 0.1
#: A hit of length counts as this many mm of y then (the longest common length is what a pair saves).
PAIR_LENGTH_WEIGHT = 8.0
#: Slots paired, runs inserted and run rows filled between two looks at the clock.
CHUNK_SLOTS = 256
CHUNK_RUNS = 128
CHUNK_ROWS = 8192
#: Base steps tried for a pair run at each of its ends (nearest on both its heads).
PAIR_NEAR_STEPS = 8


class _Runs:
    """The runs of a set of slots: ``table`` (R, 9) rows ``[lanes, a_start, a_len, a_rev, b_start, b_len, b_rev,
    n_rows, pass]`` over the flat ``hits`` (point indices of every slot, slot after slot)."""

    def __init__(self, slots, slot_pass) -> None:
        self.length = np.array([len(s) for s in slots], dtype=np.int64)
        self.start = np.concatenate([[0], np.cumsum(self.length)[:-1]]).astype(np.int64) if len(slots) else self.length
        self.hits = (
            np.concatenate([np.asarray(s, dtype=np.int64) for s in slots]) if len(slots) else np.zeros(0, np.int64)
        )
        self.slot_pass = (
            np.zeros(len(slots), dtype=np.int64) if slot_pass is None else np.asarray(slot_pass, dtype=np.int64)
        )
        self.table = np.zeros((0, 9), dtype=np.int64)

    def alone(self) -> None:
        """Every slot a run of its own."""
        self.table = self._single(np.arange(self.length.size))

    def _single(self, idx: np.ndarray) -> np.ndarray:
        t = np.zeros((idx.size, 9), dtype=np.int64)
        t[:, 0] = 1
        t[:, 1] = self.start[idx]
        t[:, 2] = self.length[idx]
        t[:, 7] = self.length[idx]
        t[:, 8] = self.slot_pass[idx]
        return t

    def paired(self, mate: np.ndarray, rec: np.ndarray) -> None:
        """Runs of the pairs (``rec``: the slot that records a pair, :func:`_k._pair_greedy`) and the lone slots,
        in the slots' order."""
        alone = mate < 0
        rows = np.flatnonzero(alone | (rec[:, 0] >= 0))
        t = self._single(rows)
        two = ~alone[rows]
        a, b = rec[rows[two], 0], rec[rows[two], 1]
        t[two, 0] = 2
        t[two, 1], t[two, 2], t[two, 3] = self.start[a], self.length[a], rec[rows[two], 2]
        t[two, 4], t[two, 5], t[two, 6] = self.start[b], self.length[b], rec[rows[two], 3]
        t[two, 7] = np.maximum(self.length[a], self.length[b])
        self.table = t


def _clock_over(clock: Clock | None) -> bool:
    return clock is not None and clock.over()


def _pairs(xy: np.ndarray, runs: _Runs, machine: Machine, clock: Clock | None):
    """``(mate, rec)`` of :func:`_k._pair_greedy` over all slots, pass by pass; stops pairing when the clock is over.

    Two rounds: every slot with its :data:`PAIR_CANDIDATES` nearest to each
    side, then the slots left alone with twice as many among the others left.
    """
    s_n = runs.length.size
    mate = np.full(s_n, -1, dtype=np.int64)
    rec = np.full((s_n, 4), -1, dtype=np.int64)
    if machine.heads < 2 or s_n < 2 or _clock_over(clock):
        return mate, rec
    lo = np.minimum.reduceat(xy[runs.hits], runs.start, axis=0)
    hi = np.maximum.reduceat(xy[runs.hits], runs.start, axis=0)
    mid = 0.5 * (lo + hi)
    q = quantise(xy)
    sep2 = np.ascontiguousarray(machine.sep_q[:2], dtype=np.int64)
    mid_y = np.ascontiguousarray(mid[:, 1])
    for k in (PAIR_CANDIDATES, 2 * PAIR_CANDIDATES):
        if _clock_over(clock):
            break
        active = np.flatnonzero(mate < 0)
        cand_ptr, cand = _pair_candidates(mid, runs.length, runs.slot_pass, active, k, float(machine.s_min), s_n)
        order = active[np.lexsort((active, -runs.length[active]))].astype(np.int64)
        for a in range(0, order.size, CHUNK_SLOTS):
            if _clock_over(clock):
                return mate, rec
            _k._pair_greedy(
                order, a, min(order.size, a + CHUNK_SLOTS), cand_ptr, cand, q, runs.hits, runs.start, runs.length,
                mid_y, sep2, int(machine.window_q), mate, rec,
            )  # fmt: skip
    return mate, rec


def _pair_candidates(mid, length, slot_pass, active: np.ndarray, k: int, off: float, s_n: int):
    """Candidate partners (CSR over all ``s_n`` slots) of the ``active`` slots: the ``k`` active slots of their pass
    nearest to ``off`` mm to either side and of the nearest length (a KD-tree of the midpoints and the lengths,
    Chebyshev, x at :data:`PAIR_X_WEIGHT`, a hit at :data:`PAIR_LENGTH_WEIGHT` mm)."""

    per = np.zeros(s_n, dtype=np.int64)
    blocks = []
    for qp in np.unique(slot_pass[active]).tolist():
        idx = active[slot_pass[active] == qp]
        if idx.size < 2:
            continue
        lam = PAIR_LENGTH_WEIGHT * length[idx]
        tree = cKDTree(np.column_stack([PAIR_X_WEIGHT * mid[idx, 0], mid[idx, 1], lam]))
        kk = min(k, idx.size)
        near = []
        for side in (1.0, -1.0):
            targets = np.column_stack([PAIR_X_WEIGHT * (mid[idx, 0] + side * off), mid[idx, 1], lam])
            _, nb = tree.query(targets, k=kk, p=np.inf)
            near.append(idx[np.asarray(nb).reshape(idx.size, kk)])
        blocks.append((idx, np.hstack(near)))
        per[idx] = 2 * kk
    cand_ptr = np.concatenate([[0], np.cumsum(per)]).astype(np.int64)
    cand = np.empty(int(cand_ptr[-1]), dtype=np.int64)
    for idx, near in blocks:  # each block's rows go to its slots' places, in one scatter
        cols = np.arange(near.shape[1])
        cand[(cand_ptr[idx][:, None] + cols[None, :]).reshape(-1)] = near.reshape(-1)
    return cand_ptr, cand


def pair_slots(xy: np.ndarray, slots: list, slot_pass, machine: Machine, clock: Clock | None = None) -> list:
    """Greedy pairs of slots two neighbouring heads can drill side by side (see the module's notes).

    Returns
    -------
    list
        Runs in the slots' order: ``(i,)`` for a slot on its own,
        ``(i, j, left, right)`` for slots ``i`` and ``j`` drilled together,
        ``left`` and ``right`` their hits (each in its own order or reversed)
        on the left and the right head.
    """
    xy = np.asarray(xy, dtype=np.float64)
    runs = _Runs(slots, slot_pass)
    mate, rec = _pairs(xy, runs, machine, clock)
    out = []
    for i in range(len(slots)):
        if mate[i] < 0:
            out.append((i,))
        elif rec[i, 0] >= 0:
            a, b = int(rec[i, 0]), int(rec[i, 1])
            left = list(slots[a])[::-1] if rec[i, 2] else list(slots[a])
            right = list(slots[b])[::-1] if rec[i, 3] else list(slots[b])
            out.append((i, int(mate[i]), left, right))
    return out


def _grid_geometry(xs: list, ys: np.ndarray, entries: int):
    """``geo`` (one ``[x0, y0, side]`` a head), ``gx``, ``gy``: about one entry a cell over the boxes of ``xs``, ``ys``."""
    y0, y1 = float(ys.min()), float(ys.max())
    x0 = [float(x.min()) for x in xs]
    span = max(float(x.max()) - a for x, a in zip(xs, x0, strict=True))
    wy = y1 - y0
    entries = max(1, int(entries))
    area = span * wy
    side = math.sqrt(area / entries) if area > 0 else max(span, wy) / entries
    side = max(side, 1e-4)
    while True:
        gx, gy = int(span / side) + 1, int(wy / side) + 1
        if gx * gy <= 4 * entries + 64:
            break
        side *= 1.5
    geo = np.array([[a, y0, side] for a in x0], dtype=np.float64)
    return geo, gx, gy


def _near_pairs(xy, runs: _Runs, js: np.ndarray, mine: np.ndarray, base_pos: np.ndarray, k: int) -> np.ndarray:
    """``(R, K - 1, 2 * PAIR_NEAR_STEPS)``: for each pair run among ``js`` and each left head ``c``, the base steps
    ``mine`` nearest to its first and to its last row on heads ``c`` and ``c + 1`` at once (a KD-tree of their
    poses on those heads, Chebyshev); -1 elsewhere.  The grids of one head each miss them: a pair's cost is the
    worse of its two heads'."""
    table = runs.table
    out = np.full((table.shape[0], max(k - 1, 1), 2 * PAIR_NEAR_STEPS), -1, dtype=np.int64)
    pj = js[table[js, 0] == 2]
    if not pj.size or not mine.size or k < 2:
        return out
    t = table[pj]
    n = t[:, 7]

    def hit(start, length, rev, i):  # hit i of a lane, its last one past its end
        i = np.minimum(i, length - 1)
        return runs.hits[start + np.where(rev != 0, length - 1 - i, i)]

    rows = []
    for i in (np.zeros_like(n), n - 1):
        a, b = hit(t[:, 1], t[:, 2], t[:, 3], i), hit(t[:, 4], t[:, 5], t[:, 6], i)
        rows.append(np.column_stack([xy[a], xy[b]]))
    nb = min(PAIR_NEAR_STEPS, mine.size)
    for c in range(k - 1):
        tree = cKDTree(base_pos[mine][:, 2 * c : 2 * c + 4])
        for side, row in enumerate(rows):
            _, idx = tree.query(row, k=nb, p=np.inf)
            out[pj, c, side * PAIR_NEAR_STEPS : side * PAIR_NEAR_STEPS + nb] = mine[
                np.asarray(idx).reshape(pj.size, nb)
            ]
    return out


class _Tour:
    """The closed tour the runs go into (the base steps, then the runs, linked in a circle), with the grids of
    the pass whose runs go in now: the state of :func:`_k._insert_runs` (see its module's notes)."""

    def __init__(self, xy, runs: _Runs, base_steps, base_pos, base_pass, machine: Machine) -> None:
        k = machine.heads
        t_n, r_n = int(base_steps.shape[0]), int(runs.table.shape[0])
        self.xy, self.runs, self.k, self.t_n = xy, runs, k, t_n
        self.base_steps, self.base_pos, self.base_pass = base_steps, base_pos, base_pass
        self.sep = np.ascontiguousarray(machine.sep, dtype=np.float64)
        self.window = float(machine.window)
        nxt = np.empty(t_n + r_n, dtype=np.int64)
        prv = np.empty(t_n + r_n, dtype=np.int64)
        ends = np.array([-1, -1], dtype=np.int64)
        if t_n:
            nxt[:t_n] = (np.arange(t_n) + 1) % t_n
            prv[:t_n] = (np.arange(t_n) - 1) % t_n
            ends[:] = (0, t_n - 1)
        elem_pass = np.zeros(t_n + r_n, dtype=np.int64)
        elem_pass[:t_n] = base_pass
        self.run = (xy, runs.hits, runs.table, self.sep, self.window)
        self.els = (t_n, base_pos, np.zeros((r_n, 2 * k)), np.zeros((r_n, 2 * k)))
        self.tour = (nxt, prv, ends, elem_pass, np.array([-1, -1], dtype=np.int64), np.full((r_n, 2), -1, np.int64))
        self.grid = None

    def open_pass(self, q: int) -> np.ndarray:
        """The runs of pass ``q`` (in their order), with the grids of that pass's elements made for them."""
        xy, runs, k, base_pos, base_pass = self.xy, self.runs, self.k, self.base_pos, self.base_pass
        nxt, prv, ends, _, anchor, _ = self.tour
        table = runs.table
        js = np.flatnonzero(table[:, 8] == q).astype(np.int64)
        mine = np.flatnonzero(base_pass == q).astype(np.int64)
        pts = xy[runs.hits[np.repeat(runs.slot_pass == q, runs.length)]]  # the hits of the pass's slots
        xs = [np.concatenate([pts[:, 0], base_pos[mine, 2 * h]]) for h in range(k)]
        ys = np.concatenate([pts[:, 1], base_pos[mine, 1::2].reshape(-1)])
        n_entries = mine.size + 2 * js.size
        geo, gx, gy = _grid_geometry(xs, ys, n_entries)
        first = np.full((k, gx * gy), -1, dtype=np.int64)
        nexts = np.empty((k, n_entries), dtype=np.int64)
        ex = np.empty((k, n_entries))
        ey = np.empty((k, n_entries))
        codes = np.empty(n_entries, dtype=np.int64)
        n_codes = np.zeros(1, dtype=np.int64)
        _k._grid_base(mine, base_pos, first, nexts, ex, ey, codes, n_codes, geo, gx, gy)
        anchor[0] = -1
        if mine.size:
            anchor[0] = mine[-1]
        elif ends[0] >= 0:  # the pass's place: before the first step of a later pass, else at the end
            later = int(np.searchsorted(base_pass, q, side="right")) if self.t_n else 0
            anchor[0] = prv[later] if later < self.t_n else ends[1]
        near_pairs = _near_pairs(xy, runs, js, mine, base_pos, k)
        self.grid = (first, nexts, ex, ey, codes, n_codes, geo, gx, gy, near_pairs)
        return js

    def insert(self, js: np.ndarray, lo: int, hi: int, quick: bool) -> None:
        """The runs ``js[lo:hi]`` of the open pass into the tour (``quick``: by the quick rule)."""
        _k._insert_runs(js, lo, hi, quick, self.run, self.els, self.tour, self.grid)

    def plan(self):
        """``(steps, positions, step_pass, run_of)`` of the tour from its first element."""
        nxt, _, ends, elem_pass, _, placed = self.tour
        table = self.runs.table
        m = self.t_n + int(table[:, 7].sum())
        return _k._assemble(
            self.t_n, self.base_steps, self.base_pos, self.xy, self.runs.hits, table, placed, self.els[2], nxt,
            ends, elem_pass, self.sep, self.window, m,
        )  # fmt: skip


def _insert(xy, runs: _Runs, base_steps, base_pos, base_pass, machine: Machine, clock: Clock | None):
    """Insert every run of ``runs`` into the tour ``base_*``, pass by pass: ``(steps, positions, step_pass,
    run_of)``.  Once the clock is over, the runs still to go in go by the quick rule, at once."""
    tour = _Tour(xy, runs, base_steps, base_pos, base_pass, machine)
    for q in np.unique(runs.table[:, 8]).tolist():
        js = tour.open_pass(q)
        for lo in range(0, js.size, CHUNK_RUNS):
            quick = _clock_over(clock)
            tour.insert(js, lo, js.size if quick else min(js.size, lo + CHUNK_RUNS), quick)
            if quick:
                break
    return tour.plan()


def _fill(xy, steps, pos, spass, run_of, machine: Machine, clock: Clock | None, worth: float):
    """Sparse steps moved into the idle heads of the runs' rows (see the module's notes): the new arrays."""
    k = machine.heads
    m = steps.shape[0]
    if k < 2 or m < 2 or worth < 0 or _clock_over(clock):
        return steps, pos, spass, run_of
    busy_n = (steps >= 0).sum(axis=1)
    sparse = (busy_n < k) & (run_of < 0)
    idle_rows = (run_of >= 0) & (busy_n < k)
    alive = np.ones(m, dtype=np.bool_)
    seq = (
        steps,
        pos,
        run_of,
        alive,
        ((np.arange(m) + 1) % m).astype(np.int64),
        ((np.arange(m) - 1) % m).astype(np.int64),
    )
    points = (xy, quantise(xy))
    mach = (
        np.ascontiguousarray(machine.sep),
        np.ascontiguousarray(machine.sep_q),
        float(machine.window),
        int(machine.window_q),
    )
    removed = 0
    for q in np.unique(spass[idle_rows]).tolist():
        st, hd = np.nonzero(steps[sparse & (spass == q)] >= 0)
        if not st.size:
            continue
        cand_step = np.flatnonzero(sparse & (spass == q))[st].astype(np.int64)
        pts = xy[steps[cand_step, hd]]
        geo, gx, gy = _grid_geometry([pts[:, 0]], pts[:, 1], cand_step.size)
        px, py = np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1])
        first, nexts = _k._points_grid(px, py, geo[0], gx, gy)
        grid = (first, nexts, px, py, cand_step, hd.astype(np.int64), geo[0], gx, gy)
        rows = np.flatnonzero(spass == q)
        for a in range(int(rows[0]), int(rows[-1]) + 1, CHUNK_ROWS):
            if _clock_over(clock):
                break
            removed += _k._fill(a, min(int(rows[-1]) + 1, a + CHUNK_ROWS), seq, points, grid, mach, float(worth))
    if not removed:
        return steps, pos, spass, run_of
    return steps[alive], pos[alive], spass[alive], run_of[alive]


#: The kernels :func:`insert_slots` calls (each compiles the ones it calls with it).
ENTRY_KERNELS = (_k._assemble, _k._fill, _k._grid_base, _k._insert_runs, _k._pair_greedy, _k._points_grid)


def compile_kernels(machine: Machine) -> bool:
    """Compile the slot stage's kernels on a toy set when numba's cache does not hold them; True if it did.

    On an empty cache the kernels compile on their first call, which the stage's
    clock would count (seconds on one core): its callers run this first and leave
    its time out of the stage's, as the joint search leaves out its warm-up
    (the time limit does not hold on a cold cache anyway).  The toy has a pair of
    slots side by side, a lone one and sparse steps for the idle heads, so that
    every kernel and branch type the stage uses is compiled.
    """
    if cached(*ENTRY_KERNELS):
        return False
    toy_insert(machine)
    return True


def toy_insert(machine: Machine) -> None:
    """:func:`insert_slots` on the toy set of :func:`compile_kernels` (its kernels loaded or compiled)."""
    m = machine if machine.heads >= 2 else Machine(heads=2, delta=machine.delta, s_min=machine.s_min)
    gap = max(m.s_min, 1.0)
    holes = np.array([[i * gap, 0.0] for i in range(4)] + [[i * gap, 40.0] for i in range(4)], dtype=np.float64)
    lines = []
    for x0, y0, n in ((0.0, 10.0, 5), (gap, 10.0, 5), (0.5 * gap, 25.0, 3)):  # a pair, then a lone slot
        lines.append(np.column_stack([np.full(n, x0), y0 + 0.2 * np.arange(n)]))
    xy = np.vstack([holes, *lines])
    slots, at = [], len(holes)
    for seg in lines:
        slots.append(list(range(at, at + len(seg))))
        at += len(seg)
    steps = np.full((len(holes), m.heads), -1, dtype=np.int64)
    steps[:, 0] = np.arange(len(holes))
    pos = tuple_positions(xy[: len(holes)], steps, m.sep, m.window)
    insert_slots(steps, pos, None, xy, slots, None, m)


def insert_slots(
    steps,
    positions,
    step_pass,
    xy,
    slots,
    slot_pass,
    machine: Machine,
    *,
    pairs: bool = True,
    fill: bool = True,
    worth: float = math.inf,
    clock: Clock | None = None,
    progress=None,
):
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
    fill
        Let idle heads in a run's steps take the points of lone steps (the
        module's notes), each when the travel it adds is at most ``worth`` mm.
    clock
        The deadline and the stop (None: every part runs to its end).
    progress
        Optional ``progress(fraction)``, called between the parts.

    Returns
    -------
    tuple
        ``(steps, positions, step_pass)`` with every slot's hits in
        consecutive steps of one head (``step_pass`` None when given None).
    """
    k = machine.heads
    xy = np.ascontiguousarray(xy, dtype=np.float64)
    S = np.ascontiguousarray(steps, dtype=np.int64).reshape(-1, k)
    P = np.ascontiguousarray(positions, dtype=np.float64).reshape(-1, 2 * k)
    has_pass = step_pass is not None
    base_pass = (
        np.ascontiguousarray(step_pass, dtype=np.int64).reshape(-1) if has_pass else np.zeros(S.shape[0], np.int64)
    )
    runs = _Runs(slots, slot_pass if has_pass else None)
    if not len(slots):
        return S, P, (base_pass if has_pass else None)
    tick = progress or (lambda fraction: None)
    tick(0.0)
    if pairs and k >= 2:
        runs.paired(*_pairs(xy, runs, machine, clock))
    else:
        runs.alone()
    tick(0.3)
    S, P, SP, run_of = _insert(xy, runs, S, P, base_pass, machine, clock)
    tick(0.8)
    if fill:
        S, P, SP, run_of = _fill(xy, S, P, SP, run_of, machine, clock, worth)
    tick(1.0)
    return np.ascontiguousarray(S), np.ascontiguousarray(P), (SP if has_pass else None)


def single_order_with_slots(order, xy, slots, slot_pass, point_pass, machine: Machine, clock: Clock | None = None):
    """One head's order of all points: ``order`` (the points in no slot) with each slot inserted as a run.

    The same insertion as the K-head plan's (:func:`insert_slots` with one
    head, no pairs), passes kept in order (``point_pass``: (N,) or None).
    """
    one = Machine(heads=1, delta=machine.delta, s_min=machine.s_min, spacing=machine.spacing)
    xy = np.ascontiguousarray(xy, dtype=np.float64)
    order = np.asarray(order, dtype=np.int64).reshape(-1)
    base_pass = None if point_pass is None else np.asarray(point_pass, dtype=np.int64)[order]
    s, _, _ = insert_slots(
        order[:, None], xy[order], base_pass, xy, slots, slot_pass, one, pairs=False, fill=False, clock=clock
    )
    return s[:, 0].copy()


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
        in_slot[np.asarray(s, dtype=np.int64)] = True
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


def with_slot_runs(
    ps,
    machine: Machine,
    passes,
    others,
    keep,
    weight: float,
    *,
    clock: Clock | None = None,
    worth: float = math.inf,
    baseline: bool = False,
    progress=None,
):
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
    clock
        The slot stage's deadline and the stop.
    worth
        Travel (mm) one step saved is worth on the objective (see :func:`insert_slots`).
    baseline
        The single-head baseline is planned: with ``others`` None (every point a slot's hit) it is the slots'
        runs alone (with ``others``, its ``single_order`` with the slots' runs).
    progress
        Optional ``progress(fraction)``.

    Returns
    -------
    Plan
        For all of ``ps``'s points, with ``slots`` set; steps, travel,
        passes, single-head travel and gain recomputed.
    """
    n = len(ps)
    xy = np.ascontiguousarray(ps.xy, dtype=np.float64)
    slots = [np.asarray(s, dtype=np.int64).tolist() for s in ps.slots]
    full_pass = None if passes is None else np.asarray(passes, dtype=np.int64).reshape(-1)
    keep = np.asarray(keep, dtype=np.int64)
    if others is not None:
        steps = np.where(others.steps >= 0, keep[np.maximum(others.steps, 0)], -1)
        single = None if others.single_order is None else keep[others.single_order]
        p = others
    else:
        k = machine.heads
        p = Plan(machine=machine, n_points=0, steps=np.zeros((0, k), dtype=np.int64), positions=np.zeros((0, 2 * k)))
        steps = p.steps
        single = np.zeros(0, dtype=np.int64) if baseline else None
    step_pass = None if full_pass is None else full_pass[steps.max(axis=1)]
    slot_pass = None if full_pass is None else full_pass[[s[0] for s in slots]]
    S, P, SP = insert_slots(
        steps, p.positions, step_pass, xy, slots, slot_pass, machine, clock=clock, worth=worth, progress=progress
    )
    changes = {"n_points": n, "slots": slots, "metrics": replace(p.metrics)}
    if isinstance(p.input, dict) and p.input.get("points") == len(keep):
        changes["input"] = dict(p.input, points=n)
    if full_pass is not None:
        full = (S >= 0).all(axis=1)
        changes["passes"] = [
            PassRecord(int(q), int((full_pass == q).sum()), 0, int((full & (SP == q)).sum()))
            for q in np.unique(full_pass).tolist()
        ]
    if single is not None:
        single = single_order_with_slots(single, xy, slots, slot_pass, full_pass, machine, clock)
        changes["metrics"].single_robot_travel = closed_travel(xy[single])
    changes["single_order"] = single
    return with_sequence(p, S, P, full_pass, weight, **changes)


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
