"""The first run's warm-up: when it starts, what its plan is, and that it never changes a plan."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_valid_plan

import coverplan
from coverplan.jit import warmup
from coverplan.machine import Machine
from coverplan.planner import SolveParams


@pytest.fixture
def fresh(monkeypatch):
    """The module's state of a process that has started no warm-up."""
    monkeypatch.setattr(warmup, "_started", False)
    monkeypatch.setattr(warmup, "_process", None)
    monkeypatch.delenv("COVERPLAN_WARMUP", raising=False)
    return monkeypatch


def test_not_wanted_on_one_thread_when_turned_off_or_when_cached(fresh):
    fresh.setattr(warmup, "search_kernels_cached", lambda: False)
    assert warmup.wanted(2)
    assert not warmup.wanted(1)
    fresh.setenv("COVERPLAN_WARMUP", "0")
    assert not warmup.wanted(2)
    fresh.delenv("COVERPLAN_WARMUP")
    fresh.setattr(warmup, "search_kernels_cached", lambda: True)
    assert not warmup.wanted(2)


def test_the_search_kernels_of_this_process_are_cached():
    coverplan.solve(np.array([[0.0, 0.0], [100.0, 1.0], [5.0, 30.0], [110.0, 31.0]]), Machine(heads=2))
    assert warmup.search_kernels_cached()


def test_the_warm_up_plan_is_cheap_and_keeps_the_choices_that_pick_kernels():
    params = SolveParams(objective="time", kinematics="laser", baseline=True, time_limit=5.0, threads=2, weight=0.3)
    got = warmup._warm_params(params)
    assert (got.split, got.time_limit, got.threads, got.baseline, got.report) == ("greedy", None, 1, False, False)
    assert (got.objective, got.kinematics, got.search, got.weight) == ("time", "laser", "joint", 0.3)


@pytest.mark.parametrize("robots", [2, 3])
def test_the_warm_up_plan_runs_for_the_machine(robots):
    warmup.warm_plan(coverplan.solve, Machine(heads=robots), warmup._warm_params(SolveParams()))


def test_started_once_a_process_in_a_child_that_plans_and_ends(fresh):
    fresh.setattr(warmup, "search_kernels_cached", lambda: False)
    assert warmup.start(Machine(heads=2), SolveParams(), threads=2)
    proc = warmup._process
    assert proc is not None
    assert not warmup.start(Machine(heads=2), SolveParams(), threads=2)  # one a process
    warmup.wait()
    assert proc.returncode == 0
    assert warmup._process is None


def test_wait_returns_at_once_on_stop(fresh):
    class Running:
        def poll(self):
            return None

    fresh.setattr(warmup, "_process", Running())
    warmup.wait(stop=lambda: True)  # returns, never waits WAIT_S
    assert warmup._process is not None


def test_a_plan_is_the_same_with_and_without_a_warm_up(fresh):
    xy = np.random.default_rng(3).uniform(0, 300, (120, 2))
    fresh.setattr(warmup, "search_kernels_cached", lambda: False)
    with_warm = coverplan.solve(xy, Machine(heads=2), SolveParams(threads=2, deterministic=True)).plan
    assert warmup._started
    fresh.setenv("COVERPLAN_WARMUP", "0")
    fresh.setattr(warmup, "_started", False)
    without = coverplan.solve(xy, Machine(heads=2), SolveParams(threads=2, deterministic=True)).plan
    assert np.array_equal(with_warm.steps, without.steps)
    assert with_warm.metrics.travel == without.metrics.travel
    assert_valid_plan(xy, with_warm)


@pytest.mark.parametrize("spacing", ["gantry", "paper"])
@pytest.mark.parametrize("robots", [1, 2, 3, 4])
def test_the_search_plan_made_by_hand_is_a_plan_of_the_machine(robots, spacing):
    machine = Machine(heads=robots, spacing=spacing)
    pts, steps, positions = warmup.search_plan(machine, 40)
    assert steps.shape == (40, robots)
    assert np.array_equal(np.sort(steps.ravel()), np.arange(pts.shape[0]))  # every point once
    assert all(machine.feasible_tuple(pts[row]) for row in steps)
    assert np.array_equal(positions.reshape(40, robots, 2), pts[steps])


@pytest.mark.parametrize("objective", ["travel", "gain", "time"])
def test_the_warm_up_searches_its_plan_on_the_objective(objective):
    kinematics = "laser" if objective == "time" else None
    info = warmup.warm_search(Machine(heads=2), SolveParams(objective=objective, kinematics=kinematics))
    assert info["evaluations"] > 0  # the search's sweep ran: its kernels are compiled
    assert info["objective_after"] <= info["objective_before"]
