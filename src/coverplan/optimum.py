"""The joint optimum of tiny instances: fewest steps, then the shortest closed travel.

:func:`joint_optimum` solves the paper's Appendix A problem in its
path-planning form for instances of up to about 10–12
points, so that split-then-order can be measured against it.

What is exact
-------------
The search space is every valid plan of the contract: a sequence of steps,
each a set of 1..K points placed on head slots (busy heads exactly at their
points), idle heads anywhere that keeps ``x[b] - x[a] >= sep[b - a]`` (the machine's spacing rule) and
``max y - min y <= 2Δ`` at that step.  The result is lexicographically
optimal over that space:

1. **Steps.**  The fewest steps is found by a dynamic programme over subsets
   of points (bitmasks): ``f[S] = 1 + min f[S \\ t]`` over feasible point
   sets ``t`` holding the lowest point of ``S``.  Feasibility is decided on
   quantised coordinates exactly as the planner decides it
   (:func:`coverplan.machine.row_feasible_q`, idle-head room included:
   busy slots ``a < b`` need ``x_b - x_a >= sep[b - a]``, every pair).
2. **Travel.**  Every partition into ``f[all]`` feasible sets is enumerated;
   for each, a depth-first branch and bound runs over the sequences of
   *placed* tuples (tuple + slot assignment of its points; for K = 2 a pair's
   left point is always on head 0, a singleton may be on either head).  The
   bound uses, for every edge, the largest coordinate distance that the
   edge must cover whatever the idle heads do: busy coordinates are points,
   an idle head's coordinate ranges over its exact feasible interval (its
   projection of the step's feasible set).  A sequence whose bound is below
   the incumbent is evaluated exactly: with no idle head the bound *is* the
   cost; otherwise a linear programme (``scipy.optimize.linprog``, HiGHS)
   over the idle heads' coordinates and one variable ``t_e`` per edge
   (``t_e >= ±(u_c - v_c)`` for every coordinate, the step constraints as
   linear rows) gives the least travel of that sequence.  Pruning only
   drops sequences whose valid lower bound is not below the incumbent, so
   the returned travel is the optimum up to the LP solver's precision
   (simplex vertex solutions; ~1e-9 mm).

Reversed tours are skipped (the metric is symmetric).  Partitions are
visited in increasing order of a partition-level lower bound and the search
stops once that bound reaches the incumbent.  With ``time_limit`` the best
plan found so far is returned and ``plan.optimum.optimal`` is
False.  The cost grows quickly with the number of steps and of partial
tuples (their slot choices), hence "tiny".
"""

from __future__ import annotations

import itertools
import time

import numpy as np
from scipy.optimize import linprog
from scipy.sparse import coo_matrix

from coverplan.clock import Clock
from coverplan.machine import Machine, as_points, quantise, row_feasible_q
from coverplan.metrics import closed_travel
from coverplan.plan import OptimumStats, Plan

__all__ = ["MAX_POINTS", "joint_optimum", "min_steps", "placed_tuples", "sequence_travel"]

#: most points :func:`joint_optimum` accepts (the step DP holds ``2**N`` entries)
MAX_POINTS = 16
_EPS = 1e-9


def placed_tuples(points: np.ndarray, machine: Machine) -> list[tuple[int, tuple[int, ...]]]:
    """Every feasible placed tuple: a set of points on head slots.

    Parameters
    ----------
    points
        (N, 2) float64 mm.
    machine
        The machine.

    Returns
    -------
    list of (mask, row)
        ``mask`` the bitmask of the points, ``row`` a length-K tuple with the
        point of each head or -1.  Every slot assignment that can be one step
        (idle heads included) is listed.

    Notes
    -----
    Tries every ordered choice of ``s <= K`` points on every ``s`` of the K
    slots, ``sum_s C(N, s) s! C(K, s) <= (N + 1)^K`` placements, each decided
    by :func:`coverplan.machine.row_feasible_q` in O(K²).
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    n, k = pts.shape[0], machine.heads
    q = quantise(pts)
    mean = machine.y_rule == "mean"
    out: list[tuple[int, tuple[int, ...]]] = []
    for size in range(1, min(k, n) + 1):
        for subset in itertools.combinations(range(n), size):
            mask = sum(1 << i for i in subset)
            for slots in itertools.combinations(range(k), size):
                busy = np.zeros(k, dtype=bool)
                busy[list(slots)] = True
                for perm in itertools.permutations(subset):
                    qq = np.zeros((k, 2), dtype=np.int64)
                    qq[list(slots)] = q[list(perm)]
                    slot_row = np.where(busy, np.arange(k), -1).astype(np.int64)
                    if row_feasible_q(slot_row, qq, machine.sep_q, machine.window_q, mean):
                        row = [-1] * k
                        for s, p in zip(slots, perm, strict=True):
                            row[s] = p
                        out.append((mask, tuple(row)))
    return out


def min_steps(n: int, masks: set[int]) -> np.ndarray:
    """Fewest feasible sets covering each subset of ``n`` points (DP over bitmasks).

    Parameters
    ----------
    n
        Number of points.
    masks
        Bitmasks of the feasible point sets (every singleton must be there).

    Returns
    -------
    numpy.ndarray
        ``f`` of length ``2**n``: ``f[S]`` the least number of sets
        partitioning ``S``.

    Notes
    -----
    O(2^n d) time, ``d`` the most sets sharing a lowest point, and O(2^n)
    memory: each subset tries only the sets holding its lowest point.
    """
    by_low: list[list[int]] = [[] for _ in range(n)]
    for m in masks:
        by_low[(m & -m).bit_length() - 1].append(m)
    full = (1 << n) - 1
    f = np.full(full + 1, np.iinfo(np.int64).max // 2, dtype=np.int64)
    f[0] = 0
    for s in range(1, full + 1):
        low = (s & -s).bit_length() - 1
        best = f[s]
        for m in by_low[low]:
            if m & ~s == 0:
                v = f[s ^ m] + 1
                if v < best:
                    best = v
        f[s] = best
    return f


def _partitions(n: int, masks: set[int], f: np.ndarray):
    """Yield every partition of all points into ``f[all]`` feasible sets (lists of masks)."""
    by_low: list[list[int]] = [[] for _ in range(n)]
    for m in masks:
        by_low[(m & -m).bit_length() - 1].append(m)

    def rec(s: int, acc: list[int]):
        if s == 0:
            yield list(acc)
            return
        low = (s & -s).bit_length() - 1
        for m in by_low[low]:
            if m & ~s == 0 and f[s ^ m] == f[s] - 1:
                acc.append(m)
                yield from rec(s ^ m, acc)
                acc.pop()

    yield from rec((1 << n) - 1, [])


def _intervals(points: np.ndarray, rows: np.ndarray, machine: Machine) -> tuple[np.ndarray, np.ndarray]:
    """Per placed tuple and coordinate, the interval a head's coordinate can take.

    Busy heads: the point.  Idle head r: x in ``[max_a x_a + sep[r-a], min_b x_b - sep[b-r]]``
    over busy ``a < r < b`` (the machine's spacing table) (unbounded on a side without busy heads), y in
    ``[max y_busy - 2Δ, min y_busy + 2Δ]`` — the exact projections of the
    step's feasible set.
    """
    p, k = rows.shape
    lo = np.empty((p, 2 * k))
    hi = np.empty((p, 2 * k))
    sep, w = machine.sep, machine.window
    for i, row in enumerate(rows):
        busy = np.flatnonzero(row >= 0)
        bx, by = points[row[busy], 0], points[row[busy], 1]
        ylo, yhi = by.max() - w, by.min() + w
        for r in range(k):
            if row[r] >= 0:
                lo[i, 2 * r : 2 * r + 2] = hi[i, 2 * r : 2 * r + 2] = points[row[r]]
                continue
            left, right = busy < r, busy > r
            lo[i, 2 * r] = (bx[left] + sep[r - busy[left]]).max() if left.any() else -np.inf
            hi[i, 2 * r] = (bx[right] - sep[busy[right] - r]).min() if right.any() else np.inf
            lo[i, 2 * r + 1], hi[i, 2 * r + 1] = ylo, yhi
    return lo, hi


def _edge_bounds(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Lower bound of the move between every two placed tuples (the larger interval gap)."""
    with np.errstate(invalid="ignore"):
        a = lo[None, :, :] - hi[:, None, :]
        b = lo[:, None, :] - hi[None, :, :]
    d = np.fmax(np.fmax(a, b), 0.0)
    return np.nan_to_num(d, nan=0.0).max(axis=2)


def _unknowns(points: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Split the coordinates of a sequence into known (busy heads) and unknown (idle heads).

    Returns ``const`` (T, 2K), the busy heads' coordinates (0 elsewhere),
    ``var`` (T, 2K), the LP variable of each idle coordinate (-1 for a busy
    one), and the number of those variables.
    """
    t, k = rows.shape
    const = np.zeros((t, 2 * k))
    var = -np.ones((t, 2 * k), dtype=np.int64)
    nv = 0
    for i in range(t):
        for r in range(k):
            if rows[i, r] >= 0:
                const[i, 2 * r : 2 * r + 2] = points[rows[i, r]]
            else:
                var[i, 2 * r], var[i, 2 * r + 1] = nv, nv + 1
                nv += 2
    return const, var, nv


class _Inequalities:
    """Rows ``sum_j a_j x_j <= b`` of a sparse system over the unknowns of a sequence.

    ``const`` and ``var`` are those of :func:`_unknowns`: a coordinate is a
    variable when idle, otherwise a constant that moves to the right side.
    """

    def __init__(self, const: np.ndarray, var: np.ndarray):
        self.const, self.var = const, var
        self.ri: list[int] = []
        self.ci: list[int] = []
        self.vals: list[float] = []
        self.rhs: list[float] = []

    def add(self, terms: list[tuple[int, float]], b: float) -> None:
        """Append the row ``sum coef * x[column] <= b`` for ``terms`` of (column, coef)."""
        row = len(self.rhs)
        for c, v in terms:
            self.ri.append(row)
            self.ci.append(c)
            self.vals.append(v)
        self.rhs.append(b)

    def add_difference(
        self, u: tuple[int, int], v: tuple[int, int], coef: float, bound: float, extra: list[tuple[int, float]]
    ) -> None:
        """Append ``coef * (value(u) - value(v)) + extra <= bound``; ``u``, ``v`` are (step, coordinate)."""
        terms, bnd = list(extra), bound
        if self.var[u] >= 0:
            terms.append((int(self.var[u]), coef))
        else:
            bnd -= coef * self.const[u]
        if self.var[v] >= 0:
            terms.append((int(self.var[v]), -coef))
        else:
            bnd += coef * self.const[v]
        self.add(terms, bnd)

    def free(self, step: int, coord: int) -> bool:
        """Whether the coordinate is an unknown (an idle head's)."""
        return bool(self.var[step, coord] >= 0)

    def minimise(self, cost: np.ndarray) -> np.ndarray | None:
        """The free variables minimising ``cost @ x`` under the rows (HiGHS); None when infeasible."""
        a_ub = coo_matrix((self.vals, (self.ri, self.ci)), shape=(len(self.rhs), cost.size)).tocsr()
        res = linprog(cost, A_ub=a_ub, b_ub=np.asarray(self.rhs), bounds=[(None, None)] * cost.size, method="highs")
        return res.x if res.status == 0 else None


def _add_edge_rows(system: _Inequalities, n_edges: int, first_t: int) -> None:
    """``t_e >= ±(u_c - v_c)`` for every coordinate of every edge of the closed tour.

    Edge ``e`` joins step ``e`` to step ``e + 1`` (the last one back to 0);
    its variable ``t_e`` is column ``first_t + e``.
    """
    t, width = system.var.shape
    for e in range(n_edges):
        a, b = e, (e + 1) % t
        te = first_t + e
        for c in range(width):
            for s in (1.0, -1.0):  # s*(val_a - val_b) <= t_e
                system.add_difference((a, c), (b, c), s, 0.0, [(te, -1.0)])


def _add_step_rows(system: _Inequalities, step: int, machine: Machine) -> None:
    """The rows of one step with an idle head: x spacing of every head pair, the y window."""
    k = machine.heads
    # x spacing, every pair a < b: x_a - x_b <= -sep[b - a]
    for r, r2 in itertools.combinations(range(k), 2):
        c1, c2 = 2 * r, 2 * r2
        if system.free(step, c1) or system.free(step, c2):
            system.add_difference((step, c1), (step, c2), 1.0, -float(machine.sep[r2 - r]), [])
    # y window: y_r - y_s <= w for every ordered pair with a variable
    for r in range(k):
        for s in range(k):
            c1, c2 = 2 * r + 1, 2 * s + 1
            if r != s and (system.free(step, c1) or system.free(step, c2)):
                system.add_difference((step, c1), (step, c2), 1.0, machine.window, [])


def sequence_travel(points: np.ndarray, rows: np.ndarray, machine: Machine) -> tuple[float, np.ndarray] | None:
    """Least closed travel of a fixed sequence of placed tuples, idle heads free.

    A linear programme: variables the idle heads' coordinates and one
    ``t_e`` per edge of the closed tour; minimise ``sum t_e`` subject to
    ``t_e >= ±(u_c - v_c)`` for every coordinate ``c`` of the edge's two
    steps, ``x[b] - x[a] >= sep[b - a]`` for every pair and ``y_r - y_s <= 2Δ`` at every
    step.  Exact for the given sequence.

    Parameters
    ----------
    points
        (N, 2) float64 mm.
    rows
        (T, K) int64, the steps in order, -1 for an idle head.
    machine
        The machine.

    Returns
    -------
    (travel, positions) or None
        The least travel and the (T, 2K) positions reaching it; None when
        the LP is infeasible (a sequence of infeasible steps).

    Notes
    -----
    The LP has ``2 I + T`` variables (``I`` idle head slots over the
    sequence) and at most ``4 K T + 3 K (K - 1) / 2 T`` rows; building it is
    O(T K²) and HiGHS solves it (a simplex vertex, ~1e-9 mm).  Without an
    idle head no LP is solved: the travel is the closed tour of the points,
    O(T K).
    """
    rows = np.asarray(rows, dtype=np.int64).reshape(-1, machine.heads)
    t = rows.shape[0]
    const, var, nv = _unknowns(points, rows)
    if nv == 0:
        return closed_travel(const), const
    n_edges = t if t > 1 else 0
    system = _Inequalities(const, var)
    _add_edge_rows(system, n_edges, nv)
    for i in range(t):
        _add_step_rows(system, i, machine)
    cost = np.zeros(nv + n_edges)
    cost[nv:] = 1.0
    x = system.minimise(cost)
    if x is None:
        return None
    pos = const.copy()
    mask = var >= 0
    pos[mask] = x[var[mask]]
    return closed_travel(pos), pos


class _Timeout(Exception):
    pass


def _entry_bounds(lb: np.ndarray, cand: list[np.ndarray]) -> np.ndarray:
    """Per tuple of a partition, the least edge bound of entering it from another of its tuples.

    ``cand[j]`` holds the placed tuples (rows of ``lb``) of the partition's
    ``j``-th point set; needs two sets or more.
    """
    t = len(cand)
    return np.array(
        [float(lb[np.ix_(np.concatenate([cand[i] for i in range(t) if i != j]), cand[j])].min()) for j in range(t)]
    )


def _partition_bound(lb: np.ndarray, cand: list[np.ndarray]) -> float:
    """Lower bound of every closed tour over a partition: each of its tuples must be entered once."""
    if len(cand) == 1:
        return 0.0
    bound = 0.0
    for v in _entry_bounds(lb, cand):
        bound += float(v)
    return bound


class _TravelSearch:
    """Branch and bound for the least travel over the min-step partitions.

    Holds the placed tuples (``rows``), the edge bounds between them
    (``lb``), the incumbent (``best_travel``, ``best_rows``, ``best_pos``;
    ``best_pos`` None while the incumbent's positions are not computed) and
    the count of LPs solved.
    """

    def __init__(self, points: np.ndarray, machine: Machine, placed, masks: set[int], clock: Clock):
        self.points, self.machine, self.clock = points, machine, clock
        self.rows = np.array([r for _, r in placed], dtype=np.int64).reshape(-1, machine.heads)
        pmask = np.array([m for m, _ in placed], dtype=np.int64)
        lo, hi = _intervals(points, self.rows, machine)
        self.lb = _edge_bounds(lo, hi)
        self.all_busy = (self.rows >= 0).all(axis=1)  # no idle head: the bound is the cost
        self.by_mask: dict[int, np.ndarray] = {}
        for m in masks:
            self.by_mask[m] = np.flatnonzero(pmask == m)
        self.best_travel = np.inf
        self.best_rows: np.ndarray | None = None
        self.best_pos: np.ndarray | None = None
        self.lp_calls = 0
        # the partition being searched: its tuples, entry bounds, the sequence so far
        self.cand: list[np.ndarray] = []
        self.min_in = np.zeros(0)
        self.seq: list[int] = []
        self.seq_tuple: list[int] = []
        self.visited: list[bool] = []

    def ordered_partitions(self, partitions) -> list[tuple[float, list[int]]]:
        """The partitions (lists of masks) with their bounds, in increasing order of the bound."""
        parts = [(_partition_bound(self.lb, [self.by_mask[m] for m in part]), part) for part in partitions]
        parts.sort(key=lambda x: x[0])
        return parts

    def run(self, parts: list[tuple[float, list[int]]]) -> bool:
        """Search the partitions in order until their bound reaches the incumbent; False on timeout."""
        try:
            for pbound, part in parts:
                if pbound >= self.best_travel - _EPS:
                    break
                self.check_time()
                self.search_partition([self.by_mask[m] for m in part])
        except _Timeout:
            return False
        return True

    def check_time(self) -> None:
        if self.clock.over():
            raise _Timeout

    def evaluate(self, seq: list[int], bound: float) -> None:
        """Least travel of one sequence of placed tuples; keep it if it beats the incumbent."""
        seq_rows = self.rows[seq]
        if all(self.all_busy[s] for s in seq):
            if bound < self.best_travel - _EPS:
                self.best_travel, self.best_rows, self.best_pos = bound, seq_rows, None
            return
        self.lp_calls += 1
        self.check_time()
        res = sequence_travel(self.points, seq_rows, self.machine)
        if res is not None and res[0] < self.best_travel - _EPS:
            self.best_travel, self.best_rows, self.best_pos = res[0], seq_rows, res[1]

    def search_partition(self, cand: list[np.ndarray]) -> None:
        """Branch and bound over the sequences of placed tuples of one partition.

        ``cand[j]`` holds the placed tuples of the ``j``-th point set; the
        tour starts at set 0.
        """
        t = len(cand)
        if t == 1:
            for p in cand[0]:
                self.evaluate([int(p)], 0.0)
            return
        self.cand = cand
        self.min_in = _entry_bounds(self.lb, cand)  # for the completion bound
        self.seq, self.seq_tuple = [], []
        self.visited = [False] * t
        self.visited[0] = True
        for p in cand[0]:
            self._push(int(p), 0)
            self._extend(0.0, float(self.min_in.sum()))
            self._pop()

    def _push(self, p: int, j: int) -> None:
        self.seq.append(p)
        self.seq_tuple.append(j)

    def _pop(self) -> None:
        self.seq.pop()
        self.seq_tuple.pop()

    def _close(self, cost: float) -> None:
        """A complete sequence: evaluate its closed tour unless it is a reversed one or bound out."""
        if len(self.cand) > 2 and self.seq_tuple[1] > self.seq_tuple[-1]:
            return  # the reversed tour is visited too
        total = cost + float(self.lb[self.seq[-1], self.seq[0]])
        if total < self.best_travel - _EPS:
            self.evaluate(list(self.seq), total)

    def _extend(self, cost: float, rest_in: float) -> None:
        """Depth-first over the next tuple, cheapest move first; ``rest_in`` bounds the entries left."""
        t = len(self.cand)
        depth = len(self.seq)
        if depth == t:
            self._close(cost)
            return
        last = self.seq[-1]
        options = sorted(
            (float(self.lb[last, p]), j, int(p)) for j in range(t) if not self.visited[j] for p in self.cand[j]
        )
        for c, j, p in options:
            # still to enter: the other unvisited tuples and the start
            if cost + c + (rest_in - self.min_in[j]) >= self.best_travel - _EPS:
                continue
            self.visited[j] = True
            self._push(p, j)
            self._extend(cost + c, rest_in - self.min_in[j])
            self._pop()
            self.visited[j] = False
        if depth % 2 == 0:
            self.check_time()


def joint_optimum(
    points, machine: Machine | None = None, *, time_limit: float | None = 60.0, clock: Clock | None = None
) -> Plan:
    """The plan with the fewest steps and, among those, the shortest closed travel.

    Parameters
    ----------
    points
        (N, 2) coordinates in mm; N up to about 10–12 (at most 16 accepted).
    machine
        The machine; default ``Machine()`` (K = 2, Δ = 8, s_min = 96).
    time_limit
        Seconds for the travel search (the step count is always exact), or
        None for no limit.  When it bites, the best plan found is returned
        and ``plan.optimum.optimal`` is False.
    clock
        A :class:`~coverplan.clock.Clock` in place of ``time_limit`` (its stop
        ends the search too).

    Returns
    -------
    Plan
        A valid plan; ``plan.optimum`` (:class:`~coverplan.plan.OptimumStats`) holds ``optimal``,
        ``partitions`` (min-step partitions seen), ``lp_calls``, ``seconds``.

    Raises
    ------
    ValueError
        More than ``MAX_POINTS`` points, or none.
    TimeoutError
        The time limit ran out before any plan was found.

    Notes
    -----
    Exponential, hence "tiny": the placed tuples number O((N + 1)^K) (see
    :func:`placed_tuples`), the step DP is O(2^N) in time and memory, and
    the travel search visits, for each of the P min-step partitions into T
    sets, up to ``(T - 1)! / 2`` orders times the slot choices of the sets,
    each leaf costing one LP (:func:`sequence_travel`) unless it has no idle
    head.  Pruning by the edge bounds keeps N <= 10 at about a second on
    average (``benchmarks/bench_gap.py``).
    """
    machine = machine or Machine()
    pts = as_points(points)
    n = pts.shape[0]
    if n == 0 or n > MAX_POINTS:
        raise ValueError(f"joint_optimum is for 1..{MAX_POINTS} points, got {n}")
    t0 = time.perf_counter()
    clock = Clock.of(time_limit, clock=clock)

    placed = placed_tuples(pts, machine)
    masks = {m for m, _ in placed}
    f = min_steps(n, masks)
    n_steps = int(f[(1 << n) - 1])
    search = _TravelSearch(pts, machine, placed, masks, clock)
    parts = search.ordered_partitions(_partitions(n, masks, f))
    optimal = search.run(parts)

    if search.best_rows is None:
        raise TimeoutError("joint_optimum found no plan within the time limit")
    best_pos = search.best_pos
    if best_pos is None:
        best_pos = sequence_travel(pts, search.best_rows, machine)[1]
    p = Plan(machine=machine, n_points=n, steps=search.best_rows, positions=best_pos)
    assert p.n_steps == n_steps
    p.optimum = OptimumStats(
        lp_calls=search.lp_calls, partitions=len(parts), optimal=optimal, seconds=time.perf_counter() - t0
    )
    return p
