"""Tests of :mod:`coverplan.kinematics.check`: the continuous-time check catches what it must."""

from __future__ import annotations

import numpy as np
import pytest

from coverplan import kinematics as km
from coverplan.machine import Machine

from .helpers import A, V, crossing_plan, make_plan, spec


def test_checker_catches_mid_move_collision():
    plan, dwell = crossing_plan()
    assert plan.verify(np.array([[0, 0], [100, 0], [80, 0], [180, 0]])) == []  # valid at the steps
    s = spec()
    bad = km.check_motion(plan, s, policy="eager", dwell=dwell)
    assert len(bad) == 1 and "heads 0,1" in bad[0] and "< s_min" in bad[0]
    assert km.check_motion(plan, s, policy="eager", dwell=dwell, samples=0) == bad  # exact analysis alone
    assert km.check_motion(plan, s, policy="overlapped", dwell=dwell) == []
    assert km.check_motion(plan, s, policy="synchronous", dwell=dwell) == []


def test_checker_catches_dwell_outside_footprint():
    s = spec()
    plan = make_plan(1, [[0], [1]], [[0, 0], [300, 0]])
    rep = km.time_plan(plan, s)
    rep.dwell_start[1] = rep.move_start[1]  # pretend processing starts while moving
    bad = km.check_motion(plan, s, report=rep)
    assert len(bad) == 1 and "footprint in x" in bad[0]
    rep2 = km.time_plan(plan, s)
    assert km.check_motion(plan, s, report=rep2, points=[[0, 0], [300, 30]])[0].startswith(
        "head 0: 1 dwells leave the footprint in y"
    )


def test_checker_exact_finds_dip_between_samples():
    # a gap that dips only between breakpoints: both heads move, right one starts late
    left, right = km._Track(0.0, 0.0), km._Track(0.0, 200.0)
    lim = km.AxisLimits(V, A)
    left.move(0.0, km._profile_phases(150.0, lim), 0.0, 1.0)
    right.move(0.01, km._profile_phases(150.0, lim), 200.0, 1.0)
    gap, when = km._min_difference(right.done(), left.done(), 1.0, samples=0)
    ts = np.linspace(0, 1, 100001)
    dense = (right.done()(ts) - left.done()(ts)).min()
    assert gap <= dense + 1e-9 and gap == pytest.approx(dense, abs=1e-3)
    assert 0 < when < 1


@pytest.mark.parametrize("k", [3, 4, 6])
def test_gantry_plans_are_proved_in_continuous_time(k):
    import coverplan

    rng = np.random.default_rng(k)
    pts = rng.uniform(0, [k * 110.0, 40.0], (60, 2))
    plan = coverplan.solve(pts, Machine(k, 8.0, 96.0)).plan
    assert plan.verify(pts) == []
    assert (plan.steps >= 0).sum(axis=1).max() >= 3  # steps with three or more heads at work
    for policy in ("synchronous", "overlapped"):
        assert km.check_motion(plan, spec(), policy=policy, points=pts) == []
