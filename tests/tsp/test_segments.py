"""Parts of the segment engine (coverplan.tsp._segments): segmentation, round budgets, stopping."""

from __future__ import annotations

import numpy as np
import pytest

from coverplan.clock import Clock
from coverplan.tsp import _segments


@pytest.mark.parametrize(("n", "S"), [(10, 2), (2001, 2), (7777, 5)])
def test_segmentation_covers_the_tour_in_contiguous_ranges(n, S):
    seg = _segments._Segmentation.of(n, S)
    assert seg.count == S and int(seg.sizes.sum()) == n and seg.sizes.max() - seg.sizes.min() <= 1
    for k in range(S):
        lo, hi = seg.bounds[k], seg.bounds[k + 1]
        assert (seg.label[lo:hi] == k).all()
        assert np.array_equal(seg.rank[lo:hi], np.arange(hi - lo))
    assert np.array_equal(seg.ends, np.unique(np.concatenate([seg.bounds[:-1], seg.bounds[1:] - 1])))


@pytest.mark.parametrize(("n", "S", "total", "done"), [(5000, 2, None, 0), (5000, 3, 1000, 900), (3001, 4, None, 0)])
def test_kick_budgets_share_the_round_by_segment_size(n, S, total, done):
    sizes = _segments._Segmentation.of(n, S).sizes
    kicks = _segments._kick_budgets(n, sizes, total, done)
    budget = max(S, int(_segments.ROUND_KICKS_PER_NODE * n))
    if total is not None:
        budget = min(budget, total - done)
    assert int(kicks.sum()) == budget
    assert (np.abs(kicks - budget * sizes / n) <= 1).all()


def test_slice_seconds_stay_within_the_round_bounds():
    lo, hi = _segments.ROUND_SECONDS
    assert _segments._slice_seconds(1000.0, 4, 2) == pytest.approx(hi / 2)
    assert _segments._slice_seconds(0.0, 3, 3) == pytest.approx(lo)


def test_poll_stops_for_good_once_asked():
    calls = []

    def should_stop():
        calls.append(1)
        return len(calls) >= 2

    poll = _segments._Poll(Clock(stop=should_stop))
    assert not poll() and not poll.halt.is_set()
    assert poll() and poll.halt.is_set()
    assert poll() and len(calls) == 2  # halted: should_stop is not asked again
    assert _segments._Poll(Clock.of(0.0))()
