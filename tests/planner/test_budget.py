"""The time budget: one table of shares, and a Budget that hands out a clock by share (no deadline without a
limit but for the shares in seconds)."""

from __future__ import annotations

import time

import pytest

from coverplan.planner.budget import KINDS, MIN_STAGE_S, SHARES, Budget


def test_every_fixed_share_is_in_the_table_with_its_reason():
    values = {name: s.value for name, s in SHARES.items()}
    assert values == {
        "pipeline_before_search": 0.8,
        "search": 1.0,
        "search_before_optimum": 0.9,
        "search_smoothing": 0.05,
        "guard_reserve": 0.3,
        "optimum_seconds": 10.0,
        "time_candidates_search": 0.2,
        "time_candidates_alone": 0.5,
        "time_search_end": 0.85,
        "time_search_first": 0.5,
        "split": 0.15,
        "order": 1.0,
        "order_before_baseline": 0.7,
        "baseline": 1.0,
        "planning_before_report": 0.9,
        "report_seconds": 10.0,
        "slots": 0.3,
        "reserve_cap": 0.25,
    }
    assert all(len(s.why) > 20 and s.of in KINDS for s in SHARES.values())


def test_without_a_limit_no_clock_has_a_deadline_but_the_shares_in_seconds():
    b = Budget(None, 1000)
    for name in [None] + [n for n, s in SHARES.items() if s.of in ("limit", "left")]:
        c = b.clock(name, keep=1.0)
        assert c.deadline is None and c.left() is None and not c.over()
    assert b.reserve() == 0.0 and b.guard_reserve(1000, 2) == 0.0 and b.part().time_limit is None
    assert b.part("pipeline_before_search").time_limit is None and not b.stopped()
    assert 9.9 < b.clock("optimum_seconds").left() <= 10.0  # capped with or without a limit
    assert 9.9 < b.clock("report_seconds").left() <= 10.0


def test_with_a_limit_the_shares_and_the_time_left():
    flag = {"stop": False}
    b = Budget(2.0, 1000, stop=lambda: flag["stop"])
    assert b.part("pipeline_before_search").time_limit == 1.6
    assert b.part("time_candidates_search", weight=2.0).time_limit == pytest.approx(0.8)
    # a share of the limit ends at its part of it from the start, less keep
    assert b.clock("time_search_end").deadline == pytest.approx(b.start + 1.7)
    assert b.clock("search", keep=0.5).deadline == pytest.approx(b.start + 1.5)
    search, before_optimum = b.clock("search"), b.clock("search_before_optimum")
    assert search.deadline - before_optimum.deadline == pytest.approx(0.2)  # the optimum's tenth of the limit
    first = b.clock().left()
    time.sleep(0.02)
    assert 0.0 < b.clock().left() < first <= 2.0
    # a share of what is left: its part of the seconds left less keep, at least MIN_STAGE_S
    left = b.clock().left()
    assert b.clock("split", weight=0.5).left() <= 0.15 * 0.5 * left + 1e-3
    assert b.clock("split", keep=10.0).left() <= MIN_STAGE_S  # a stage given a limit always gets to start
    assert b.clock("split", keep=10.0).deadline > time.perf_counter() - 1e-3
    assert 0.05 <= b.clock("optimum_seconds").left() <= 2.0
    assert b.clock("report_seconds", keep=10.0).left() == 0.0  # nothing left: the report's what-if does not start
    with pytest.raises(ValueError, match="fraction"):
        b.clock("reserve_cap")
    with pytest.raises(ValueError, match="share of the limit"):
        b.part("split")
    assert 0.0 < b.reserve() <= 1000 * 2e-6 * 8
    assert not b.stopped() and not b.part().stopped() and not b.clock("split").over()
    flag["stop"] = True
    assert b.stopped() and b.part("pipeline_before_search").stopped()  # a part shares the stop
    assert b.clock("split").over() and b.clock().over()  # and so does every clock


def test_a_budget_for_fewer_points_keeps_its_start_and_limit():
    b = Budget(3.0, 10**6)
    time.sleep(0.01)
    sub = b.with_points(10)
    assert (sub.start, sub.time_limit, sub.n_points) == (b.start, 3.0, 10)
    assert sub.clock().deadline == b.clock().deadline
