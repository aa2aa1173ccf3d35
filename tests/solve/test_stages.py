"""The stages after the pipeline: here the never-worse guard's quick exits."""

from __future__ import annotations

import numpy as np
from conftest import assert_valid_plan

from coverplan import Machine, solve


def test_copies_of_one_point_skip_the_one_head_plan():
    # 10^6 copies at K = 4 / 8 spent seconds past a 10 s limit on the guard's one-head plan: a plan of a
    # step per point with no travel ties any one-head plan, so the guard returns at once
    pts = np.tile([[10.0, 20.0]], (3000, 1))
    for k in (4, 8):
        p = solve(pts, Machine(k), baseline=False, time_limit=5.0)
        assert_valid_plan(pts, p)
        assert p.n_steps == 3000 and p.travel == 0.0
        assert p.single_order is None  # no single-head tour was planned for the guard
        assert p.metrics.chosen == "K heads"
