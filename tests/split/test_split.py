"""Tests of the splitting façade (coverplan.split.split): methods and their edge cases, bad input,
huge and tiny coordinates, the best and exact two-head splits."""

from __future__ import annotations

import numpy as np
import pytest

from coverplan.exceptions import InputError
from coverplan.machine import Machine
from coverplan.split import split
from coverplan.split.greedy import band_greedy, best_greedy, point_greedy
from coverplan.split.ktuple import ktuple_greedy

from .helpers import check


def test_split_facade_edge_cases():
    pts = np.array([[0, 0], [100, 0], [200, 1.0]])
    s = split(pts, Machine(1, 8.0, 96.0))
    assert s.method == "single" and s.tuples.shape == (3, 1)
    for K in (1, 2, 3, 4):
        for method in ("greedy", "best"):
            e = split(np.zeros((0, 2)), Machine(K, 8.0, 96.0), method)
            assert e.tuples.shape == (0, K) and e.tuples.dtype == np.int64
    s = split(pts, Machine(2, 8.0, 96.0), "greedy")
    assert s.pairs == 1 and s.info["variant"] == "band"
    with pytest.raises(InputError, match="K = 2 only"):
        split(pts, Machine(3, 8.0, 96.0), "exact")
    with pytest.raises(InputError):
        split(pts, Machine(2, 8.0, 96.0), "fastest")
    for bad in ([[np.nan, 0.0]], np.zeros((3, 3)), [[1e300, 0.0]]):
        with pytest.raises(InputError):
            split(bad, Machine(2, 8.0, 96.0))


def test_split_best_k2_never_below_greedy(cpu_clock):
    # the limited way (the greedy first, then the matching in the time left), with 20 s on the process's CPU
    # clock: far more than the matching needs, however busy the machine
    rng = np.random.default_rng(3)
    m = Machine(2, 8.0, 96.0)
    for _ in range(5):
        pts = np.column_stack([rng.uniform(0, 200, 300), rng.uniform(0, 60, 300)])
        s = split(pts, m, "best", time_limit=20)
        check(s, pts, m)
        assert s.pairs >= best_greedy(pts, m).pairs >= band_greedy(pts, m).pairs


def test_huge_and_tiny_coordinates_large_random():
    rng = np.random.default_rng(5)
    for scale, shift in ((1.0, 1e8), (1e-4, 0.0), (1.0, -9.9e8)):
        m = Machine(4, 8.0 * scale, 96.0 * scale)
        pts = np.column_stack([rng.uniform(0, 450, 3000), rng.uniform(0, 300, 3000)]) * scale + shift
        for s in (
            ktuple_greedy(pts, m),
            band_greedy(pts, Machine(2, m.delta, m.s_min)),
            point_greedy(pts, Machine(2, m.delta, m.s_min)),
        ):
            check(s, pts, Machine(s.heads, m.delta, m.s_min))
            assert s.full > 0


def test_split_exact_k2_if_available():
    pytest.importorskip("coverplan.split.matching")
    rng = np.random.default_rng(11)
    m = Machine(2, 8.0, 96.0)
    pts = np.column_stack([rng.uniform(0, 150, 200), rng.uniform(0, 40, 200)])
    e = split(pts, m, "exact")
    check(e, pts, m)
    b = split(pts, m, "best")
    check(b, pts, m)
    assert b.pairs >= best_greedy(pts, m).pairs
    if e.certified:
        assert b.pairs == e.pairs


@pytest.mark.parametrize(("K", "n"), [(2, 4000), (4, 4000), (2, 25_000)])  # 25 000: the graph beside the greedy
def test_split_same_on_one_and_two_threads(K, n):
    rng = np.random.default_rng(11)
    pts = np.column_stack([rng.uniform(0, 450, n), rng.uniform(0, 300, n)])
    m = Machine(K, 8.0, 96.0)
    one = split(pts, m, "best", seed=3, threads=1)
    two = split(pts, m, "best", seed=3, threads=2)
    check(two, pts, m)
    assert np.array_equal(one.tuples, two.tuples)
    assert one.upper_bound == two.upper_bound and one.certified == two.certified
    if K == 2:
        assert two.certified  # a maximum matching, proved


@pytest.mark.parametrize(("K", "n"), [(2, 3000), (4, 3000), (8, 3000), (2, 25_000)])  # 25 000: graph beside
def test_split_honours_a_stop_with_a_cheap_valid_split(K, n):
    rng = np.random.default_rng(12)
    pts = np.column_stack([rng.uniform(0, 450, n), rng.uniform(0, 300, n)])
    m = Machine(K, 8.0, 96.0)
    polls = []

    def stop():
        polls.append(1)
        return True

    s = split(pts, m, "best", stop=stop, threads=2)
    check(s, pts, m)
    assert polls  # the stop was polled
    if K == 2:  # the paper's band greedy alone, no matching started
        assert s.method == "greedy" and s.info["exact"] == "no time left"
        assert [t[0] for t in s.info["tried"]] == ["band"]
    else:  # the paper's K-tuple greedy alone: every later phase left out
        assert s.info["variant"] == "ktuple" and s.info["phases_skipped"] == ["bound", "bands", "ktuple", "merge"]
        assert s.info["lower_bound"] is None


def test_split_under_a_tiny_time_limit_falls_back():
    rng = np.random.default_rng(13)
    pts = np.column_stack([rng.uniform(0, 450, 5000), rng.uniform(0, 300, 5000)])
    for K in (2, 4):
        m = Machine(K, 8.0, 96.0)
        s = split(pts, m, "best", time_limit=1e-6)
        check(s, pts, m)
        if K == 2:
            assert s.info["exact"] == "no time left"
        else:
            assert "bands" in s.info["phases_skipped"]
