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
        p = solve(pts, Machine(k), baseline=False, time_limit=5.0).plan
        assert_valid_plan(pts, p)
        assert p.n_steps == 3000 and p.travel == 0.0
        assert p.single_order is None  # no single-head tour was planned for the guard
        assert p.metrics.chosen == "K heads"


def test_the_polish_reorders_a_poor_sequence_with_its_steps_fixed():
    # the time a limit kept for the joint search and the search did not use goes to the order of the steps:
    # a plan whose steps are shuffled is shortened, with the same steps (same tuples, any order is valid)
    from coverplan.clock import Clock
    from coverplan.plan.sequence import with_sequence
    from coverplan.planner import SolveParams
    from coverplan.planner.run import Run
    from coverplan.planner.stages import polish_stage

    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(0, 450, 4000), rng.uniform(0, 300, 4000)])
    for k in (2, 3):
        run = Run.of(pts, Machine(k), SolveParams(baseline=False, search="none"))
        p = solve(pts, Machine(k), baseline=False, search="none").plan
        shuffled = rng.permutation(p.n_steps)
        poor = with_sequence(p, p.steps[shuffled], p.positions[shuffled], run.passes, run.params.weight)
        out = polish_stage(run, poor, Clock.of(1.0))
        assert_valid_plan(pts, out)
        assert out.n_steps == poor.n_steps and out.travel < 0.5 * poor.travel
        assert sorted(map(tuple, np.sort(out.steps, axis=1))) == sorted(map(tuple, np.sort(poor.steps, axis=1)))
        assert "polish" in out.timings
        # without a limit the plan as it is: the polish only spends what a limit left
        same = polish_stage(run, poor, Clock())
        assert same is poor


def test_the_joint_search_on_time_prices_the_bit_stops():
    # 21 holes on a strip too narrow for pairs, all on head 0, bits of 20 hits: the stage gives the search the
    # tools' limits, and it moves one hole to head 1 (a gantry move) rather than stop 6 s for a fresh bit
    from coverplan.clock import Clock
    from coverplan.io import PointSet
    from coverplan.kinematics import bit_stop_seconds, preset
    from coverplan.order.idle import tuple_positions
    from coverplan.plan import Plan
    from coverplan.planner import SolveParams
    from coverplan.planner.run import Run
    from coverplan.planner.stages import joint_stage
    from coverplan.planner.timing import seconds

    n = 21
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(0, 40, n), 5.0 * np.arange(n)])
    ps = PointSet(xy=pts, tool=np.zeros(n, np.int64), tools=[{"index": 0, "name": "T01", "max_hits": 20}])
    m = Machine(2)
    spec = preset("mechanical")
    run = Run.of(ps, m, SolveParams(objective="time", kinematics=spec, baseline=False))
    steps = np.column_stack([np.arange(n), np.full(n, -1)]).astype(np.int64)
    start = Plan(m, n, steps, tuple_positions(pts, steps, m.sep, m.window))
    assert bit_stop_seconds(start, run.ps, spec) == spec.bit_change_s
    out = joint_stage(run, start, Clock())
    assert_valid_plan(pts, out)
    assert out.metrics.joint_search.moves > 0
    assert bit_stop_seconds(out, run.ps, spec) == 0.0
    assert seconds(out, run.ps, spec) < seconds(start, run.ps, spec) - 0.5 * spec.bit_change_s
