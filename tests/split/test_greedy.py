"""Tests of the greedy splitters (coverplan.split): validity, oracles, bounds."""

from __future__ import annotations

import naive
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coverplan.machine import InputError, Machine  # noqa: E402
from coverplan.split.greedy import band_greedy, best_greedy, point_greedy  # noqa: E402

SETTINGS = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large]
)


def as_sets(tuples):
    t = np.asarray(tuples)
    pairs = {(int(a), int(b)) for a, b in t if a >= 0 and b >= 0}
    lefts = {int(a) for a, b in t if b < 0}
    rights = {int(b) for a, b in t if a < 0}
    return pairs, lefts, rights


def check(split, pts, m: Machine):
    msg = naive.valid_split(split.tuples, pts, m.robots, m.delta, m.s_min, m.y_rule, spacing=m.spacing)
    assert msg is None, msg


# --- point sets -------------------------------------------------------------
@st.composite
def point_sets(draw, max_n=40):
    """Random and degenerate sets around the machine's scales."""
    n = draw(st.integers(0, max_n))
    kind = draw(st.sampled_from(["uniform", "grid", "column", "band", "dups", "boundary"]))
    w = draw(st.sampled_from([20.0, 100.0, 250.0, 500.0]))
    h = draw(st.sampled_from([5.0, 16.0, 50.0, 120.0]))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    if kind == "uniform":
        p = np.column_stack([rng.uniform(0, w, n), rng.uniform(0, h, n)])
    elif kind == "grid":  # many exact ties and exact-boundary distances (multiples of 8 and 16)
        p = np.column_stack([rng.integers(0, int(w // 8) + 1, n) * 8.0, rng.integers(0, int(h // 4) + 1, n) * 4.0])
    elif kind == "column":
        p = np.column_stack([np.full(n, 7.5), rng.uniform(0, h, n)])
    elif kind == "band":  # all in one band
        p = np.column_stack([rng.uniform(0, w, n), rng.uniform(0, 15.9, n)])
    elif kind == "dups":
        base = np.column_stack([rng.uniform(0, w, 3), rng.uniform(0, h, 3)])
        p = base[rng.integers(0, 3, n)]
    else:  # pairs exactly at dx = 80, dy = 16 (the compatibility boundary)
        p = np.column_stack([rng.integers(0, 5, n) * 80.0, rng.integers(0, 5, n) * 16.0])
    scale = draw(st.sampled_from([1.0, 1.0, 1.0, 1e-3, 1e5]))
    shift = draw(st.sampled_from([0.0, 0.0, 1e6, -3e7, 1e8]))
    return p * scale + shift, scale


machines2 = st.sampled_from(
    [Machine(2, 8.0, 96.0), Machine(2, 8.0, 10.0), Machine(2, 2.5, 30.0), Machine(2, 8.0, 16.0)]
)


def scaled(m: Machine, scale: float) -> Machine:
    return Machine(m.robots, m.delta * scale, m.s_min * scale, m.y_rule, m.spacing)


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


# --- K-tuple greedy --------------------------------------------------------
from coverplan.split import split  # noqa: E402
from coverplan.split.ktuple import ktuple_best, ktuple_greedy  # noqa: E402

machinesK = st.builds(
    Machine,
    st.sampled_from([2, 3, 4, 5]),
    st.sampled_from([8.0, 2.5]),
    st.sampled_from([96.0, 30.0, 10.0]),
    st.sampled_from(["range", "mean"]),
    st.sampled_from(["gantry", "gantry", "paper"]),
)


@SETTINGS
@given(
    point_sets(),
    machinesK,
    st.sampled_from([0.0, 5.0]),
    st.sampled_from([("quantile", "s_min"), ("quantile", "gap"), ("width", "none"), ("chain", "none")]),
    st.booleans(),
)
def test_ktuple_valid_and_equals_transcription(ps, m, offset, variant, mirror):
    pts, scale = ps
    m = scaled(m, scale)
    offset *= scale
    zones, corr = variant
    s = ktuple_greedy(pts, m, offset=offset, zones=zones, correction=corr, mirror=mirror)
    check(s, pts, m)
    src = pts * [-1.0, 1.0] if mirror else pts
    want = naive.ktuple(src, m.robots, m.delta, m.s_min, m.y_rule, offset, zones, corr, spacing=m.spacing)
    if mirror:
        want = [w[::-1] for w in want]
    assert sorted(map(tuple, s.tuples.tolist())) == sorted(map(tuple, want))
    if m.robots == 2 and zones == "quantile" and corr == "s_min" and not mirror:
        # for K = 2 the K-tuple greedy is Algorithm 1
        assert as_sets(s.tuples) == as_sets(band_greedy(pts, m, offset=offset).tuples)


@SETTINGS
@given(point_sets(max_n=30), machinesK)
def test_ktuple_best_and_facade(ps, m):
    pts, scale = ps
    m = scaled(m, scale)
    b = ktuple_best(pts, m, offsets=2)
    check(b, pts, m)
    g = ktuple_greedy(pts, m)
    assert (b.tuples.shape[0], -b.full) <= (g.tuples.shape[0], -g.full)
    for method in ("greedy", "best"):
        s = split(pts, m, method)
        check(s, pts, m)
    if m.y_rule == "mean":  # Eq. 6 literally on the floats
        for row in b.tuples:
            ys = pts[row[row >= 0], 1]
            assert np.all(np.abs(ys - ys.mean()) <= m.delta + 1e-6)


def test_mean_rule_is_stricter_than_range():
    # y = 0, 0, 15: range 15 <= 16 but the mean is 5 and 15 - 5 > 8
    pts = np.array([[0, 0], [100, 0], [200, 15.0]])
    r = ktuple_greedy(pts, Machine(3, 8.0, 96.0, "range"))
    mm = ktuple_greedy(pts, Machine(3, 8.0, 96.0, "mean"))
    assert r.full == 1 and mm.full == 0
    check(mm, pts, Machine(3, 8.0, 96.0, "mean"))


def test_ktuple_leaves_room_for_idle_heads():
    # slots 0 and 2 busy need x distance >= 2 * 80; 100 is not enough for slot 2
    m = Machine(3, 8.0, 96.0)
    pts = np.array([[0, 0], [100, 1], [150, 2], [1000, 3.0], [1001, 4.0]])
    s = ktuple_greedy(pts, m)
    check(s, pts, m)
    bad = np.array([[0, -1, 1]])
    assert naive.valid_split(bad, pts[:2], 3, 8.0, 96.0) is not None  # the checker sees it


# --- façade ------------------------------------------------------------------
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


def test_split_best_k2_never_below_greedy():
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
            check(s, pts, Machine(s.robots, m.delta, m.s_min))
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
