"""The time budget: one table of shares, and a Budget that answers None without a limit."""

from __future__ import annotations

import time

from coverplan.planner.budget import SHARES, Budget


def test_every_fixed_share_is_in_the_table_with_its_reason():
    values = {name: s.value for name, s in SHARES.items()}
    assert values == {
        "pipeline_before_search": 0.8,
        "optimum_after_search": 0.1,
        "reserve_cap": 0.25,
        "optimum_seconds": 10.0,
        "time_candidates_search": 0.2,
        "time_candidates_alone": 0.5,
        "time_search_end": 0.85,
        "order_before_baseline": 0.7,
        "split": 0.15,
        "guard_reserve": 0.3,
    }
    assert all(len(s.why) > 20 for s in SHARES.values())


def test_without_a_limit_every_budget_is_none():
    b = Budget(None, 1000)
    assert b.limit() is None and b.limit("split") is None and b.left("split") is None
    assert (
        b.budget(0.5) is None
        and b.reserve() == 0.0
        and b.search_left(1.0, optimum_follows=True) is None
        and b.part("split").time_limit is None
    )
    assert b.optimum_seconds() == 10.0 and not b.stopped()


def test_with_a_limit_the_shares_and_the_time_left():
    flag = {"stop": False}
    b = Budget(2.0, 1000, stop=lambda: flag["stop"])
    assert b.limit("optimum_after_search") == 0.2 and b.part("pipeline_before_search").time_limit == 1.6
    first = b.left()
    time.sleep(0.02)
    assert 0.0 < b.left() < first <= 2.0
    assert 0.05 <= b.optimum_seconds() <= 2.0
    # the search runs to the end less the reserve (and the optimum's share when one follows)
    assert b.search_left() - b.search_left(optimum_follows=True) >= 0.2 - 1e-3
    assert 0.5 <= b.left() - b.search_left(0.5) <= 0.5 + 1000 * 2e-6 * 8 + 0.01  # the reserve: N x 2 us x pace
    assert b.budget(0.5, keep=10.0) == 0.01  # at least a hundredth of a second
    assert not b.stopped() and not b.part().stopped()
    flag["stop"] = True
    assert b.stopped() and b.part("split").stopped()  # a part shares the stop
