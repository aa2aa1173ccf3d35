"""The compiled time model is the kinematic one: ``plan_seconds`` equals ``time_plan`` (synchronous)."""

from __future__ import annotations

import numpy as np
import pytest

import coverplan
from coverplan import Machine
from coverplan.io.read.pointset import PointSet
from coverplan.kinematics import point_dwell, preset, time_plan
from coverplan.kinematics.compiled import plan_seconds
from coverplan.plan import Plan


def _points(n: int, seed: int) -> PointSet:
    rng = np.random.default_rng(seed)
    tools = [{"index": i, "name": f"T{i + 1:02d}", "diameter": 0.3 + 0.2 * i, "plated": None} for i in range(3)]
    return PointSet(xy=rng.uniform(0, [400, 300], (n, 2)), tool=rng.integers(0, 3, n), tools=tools)


@pytest.mark.parametrize("machine", ["laser", "mechanical"])
@pytest.mark.parametrize("k", [1, 2, 3])
def test_plan_seconds_equals_time_plan(machine, k):
    spec = preset(machine)
    assert spec.x.jerk is None and spec.y.jerk is None  # the compiled model's profiles: trapezoidal
    ps = _points(80, k)
    p = coverplan.solve(ps, Machine(k), search="none", threads=1, kinematics=spec, tools="merge").plan
    rng = np.random.default_rng(7)
    for order in (np.arange(p.n_steps), rng.permutation(p.n_steps)):  # the planned order and a poor one
        steps, pos = p.steps[order], p.positions[order]
        plan = Plan(machine=p.machine, n_points=p.n_points, steps=steps, positions=pos)
        dwell = point_dwell(spec, p.n_points, dwell=ps.dwell, tool=ps.tool, tools=ps.tools)
        compiled = plan_seconds(ps.xy, steps, pos, p.machine, spec, dwell, ps.tool)
        model = time_plan(plan, spec, policy="synchronous", points=ps).makespan
        assert compiled == pytest.approx(model, rel=1e-9)


@pytest.mark.parametrize("k", [1, 2, 3])
def test_plan_seconds_equals_time_plan_with_a_controller(k):
    """The controller's model in both: coordinated lines, one tool change for every head, per-step seconds."""
    from dataclasses import replace

    from coverplan.kinematics import AxisLimits
    from coverplan.kinematics.spec import ControllerSpec

    # v/a differ between the axes (0.1 s and 0.04 s), so a coordinated line is slower than either axis alone
    ctl = ControllerSpec(step_s=0.021, head_s=0.004, move_s=0.003, coordinated=True)
    spec = replace(preset("mechanical"), y=AxisLimits(200.0, 5000.0), controller=ctl)
    ps = _points(80, 10 + k)
    p = coverplan.solve(ps, Machine(k), search="none", threads=1, kinematics=spec, tools="merge").plan
    rng = np.random.default_rng(3)
    for order in (np.arange(p.n_steps), rng.permutation(p.n_steps)):
        steps, pos = p.steps[order], p.positions[order]
        plan = Plan(machine=p.machine, n_points=p.n_points, steps=steps, positions=pos)
        dwell = point_dwell(spec, p.n_points, dwell=ps.dwell, tool=ps.tool, tools=ps.tools)
        compiled = plan_seconds(ps.xy, steps, pos, p.machine, spec, dwell, ps.tool)
        rep = time_plan(plan, spec, policy="synchronous", points=ps)
        assert compiled == pytest.approx(rep.makespan, rel=1e-9)
        idle = replace(ctl, step_s=0.0, head_s=0.0, move_s=0.0)
        plain = time_plan(plan, replace(spec, controller=idle), policy="synchronous", points=ps)
        assert rep.makespan - plain.makespan > 0.02 * (p.n_steps - 1)  # the controller's seconds count
        # a tool change is one stop for every head: as many as the step's tool changes, never per head
        tool = ps.tool[steps[np.arange(len(steps)), np.argmax(steps >= 0, axis=1)]]
        assert (rep.parts[:, 2] > 0).sum() == (np.diff(tool) != 0).sum()
