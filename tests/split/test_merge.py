"""Merging partial tuples: fewer steps, every tuple still feasible."""

from __future__ import annotations

import numpy as np
from conftest import assert_valid_plan

import coverplan
from coverplan import Machine
from coverplan.split import Split, split
from coverplan.split.merge import merge_partials


def _feasible(points, tuples, m):
    for row in tuples:
        pts = np.full((m.heads, 2), np.nan)
        pts[row >= 0] = points[row[row >= 0]]
        assert m.feasible_tuple(pts), row


def test_two_partials_that_fit_become_one_step():
    pts = np.array([[0.0, 0.0], [100.0, 1.0], [200.0, 2.0], [300.0, 3.0]])
    m = Machine(4)
    s = Split(np.array([[0, 1, -1, -1], [2, 3, -1, -1]]), "test")
    out = merge_partials(pts, s, m)
    assert out.tuples.shape[0] == 1 and sorted(out.tuples[0].tolist()) == [0, 1, 2, 3]
    _feasible(pts, out.tuples, m)


def test_partials_that_do_not_fit_stay_apart():
    pts = np.array([[0.0, 0.0], [100.0, 1.0], [150.0, 2.0], [300.0, 3.0]])  # 150 - 100 < 80
    m = Machine(4)
    s = Split(np.array([[0, 1, -1, -1], [2, 3, -1, -1]]), "test")
    assert merge_partials(pts, s, m).tuples.shape[0] == 2


def test_best_k4_split_never_worse_and_valid():
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(0, 500, 3000), rng.uniform(0, 200, 3000)])
    for k in (3, 4):
        m = Machine(k)
        g = split(pts, m, "greedy")
        b = split(pts, m, "best")
        assert b.tuples.shape[0] <= g.tuples.shape[0]
        assert sorted(b.tuples[b.tuples >= 0].tolist()) == list(range(3000))
        _feasible(pts, b.tuples, m)
    p = coverplan.solve(pts[:800], Machine(4), split="best").plan
    assert_valid_plan(pts[:800], p)


def test_k_heads_never_split_worse_than_two():
    # a narrow strip: a third head never fits, so K = 4 must fall back to the best two-head split
    rng = np.random.default_rng(4)
    pts = np.column_stack([rng.uniform(0, 170, 400), rng.uniform(0, 100, 400)])
    two = split(pts, Machine(2), "best")
    for k in (3, 4):
        s = split(pts, Machine(k), "best")
        assert s.tuples.shape[0] <= two.tuples.shape[0]
        _feasible(pts, s.tuples, Machine(k))
        assert sorted(s.tuples[s.tuples >= 0].tolist()) == list(range(400))
