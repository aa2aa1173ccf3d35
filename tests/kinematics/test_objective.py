"""Tests of :mod:`coverplan.kinematics.objective`: helpers for a time objective."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coverplan import kinematics as km

from .helpers import A, V, spec


def test_axis_scaled_coords_and_pair_move_time():
    s = spec()
    pos = np.array([[0.0, 0.0, 100.0, 5.0], [1000.0, 500.0, 1100.0, 505.0]])
    sc = km.axis_scaled_coords(pos, s)
    assert sc[1].tolist() == [1.0, 1.0, 1.1, 1.01]
    t = km.pair_move_time(pos[0], pos[1], s)
    assert t == pytest.approx(max(km.move_time(1000, V, A), km.move_time(500, 500, 5000)))
    assert km.pair_move_time(pos[0], pos[0], s) == 0.0
    assert km.pair_move_time(pos[None, 0], pos[None, 1], s, settle=True) == pytest.approx([t + 0.005])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-500, 500), min_size=12, max_size=12))
def test_pair_move_time_triangle_inequality(v):
    s = km.preset("mechanical")
    a, b, c = np.array(v).reshape(3, 4)
    ab, bc, ac = (km.pair_move_time(p, q, s) for p, q in ((a, b), (b, c), (a, c)))
    assert ac <= ab + bc + 1e-9


def test_dwell_compatibility_weight():
    assert km.dwell_compatibility_weight(0.1, 0.3) == pytest.approx(0.1)
    w = km.dwell_compatibility_weight(np.array([0.1, 0.2, 0.0]), np.array([0.1, 0.1, 0.0]), relative=True)
    assert w.tolist() == [1.0, 0.5, 1.0]
    # processing time of a split = sum(d) - sum of pair weights
    d = np.array([0.1, 0.1, 0.3, 0.3])
    for pairs in itertools.permutations(range(4)):
        p = [(pairs[0], pairs[1]), (pairs[2], pairs[3])]
        assert sum(max(d[i], d[j]) for i, j in p) == pytest.approx(
            d.sum() - sum(km.dwell_compatibility_weight(d[i], d[j]) for i, j in p)
        )
