"""The planner's seconds: the compiled model with the bit stops is the kinematic model's makespan."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import assert_valid_plan

from coverplan import Machine, Plan, solve
from coverplan.io import PointSet
from coverplan.kinematics import bit_stop_seconds, preset, time_plan
from coverplan.order.idle import tuple_positions
from coverplan.planner.timing import seconds
from coverplan.split import split as split_points


@pytest.mark.parametrize("controller", [True, False])
@pytest.mark.parametrize("k,mixed", [(2, False), (2, True), (3, True)])
def test_seconds_with_hit_limits_are_the_kinematic_makespan(k, mixed, controller):
    # tools by stretches of steps (the passes) or mixed within steps (merged tools), limits small enough that
    # the stops land everywhere, some of them on a tool change (a stop then costs what the change leaves)
    spec = replace(preset("mechanical"), bit_change_s=30.0)
    if not controller:
        spec = replace(spec, controller=None)
    for seed in range(4):
        rng = np.random.default_rng(seed)
        n = 150
        pts = np.column_stack([rng.uniform(0, 110 * k, n), rng.uniform(0, 60, n)])
        m = Machine(k)
        steps = split_points(pts, m, "greedy").tuples
        steps = steps[rng.permutation(steps.shape[0])]
        tool = np.zeros(n, dtype=np.int64)
        if mixed:
            tool = rng.integers(0, 3, n).astype(np.int64)
        else:
            for t, row in enumerate(steps):
                tool[row[row >= 0]] = 3 * t // steps.shape[0]
        tools = [{"index": i, "name": f"T{i + 1:02d}", "max_hits": int(rng.integers(4, 15))} for i in range(3)]
        ps = PointSet(xy=pts, tool=tool, tools=tools)
        plan = Plan(m, n, steps, tuple_positions(pts, steps, m.sep, m.window))
        assert bit_stop_seconds(plan, ps, spec) > 0
        assert seconds(plan, ps, spec) == pytest.approx(time_plan(plan, spec, points=ps).makespan, rel=1e-9)


def test_a_plan_on_time_with_hit_limits_reports_the_stops_it_planned_around():
    rng = np.random.default_rng(2)
    n = 300
    pts = np.column_stack([rng.uniform(0, 300, n), rng.uniform(0, 100, n)])
    tool = (pts[:, 0] > 150).astype(np.int64)
    tools = [{"index": i, "name": f"T{i + 1:02d}", "diameter": 0.3 + 0.1 * i, "max_hits": 30} for i in range(2)]
    ps = PointSet(xy=pts, tool=tool, tools=tools)
    spec = replace(preset("mechanical"), bit_change_s=20.0)
    res = solve(ps, Machine(2), objective="time", kinematics=spec, baseline=False, seed=1)
    plan = res.plan
    assert_valid_plan(pts, plan)
    assert plan.bit_changes  # the finished plan's own changes: the ones its time counts
    sync = plan.metrics.time.synchronous
    assert sync == pytest.approx(time_plan(plan, spec, points=res.points).makespan, rel=1e-9)
    assert sync == pytest.approx(seconds(plan, res.points, spec), rel=1e-9)
    assert bit_stop_seconds(plan, res.points, spec) > 0
