"""Tests of the two-head greedy splitters (coverplan.split.greedy): Algorithm 1, the point greedy and
the best of both against oracles and bounds."""

from __future__ import annotations

import naive
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from coverplan.exceptions import InputError
from coverplan.machine import Machine
from coverplan.split.greedy import band_greedy, best_greedy, point_greedy

from .helpers import SETTINGS, as_sets, check, point_sets, scaled

machines2 = st.sampled_from(
    [Machine(2, 8.0, 96.0), Machine(2, 8.0, 10.0), Machine(2, 2.5, 30.0), Machine(2, 8.0, 16.0)]
)


# --- Algorithm 1 -----------------------------------------------------------
@SETTINGS
@given(point_sets(), machines2, st.sampled_from([0.0, 0.0, 3.3, 8.0, 15.99]))
def test_band_greedy_equals_pseudocode(ps, m, offset):
    pts, scale = ps
    m = scaled(m, scale)
    offset *= scale
    s = band_greedy(pts, m, offset=offset)
    check(s, pts, m)
    assert as_sets(s.tuples) == naive.algorithm1(pts, m.delta, m.s_min, offset)


def test_band_greedy_hand_example():
    m = Machine(2, 8.0, 96.0)
    # band 1: x = 0, 10, 100, 200 (median 55 -> u_min + s_min = 96); band 2 alone.
    pts = np.array([[0, 0], [10, 1], [100, 2], [200, 3], [50, 40.0]])
    pairs, lefts, rights = as_sets(band_greedy(pts, m).tuples)
    # 0 takes the least-x right point with dx >= 80: 2 (x=100); 1 takes 3 (x=200).
    assert pairs == {(0, 2), (1, 3)}
    assert lefts == {4} and rights == set()


def test_band_greedy_ties_smallest_y_and_boundaries():
    m = Machine(2, 8.0, 96.0)
    # right candidates at the same x: the one of least y wins; dx == 80 exactly is compatible.
    pts = np.array([[0, 5], [96, 9], [96, 1], [300, 0]])
    s = band_greedy(pts, m)
    assert (0, 2) in as_sets(s.tuples)[0]
    pts = np.array([[0, 0], [17, 0], [96, 0], [97, 0]])  # 17 -> 97: dx == 80 exactly
    assert as_sets(band_greedy(pts, m).tuples)[0] == {(0, 2), (1, 3)}
    # a point exactly at y_min + 2*delta opens the next band (half-open bands)
    pts = np.array([[0, 0], [100, 16.0]])
    s = band_greedy(pts, m)
    assert s.pairs == 0 and s.info["bands"] == 2
    # ... and an offset can move the band edges so that a pair is found
    pts = np.array([[0, 0], [0, 10], [100, 20.0]])
    assert band_greedy(pts, m).pairs == 0
    assert band_greedy(pts, m, offset=8.0).pairs == 1


# --- point greedy ----------------------------------------------------------
@SETTINGS
@given(point_sets(), machines2)
def test_point_greedy_oracle_and_ratio2(ps, m):
    import networkx as nx

    pts, scale = ps
    m = scaled(m, scale)
    s = point_greedy(pts, m)
    check(s, pts, m)
    assert as_sets(s.tuples)[0] == naive.point_greedy(pts, m.delta, m.s_min)
    G = naive.compatibility_graph(pts, m.delta, m.s_min)
    opt = len(nx.max_weight_matching(G, maxcardinality=True))
    assert 2 * s.pairs >= opt
    # maximal: no two singletons are compatible
    single = [int(r[r >= 0][0]) for r in s.tuples if (r >= 0).sum() == 1]
    assert not any(G.has_edge(a, b) for i, a in enumerate(single) for b in single[i + 1 :])
    bg = best_greedy(pts, m, offsets=4)
    check(bg, pts, m)
    assert bg.pairs >= max(s.pairs, band_greedy(pts, m).pairs)
    assert bg.pairs <= opt


def test_greedy_empty_and_tiny():
    m = Machine(2, 8.0, 96.0)
    for f in (band_greedy, point_greedy, best_greedy):
        assert f(np.zeros((0, 2)), m).tuples.shape == (0, 2)
        s = f([[1.0, 2.0]], m)
        check(s, np.array([[1.0, 2.0]]), m)
        s = f([[0.0, 0.0], [80.0, 16.0]], m)
        assert s.pairs == 1 or f is band_greedy  # band greedy: half-open bands, dy == 16 splits
        check(s, np.array([[0.0, 0.0], [80.0, 16.0]]), m)


def test_greedy_rejects_bad_input():
    m = Machine(2, 8.0, 96.0)
    for bad in ([[np.nan, 0.0]], [[1.0, 2.0, 3.0]], [[np.inf, 1.0]], [1.0, 2.0], [[2e9, 0.0]], [["a", "b"]]):
        with pytest.raises(InputError):
            band_greedy(bad, m)
    with pytest.raises(InputError):
        band_greedy([[0.0, 0.0]], Machine(3, 8.0, 96.0))


def test_xy_order_is_the_lexicographic_order():
    from coverplan.split.greedy import xy_order

    rng = np.random.default_rng(4)
    for span in (10, 10**9, 2**40):  # ties everywhere; a box of 2^64 cells and more (lexsort)
        x = rng.integers(-span, span, 5000)
        y = rng.integers(-span, span, 5000)
        x[:100] = x[100:200]  # equal x, then equal points
        y[:50] = y[100:150]
        assert np.array_equal(xy_order(x, y), np.lexsort((np.arange(5000), y, x)))
