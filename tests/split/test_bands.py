"""The band-exact round-robin K-tuple split (coverplan.split.bands) and the K > 2 "best" split."""

from __future__ import annotations

import naive
import numpy as np
import pytest

from coverplan.machine import Machine
from coverplan.optimum import min_steps, placed_tuples
from coverplan.split import ktuple_best, split
from coverplan.split.bands import band_rr, band_rr_best
from coverplan.split.merge import merge_partials


def check(s, pts, m):
    msg = naive.valid_split(s.tuples, pts, m.heads, m.delta, m.s_min, m.y_rule, spacing=m.spacing)
    assert msg is None, msg


def sets(seed, count, n=(20, 400)):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        k = int(rng.integers(*n))
        kind = rng.integers(0, 5)
        if kind == 0:
            p = np.column_stack([rng.uniform(0, 450, k), rng.uniform(0, 120, k)])
        elif kind == 1:  # a dense column
            x = np.where(rng.random(k) < 0.4, rng.uniform(300, 370, k), rng.uniform(0, 450, k))
            p = np.column_stack([x, rng.uniform(0, 60, k)])
        elif kind == 2:  # ties on the compatibility boundaries
            p = np.column_stack([rng.integers(0, 7, k) * 80.0, rng.integers(0, 8, k) * 8.0])
        elif kind == 3:  # one band
            p = np.column_stack([rng.uniform(0, 500, k), rng.uniform(0, 16, k)])
        else:  # duplicates
            b = np.column_stack([rng.uniform(0, 450, 6), rng.uniform(0, 30, 6)])
            p = b[rng.integers(0, 6, k)]
        yield p


@pytest.mark.parametrize("k,spacing", [(3, "gantry"), (4, "gantry"), (4, "paper"), (6, "gantry")])
def test_band_split_is_valid(k, spacing):
    m = Machine(k, spacing=spacing)
    for p in sets(k * 7 + len(spacing), 25):
        for sub in (1, 4):
            s = band_rr(p, m, offset=3.0, sub=sub)
            check(s, p, m)
        s = split(p, m)
        check(s, p, m)
        assert s.tuples.shape[0] >= s.info["lower_bound"]


@pytest.mark.parametrize("k,spacing", [(3, "gantry"), (4, "gantry"), (4, "paper")])
def test_one_band_is_optimal(k, spacing):
    # every point in one band of height 2*delta: the round-robin split is the optimum
    m = Machine(k, spacing=spacing)
    rng = np.random.default_rng(k)
    for _ in range(25):
        n = int(rng.integers(1, 9))
        p = np.column_stack([rng.choice([rng.uniform(0, 400), 0.0]) + rng.uniform(0, 400, n), rng.uniform(0, 15.9, n)])
        masks = {mask for mask, _ in placed_tuples(p, m)}
        opt = int(min_steps(n, masks)[-1])
        s = band_rr(p, m, sub=1)
        check(s, p, m)
        assert s.tuples.shape[0] == opt


def test_mean_rule_checked():
    m = Machine(4, y_rule="mean")
    rng = np.random.default_rng(5)
    p = np.column_stack([rng.uniform(0, 450, 300), rng.uniform(0, 40, 300)])
    b = band_rr_best(p, m)
    if b is not None:
        check(b, p, m)
    check(split(p, m), p, m)


def test_best_never_worse_than_greedy_and_merge():
    for k in (3, 4):
        m = Machine(k)
        for p in sets(11 + k, 12, n=(200, 1500)):
            old = merge_partials(p, ktuple_best(p, m), m)
            s = split(p, m)
            check(s, p, m)
            assert s.tuples.shape[0] <= old.tuples.shape[0]
            assert s.info["greedy_tuples"] in (None, old.tuples.shape[0])
            lb = s.info["lower_bound"]
            assert 1 <= lb <= s.tuples.shape[0]
            assert s.info["steps_over_bound"] == pytest.approx(s.tuples.shape[0] / lb)


def test_panel_columns_multiple_of_k_all_full():
    # a board repeated in 8 columns at pitch >= s_min: every step full, the same hole in 4 boards
    rng = np.random.default_rng(9)
    board = np.column_stack([rng.uniform(0, 90, 150), rng.uniform(0, 90, 150)])
    pitch = 100.0
    p = np.vstack([board + [c * pitch, r * pitch] for r in range(2) for c in range(8)])
    s = split(p, Machine(4))
    check(s, p, Machine(4))
    assert s.tuples.shape[0] == len(p) // 4 == s.info["lower_bound"]
    assert s.full == s.tuples.shape[0]


def test_deterministic():
    p = next(sets(3, 1, n=(500, 501)))
    a, b = split(p, Machine(4)), split(p, Machine(4))
    assert np.array_equal(a.tuples, b.tuples)


def test_far_apart_bands_cost_no_memory():
    # y spread over 2e9 mm (the limit): only non-empty slabs are looked at
    p = np.array([[0, 0], [100, 1e9], [200, 5], [300, -1e9], [400, 1e9 - 3]], float)
    s = split(p, Machine(4))
    check(s, p, Machine(4))
    assert s.tuples.shape[0] == s.info["lower_bound"] == 3
