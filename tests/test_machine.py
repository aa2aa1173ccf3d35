"""The machine's one feasibility predicate and idle placement, against independent oracles."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_valid_plan, contract_problems
from hypothesis import given, settings
from hypothesis import strategies as st
from naive import positions_short
from scipy.optimize import linprog

import coverplan
from coverplan.exceptions import InputError
from coverplan.machine import Machine, place_idle_x, quantise, row_feasible_q
from coverplan.plan import Plan


def centres_exist(xs, busy, delta, s_min) -> bool:
    """Oracle: an LP says whether head centres c_r exist with |c_r - x_r| <= delta (busy) and c_{r+1} - c_r >= s_min."""
    k = len(busy)
    a_ub, b_ub = [], []
    for r in range(k - 1):  # c_r - c_{r+1} <= -s_min
        row = np.zeros(k)
        row[r], row[r + 1] = 1.0, -1.0
        a_ub.append(row)
        b_ub.append(-s_min)
    bounds = [(x - delta, x + delta) if b else (None, None) for x, b in zip(xs, busy, strict=True)]
    if k == 1:
        return True
    res = linprog(np.zeros(k), A_ub=np.array(a_ub), b_ub=np.array(b_ub), bounds=bounds, method="highs")
    return res.status == 0


def test_paper_example_is_no_gantry_step():
    # points at x = 0, 80, 160 meet Eq. 6 (s_min - 2Δ = 80) but no three heads can work them
    pts = np.array([[0.0, 0.0], [80.0, 0.0], [160.0, 0.0]])
    assert not Machine(3, 8, 96).feasible_tuple(pts)
    assert Machine(3, 8, 96, spacing="paper").feasible_tuple(pts)
    assert not centres_exist(pts[:, 0], [True] * 3, 8.0, 96.0)
    assert Machine(3, 8, 96).feasible_tuple([[0.0, 0.0], [80.0, 0.0], [176.0, 0.0]])
    # an idle middle head needs room too: 2*96 - 16 = 176 between heads 0 and 2
    assert not Machine(3, 8, 96).feasible_tuple([[0.0, 0.0], [np.nan, np.nan], [175.0, 0.0]])
    assert Machine(3, 8, 96).feasible_tuple([[0.0, 0.0], [np.nan, np.nan], [176.0, 0.0]])


def test_separation_tables():
    g = Machine(5, 8, 96)
    assert g.sep.tolist() == [0.0, 80.0, 176.0, 272.0, 368.0]
    p = Machine(5, 8, 96, spacing="paper")
    assert p.sep.tolist() == [0.0, 80.0, 160.0, 240.0, 320.0]
    neg = Machine(4, 8, 10, spacing="paper")  # s_min < 2Δ: every pair keeps the (negative) gap
    assert neg.sep.tolist() == [0.0, -6.0, -6.0, -6.0]
    assert Machine(2, 8, 96).sep_q[1] == Machine(2, 8, 96).gap_q
    for m in (g, p, neg):
        s = m.sep
        for i in range(1, m.heads):
            for j in range(1, m.heads - i):
                assert s[i] + s[j] <= s[i + j] + 1e-12  # superadditive: placement never gets stuck


def test_spacing_is_validated_and_written():
    with pytest.raises(InputError, match="spacing must be one of gantry, paper"):
        Machine(3, spacing="tight")
    assert Machine(3).to_dict()["spacing"] == "gantry"
    one = {"format": "coverplan-plan/1", "n_points": 1, "steps": [[0, -1, -1]], "positions": [[0, 0, 200, 0, 400, 0]]}
    assert Plan.from_dict(dict(one, machine={"robots": 3, "delta": 8, "s_min": 96})).machine.spacing == "gantry"
    with pytest.raises(InputError, match="whole number"):
        Plan.from_dict(dict(one, machine={"robots": 2.7, "delta": 8, "s_min": 96}))
    with pytest.raises(InputError, match="spacing"):
        Plan.from_dict(dict(one, machine={"robots": 3, "delta": 8, "s_min": 96, "spacing": "loose"}))


def test_max_busy():
    m = Machine(8, 8, 96)
    assert m.max_busy(450.0) == 5  # 4*96 - 16 = 368 <= 450 < 464
    assert m.max_busy(0.0) == 1
    assert Machine(8, 8, 96, spacing="paper").max_busy(450.0) == 6


@settings(max_examples=300, deadline=None)
@given(
    st.integers(2, 6),
    st.sampled_from([8.0, 2.5]),
    st.sampled_from([96.0, 30.0, 10.0]),
    st.lists(st.floats(-50, 600, allow_nan=False), min_size=6, max_size=6),
    st.lists(st.booleans(), min_size=6, max_size=6),
)
def test_predicate_is_the_existence_of_centres(k, delta, s_min, xs, busy):
    xs = np.sort(np.array(xs[:k]))
    busy = np.array(busy[:k])
    if not busy.any():
        busy[0] = True
    m = Machine(k, delta, s_min)
    q = quantise(np.column_stack([xs, np.zeros(k)]))
    row = np.where(busy, np.arange(k), -1).astype(np.int64)
    ok = row_feasible_q(row, q, m.sep_q, m.window_q, False)
    # the LP oracle on real numbers; quantisation may decide a boundary case within 1e-7 mm
    loose = centres_exist(xs, busy, delta + 1e-6, s_min)
    tight = centres_exist(xs, busy, delta - 1e-6, s_min)
    assert (not tight or ok) and (not ok or loose)
    if ok:  # then idle heads can be placed, anywhere near where they are wanted
        out = np.zeros(2 * k)
        out[0::2] = np.where(busy, xs, 0.0)
        desired = np.zeros(2 * k)
        desired[0::2] = np.random.default_rng(k).uniform(-100, 700, k)
        place_idle_x(out, busy, desired, np.ascontiguousarray(m.sep))
        short, _, _ = positions_short(out[None, :], m.sep, m.window)
        assert short[0] <= 1e-6
        assert np.array_equal(out[0::2][busy], xs[busy])


@pytest.mark.parametrize("k", [3, 4, 5, 8])
@pytest.mark.parametrize("spacing", ["gantry", "paper"])
def test_plans_keep_their_rule(k, spacing):
    rng = np.random.default_rng(k)
    pts = np.vstack([rng.uniform(0, [600, 40], (150, 2)), rng.uniform(0, [120, 20], (30, 2))])
    m = Machine(k, 8, 96, spacing=spacing)
    p = coverplan.solve(pts, m, seed=1).plan
    assert_valid_plan(pts, p)
    d = p.to_dict()
    assert d["machine"]["spacing"] == spacing
    if spacing == "paper":
        # the same positions judged by the gantry rule: the independent checker tells them apart
        gantry = dict(d, machine=dict(d["machine"], spacing="gantry"))
        xs = p.positions[:, 0::2]
        need = np.array(
            [
                [xs[t, b] - xs[t, a] - ((b - a) * 96 - 16) for a in range(k) for b in range(a + 1, k)]
                for t in range(p.n_steps)
            ]
        )
        assert (contract_problems(pts, gantry) == []) == bool((need >= -1e-6).all())
