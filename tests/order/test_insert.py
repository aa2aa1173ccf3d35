"""Cheapest insertion of the partial tuples (coverplan.order.insert, paper Section V-C)."""

from __future__ import annotations

import numpy as np
from conftest import assert_valid_plan
from hypothesis import given, settings
from hypothesis import strategies as st

import coverplan
import coverplan.split
from coverplan import Machine, Plan
from coverplan.order.idle import tuple_positions
from coverplan.order.insert import cheapest_insertion


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31), k=st.sampled_from([2, 3, 4]))
def test_insertion_keeps_every_tuple_once_and_valid(seed, k):
    rng = np.random.default_rng(seed)
    n = 150
    pts = np.column_stack([rng.uniform(0, 100 * k, n), rng.uniform(0, 50, n)])
    m = Machine(k)
    sp = coverplan.split.split(pts, m, "greedy")
    tuples = sp.tuples.copy()
    busy = tuples >= 0
    full = np.flatnonzero(busy.all(axis=1))
    partial = np.flatnonzero(~busy.all(axis=1))
    if full.size == 0:
        return
    pos = tuple_positions(pts, tuples, m.sep, m.window)
    seq = cheapest_insertion(pos, busy, full, partial, m.sep, m.window)
    assert sorted(seq.tolist()) == list(range(tuples.shape[0]))
    from coverplan.order.idle import sync_tuples

    sync_tuples(tuples, busy)
    assert_valid_plan(pts, Plan(m, n, tuples[seq], pos[seq]))


def test_a_lone_point_goes_to_the_head_that_costs_least():
    # five pairs, and a lone point at the far left that no point can pair with (y too far):
    # on head 1 it would push head 0 80 mm further left, so head 0 takes it
    m = Machine(2)
    left = np.column_stack([np.full(5, 100.0), np.arange(5) * 10.0])
    pts = np.vstack([left, left + [100.0, 0.0], [[0.0, 200.0]]])
    p = coverplan.solve(pts, m).plan
    assert p.n_steps == 6
    assert p.steps[(p.steps == 10).any(axis=1)][0].tolist() == [10, -1]
    # handed to the insertion on head 1, it is moved to head 0
    tuples = np.array([[i, i + 5] for i in range(5)] + [[-1, 10]])
    busy = tuples >= 0
    pos = tuple_positions(pts, tuples, m.sep, m.window)
    seq = cheapest_insertion(pos, busy, np.arange(5), np.array([5]), m.sep, m.window)
    from coverplan.order.idle import sync_tuples

    sync_tuples(tuples, busy)
    assert tuples[5].tolist() == [10, -1]
    assert_valid_plan(pts, Plan(m, 11, tuples[seq], pos[seq]))
