"""Tests of :mod:`coverplan.kinematics.placement`: table offsets and head centres."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from coverplan import kinematics as km


@settings(max_examples=80, deadline=None)
@given(st.lists(st.tuples(st.floats(-50, 50), st.floats(0, 16)), min_size=1, max_size=7))
def test_table_offsets_are_least_travel(bands):
    # one busy head per step: interval [y - 8, y + 8]; compare with an exact DP over endpoints
    ys = np.array([[b[0]] for b in bands])
    busy = np.ones_like(ys, dtype=bool)
    y = km._table_offsets(ys, busy, 8.0)
    lo, hi = ys[:, 0] - 8, ys[:, 0] + 8
    assert np.all(y >= lo - 1e-9) and np.all(y <= hi + 1e-9)
    cand = np.unique(np.concatenate([lo, hi]))
    best = np.where((cand >= lo[0]) & (cand <= hi[0]), 0.0, np.inf)
    for t in range(1, len(lo)):
        ok = (cand >= lo[t]) & (cand <= hi[t])
        best = np.where(ok, (best[None, :] + np.abs(cand[:, None] - cand[None, :])).min(axis=1), np.inf)
    assert np.abs(np.diff(y)).sum() <= best.min() + 1e-9


def test_centres_keep_chain_and_footprint():
    xs = np.array([[0.0, 82.0, 170.0], [10.0, 90.0, 250.0]])
    busy = np.array([[True, True, False], [True, False, True]])
    c = km._centres(xs, busy, 8.0, 96.0)
    assert np.all(np.diff(c, axis=1) >= 96.0 - 1e-9)
    assert np.all(np.abs(c - xs)[busy] <= 8.0 + 1e-9)
