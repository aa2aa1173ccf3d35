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
plan found so far is returned and ``plan.exact.optimal`` is
False.  The cost grows quickly with the number of steps and of partial
tuples (their slot choices), hence "tiny".
"""

from __future__ import annotations

import itertools
import time

import numpy as np
from scipy.optimize import linprog
from scipy.sparse import coo_matrix

from .machine import Machine, quantise, row_feasible_q
from .plan import ExactStats, Plan, closed_travel

__all__ = ["joint_optimum", "min_steps", "placed_tuples", "sequence_travel"]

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
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    n, k = pts.shape[0], machine.robots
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
    """
    rows = np.asarray(rows, dtype=np.int64).reshape(-1, machine.robots)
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
    if nv == 0:
        return closed_travel(const), const
    n_edges = t if t > 1 else 0
    nvar = nv + n_edges
    ri, ci, vals, rhs = [], [], [], []
    row = 0

    def add(terms: list[tuple[int, float]], b: float) -> None:
        nonlocal row
        for c, v in terms:
            ri.append(row)
            ci.append(c)
            vals.append(v)
        rhs.append(b)
        row += 1

    # edges: u - v - t_e <= 0 and v - u - t_e <= 0, constants moved to the right
    for e in range(n_edges):
        a, b = e, (e + 1) % t
        te = nv + e
        for c in range(2 * k):
            for s in (1.0, -1.0):  # s*(val_a - val_b) <= t_e
                terms, bnd = [(te, -1.0)], 0.0
                if var[a, c] >= 0:
                    terms.append((int(var[a, c]), s))
                else:
                    bnd -= s * const[a, c]
                if var[b, c] >= 0:
                    terms.append((int(var[b, c]), -s))
                else:
                    bnd += s * const[b, c]
                add(terms, bnd)
    sep, w = machine.sep, machine.window
    for i in range(t):
        # x spacing, every pair a < b: x_a - x_b <= -sep[b - a]
        for r, r2 in itertools.combinations(range(k), 2):
            c1, c2 = 2 * r, 2 * r2
            if var[i, c1] < 0 and var[i, c2] < 0:
                continue
            terms, bnd = [], -float(sep[r2 - r])
            if var[i, c1] >= 0:
                terms.append((int(var[i, c1]), 1.0))
            else:
                bnd -= const[i, c1]
            if var[i, c2] >= 0:
                terms.append((int(var[i, c2]), -1.0))
            else:
                bnd += const[i, c2]
            add(terms, bnd)
        # y window: y_r - y_s <= w for every ordered pair with a variable
        for r in range(k):
            for s_ in range(k):
                c1, c2 = 2 * r + 1, 2 * s_ + 1
                if r == s_ or (var[i, c1] < 0 and var[i, c2] < 0):
                    continue
                terms, bnd = [], w
                if var[i, c1] >= 0:
                    terms.append((int(var[i, c1]), 1.0))
                else:
                    bnd -= const[i, c1]
                if var[i, c2] >= 0:
                    terms.append((int(var[i, c2]), -1.0))
                else:
                    bnd += const[i, c2]
                add(terms, bnd)
    a_ub = coo_matrix((vals, (ri, ci)), shape=(row, nvar)).tocsr()
    cost = np.zeros(nvar)
    cost[nv:] = 1.0
    res = linprog(cost, A_ub=a_ub, b_ub=np.asarray(rhs), bounds=[(None, None)] * nvar, method="highs")
    if res.status != 0:
        return None
    pos = const.copy()
    mask = var >= 0
    pos[mask] = res.x[var[mask]]
    return closed_travel(pos), pos


class _Timeout(Exception):
    pass


def joint_optimum(points, machine: Machine | None = None, *, time_limit: float | None = 60.0) -> Plan:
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
        and ``plan.exact.optimal`` is False.

    Returns
    -------
    Plan
        A valid plan; ``plan.exact`` (:class:`~coverplan.plan.ExactStats`) holds ``optimal``,
        ``partitions`` (min-step partitions seen), ``lp_calls``, ``seconds``.

    Raises
    ------
    ValueError
        More than ``MAX_POINTS`` points, or none.
    """
    from .machine import as_points

    machine = machine or Machine()
    pts = as_points(points)
    n, k = pts.shape[0], machine.robots
    if n == 0 or n > MAX_POINTS:
        raise ValueError(f"joint_optimum is for 1..{MAX_POINTS} points, got {n}")
    t0 = time.perf_counter()
    deadline = None if time_limit is None else t0 + float(time_limit)

    placed = placed_tuples(pts, machine)
    masks = {m for m, _ in placed}
    f = min_steps(n, masks)
    full = (1 << n) - 1
    n_steps = int(f[full])

    rows = np.array([r for _, r in placed], dtype=np.int64).reshape(-1, k)
    pmask = np.array([m for m, _ in placed], dtype=np.int64)
    lo, hi = _intervals(pts, rows, machine)
    lb = _edge_bounds(lo, hi)
    exact_row = (rows >= 0).all(axis=1)  # no idle head: the bound is the cost
    by_mask: dict[int, np.ndarray] = {}
    for m in masks:
        by_mask[m] = np.flatnonzero(pmask == m)

    # partitions with a cheap bound: every tuple must be entered once
    parts = []
    for part in _partitions(n, masks, f):
        if len(part) == 1:
            parts.append((0.0, part))
            continue
        cand = [by_mask[m] for m in part]
        bound = 0.0
        for j, c in enumerate(cand):
            others = np.concatenate([cand[i] for i in range(len(cand)) if i != j])
            bound += float(lb[np.ix_(others, c)].min())
        parts.append((bound, part))
    parts.sort(key=lambda x: x[0])

    best = [np.inf, None, None]  # travel, rows, positions
    stats = {"lp_calls": 0, "partitions": len(parts), "optimal": True}

    def check_time() -> None:
        if deadline is not None and time.perf_counter() > deadline:
            raise _Timeout

    def evaluate(seq: list[int], bound: float) -> None:
        seq_rows = rows[seq]
        if all(exact_row[s] for s in seq):
            if bound < best[0] - _EPS:
                best[:] = [bound, seq_rows, None]
            return
        stats["lp_calls"] += 1
        check_time()
        res = sequence_travel(pts, seq_rows, machine)
        if res is not None and res[0] < best[0] - _EPS:
            best[:] = [res[0], seq_rows, res[1]]

    def search_partition(cand: list[np.ndarray]) -> None:
        """Branch and bound over the sequences of placed tuples of one partition."""
        t = len(cand)
        if t == 1:
            for p in cand[0]:
                evaluate([int(p)], 0.0)
            return
        # least bound of entering each tuple, for the completion bound
        min_in = np.array(
            [float(lb[np.ix_(np.concatenate([cand[i] for i in range(t) if i != j]), cand[j])].min()) for j in range(t)]
        )
        seq: list[int] = []
        seq_tuple: list[int] = []
        visited = [False] * t

        def dfs(cost: float, rest_in: float) -> None:
            depth = len(seq)
            if depth == t:
                if t > 2 and seq_tuple[1] > seq_tuple[-1]:
                    return  # the reversed tour is visited too
                total = cost + float(lb[seq[-1], seq[0]])
                if total < best[0] - _EPS:
                    evaluate(list(seq), total)
                return
            last = seq[-1]
            options = sorted((float(lb[last, p]), j, int(p)) for j in range(t) if not visited[j] for p in cand[j])
            for c, j, p in options:
                # still to enter: the other unvisited tuples and the start
                if cost + c + (rest_in - min_in[j]) >= best[0] - _EPS:
                    continue
                visited[j] = True
                seq.append(p)
                seq_tuple.append(j)
                dfs(cost + c, rest_in - min_in[j])
                seq.pop()
                seq_tuple.pop()
                visited[j] = False
            if depth % 2 == 0:
                check_time()

        visited[0] = True
        for p in cand[0]:
            seq.append(int(p))
            seq_tuple.append(0)
            dfs(0.0, float(min_in.sum()))
            seq.pop()
            seq_tuple.pop()

    try:
        for pbound, part in parts:
            if pbound >= best[0] - _EPS:
                break
            check_time()
            search_partition([by_mask[m] for m in part])
    except _Timeout:
        stats["optimal"] = False

    travel, best_rows, best_pos = best
    if best_rows is None:
        raise TimeoutError("joint_optimum found no plan within the time limit")
    if best_pos is None:
        res = sequence_travel(pts, best_rows, machine)
        best_pos = res[1]
    stats["seconds"] = time.perf_counter() - t0
    p = Plan(machine=machine, n_points=n, steps=best_rows, positions=best_pos)
    assert p.n_steps == n_steps
    p.exact = ExactStats(**stats)
    return p
