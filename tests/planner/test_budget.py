"""The time budget: one table of shares, and a Budget that answers None without a limit."""

from __future__ import annotations

import pytest

from coverplan.planner import budget as budget_module
from coverplan.planner.budget import RESERVE_S_PER_POINT, SHARES, Budget


class _Clock:
    """The budget's clock, moved by the test: wall seconds (``perf_counter``) and CPU seconds (``process_time``)."""

    def __init__(self):
        self.wall, self.cpu = 1000.0, 50.0

    def perf_counter(self) -> float:
        return self.wall

    def process_time(self) -> float:
        return self.cpu

    def advance(self, wall: float, cpu: float) -> None:
        self.wall += wall
        self.cpu += cpu


@pytest.fixture
def clock(monkeypatch) -> _Clock:
    c = _Clock()
    monkeypatch.setattr(budget_module, "time", c)
    return c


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


def test_with_a_limit_the_shares_and_the_time_left(clock):
    flag = {"stop": False}
    b = Budget(2.0, 1000, stop=lambda: flag["stop"])
    assert b.limit("optimum_after_search") == 0.2 and b.part("pipeline_before_search").time_limit == 1.6
    assert b.left() == 2.0
    clock.advance(wall=0.5, cpu=0.5)
    assert b.left() == pytest.approx(1.5) and b.left("split") == 0.0  # the split's 0.3 s are spent
    assert b.optimum_seconds() == pytest.approx(1.5)  # what is left, below the 10 s of a run without a limit
    # the search runs to the end less the reserve (and the optimum's share when one follows)
    assert b.search_left() - b.search_left(optimum_follows=True) == pytest.approx(0.2)
    assert b.left() - b.search_left(0.5) == pytest.approx(0.5 + 1000 * RESERVE_S_PER_POINT)  # N x 2 us at pace 1
    clock.advance(wall=1.0, cpu=0.1)  # a busy machine: wall 1.5 s, CPU 0.6 s, pace 2.5
    assert b.pace() == pytest.approx(2.5)
    assert b.left() - b.search_left() == pytest.approx(1000 * RESERVE_S_PER_POINT * 2.5)
    assert b.budget(0.5) == pytest.approx(0.25)  # half of the 0.5 s left
    assert b.budget(0.5, keep=10.0) == 0.01  # at least a hundredth of a second
    clock.advance(wall=1.0, cpu=1.0)
    assert b.left() == 0.0 and b.search_left() == 0.0 and b.optimum_seconds() == 0.05  # spent: never below 0
    assert not b.stopped() and not b.part().stopped()
    flag["stop"] = True
    assert b.stopped() and b.part("split").stopped()  # a part shares the stop
