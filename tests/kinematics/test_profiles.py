"""Tests of :mod:`coverplan.kinematics.profiles`: move times, profile phases, trajectories."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coverplan import kinematics as km

from .helpers import A, V


def test_trapezoid_short_move_never_reaches_top_speed():
    # v^2/a = 100 mm: a 1 mm move is a triangle, t = 2 sqrt(d/a)
    assert km.move_time(1.0, V, A) == pytest.approx(2 * math.sqrt(1.0 / A))
    assert km.move_time(25.0, V, A) == pytest.approx(0.1)


def test_trapezoid_long_move_cruises():
    assert km.move_time(1000.0, V, A) == pytest.approx(1000 / V + V / A)  # 1.1 s
    assert km.move_time(-1000.0, V, A) == pytest.approx(1.1)


def test_trapezoid_continuous_at_the_switch_and_vectorised():
    d = np.array([0.0, 99.999999, 100.0, 100.000001, 500.0])
    t = km.move_time(d, V, A)
    assert t.shape == d.shape and t[0] == 0.0
    assert t[1:4] == pytest.approx([0.2, 0.2, 0.2], abs=1e-7)
    assert np.all(np.diff(t) >= 0)


def test_scurve_cases():
    j = 1e6
    # pure jerk phases (tiny move): t = 4 (d / 2j)^(1/3)
    assert km.move_time(1e-3, V, A, j) == pytest.approx(4 * (1e-3 / (2 * j)) ** (1 / 3))
    # cruise reached with a constant-acceleration phase (v >= a^2/j): t = d/v + v/a + a/j
    assert km.move_time(1000.0, V, A, j) == pytest.approx(1.0 + 0.1 + 0.01)
    # very large jerk converges to the trapezoid
    d = np.array([0.5, 10.0, 300.0])
    assert km.move_time(d, V, A, 1e12) == pytest.approx(km.move_time(d, V, A), rel=1e-4)
    assert np.all(km.move_time(d, V, A, j) >= km.move_time(d, V, A))


@settings(max_examples=60, deadline=None)
@given(d=st.floats(1e-4, 5000.0), jerk=st.sampled_from([None, 2e5, 1e6, 1e8]))
def test_profile_phases_match_move_time_and_limits(d, jerk):
    lim = km.AxisLimits(V, A, jerk)
    ph = km._profile_phases(d, lim)
    dur = sum(p[0] for p in ph)
    assert dur == pytest.approx(km.move_time(d, V, A, jerk), rel=1e-9, abs=1e-12)
    track = km._Track(0.0, 0.0)
    track.move(0.0, ph, 0.0, 1.0)
    tr = track.done()
    assert tr(dur + 1.0) == pytest.approx(d, rel=1e-12, abs=1e-12)
    ts = np.linspace(0, dur, 401)
    tay = tr.taylor(ts)
    assert np.all(tay[:, 1] <= V * (1 + 1e-9) + 1e-9)
    assert np.all(np.abs(2 * tay[:, 2]) <= A * (1 + 1e-9) + 1e-9)
    assert np.all(np.diff(tay[:, 0]) >= -1e-9)
