"""Helpers of the splitter tests: point sets around the machine's scales, the independent validity
check of a split (``naive.valid_split``) and the pairs of a two-head split as sets."""

from __future__ import annotations

import naive
import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from coverplan.machine import Machine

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
    msg = naive.valid_split(split.tuples, pts, m.heads, m.delta, m.s_min, m.y_rule, spacing=m.spacing)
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


def scaled(m: Machine, scale: float) -> Machine:
    return Machine(m.heads, m.delta * scale, m.s_min * scale, m.y_rule, m.spacing)
