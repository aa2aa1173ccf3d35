"""coverplan.solve: parameters at the door, and threads that change the wall time, not the plan."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_valid_plan

import coverplan
from coverplan import InputError, Machine, SolveParams


@pytest.mark.parametrize(
    "kw",
    [
        {"threads": 0},
        {"threads": 1.5},
        {"objective": "time"},
        {"objective": "fast"},
        {"tools": "all"},
        {"time_limit": float("inf")},
        {"seed": -1},
    ],
)
def test_parameters_are_checked_at_the_door(kw):
    with pytest.raises(InputError):
        SolveParams(**kw)


def test_unknown_override_is_a_type_error():
    with pytest.raises(TypeError, match="unknown parameters"):
        coverplan.solve(np.zeros((2, 2)), Machine(2), speed=3)


@pytest.mark.parametrize("objective", ["travel", "gain", "time"])
def test_deterministic_two_threads_give_the_one_thread_plan(objective):
    rng = np.random.default_rng(5)
    pts = np.vstack([rng.uniform(0, [400, 60], (2600, 2)), rng.uniform(0, [90, 20], (40, 2))])
    kw = {
        "baseline": True,
        "objective": objective,
        "kinematics": "laser" if objective == "time" else None,
        "deterministic": True,
    }
    one = coverplan.solve(pts, Machine(2), SolveParams(threads=1, **kw)).plan
    two = coverplan.solve(pts, Machine(2), SolveParams(threads=2, **kw)).plan
    assert_valid_plan(pts, two)
    assert np.array_equal(one.steps, two.steps) and np.array_equal(one.positions, two.positions)
    assert one.metrics.single_robot_travel == two.metrics.single_robot_travel
    if objective == "time":
        assert one.metrics.time.synchronous == two.metrics.time.synchronous
    assert {**one.to_dict(), "timings": None} == {**two.to_dict(), "timings": None}  # the whole plan file


def test_segmented_k_head_tour_is_the_same_for_every_thread_count_when_deterministic():
    pts = np.random.default_rng(8).uniform(0, [300, 200], (6000, 2))  # >= 2000 tuples: the tour is segmented
    plans = {
        t: coverplan.solve(pts, Machine(2), SolveParams(baseline=True, threads=t, deterministic=True)).plan
        for t in (1, 2)
    }
    assert_valid_plan(pts, plans[2])
    assert np.array_equal(plans[1].steps, plans[2].steps)
    assert plans[1].metrics.single_robot_travel == plans[2].metrics.single_robot_travel
    free = coverplan.solve(pts, Machine(2), SolveParams(baseline=True, threads=2)).plan
    assert_valid_plan(pts, free)
    assert free.travel <= 1.02 * plans[1].travel


def test_a_failing_k_head_plan_cancels_the_baseline_beside_it():
    import threading

    pts = np.random.default_rng(1).uniform(0, [400, 60], (20000, 2))
    with pytest.raises(InputError, match="K = 2 only"):  # raised by the split, after the baseline started
        coverplan.solve(pts, Machine(3), SolveParams(split="exact", baseline=True, threads=2))
    assert not [t for t in threading.enumerate() if t.name.startswith("coverplan-baseline")]


def _shape(name: str, n: int) -> np.ndarray:
    rng = np.random.default_rng(5)
    if name == "copies":
        return np.tile([[10.0, 20.0]], (n, 1))
    if name == "clusters":  # 50 clusters, each within 1 mm
        centres = np.column_stack([rng.uniform(0, 450, 50), rng.uniform(0, 300, 50)])
        return centres[rng.integers(0, 50, n)] + rng.uniform(0, 1, (n, 2))
    if name == "column":
        return np.column_stack([np.full(n, 5.0), rng.uniform(0, 300, n)])
    if name == "row":
        return np.column_stack([rng.uniform(0, 450, n), np.full(n, 5.0)])
    return np.column_stack([rng.uniform(0, 450, n), rng.uniform(0, 16, n)])  # one band


@pytest.mark.parametrize("shape", ["copies", "clusters", "column", "row", "band"])
@pytest.mark.parametrize("k", [2, 8])
def test_degenerate_shapes_hold_a_short_limit(shape, k, cpu_clock):
    # the benchmark's shapes (benchmarks/bench_limits.py, which times them on the wall clock), small, with the
    # command line's defaults; here on the planner's clock, the process's CPU seconds, which the load of the
    # machine does not move
    xy = _shape(shape, 30000)
    coverplan.solve(xy[:200], Machine(k), time_limit=0.5)  # compiled kernels loaded: start-up, not planning
    t = cpu_clock()
    p = coverplan.solve(xy, Machine(k), SolveParams(time_limit=2.0)).plan
    spent = cpu_clock() - t
    assert spent <= 1.1 * 2.0 + 2.0, f"{shape} K={k}: {spent:.1f} CPU s at 2 s ({p.timings})"
    assert_valid_plan(xy, p)
    assert not p.interrupted and p.n_points == xy.shape[0]
