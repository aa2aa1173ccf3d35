"""Tests of the K-tuple greedy splitter (coverplan.split.ktuple): valid, equal to a transcription of
its rule, the best of its variants, the mean rule, room for idle heads."""

from __future__ import annotations

import naive
import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from coverplan.machine import Machine
from coverplan.split import split
from coverplan.split.greedy import band_greedy
from coverplan.split.ktuple import ktuple_best, ktuple_greedy

from .helpers import SETTINGS, as_sets, check, point_sets, scaled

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
    want = naive.ktuple(src, m.heads, m.delta, m.s_min, m.y_rule, offset, zones, corr, spacing=m.spacing)
    if mirror:
        want = [w[::-1] for w in want]
    assert sorted(map(tuple, s.tuples.tolist())) == sorted(map(tuple, want))
    if m.heads == 2 and zones == "quantile" and corr == "s_min" and not mirror:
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
