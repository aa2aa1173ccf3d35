"""Tests of :mod:`coverplan.sweep.task`: the time columns of a task, the makespans of :func:`coverplan.solve`."""

from __future__ import annotations

import pytest

from coverplan.sweep import run_sweep


def test_time_columns_with_a_machine(tmp_path, boards):
    res = run_sweep(
        [boards[2]],
        heads=[1, 2],
        s_min=[96.0],
        delta=[8.0],
        out=tmp_path / "o",
        split="greedy",
        serial=True,
        kinematics="laser",
        objective="time",
        plots=False,
    )
    assert res.failed == 0
    one, two = res
    assert one["time_gain"] == pytest.approx(1.0, rel=0.05)  # K = 1 plan vs the baseline tour: same points
    assert two["makespan"] > 0 and two["makespan_overlapped"] <= two["makespan"] + 1e-9
    assert two["single_makespan"] == pytest.approx(one["single_makespan"])  # one baseline per input
    assert one["makespan"] == pytest.approx(one["single_makespan"], rel=0.05)
    assert two["time_gain"] == pytest.approx(two["single_makespan"] / two["makespan"])


def test_time_objective_gives_the_makespans_of_solve(tmp_path, boards):
    # the sweep and `coverplan plan --objective time` are one code path: coverplan.solve
    import coverplan
    from coverplan.io import read_points

    res = run_sweep(
        [boards[2]],
        heads=[2],
        s_min=[96.0],
        delta=[8.0],
        out=tmp_path / "o",
        serial=True,
        kinematics="laser",
        objective="time",
        plots=False,
    )
    ps = read_points(boards[2])
    p = coverplan.solve(ps, coverplan.Machine(2), coverplan.SolveParams(objective="time", kinematics="laser")).plan
    assert res[0]["makespan"] == pytest.approx(p.metrics.time.synchronous, rel=1e-12)
    assert res[0]["makespan_overlapped"] == pytest.approx(p.metrics.time.overlapped, rel=1e-12)
    assert res[0]["steps"] == p.n_steps
