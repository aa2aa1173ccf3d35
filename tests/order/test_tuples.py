"""The ordering stage (coverplan.order.tuples): strategy choice, lone points, tour start, the result."""

from __future__ import annotations

import numpy as np
import pytest

import coverplan.order as order_pkg
from coverplan.machine import Machine
from coverplan.order import tuples as order_mod
from coverplan.order.idle import tuple_positions


def _pairs_and_singletons(n_pairs, n_single, seed=0):
    """Points in two columns 100 mm apart (pairs a K = 2 gantry can drill at once) plus lone points."""
    rng = np.random.default_rng(seed)
    y = rng.random(n_pairs) * 200
    left = np.column_stack([rng.random(n_pairs) * 10, y])
    right = np.column_stack([100 + rng.random(n_pairs) * 10, y + rng.random(n_pairs)])
    lone = np.column_stack([rng.random(n_single) * 110, 300 + rng.random(n_single) * 200])
    points = np.vstack([left, right, lone])
    pairs = np.column_stack([np.arange(n_pairs), n_pairs + np.arange(n_pairs)])
    ids = 2 * n_pairs + np.arange(n_single)
    single = np.where(np.arange(n_single)[:, None] % 2 == np.arange(2), ids[:, None], -1)
    return points, np.vstack([pairs, single]).astype(np.int64)


def test_package_reexports_the_module():
    assert order_pkg.order_tuples is order_mod.order_tuples
    assert order_pkg.STRATEGIES == order_mod.STRATEGIES == ("auto", "insert", "tsp")
    assert order_pkg.FIXED_S_PER_STEP == order_mod.FIXED_S_PER_STEP


@pytest.mark.parametrize(
    ("strategy", "n_full", "n_partial", "chosen"),
    [("auto", 10, 3, "insert"), ("auto", 5, 5, "insert"), ("auto", 3, 10, "tsp"), ("auto", 0, 0, "tsp")]
    + [("insert", 0, 10, "insert"), ("tsp", 10, 0, "tsp")],
)
def test_chosen_strategy(strategy, n_full, n_partial, chosen):
    assert order_mod._chosen_strategy(strategy, n_full, n_partial) == chosen


def test_lone_points_go_to_the_most_used_head():
    tuples = np.array([[0, 1], [2, -1], [-1, 3], [-1, 4], [-1, 5]], dtype=np.int64)
    order_mod._lone_points_on_one_head(tuples, tuples >= 0)
    assert tuples.tolist() == [[0, 1], [-1, 2], [-1, 3], [-1, 4], [-1, 5]]


def test_tour_starts_nearest_the_lower_left_corner():
    pos = np.array([[5.0, 5.0, 0.0, 0.0], [1.0, 1.0, 0.0, 0.0], [3.0, 0.5, 0.0, 0.0]])
    busy = np.array([[True, False], [True, False], [True, False]])
    assert order_mod._start_near_corner(np.array([0, 2, 1]), pos, busy).tolist() == [1, 0, 2]


@pytest.mark.parametrize("strategy", ["insert", "tsp"])
@pytest.mark.parametrize("polish", [True, False])
def test_every_tuple_is_ordered_once_with_its_points(strategy, polish):
    points, tuples = _pairs_and_singletons(40, 12)
    machine = Machine(heads=2)
    steps, pos, info = order_mod.order_tuples(points, tuples, machine, seed=1, strategy=strategy, polish=polish)
    assert info["strategy"] == strategy
    assert steps.shape == tuples.shape and pos.shape == (tuples.shape[0], 4)
    # every point is processed exactly once (singletons may change head, pairs may change partner)
    done = np.sort(steps[steps >= 0])
    assert np.array_equal(done, np.arange(points.shape[0]))
    busy = steps >= 0
    xy = pos.reshape(-1, 2, 2)
    assert np.allclose(xy[busy], points[steps[busy]])
    assert info["tour_final"] <= info["tour_inserted"] + 1e-9
    # same seed, same order
    again = order_mod.order_tuples(points, tuples, machine, seed=1, strategy=strategy, polish=polish)
    assert np.array_equal(again[0], steps) and np.array_equal(again[1], pos)


def test_no_tuples():
    machine = Machine(heads=3)
    steps, pos, info = order_mod.order_tuples(np.zeros((0, 2)), np.zeros((0, 3), dtype=np.int64), machine)
    assert steps.shape == (0, 3) and pos.shape == (0, 6) and info == {}


def test_positions_of_a_pair_are_its_points():
    points, tuples = _pairs_and_singletons(3, 0)
    machine = Machine(heads=2)
    pos = tuple_positions(points, tuples, np.ascontiguousarray(machine.sep, dtype=np.float64), machine.window)
    steps, out, _ = order_mod.order_tuples(points, tuples, machine, exchange=False)
    for s, p in zip(steps, out, strict=True):
        row = int(np.flatnonzero((tuples == s).all(axis=1))[0])
        assert np.allclose(p, pos[row])


@pytest.mark.parametrize(("threads", "deterministic", "more"), [(1, False, False), (2, False, True), (1, True, True)])
def test_first_tour_on_segments_gets_the_larger_kick_budget(threads, deterministic, more, monkeypatch):
    from conftest import assert_valid_plan

    from coverplan import Plan
    from coverplan.tsp import default_kicks

    budgets = []
    solve = order_mod.solve

    def recorded(coords, **kw):
        budgets.append((coords.shape[0], kw.get("kicks"), kw.get("start") is None))
        return solve(coords, **kw)

    monkeypatch.setattr(order_mod, "solve", recorded)
    points, tuples = _pairs_and_singletons(2500, 40, seed=4)
    machine = Machine(2)
    steps, pos, _ = order_mod.order_tuples(
        points, tuples, machine, threads=threads, deterministic=deterministic, exchange=False
    )
    assert_valid_plan(points, Plan(machine, points.shape[0], steps, pos))
    (n, first, fresh), *polish = budgets
    assert fresh and n == 2500 and polish and not any(f for _, _, f in polish)
    if not more:
        assert first is None and all(k is None for _, k, _ in polish)
        return
    # four times the engine's budget (1 250 kicks), but at most one kick per tuple
    assert default_kicks(n) < first == n * order_mod.FIRST_TOUR_SEGMENT_KICKS_PER_STEP < 4 * default_kicks(n)
    # the polish over every tuple: a quarter of a kick per tuple, at least 1 000, at most the engine's budget
    for m, k, _ in polish:
        assert m == tuples.shape[0] and k == min(default_kicks(m), max(1000, int(m / 4)))


@pytest.mark.parametrize(("threads", "deterministic", "rounds"), [(1, False, 3), (2, False, 4), (1, True, 4)])
def test_rounds_without_a_limit_one_more_on_segments(threads, deterministic, rounds, monkeypatch):
    from conftest import assert_valid_plan

    from coverplan import Plan

    calls = []
    exchange = order_mod.partner_exchange

    def recorded(*a, **kw):
        calls.append((kw["threads"], kw["deterministic"]))
        return exchange(*a, **kw)

    monkeypatch.setattr(order_mod, "partner_exchange", recorded)
    monkeypatch.setattr(order_mod, "MIN_ROUND_GAIN", 0.0)  # no round is the last for gaining little
    rng = np.random.default_rng(2)
    points = np.column_stack([rng.uniform(0, 300, 5000), rng.uniform(0, 200, 5000)])
    machine = Machine(2)
    tuples = coverplan_split(points, machine)
    steps, pos, info = order_mod.order_tuples(points, tuples, machine, threads=threads, deterministic=deterministic)
    assert_valid_plan(points, Plan(machine, points.shape[0], steps, pos))
    assert len(calls) == rounds >= info["rounds"]  # a round whose exchange moves nothing is not counted
    assert all(c == (threads, deterministic) for c in calls)


def coverplan_split(points, machine):
    import coverplan.split

    return coverplan.split.split(points, machine, "greedy").tuples
