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
of the kinematic model, with the stops of the bit changes when the tools have
hit limits: :func:`coverplan.kinematics.simulate.bit_stop_seconds`).  A move
is judged by the change of the objective over the touched stretch of the
sequence.  For steps and travel that change is exact
(the edges around the touched steps).  For time, a stretch of ``window`` steps
on either side of each touched step is re-timed between the fixed states (head
centres, table offset) of its outer neighbours -- the machine places the
table over the whole sequence and the centres greedily, so this is an
estimate; after every sweep the whole plan is re-timed (same model, compiled)
and a sweep that made the plan slower is undone.  The bit stops are not
estimated: every move is priced with the exact change of the stop seconds of
the sequence it makes (the rule of :func:`coverplan.drill.bits.bit_changes`
walked from the first step the move can change until the walk agrees with the
plan's again, :mod:`._stop_kernels`), the walk's tables follow every
accepted move, and the whole plan's stops are counted again with every full
re-timing, so the search's seconds are the compiled model's makespan plus the
stops, :func:`coverplan.planner.timing.seconds`.  The caller confirms the
result with :func:`coverplan.kinematics.time_plan`.
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from scipy.spatial import cKDTree

from coverplan.clock import Clock
from coverplan.drill.bits import SHARE
from coverplan.kinematics.compiled import _kin_vector, _retime
from coverplan.machine import Machine, quantise
from coverplan.neighbours import _distinct
from coverplan.order._search_kernels import _kick, _objective, _scan, _smooth, _sweep, _two_opt
from coverplan.order._stop_kernels import _stop_build, _stop_scratch

OBJECTIVES = ("steps-then-travel", "gain", "time")
#: the move kinds of :func:`._search_kernels._propose`, in its numbering
KINDS = (
    "relocate",
    "swap",
    "split before",
    "split after",
    "or-opt before",
    "or-opt after",
    "merge",
    "other head",
    "shift heads",
)
#: plans of at least this many points are searched in rounds of a look at many points side by side, then
#: the moves found (:meth:`_Search.scanned_sweep`); smaller ones one point after the other
SCAN_FROM = 50_000
_OBJ = {name: i for i, name in enumerate(OBJECTIVES)}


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


def _neighbour_table(
    coords: np.ndarray, neighbours: int, clock: Clock | None = None, workers: int = 1
) -> np.ndarray | None:
    """(N, neighbours) nearest other points of each point (Chebyshev), -1 padded; None when a bound bites.

    A k-d tree over many copies of one point cannot split them and every
    query then scans them all (quadratic: minutes at 10^5 copies).  With
    copies, the tree holds the distinct coordinates: a point's candidates are
    some copies of its own coordinate (the next ones in input order, half of
    the slots at most when other coordinates are near) and one copy of each
    nearest other coordinate (which copy rotates with the point).  The
    queries run in chunks that poll ``clock`` (None: none), in the tree's
    leaf order (neighbouring queries one after the other: 3x faster at 10^6
    points than in input order), each on ``workers`` threads.  On 2 or more
    workers the tree over the points is built beside the search for copies
    (both release the GIL), and used when there are none.
    """
    clock = Clock.of(clock=clock)
    n = coords.shape[0]
    out = np.full((n, neighbours), -1, dtype=np.int64)
    if n <= 1 or neighbours <= 0:
        return out[:, :0] if n <= 1 else out
    if workers > 1:
        with ThreadPoolExecutor(1, thread_name_prefix="coverplan-search") as pool:
            ahead = pool.submit(cKDTree, coords)
            uniq, inv = _distinct(coords)
            point_tree = ahead.result()
    else:
        uniq, inv = _distinct(coords)
        point_tree = None
    u = uniq.shape[0]
    if u == n:  # no copies: the tree over the points themselves
        m = min(neighbours + 1, n)
        if m <= 1:
            return out[:, :0]
        tree = cKDTree(coords) if point_tree is None else point_tree
        for lo in range(0, n, _QUERY_CHUNK):
            if clock.over():
                return None
            q = tree.indices[lo : lo + _QUERY_CHUNK]
            _, got = tree.query(coords[q], k=m, p=np.inf, workers=workers)
            out[q, : m - 1] = np.asarray(got, dtype=np.int64).reshape(-1, m)[:, 1:]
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
        if clock.over():
            return None
        q = tree.indices[lo : lo + _QUERY_CHUNK]
        _, got = tree.query(uniq[q], k=mu, p=np.inf, workers=workers)
        nb[q] = np.asarray(got, dtype=np.int64).reshape(-1, mu)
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


def _bit_groups(S0: np.ndarray, tool: np.ndarray, passes: np.ndarray, n_tools: int) -> np.ndarray:
    """(n_tools,) group of each tool for the stop walk (0, 1, ...): its pass, when every tool is drilled in one
    pass, every step in one pass and the passes follow one another in the sequence (their bits are then fresh at
    their first step, as the moves keep them so); else one group of all."""
    grp = np.zeros(n_tools, dtype=np.int64)
    busy = S0 >= 0
    step_pass = passes[S0.max(axis=1)]
    if (np.where(busy, passes[np.where(busy, S0, 0)], step_pass[:, None]) != step_pass[:, None]).any():
        return grp
    if np.count_nonzero(np.diff(step_pass)) + 1 != np.unique(step_pass).size:
        return grp
    pts = S0[busy]
    pairs = np.unique(np.column_stack([tool[pts], passes[pts]]), axis=0)
    if np.unique(pairs[:, 0]).size != pairs.shape[0]:
        return grp
    grp[pairs[:, 0]] = np.unique(pairs[:, 1], return_inverse=True)[1].reshape(-1)
    return grp


def _bit_rules(S0, tool, passes, limits, spec, cap: int, on: bool) -> tuple:
    """The bit stops' bundle of :mod:`._stop_kernels` (its tables unfilled): off without hit limits or stop
    seconds; the same types either way (one compiled search)."""
    k = S0.shape[1]
    lim = np.zeros(max(int(tool.max(initial=-1)) + 1, 1 if limits is None else len(limits), 1), dtype=np.int64)
    if limits is not None:
        lim[: len(limits)] = np.maximum(np.asarray(limits, dtype=np.int64), 0)
    bc_s = float(getattr(spec, "bit_change_s", 0.0) or 0.0) if spec is not None else 0.0
    on = on and bc_s > 0 and tool.size > 0 and bool((lim[tool] > 0).any())
    loc = np.full(lim.size, -1, dtype=np.int64)
    grp = np.zeros(lim.size, dtype=np.int64)
    u = 1
    if on:
        grp = _bit_groups(S0, tool, passes, lim.size)
        u = max(1, max(int(((grp == g) & (lim > 0)).sum()) for g in np.unique(grp)))
    glim = np.zeros((int(grp.max()) + 1, u), dtype=np.int64)
    if on:
        for g in np.unique(grp):
            mine = np.flatnonzero((grp == g) & (lim > 0))
            loc[mine] = np.arange(mine.size)
            glim[g, : mine.size] = lim[mine]
    rows = cap if on else 1
    consts = np.array(
        [
            SHARE,
            bc_s,
            float(getattr(spec, "tool_change", 0.0) or 0.0) if spec is not None else 0.0,
            1.0 if spec is not None and getattr(spec, "controller", None) is not None else 0.0,
        ]
    )
    return (
        bool(on),
        lim,
        loc,
        grp,
        consts,
        np.full((rows, k), -1, dtype=np.int64),
        np.zeros((rows, k, u), dtype=np.int64),
        np.zeros(rows, dtype=np.bool_),
        np.zeros(rows),
        np.full((rows, k), -1, dtype=np.int64),
        np.full(rows, -1, dtype=np.int64),
        glim,
    )


class _Search:
    """One search: the plan arrays the kernels change in place, and the constants they read.

    ``plan`` = (S, P, C, Y, at, slot) with room for ``cap`` rows, ``T`` rows in
    use; ``cur`` = (steps, travel, seconds) of the plan; ``search``, ``model``
    and ``rules`` are the argument bundles of :func:`_sweep`.
    """

    def __init__(
        self, pts, S0, P0, machine, obj, kin, *, passes, dwell, tool, nbr, weight, single, window, seed, limits, spec
    ):
        self.passes = passes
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
        self.bits = _bit_rules(S0, tool, passes, limits, spec, cap, obj == 2)
        self.active = np.ones(n, dtype=np.bool_)
        order = np.random.default_rng(seed).permutation(n).astype(np.int64)
        self.order = order
        self.kind_on = np.ones(len(KINDS), dtype=np.bool_)
        if obj == 0:  # a split adds a step: never better on steps first, never proposed (so never pruned either)
            self.kind_on[[2, 3]] = False
        if obj == 0 and not (S0 < 0).any():  # every step full and none split off: no idle head to move to, ever
            self.kind_on[[0, 6, 7, 8]] = False
        self.tally = np.zeros((2, len(KINDS)), dtype=np.int64)  # moves evaluated, accepted, per kind
        self.search = (passes, nbr, self.active, order, self.alpha, self.weight, self.single, obj != 0, True)
        self.search += (self.kind_on, self.tally)
        self.cur = np.array([float(T), _closed_travel(P0), self.retime() if obj == 2 else 0.0])

    def use_neighbours(self, nbr: np.ndarray) -> None:
        """The candidate points of each point (the neighbour table) the moves look at."""
        self.search = self.search[:1] + (nbr,) + self.search[2:]

    def f(self, cur=None) -> float:
        """The objective of ``cur`` (default: the plan's): steps * alpha + travel, -gain or seconds."""
        c = self.cur if cur is None else cur
        return float(_objective(self.obj, c[0], c[1], c[2], self.alpha, self.weight, self.n, self.single))

    def retime(self) -> float:
        """Makespan of the whole plan by the compiled model, with its bit stops; its centres and table offsets
        refreshed, and the stop walk's tables."""
        S, P, C, Y = self.plan[:4]
        pts, dwell, tool, kin = self.model[0], self.model[1], self.model[2], self.model[7]
        return float(_retime(S, P, self.T, pts, dwell, tool, kin, C, Y)) + self.stop_seconds()

    def stop_seconds(self) -> float:
        """The bit stops of the whole plan, counted again (its stop walk's tables rebuilt); 0 when they are off."""
        if not self.bits[0]:
            return 0.0
        k, u = self.bits[6].shape[1:]
        scr = _stop_scratch(k, u, 1)
        return float(_stop_build(self.plan[0], self.T, self.model[2], self.bits, scr[2], scr[3]))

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
        self.stop_seconds()  # the stop walk's tables of the plan restored

    def sweep(self, clock, info) -> tuple[int, bool]:
        """One sweep over every point, in chunks so that the bounds are polled; (moves, interrupted)."""
        if self.n >= self.scan_from and self.obj != 2:
            return self.scanned_sweep(clock, info)
        start, moves = 0, 0
        while start < self.n:
            start, self.T, ev, mv = _sweep(
                self.plan, self.T, self.cur, self.search, self.model, self.rules, self.bits, start, _CHUNK
            )
            info["evaluations"] += int(ev)
            moves += int(mv)
            _prune_kinds(self.kind_on, self.tally)
            if clock.over():
                return moves, True
        return moves, False

    scan_from = SCAN_FROM  # set by joint_search
    threads = 1

    def scanned_sweep(self, clock, info) -> tuple[int, bool]:
        """One sweep in rounds of up to ``_ROUND`` points: each round looked at on the plan as it is, in stretches
        side by side on ``threads`` threads (:func:`_scan`, read-only), then the points that have an improving
        move searched again and moved one after the other (:func:`_sweep`).

        What a point is found to have does not depend on the stretches nor on the
        threads, and the moves are made in the points' order: the same plan at
        any thread count.  On a large plan moves are rare (one in 10^4 to 10^5
        evaluations), so nearly all of the work is the side-by-side scanning.
        """
        moves = 0
        pool = None
        if self.threads > 1:
            pool = ThreadPoolExecutor(self.threads)
        try:
            r0, size = 0, 2 * _PIECE
            while r0 < self.n and self.kind_on.any():
                r1 = min(self.n, r0 + size)
                found = np.zeros(self.n, dtype=np.bool_)
                cur = self.cur.copy()
                pieces = [(lo, min(r1, lo + _PIECE)) for lo in range(r0, r1, _PIECE)]

                def scan(piece, cur=cur, found=found):
                    tally = np.zeros_like(self.tally)
                    if clock.over():
                        return 0, tally, True
                    search = self.search[:10] + (tally,)
                    ev = _scan(
                        self.plan, self.T, cur, search, self.model, self.rules, self.bits, piece[0], piece[1], found
                    )
                    return int(ev), tally, False

                done = list(pool.map(scan, pieces)) if pool is not None else [scan(pc) for pc in pieces]
                for ev, tally, _ in done:
                    info["evaluations"] += ev
                    self.tally += tally
                if any(d[2] for d in done):
                    return moves, True
                again = self.order[np.flatnonzero(found[r0:r1]) + r0]
                search = self.search[:3] + (again,) + self.search[4:]
                start = 0
                while start < again.shape[0]:
                    start, self.T, ev, mv = _sweep(
                        self.plan, self.T, self.cur, search, self.model, self.rules, self.bits, start, _CHUNK
                    )
                    info["evaluations"] += int(ev)
                    moves += int(mv)
                    if clock.over():
                        return moves, True
                _prune_kinds(self.kind_on, self.tally)
                r0, size = r1, min(_ROUND, 2 * size)  # small rounds first: kinds that do not pay are dropped soon
        finally:
            if pool is not None:
                pool.shutdown()
        return moves, False


_CHUNK = 20000  # evaluations between two polls of the time limit and of ``stop``
_ROUND = 1 << 15  # points looked at before the moves found are made
_PIECE = 1 << 11  # points of one stretch on one thread (a few ms): the bounds are polled between them
#: a move kind is no longer tried once it was evaluated this often and accepted less than once in
#: _KIND_ODDS evaluations: on a pipeline's plan of 2*10^5 random points (K = 2) the Or-opt moves took 2/3 of
#: the evaluations and one was accepted in 2.9*10^6 (swaps: one in 19 000); see benchmarks/RESULTS.md
_KIND_PROBE = 100_000
_KIND_ODDS = 100_000


def _prune_kinds(kind_on: np.ndarray, tally: np.ndarray) -> None:
    """Switch off, in place, the kinds that were tried ``_KIND_PROBE`` times and seldom paid (``tally``)."""
    kind_on &= ~((tally[0] >= _KIND_PROBE) & (tally[1] * _KIND_ODDS < tally[0]))


def _descend(st: _Search, max_sweeps: int, clock, info: dict) -> tuple:
    """Sweeps until none improves (or a bound bites); returns the best (steps, positions, cur) seen."""
    best = st.rows() + (st.cur.copy(),)
    sweeps = 0
    while sweeps < max_sweeps:
        snap = st.snapshot()
        moves, interrupted = st.sweep(clock, info)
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


def _two_opt_smooth(st: _Search) -> int:
    """2-opt of the steps, then idle heads re-placed between their new neighbours; the number of reversals."""
    S, P, at, slot = st.plan[0], st.plan[1], st.plan[4], st.plan[5]
    moves = int(_two_opt(S, P, st.T))
    if moves:
        _smooth(S, P, st.T, at, slot, st.model[3], st.model[4])
        st.cur[1] = _closed_travel(P[: st.T])
    return moves


def _local_optimum(st: _Search, max_sweeps: int, clock, info: dict) -> None:
    """Descent of the point moves and 2-opt of the steps in turn, until neither improves (travel objectives)."""
    while True:
        f0 = st.f()
        st.active[:] = True
        _descend(st, max_sweeps, clock, info)
        info["two_opt"] = info.get("two_opt", 0) + _two_opt_smooth(st)
        if not st.f() < f0 - 1e-9 * max(1.0, abs(f0)) or clock.over():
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


def _iterate(st: _Search, kicks: int, seed: int, max_sweeps: int, clock, info: dict) -> tuple:
    """Iterated local search on a travel objective: kick the best plan, descend, keep the result if better.

    Returns the best (steps, positions, cur).
    """
    rng = np.random.default_rng(seed)
    _local_optimum(st, max_sweeps, clock, info)
    best = st.snapshot()
    for _ in range(kicks):
        if clock.over():
            break
        st.restore(best)
        _kick_once(st, rng)
        _local_optimum(st, max_sweeps, clock, info)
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
    limits=None,
    passes=None,
    weight: float = 0.5,
    single_travel: float | None = None,
    neighbours: int = 8,
    window: int = 3,
    max_sweeps: int = 30,
    time_limit: float | None = None,
    stop=None,
    seed: int = 0,
    threads: int = 1,
    scan_from: int | None = None,
    clock: Clock | None = None,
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
    limits
        For ``"time"``: the hit limit of each tool index (0: none), as
        :func:`coverplan.drill.bits.tool_limits` gives them, or None.  With
        limits and ``spec.bit_change_s`` the seconds include the bit stops of
        :func:`coverplan.drill.bits.bit_changes` (its default share), every
        move priced with the stops it adds or removes.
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
    threads, scan_from
        From ``scan_from`` points on (None: :data:`SCAN_FROM`), the travel and gain objectives are
        searched in rounds: many points looked at side by side on ``threads``
        threads, then the moves found made one after the other.  Which points
        move does not depend on ``threads``: the same plan at any thread count
        (unless a bound bites).
    clock
        A :class:`~coverplan.clock.Clock` in place of ``time_limit`` and ``stop``.

    Returns
    -------
    steps, positions, info
        ``info``: ``moves``, ``sweeps``, ``evaluations``, ``objective_before`` /
        ``objective_after`` (the search's own measure: steps * alpha + travel,
        -gain or seconds, the bit stops included), ``seconds``, ``kinds`` (kind
        name: moves evaluated, accepted); with bit stops ``stop_seconds`` and
        ``stops`` of the plan returned.  Never worse than the input on that measure.
    """
    obj = _check_objective(objective, spec, single_travel)
    t0 = time.perf_counter()
    clock = Clock.of(time_limit, stop, clock=clock)
    pts = np.ascontiguousarray(points, dtype=np.float64)
    n = pts.shape[0]
    S0 = np.ascontiguousarray(steps, dtype=np.int64)
    P0 = np.ascontiguousarray(positions, dtype=np.float64)
    info = {"moves": 0, "sweeps": 0, "evaluations": 0, "seconds": 0.0}
    if S0.shape[0] < 3 or n < 2:
        return S0.copy(), P0.copy(), info
    coords = pts if obj != 2 else pts / np.array([spec.x.vmax, spec.y.vmax])
    if clock.deadline is not None and not clock.fits(SETUP_S_PER_POINT * n):
        info["seconds"] = time.perf_counter() - t0  # no time for the set-up: the plan as it came
        return S0.copy(), P0.copy(), info
    threads = max(1, int(threads))

    def table():
        return _neighbour_table(coords, neighbours, clock, workers=threads)

    def search_arrays():
        return _Search(
            pts,
            S0,
            P0,
            machine,
            obj,
            _kin_vector(spec, machine),
            passes=_per_point(passes, n, np.int64),
            dwell=_per_point(dwell, n, np.float64),
            tool=_per_point(tool, n, np.int64),
            nbr=None,
            weight=weight,
            single=single_travel,
            window=window,
            seed=seed,
            limits=limits,
            spec=spec,
        )

    if threads > 1 and n >= SCAN_FROM:  # the table's tree and sorts on one thread, the plan's arrays beside
        with ThreadPoolExecutor(1, thread_name_prefix="coverplan-search") as pool:
            ahead = pool.submit(table)
            st = search_arrays()
            nbr = ahead.result()
    else:
        nbr = table()
        st = None if nbr is None else search_arrays()
    if nbr is None:  # a bound bit before the search could start: the plan as it came
        info["seconds"] = time.perf_counter() - t0
        return S0.copy(), P0.copy(), info
    st.use_neighbours(nbr)
    st.threads, st.scan_from = threads, SCAN_FROM if scan_from is None else int(scan_from)
    info["objective_before"] = st.f()
    S, P, cur = _descend(st, max_sweeps, clock, info)
    one_pass = passes is None or bool(np.all(st.search[0] == st.search[0][0]))  # kicks and 2-opt mix passes
    if obj != 2 and one_pass and st.T <= _TWO_OPT_ROWS and not clock.over():
        kicks = min(_MAX_KICKS, _KICK_WORK // n)
        S2, P2, cur2 = _iterate(st, kicks, seed, max_sweeps, clock, info)
        if st.f(cur2) < st.f(cur):
            S, P, cur = S2, P2, cur2
    info["objective_after"] = st.f(cur)
    if st.bits[0]:  # the stops of the plan returned
        k, u = st.bits[6].shape[1:]
        scr = _stop_scratch(k, u, 1)
        info["stop_seconds"] = float(_stop_build(S, S.shape[0], st.model[2], st.bits, scr[2], scr[3]))
        info["stops"] = int(st.bits[7][: S.shape[0]].sum())
    info["kinds"] = {name: (int(st.tally[0, z]), int(st.tally[1, z])) for z, name in enumerate(KINDS)}
    info["seconds"] = time.perf_counter() - t0
    return S, P, info
