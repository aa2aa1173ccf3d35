"""Tests of :func:`coverplan.optimum.joint_optimum`: known answers, validity, the planner never beats it,
and agreement with an independent brute force on very small sets.

Every optimum here is searched without a time limit (``time_limit=None``): the default limit could bite on a
busy machine and leave a plan that is not proven optimal.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from conftest import assert_valid_plan
from scipy.optimize import linprog

import coverplan
from coverplan.optimum import joint_optimum, sequence_travel
from coverplan.split.greedy import band_greedy

M2 = coverplan.Machine(2)  # gap 80 mm, window 16 mm
M3 = coverplan.Machine(3)


def test_two_obvious_pairs():
    pts = np.array([[0, 0], [100, 0], [0, 50], [100, 50]], float)
    p = joint_optimum(pts, M2, time_limit=None)
    assert_valid_plan(pts, p)
    assert p.n_steps == 2
    assert p.travel == pytest.approx(100.0, abs=1e-9)
    assert sorted(map(tuple, p.steps.tolist())) == [(0, 1), (2, 3)]
    assert p.optimum.optimal


def test_beats_the_greedy_split():
    # band greedy pairs A with its nearest partner B and strands C and D
    pts = np.array([[0, 0], [81, 0], [90, 0], [165, 0]], float)
    g = band_greedy(pts, M2)
    assert g.tuples.shape[0] == 3
    p = joint_optimum(pts, M2, time_limit=None)
    assert_valid_plan(pts, p)
    assert p.n_steps == 2
    assert sorted(map(tuple, p.steps.tolist())) == [(0, 2), (1, 3)]
    assert p.travel == pytest.approx(162.0, abs=1e-9)


def test_idle_head_placed_optimally():
    # pair (0,0)-(100,0), singleton (0,30): the idle right head waits at (100, 14)
    pts = np.array([[0, 0], [100, 0], [0, 30]], float)
    p = joint_optimum(pts, M2, time_limit=None)
    assert_valid_plan(pts, p)
    assert p.n_steps == 2
    assert p.travel == pytest.approx(60.0, abs=1e-9)
    single = p.steps[(p.steps >= 0).sum(axis=1) == 1][0]
    assert single[0] == 2  # on the left head: the right head would have to move 80 mm


def test_one_point_and_one_step():
    pts = np.array([[5.0, 5.0]])
    for m in (M2, M3):
        p = joint_optimum(pts, m, time_limit=None)
        assert_valid_plan(pts, p)
        assert p.n_steps == 1 and p.travel == 0.0
    pts = np.array([[0, 0], [90, 3], [180, -3]], float)
    p = joint_optimum(pts, M3, time_limit=None)
    assert_valid_plan(pts, p)
    assert p.n_steps == 1 and p.travel == 0.0


def test_sequence_travel_of_a_fixed_order():
    pts = np.array([[0, 0], [100, 0], [0, 30]], float)
    travel, pos = sequence_travel(pts, np.array([[0, 1], [2, -1]]), M2)
    assert travel == pytest.approx(60.0, abs=1e-9)
    assert pos[1, 2] >= 80.0 - 1e-9 and abs(pos[1, 3] - 30.0) <= 16.0 + 1e-9


def _random_sets(count: int, seed: int):
    rng = np.random.default_rng(seed)
    for i in range(count):
        k = 3 if i % 4 == 3 else 2
        n = int(rng.integers(5, 10 if k == 2 else 9))
        yield rng.uniform([0, 0], [200, 40], (n, 2)), coverplan.Machine(k)


def test_planner_never_beats_the_optimum():
    for pts, m in _random_sets(20, 7):
        e = joint_optimum(pts, m, time_limit=None)
        assert e.optimum.optimal
        assert_valid_plan(pts, e)
        p = coverplan.solve(pts, m, split="best", seed=0).plan
        assert e.n_steps <= p.n_steps
        if e.n_steps == p.n_steps:
            assert e.travel <= p.travel + 1e-9 * max(1.0, p.travel)


# --- an independent brute force: every assignment of points to (step, head) cells ----------


def _lp_travel(pts: np.ndarray, cells: dict[int, tuple[int, int]], t: int, m: coverplan.Machine) -> float | None:
    """Least closed travel with every coordinate a variable (busy ones fixed by bounds)."""
    k = m.heads
    nv = t * 2 * k + (t if t > 1 else 0)
    bounds = [(None, None)] * nv
    for i, (s, r) in cells.items():
        bounds[(s * k + r) * 2] = (pts[i, 0], pts[i, 0])
        bounds[(s * k + r) * 2 + 1] = (pts[i, 1], pts[i, 1])
    rows, rhs = [], []

    def var(s, r, c):
        return (s * k + r) * 2 + c

    for s in range(t):
        for r in range(k - 1):
            a = np.zeros(nv)
            a[var(s, r, 0)], a[var(s, r + 1, 0)] = 1, -1
            rows.append(a)
            rhs.append(-m.gap)
        for r, q in itertools.permutations(range(k), 2):
            a = np.zeros(nv)
            a[var(s, r, 1)], a[var(s, q, 1)] = 1, -1
            rows.append(a)
            rhs.append(m.window)
    if t > 1:
        for s in range(t):
            e = t * 2 * k + s
            for r in range(k):
                for c in range(2):
                    for sign in (1, -1):
                        a = np.zeros(nv)
                        a[var(s, r, c)] += sign
                        a[var((s + 1) % t, r, c)] -= sign
                        a[e] = -1
                        rows.append(a)
                        rhs.append(0.0)
    cost = np.zeros(nv)
    cost[t * 2 * k :] = 1
    res = linprog(cost, A_ub=np.array(rows), b_ub=np.array(rhs), bounds=bounds, method="highs")
    return float(res.fun) if res.status == 0 else None


def _brute(pts: np.ndarray, m: coverplan.Machine) -> tuple[int, float]:
    n, k = pts.shape[0], m.heads
    for t in range(-(-n // k), n + 1):
        cells_all = [(s, r) for s in range(t) for r in range(k)]
        best = np.inf
        for perm in itertools.permutations(cells_all, n):
            if perm[0][0] != 0:  # rotations of the closed tour: point 0 at step 0
                continue
            if len({s for s, _ in perm}) != t:  # every step processes something
                continue
            # quick necessary check on busy heads before the LP
            ok = True
            for i, j in itertools.combinations(range(n), 2):
                (si, ri), (sj, rj) = perm[i], perm[j]
                if si == sj and (
                    abs(pts[i, 1] - pts[j, 1]) > m.window
                    or (pts[j, 0] - pts[i, 0]) * np.sign(rj - ri) < abs(rj - ri) * m.gap - 1e-9
                ):
                    ok = False
                    break
            if not ok:
                continue
            v = _lp_travel(pts, dict(enumerate(perm)), t, m)
            if v is not None:
                best = min(best, v)
        if np.isfinite(best):
            return t, best
    raise AssertionError("no plan")


@pytest.mark.parametrize("seed", range(6))
def test_brute_force_agrees(seed):
    rng = np.random.default_rng(100 + seed)
    m = M3 if seed == 5 else M2
    n = 4 if seed == 5 else 5
    pts = rng.uniform([0, 0], [200, 30], (n, 2))
    steps, travel = _brute(pts, m)
    p = joint_optimum(pts, m, time_limit=None)
    assert_valid_plan(pts, p)
    assert p.n_steps == steps
    assert p.travel == pytest.approx(travel, rel=1e-7, abs=1e-7)
