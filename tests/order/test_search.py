"""The joint search over partners and order, its objectives and the never-worse-than-one-head guarantee."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import assert_valid_plan
from hypothesis import given, settings
from hypothesis import strategies as st

from coverplan import Machine, Plan, solve
from coverplan.io import PointSet
from coverplan.kinematics import bit_stop_seconds, point_dwell, preset, time_plan
from coverplan.kinematics.compiled import plan_seconds
from coverplan.metrics import closed_travel, single_robot_order
from coverplan.metrics import gain as eq5
from coverplan.optimum import joint_optimum
from coverplan.order._search_kernels import _two_opt
from coverplan.order.idle import tuple_positions
from coverplan.order.search import joint_search
from coverplan.planner.sequence import one_head_plan
from coverplan.planner.timing import makespan, seconds
from coverplan.split import split as split_points


def _random_plan(seed, k, n):
    rng = np.random.default_rng(seed)
    pts = np.column_stack([rng.uniform(0, 110 * k, n), rng.uniform(0, 60, n)])
    m = Machine(k)
    sp = split_points(pts, m, "greedy")
    order = rng.permutation(sp.tuples.shape[0])  # a poor order and pairing: much to change
    steps = sp.tuples[order]
    return pts, m, steps, tuple_positions(pts, steps, m.sep, m.window)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31), k=st.sampled_from([2, 3, 4]), n=st.integers(6, 90))
def test_steps_then_travel_never_worse_and_valid(seed, k, n):
    pts, m, steps, pos = _random_plan(seed, k, n)
    S, P, info = joint_search(pts, steps, pos, m, objective="steps-then-travel", seed=seed)
    assert S.shape[0] <= steps.shape[0]
    if S.shape[0] == steps.shape[0]:
        assert closed_travel(P) <= closed_travel(pos) + 1e-6
    assert info["objective_after"] <= info["objective_before"] + 1e-9
    assert sorted(S[S >= 0].tolist()) == list(range(n))
    assert_valid_plan(pts, Plan(m, n, S, P))


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**31), k=st.sampled_from([2, 3]), n=st.integers(6, 80), w=st.floats(0.0, 1.0))
def test_gain_never_drops_and_valid(seed, k, n, w):
    pts, m, steps, pos = _random_plan(seed, k, n)
    single = closed_travel(pts[single_robot_order(pts)])
    before = eq5(n, steps.shape[0], closed_travel(pos), single, w)
    S, P, info = joint_search(pts, steps, pos, m, objective="gain", weight=w, single_travel=single, seed=seed)
    after = eq5(n, S.shape[0], closed_travel(P), single, w)
    assert after >= before - 1e-9
    assert_valid_plan(pts, Plan(m, n, S, P))


@pytest.mark.parametrize("machine", ["laser", "mechanical"])
@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31), k=st.sampled_from([2, 3]), n=st.integers(6, 80))
def test_time_never_slower_and_model_matches(machine, seed, k, n):
    pts, m, steps, pos = _random_plan(seed, k, n)
    spec = preset(machine)
    tool = np.zeros(n, dtype=np.int64)  # two tools, each step's points one tool (as the passes plan them)
    for t, row in enumerate(steps):
        tool[row[row >= 0]] = (t * 7 // max(1, steps.shape[0])) % 2
    ps = PointSet(xy=pts, tool=tool, tools=[])
    dw = point_dwell(spec, n)
    plan = Plan(m, n, steps, pos)
    # the compiled model the search uses is the kinematic model's synchronous makespan
    assert plan_seconds(pts, steps, pos, m, spec, dw, tool) == pytest.approx(makespan(plan, ps, spec), rel=1e-9)
    passes = tool
    S, P, info = joint_search(
        pts, steps, pos, m, objective="time", spec=spec, dwell=dw, tool=tool, seed=seed, passes=passes
    )
    after = Plan(m, n, S, P)
    assert info["objective_after"] <= info["objective_before"] + 1e-9
    assert plan_seconds(pts, S, P, m, spec, dw, tool) == pytest.approx(info["objective_after"], rel=1e-9)
    assert_valid_plan(pts, after)
    for t in range(S.shape[0]):  # points of one step stay in one pass
        busy = S[t][S[t] >= 0]
        assert len(set(passes[busy].tolist())) == 1


def _limits_case(n, limit, bit_change_s):
    """A poor K = 2 plan of ``n`` random points, one tool of ``limit`` hits, a machine that stops ``bit_change_s``."""
    pts, m, steps, pos = _random_plan(5, 2, n)
    spec = replace(preset("mechanical"), bit_change_s=bit_change_s)
    tool = np.zeros(n, dtype=np.int64)
    ps = PointSet(xy=pts, tool=tool, tools=[{"index": 0, "name": "T01", "max_hits": limit}])
    return pts, m, steps, pos, spec, ps


def test_time_with_hit_limits_counts_the_stops_it_plans_around():
    pts, m, steps, pos, spec, ps = _limits_case(300, 40, 30.0)
    n = pts.shape[0]
    dw, tool, limits = point_dwell(spec, n), ps.tool, np.array([40])
    start = Plan(m, n, steps, pos)
    assert bit_stop_seconds(start, ps, spec) >= 3 * 30.0  # the stops matter
    S, P, info = joint_search(pts, steps, pos, m, objective="time", spec=spec, dwell=dw, tool=tool, limits=limits)
    after = Plan(m, n, S, P)
    assert_valid_plan(pts, after)
    assert info["moves"] > 0
    # the search's own seconds are the planner's: the compiled makespan and the stops, before and after
    assert info["objective_before"] == pytest.approx(seconds(start, ps, spec), rel=1e-9)
    assert info["objective_after"] == pytest.approx(seconds(after, ps, spec), rel=1e-9)
    assert info["objective_after"] == pytest.approx(time_plan(after, spec, points=ps).makespan, rel=1e-9)
    assert info["objective_after"] <= info["objective_before"] + 1e-9
    stops = bit_stop_seconds(after, ps, spec)
    assert info["stop_seconds"] == pytest.approx(stops, abs=1e-9) and stops > 0
    assert info["stops"] * spec.bit_change_s >= stops
    assert info["objective_after"] - stops == pytest.approx(plan_seconds(pts, S, P, m, spec, dw, tool), rel=1e-9)
    again = joint_search(pts, steps, pos, m, objective="time", spec=spec, dwell=dw, tool=tool, limits=limits)
    assert np.array_equal(S, again[0]) and np.array_equal(P, again[1])  # same seed, same plan


@pytest.mark.parametrize("controller", [True, False])
def test_a_stop_saved_is_worth_a_move_of_the_heads(controller):
    # 21 holes on a strip too narrow for pairs, all on head 0, bits of 20 hits: head 0 must stop once (6 s);
    # one hole on head 1 costs a gantry move there and back, less than the stop.  Without the stops the search
    # keeps every hole on head 0 (the stop is still there); with them it moves one and stops no more
    n = 21
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(0, 40, n), 5.0 * np.arange(n)])
    m = Machine(2)
    steps = np.column_stack([np.arange(n), np.full(n, -1)]).astype(np.int64)
    pos = tuple_positions(pts, steps, m.sep, m.window)
    spec = preset("mechanical") if controller else replace(preset("mechanical"), controller=None)
    ps = PointSet(xy=pts, tool=np.zeros(n, np.int64), tools=[{"index": 0, "name": "T01", "max_hits": 20}])
    dw = point_dwell(spec, n)
    plans = {}
    for limits in (None, np.array([20])):
        S, P, info = joint_search(
            pts, steps, pos, m, objective="time", spec=spec, dwell=dw, tool=ps.tool, limits=limits
        )
        plans[limits is None] = Plan(m, n, S, P)
        assert_valid_plan(pts, plans[limits is None])
        if limits is not None:
            assert info["objective_after"] == pytest.approx(seconds(plans[False], ps, spec), rel=1e-9)
    blind, priced = plans[True], plans[False]
    assert bit_stop_seconds(blind, ps, spec) == spec.bit_change_s and (blind.steps[:, 1] < 0).all()
    assert bit_stop_seconds(priced, ps, spec) == 0.0 and (priced.steps[:, 1] >= 0).any()
    assert seconds(priced, ps, spec) < seconds(blind, ps, spec) - 0.5 * spec.bit_change_s


def test_guarantee_without_pairs():
    # every point within 60 mm in x: no two can be partners (80 mm needed), so K heads can only work like one
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(0, 60, 40), rng.uniform(0, 200, 40)])
    m = Machine(2)
    for objective in ("travel", "gain", "time"):
        kw = {"kinematics": "laser"} if objective == "time" else {}
        p = solve(pts, m, objective=objective, baseline=True, seed=0, **kw).plan
        assert_valid_plan(pts, p)
        assert p.metrics.chosen in ("K heads", "one head")
        single = Plan(Machine(1), 40, p.single_order[:, None], pts[p.single_order])
        if objective == "time":
            ps = PointSet(xy=pts, tool=np.zeros(40, np.int64), tools=[])
            one = time_plan(single, preset("laser"), policy="synchronous", points=ps).makespan
            assert p.metrics.time.synchronous <= one + 1e-9
        elif objective == "gain":
            assert p.metrics.gain >= 1.0 - 1e-9
        else:
            assert p.n_steps == 40 and p.travel <= closed_travel(pts[p.single_order]) + 1e-6


def test_one_head_plan_times_like_one_head():
    rng = np.random.default_rng(5)
    pts = rng.uniform(0, 150, (50, 2))
    ps = PointSet(xy=pts, tool=np.zeros(50, np.int64), tools=[])
    order = rng.permutation(50)
    for k in (2, 3):
        one = one_head_plan(pts, order, Machine(k))
        assert_valid_plan(pts, one)
        assert one.travel == pytest.approx(closed_travel(pts[order]))
        single = Plan(Machine(1), 50, order[:, None], pts[order])
        assert makespan(one, ps, preset("laser")) == pytest.approx(makespan(single, ps, preset("laser")))


@pytest.mark.parametrize("seed", range(6))
def test_exact_on_tiny_sets_equals_joint_optimum(seed, monkeypatch):
    # both optima searched to the end: the planner's exact stage has a cap of its own even without a time
    # limit (Share "optimum_seconds"), out of reach here, so a busy machine cannot leave it unproven
    from coverplan.planner.budget import SHARES, Share

    monkeypatch.setitem(SHARES, "optimum_seconds", Share(3600.0, "the test's: the optimum searched to the end"))
    rng = np.random.default_rng(100 + seed)
    k = 2 if seed % 3 else 3
    pts = rng.uniform([0, 0], [200, 40], (int(rng.integers(6, 9)), 2))
    m = Machine(k)
    p = solve(pts, m, optimum_up_to=10, seed=0).plan
    e = joint_optimum(pts, m, time_limit=None)
    assert e.optimum.optimal and p.metrics.optimum.optimal
    assert p.n_steps == e.n_steps and p.travel == pytest.approx(e.travel, rel=1e-9, abs=1e-9)
    assert_valid_plan(pts, p)


# Tiny sets where split-then-order and a single descent were far from the joint optimum (+128 %, +110 %, +48 %):
# the lone points belong on one head, the busy one's partner elsewhere, a pair on the right heads (K = 3).
_TINY = [
    (
        2,
        [
            [8.2, 0.7],
            [162.7, 36.5],
            [121.3, 29.2],
            [108.7, 37.4],
            [163.2, 0.1],
            [171.5, 1.3],
            [145.9, 7.0],
            [172.6, 21.7],
        ],
    ),
    (2, [[140.6, 8.3], [193.3, 13.7], [164.8, 18.1], [158.0, 36.8], [180.5, 32.2], [64.6, 36.5]]),
    (3, [[185.7, 21.4], [140.8, 39.1], [185.4, 37.1], [82.1, 21.4], [13.4, 1.9], [106.9, 9.2]]),
]


@pytest.mark.parametrize("k, points", _TINY)
def test_heuristic_alone_near_joint_optimum_on_tiny_sets(k, points):
    pts = np.array(points)
    m = Machine(k)
    e = joint_optimum(pts, m, time_limit=None)
    assert e.optimum.optimal
    p = solve(pts, m, split="best", seed=0, optimum_up_to=0).plan
    assert_valid_plan(pts, p)
    assert p.n_steps == e.n_steps
    assert p.travel <= 1.02 * e.travel
    assert p.metrics.joint_search.moves > 0


def test_same_seed_same_plan():
    pts, m, steps, pos = _random_plan(11, 3, 40)
    a = joint_search(pts, steps, pos, m, seed=4)
    b = joint_search(pts, steps, pos, m, seed=4)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert a[2]["kicks"] == b[2]["kicks"] > 0


def test_two_opt_of_steps_shortens_and_keeps_rows():
    pts, m, steps, pos = _random_plan(12, 2, 60)
    S, P = steps.copy(), pos.copy()
    moves = _two_opt(S, P, S.shape[0])
    assert moves > 0 and closed_travel(P) < closed_travel(pos)
    before = {tuple(r) for r in np.hstack([steps, pos]).tolist()}
    assert {tuple(r) for r in np.hstack([S, P]).tolist()} == before  # the same placed steps, reordered
    assert _two_opt(S, P, S.shape[0]) == 0  # 2-optimal: no reversal left


def test_large_inputs_get_no_kicks():
    pts, m, steps, pos = _random_plan(13, 2, 1200)
    _, _, info = joint_search(pts, steps, pos, m, seed=0, max_sweeps=2)
    assert info.get("kicks", 0) == 0


def _singleton_plan(pts, m):
    steps = np.full((pts.shape[0], m.heads), -1, dtype=np.int64)
    steps[:, 0] = np.arange(pts.shape[0])
    return steps, tuple_positions(pts, steps, m.sep, m.window)


def test_copies_of_one_point_hold_the_time_limit(cpu_clock):
    # a k-d tree over equal points cannot split them: a quadratic neighbour query (20 s here, in one call that
    # no deadline cuts short) would overrun the limit on any clock; this one is the process's CPU seconds,
    # which the machine's load does not move
    pts = np.tile([[10.0, 20.0]], (40000, 1))
    m = Machine(2)
    steps, pos = _singleton_plan(pts, m)
    t = cpu_clock()
    S, P, info = joint_search(pts, steps, pos, m, time_limit=1.0)
    assert cpu_clock() - t <= 1.1 * 1.0 + 2.0
    assert S.shape == steps.shape and sorted(S[S >= 0].tolist()) == list(range(40000))


def test_neighbours_of_copies_are_other_points():
    from coverplan.order.search import _neighbour_table

    pts = np.vstack([np.tile([[0.0, 0.0]], (50, 1)), np.tile([[5.0, 0.0]], (50, 1)), [[9.0, 1.0]]])
    nbr = _neighbour_table(pts, 8)
    assert nbr.shape == (101, 8)
    for p in range(101):
        got = nbr[p][nbr[p] >= 0]
        assert p not in got and len(set(got.tolist())) == len(got) > 0
    # each copy sees some copies of its own point and the nearest other points
    assert {int(c) for c in nbr[0] if c >= 0} & set(range(50, 101))
    assert {int(c) for c in nbr[0] if c >= 0} & set(range(1, 50))


@pytest.mark.parametrize("copies", [False, True])
def test_the_neighbour_table_is_the_same_on_one_and_two_workers(copies):
    from coverplan.order.search import _neighbour_table

    pts = np.random.default_rng(5).uniform(0, 200, (3000, 2))
    if copies:
        pts[1500:] = pts[:1500]  # every coordinate twice
    one, two = _neighbour_table(pts, 8, workers=1), _neighbour_table(pts, 8, workers=2)
    assert one.shape == (3000, 8) and np.array_equal(one, two)
    assert (one[np.arange(3000)] != np.arange(3000)[:, None]).all()  # never the point itself


@pytest.mark.parametrize("objective", ["steps-then-travel", "gain"])
def test_side_by_side_sweeps_same_plan_at_one_and_two_threads(objective):
    # the rounds of a large plan (looked at side by side, then moved): here from the first point on
    pts, m, steps, pos = _random_plan(21, 2, 1500)
    single = closed_travel(pts[single_robot_order(pts)])
    runs = [
        joint_search(pts, steps, pos, m, objective=objective, single_travel=single, seed=3, threads=t, scan_from=0)
        for t in (1, 2)
    ]
    (S1, P1, i1), (S2, P2, i2) = runs
    assert np.array_equal(S1, S2) and np.array_equal(P1, P2)
    assert i1["moves"] == i2["moves"] > 0 and i1["kinds"] == i2["kinds"]
    assert i1["objective_after"] < i1["objective_before"]
    assert_valid_plan(pts, Plan(m, pts.shape[0], S1, P1))
    # about as good as one point after the other (within a few per cent on this badly ordered start)
    f = joint_search(pts, steps, pos, m, objective=objective, single_travel=single, seed=3)[2]["objective_after"]
    assert i1["objective_after"] <= f + 0.05 * abs(f)


def test_side_by_side_sweeps_honour_the_stop():
    pts, m, steps, pos = _random_plan(22, 2, 3000)
    calls = []

    def stop():
        calls.append(1)
        return len(calls) > 2

    S, P, info = joint_search(pts, steps, pos, m, seed=0, threads=2, scan_from=0, stop=stop)
    full = joint_search(pts, steps, pos, m, seed=0, threads=2, scan_from=0)[2]
    assert len(calls) <= 8  # polled, and nothing ran on after it said stop
    assert info["evaluations"] < full["evaluations"] / 4
    assert_valid_plan(pts, Plan(m, pts.shape[0], S, P))


def test_kinds_that_never_pay_are_dropped():
    from coverplan.order.search import _KIND_ODDS, _KIND_PROBE, KINDS, _prune_kinds

    on = np.ones(len(KINDS), dtype=np.bool_)
    tally = np.zeros((2, len(KINDS)), dtype=np.int64)
    tally[0, :] = _KIND_PROBE
    tally[1, 1] = _KIND_PROBE // _KIND_ODDS + 1  # swaps pay
    tally[0, 0] = _KIND_PROBE - 1  # relocations not tried enough to judge
    _prune_kinds(on, tally)
    assert on[0] and on[1] and not on[2:].any()


def test_side_by_side_sweeps_end_once_every_kind_that_can_move_is_dropped(monkeypatch):
    """Steps first: the split moves add a step and are never proposed, so they must not keep the rounds going
    once the kinds that can move are dropped (here every kind is dropped after a few evaluations)."""
    import coverplan.order.search as search

    monkeypatch.setattr(search, "_KIND_PROBE", 50)
    monkeypatch.setattr(search, "_KIND_ODDS", 1)  # dropped unless every evaluation moves
    looked = []
    scan = search._scan

    def counted(plan, T, cur, srch, model, rules, bits, lo, hi, found):
        looked.append(hi - lo)
        return scan(plan, T, cur, srch, model, rules, bits, lo, hi, found)

    monkeypatch.setattr(search, "_scan", counted)
    rng = np.random.default_rng(23)
    pts = np.column_stack([rng.uniform(0, 220, 12_000), rng.uniform(0, 60, 12_000)])
    m = Machine(2)
    steps = split_points(pts, m).tuples[rng.permutation(6000)]
    assert (steps >= 0).all()  # every step full: only swaps and Or-opt can move
    pos = tuple_positions(pts, steps, m.sep, m.window)
    S, P, info = joint_search(pts, steps, pos, m, seed=0, threads=2, scan_from=0, max_sweeps=1)
    assert info["kinds"]["split before"] == info["kinds"]["split after"] == (0, 0)
    assert 0 < sum(looked) < pts.shape[0] // 2  # the first rounds only, not every point
    assert_valid_plan(pts, Plan(m, pts.shape[0], S, P))


def test_deterministic_solve_searches_side_by_side_to_the_one_thread_plan(monkeypatch):
    import coverplan.order.search as search

    monkeypatch.setattr(search, "SCAN_FROM", 0)  # the rounds of large plans, here on 2600 points
    rng = np.random.default_rng(8)
    pts = rng.uniform(0, [400, 60], (2600, 2))
    one, two = (solve(pts, Machine(2), baseline=True, threads=t, deterministic=True).plan for t in (1, 2))
    assert_valid_plan(pts, two)
    assert np.array_equal(one.steps, two.steps) and np.array_equal(one.positions, two.positions)
    assert one.metrics.joint_search.moves == two.metrics.joint_search.moves > 0
