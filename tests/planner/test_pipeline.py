"""The whole planner: every plan valid by the contract checker, on random and degenerate sets."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_valid_plan
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import coverplan
from coverplan import InputError, Machine
from coverplan.metrics import closed_travel

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _check(points, machine, **kw):
    p = coverplan.solve(points, machine, **kw).plan
    assert_valid_plan(points, p)
    n = len(points)
    assert p.n_points == n
    assert sorted(p.steps[p.steps >= 0].tolist()) == list(range(n))
    return p


@st.composite
def point_sets(draw):
    n = draw(st.integers(1, 40))
    kind = draw(st.sampled_from(["random", "band", "column", "dups", "grid", "huge", "tiny"]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    if kind == "random":
        pts = rng.uniform(0, 300, (n, 2))
    elif kind == "band":  # all points in one band of 2Δ
        pts = np.column_stack([rng.uniform(0, 400, n), rng.uniform(0, 16, n)])
    elif kind == "column":  # all in one column: no pairs possible
        pts = np.column_stack([np.full(n, 50.0), rng.uniform(0, 200, n)])
    elif kind == "dups":
        base = rng.uniform(0, 200, (max(1, n // 4), 2))
        pts = base[rng.integers(0, len(base), n)]
    elif kind == "grid":  # exact boundary spacings: dx 80, dy 16
        pts = np.column_stack([80.0 * rng.integers(0, 5, n), 16.0 * rng.integers(0, 5, n)])
    elif kind == "huge":
        pts = rng.uniform(-1e8, 1e8, (n, 2))
    else:
        pts = rng.uniform(0, 1e-3, (n, 2))
    return np.ascontiguousarray(pts, dtype=float)


@SETTINGS
@given(
    pts=point_sets(),
    k=st.sampled_from([1, 2, 3, 4]),
    geom=st.sampled_from([(8.0, 96.0), (8.0, 10.0), (2.0, 0.0), (5.0, 40.0)]),
)
def test_every_plan_is_valid(pts, k, geom):
    delta, s_min = geom
    _check(pts, Machine(k, delta, s_min), split="greedy" if k > 2 else "best")


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_tiny_sizes(k):
    for n in (1, 2, 3):
        pts = np.array([[0.0, 0.0], [100.0, 1.0], [200.0, 2.0]])[:n]
        p = _check(pts, Machine(k))
        if n == 1:
            assert p.n_steps == 1 and p.travel == 0.0


def test_two_heads_pair_everything_on_a_wide_board():
    rng = np.random.default_rng(1)
    left = rng.uniform(0, 100, (200, 2))
    right = left + [200.0, 0.0]
    pts = np.vstack([left, right])
    p = _check(pts, Machine(2), baseline=True)
    assert p.n_steps == 200  # every point has a partner: N/2 steps
    assert p.metrics.single_robot_travel > 0
    assert p.metrics.gain > 1.5
    # a plan whose pairs sit at a fixed offset travels like one head over one half
    assert p.travel < 1.2 * p.metrics.single_robot_travel


def test_k4_mean_rule_is_an_option():
    rng = np.random.default_rng(2)
    pts = np.column_stack([rng.uniform(0, 500, 300), rng.uniform(0, 100, 300)])
    p_range = _check(pts, Machine(4, 8, 96, "range"), split="greedy")
    p_mean = _check(pts, Machine(4, 8, 96, "mean"), split="greedy")
    assert p_mean.n_steps >= p_range.n_steps  # Eq. 6 is stricter


def test_same_seed_same_plan():
    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 300, (500, 2))
    a = coverplan.solve(pts, Machine(2), seed=7, baseline=True).plan.to_dict()
    b = coverplan.solve(pts, Machine(2), seed=7, baseline=True).plan.to_dict()
    a.pop("timings"), b.pop("timings")
    assert a == b


def test_metrics_agree_with_positions():
    rng = np.random.default_rng(4)
    pts = rng.uniform(0, 300, (300, 2))
    p = coverplan.solve(pts, Machine(3), split="greedy").plan
    assert p.metrics.travel == pytest.approx(closed_travel(p.positions))
    assert p.metrics.steps == p.steps.shape[0]


def test_time_limit_is_honoured_roughly(cpu_clock):
    # on the planner's clock (here the process's CPU seconds: the machine's load does not move it) the stages
    # share the limit and end by it; without the limit this plan takes about three times as long (11 s CPU)
    rng = np.random.default_rng(5)
    pts = rng.uniform(0, 450, (20000, 2))
    coverplan.solve(pts[:100], Machine(2), baseline=True)  # compile outside the clock
    t = cpu_clock()
    p = coverplan.solve(pts, Machine(2), baseline=True, time_limit=4.0).plan
    assert cpu_clock() - t < 4.0 * 1.5 + 1.0
    assert_valid_plan(pts, p)
    assert not p.interrupted and p.metrics.single_robot_travel > 0  # a whole plan, its baseline too


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros((0, 2)),
        np.array([[1.0, np.nan]]),
        np.array([[1.0, 2.0, 3.0]]),
        np.array([[np.inf, 0.0]]),
        np.array([[2e9, 0.0]]),
        "abc",
    ],
)
def test_bad_points_raise_input_error(bad):
    with pytest.raises(InputError):
        coverplan.solve(bad, Machine(2))


@pytest.mark.parametrize(
    "kw",
    [dict(heads=0), dict(delta=0.0), dict(delta=-1.0), dict(s_min=-1.0), dict(heads=2.5), dict(delta=float("nan"))],
)
def test_bad_machine_raises_input_error(kw):
    with pytest.raises(InputError):
        Machine(**kw)


def test_bad_parameters():
    pts = np.array([[0.0, 0.0], [100.0, 0.0]])
    with pytest.raises(InputError):
        coverplan.solve(pts, Machine(2), time_limit=0)
    with pytest.raises(InputError):
        coverplan.solve(pts, Machine(2), weight=1.5)
    with pytest.raises(InputError):
        coverplan.solve(pts, Machine(3), split="exact")


def test_a_broken_plan_is_caught_by_both_checkers():
    from conftest import contract_problems

    from coverplan.plan import check_plan

    rng = np.random.default_rng(6)
    pts = rng.uniform(0, 300, (100, 2))
    d = coverplan.solve(pts, Machine(2)).plan.to_dict()
    bad = [
        dict(d, steps=d["steps"][1:], positions=d["positions"][1:]),  # a point lost
        dict(d, metrics=dict(d["metrics"], travel=d["metrics"]["travel"] + 1.0)),
    ]
    moved = [row[:] for row in d["positions"]]
    full = next(i for i, s in enumerate(d["steps"]) if min(s) >= 0)
    moved[full][2] = moved[full][0] + 1.0  # heads too close
    bad.append(dict(d, positions=moved))
    for b in bad:
        assert check_plan(pts, b)
        assert contract_problems(pts, b)


def test_passes_are_planned_one_after_another():
    rng = np.random.default_rng(8)
    pts = np.column_stack([rng.uniform(0, 400, 600), rng.uniform(0, 200, 600)])
    passes = rng.integers(0, 3, 600)
    p = _check(pts, Machine(2), passes=passes, baseline=True)
    sp = p.step_pass
    assert sp.shape[0] == p.n_steps and np.all(np.diff(sp) >= 0)  # pass by pass
    for t, row in enumerate(p.steps):
        assert all(passes[i] == sp[t] for i in row if i >= 0)  # a step never mixes passes
    assert sum(x.points for x in p.passes) == 600
    assert p.split.passes == 3
    merged = _check(pts, Machine(2))
    assert merged.n_steps <= p.n_steps  # one set can only pair more


def test_small_passes_side_by_side_give_the_one_thread_plan():
    rng = np.random.default_rng(9)
    pts = rng.uniform(0, [400, 200], (3000, 2))
    passes = np.repeat(np.arange(4), [1500, 700, 500, 300])  # every pass under the segment size
    one = _check(pts, Machine(2), passes=passes, baseline=True, threads=1)
    two = _check(pts, Machine(2), passes=passes, baseline=True, threads=2)
    assert np.array_equal(one.steps, two.steps) and np.array_equal(one.step_pass, two.step_pass)
    assert one.travel == two.travel and one.metrics.single_robot_travel == two.metrics.single_robot_travel
    assert two.timings["order"] > 0


def test_small_passes_side_by_side_hold_a_time_limit(cpu_clock):
    # the passes ordered side by side share the limit's part by their points and all end by its end, on the
    # planner's clock (the process's CPU seconds of both threads here: not the machine's load); without the
    # limit this plan takes about 5 s of CPU
    rng = np.random.default_rng(11)
    pts = rng.uniform(0, [400, 200], (6000, 2))
    passes = np.repeat(np.arange(5), [1900, 1500, 1200, 800, 600])
    coverplan.solve(pts[:400], Machine(2), passes=passes[:400] % 2, threads=2)  # compiled outside the clock
    t = cpu_clock()
    p = _check(pts, Machine(2), passes=passes, baseline=True, threads=2, time_limit=1.0)
    assert cpu_clock() - t < 1.0 + 2.0
    assert sum(x.points for x in p.passes) == 6000 and not p.interrupted


def test_no_pairs_travels_like_one_head():
    # one column of points: no pair is possible, the idle head rides along at a fixed offset
    rng = np.random.default_rng(10)
    pts = np.column_stack([rng.uniform(0, 60, 300), rng.uniform(0, 300, 300)])
    p = _check(pts, Machine(2), baseline=True)
    assert p.n_steps == 300
    assert p.travel <= 1.02 * p.metrics.single_robot_travel
    assert p.metrics.gain >= 0.99


def test_head_tours_follow_the_steps():
    rng = np.random.default_rng(12)
    pts = rng.uniform(0, 300, (200, 2))
    p = coverplan.solve(pts, Machine(3), split="greedy").plan
    tours = p.head_tours()
    assert len(tours) == 3 and sorted(np.concatenate(tours).tolist()) == list(range(200))
    for r, tour in enumerate(tours):
        assert tour.tolist() == [s[r] for s in p.steps.tolist() if s[r] >= 0]


def test_the_baseline_beside_starts_once_the_split_is_done(monkeypatch):
    # the split uses every core: the single-head baseline's thread starts between the split and the ordering,
    # and the plan is the one it was (same seed, same plan)
    from coverplan.planner import baseline, pipeline

    events = []
    split_passes, order_pass, start = pipeline.split_passes, pipeline.order_pass, baseline.SingleHeadBaseline.start

    def recorded(name, fn):
        def call(*a, **kw):
            events.append(name)
            return fn(*a, **kw)

        return call

    monkeypatch.setattr(pipeline, "split_passes", recorded("split", split_passes))
    monkeypatch.setattr(pipeline, "order_pass", recorded("order", order_pass))
    monkeypatch.setattr(baseline.SingleHeadBaseline, "start", recorded("baseline", start))
    pts = np.random.default_rng(5).uniform(0, 300, (2000, 2))
    p = _check(pts, Machine(2), baseline=True, threads=2)
    assert events == ["split", "baseline", "order"]
    assert p.metrics.single_robot_travel is not None and p.metrics.gain is not None
    monkeypatch.undo()
    q = coverplan.solve(pts, Machine(2), baseline=True, threads=2).plan
    assert np.array_equal(p.steps, q.steps) and p.metrics.single_robot_travel == q.metrics.single_robot_travel
