"""Lower bounds on the number of steps (coverplan.split.bounds) against brute force."""

from __future__ import annotations

from fractions import Fraction
from itertools import product

import numpy as np
import pytest

from coverplan.machine import Machine
from coverplan.optimum import min_steps, placed_tuples
from coverplan.split import split
from coverplan.split.bounds import groups_by_y, pair_bound, step_lower_bound
from coverplan.split.matching import exact_split


def optimum(pts: np.ndarray, m: Machine) -> int:
    masks = {mask for mask, _ in placed_tuples(pts, m)}
    return int(min_steps(len(pts), masks)[-1])


def tiny_sets(seed: int, count: int, n_max: int = 9):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        n = int(rng.integers(1, n_max + 1))
        kind = rng.integers(0, 4)
        if kind == 0:  # one band, wide
            p = np.column_stack([rng.uniform(0, 400, n), rng.uniform(0, 16, n)])
        elif kind == 1:  # a few bands
            p = np.column_stack([rng.uniform(0, 400, n), rng.uniform(0, 50, n)])
        elif kind == 2:  # a dense column and a spread
            x = np.where(rng.random(n) < 0.5, rng.uniform(300, 370, n), rng.uniform(0, 300, n))
            p = np.column_stack([x, rng.uniform(0, 30, n)])
        else:  # grid ties at the compatibility boundaries
            p = np.column_stack([rng.integers(0, 6, n) * 80.0, rng.integers(0, 4, n) * 8.0])
        yield p


@pytest.mark.parametrize("k,spacing", [(3, "gantry"), (4, "gantry"), (3, "paper"), (4, "paper")])
def test_bound_never_exceeds_the_optimum(k, spacing):
    m = Machine(k, spacing=spacing)
    m2 = Machine(2)
    tight = 0
    for i, p in enumerate(tiny_sets(100 * k + (spacing == "paper"), 40)):
        opt = optimum(p, m)
        ex = exact_split(p, m2)
        assert ex.certified
        b = step_lower_bound(p, m, matching=ex)
        assert b["lower_bound"] <= opt, (i, p.tolist(), b, opt)
        for part in ("count", "window", "drift", "pairs", "pairs_global"):
            assert b[part] <= opt, (part, b, opt)
        tight += b["lower_bound"] == opt
        s = split(p, m)
        assert s.tuples.shape[0] >= opt
        assert s.info["lower_bound"] <= opt
    assert tight >= 20  # the bound is not trivially weak on these sets


def test_pair_bound_formulas():
    for n, nu in product(range(0, 30), range(0, 16)):
        nu = min(nu, n // 2)
        # K = 4: max(n/4, (n - nu)/2, n - 2 nu); K = 2: n - nu; K = 3: max(n/3, n - 2 nu)
        assert pair_bound(n, nu, 4) == max(-(-n // 4), -(-(n - nu) // 2), n - 2 * nu)
        assert pair_bound(n, nu, 2) == max(n - nu, -(-n // 2))
        assert pair_bound(n, nu, 3) == max(-(-n // 3), n - 2 * nu)
        assert pair_bound(n, nu, 1) == n
    # brute force over step-size mixes for K = 5
    for n in range(1, 11):
        for nu in range(0, n // 2 + 1):
            best = None
            for c in product(*(range(n // (L + 1) + 1) for L in range(5))):
                if (
                    sum((L + 1) * v for L, v in enumerate(c)) == n
                    and sum(((L + 1) // 2) * v for L, v in enumerate(c)) <= nu
                ):
                    best = sum(c) if best is None else min(best, sum(c))
            assert pair_bound(n, nu, 5) <= best
    assert pair_bound(10**9, 3 * 10**8, 4) == 4 * 10**8  # n - 2 nu
    assert Fraction(pair_bound(10**9, 4 * 10**8 + 1, 4)) == Fraction(6 * 10**8 - 1, 2) + Fraction(1, 2)


def test_groups_and_sums():
    # two groups 17 mm apart in y: the bound is the sum, each group a column of 3 incompatible points
    p = np.array([[0, 0], [10, 0], [20, 0], [0, 40], [10, 40], [20, 40.0]])
    g = groups_by_y(np.rint(p[:, 1] * 1e7).astype(np.int64), Machine(4).window_q)
    assert len(set(g[:3])) == 1 and len(set(g[3:])) == 1 and g[0] != g[3]
    b = step_lower_bound(p, Machine(4))
    assert b["groups"] == 2 and b["count"] == 6 and b["lower_bound"] == 6
    assert optimum(p, Machine(4)) == 6


def test_drift_beats_static_windows():
    # two bands, each with a dense column at a different x (static windows see one column only)
    rng = np.random.default_rng(3)
    a = np.column_stack([rng.uniform(0, 60, 200), rng.uniform(0, 15, 200)])
    b = np.column_stack([rng.uniform(200, 260, 200), rng.uniform(40, 55, 200)])
    c = np.column_stack([rng.uniform(0, 450, 40), rng.uniform(0, 55, 40)])
    p = np.vstack([a, b, c])
    bd = step_lower_bound(p, Machine(4))
    assert bd["groups"] == 1
    assert bd["drift"] >= 400 > bd["window"]
    s = split(p, Machine(4))
    assert s.tuples.shape[0] >= bd["lower_bound"]


def test_empty_and_single():
    assert step_lower_bound(np.zeros((0, 2)), Machine(4))["lower_bound"] == 0
    assert step_lower_bound(np.array([[1.0, 2.0]]), Machine(4))["lower_bound"] == 1
    assert step_lower_bound(np.array([[1.0, 2.0], [500, 2.0]]), Machine(1))["lower_bound"] == 2
