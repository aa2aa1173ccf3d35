"""Partner exchange (coverplan.order.repair, paper Section V-B)."""

from __future__ import annotations

import numpy as np
from conftest import assert_valid_plan
from hypothesis import given, settings
from hypothesis import strategies as st

import coverplan
import coverplan.split
from coverplan import Machine, Plan
from coverplan.metrics import closed_travel
from coverplan.order.idle import tuple_positions
from coverplan.order.repair import partner_exchange


def test_paper_fig5_crossing_is_repaired():
    # head 0 visits 1, 2, 3, 4 upwards; head 1's pairing (1,a) (2,b) (3,c) (4,d) makes it cross
    pts = np.array(
        [
            [0, 0],
            [0, 10],
            [0, 20],
            [0, 30],  # 1 2 3 4
            [100, 0],
            [100, 20],
            [100, 10],
            [100, 30],
        ],  # a b c d
        dtype=float,
    )
    m = Machine(2)
    steps = np.array([[0, 4], [1, 5], [2, 6], [3, 7]])
    pos = np.hstack([pts[steps[:, 0]], pts[steps[:, 1]]])
    assert closed_travel(pos) == 80.0
    s2, p2, info = partner_exchange(pts, steps, pos, m)
    assert info["moves"] >= 1 and closed_travel(p2) == 60.0
    assert s2[1].tolist() == [1, 6] and s2[2].tolist() == [2, 5]  # (2, c) and (3, b), as in Fig. 5
    assert_valid_plan(pts, Plan(m, 8, s2, p2))


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31), k=st.sampled_from([2, 3, 4]), n=st.integers(8, 120))
def test_exchange_never_breaks_a_constraint_nor_lengthens(seed, k, n):
    rng = np.random.default_rng(seed)
    pts = np.column_stack([rng.uniform(0, 120 * k, n), rng.uniform(0, 60, n)])
    m = Machine(k)
    sp = coverplan.split.split(pts, m, "greedy")
    order = np.random.default_rng(seed + 1).permutation(sp.tuples.shape[0])  # a poor order: much to repair
    steps = sp.tuples[order]
    pos = tuple_positions(pts, steps, m.sep, m.window)
    before = closed_travel(pos)
    s2, p2, info = partner_exchange(pts, steps, pos, m)
    assert closed_travel(p2) <= before + 1e-9
    assert abs(before - closed_travel(p2) - info["gain"]) <= 1e-6 * max(1.0, before)
    assert s2.shape == steps.shape and (s2 >= 0).sum() == n
    assert_valid_plan(pts, Plan(m, n, s2, p2))


def _shuffled_greedy_pairs(seed: int):
    """3000 random points on a 400 x 100 mm strip, their greedy pairs in a random order, and the pairs'
    positions."""
    rng = np.random.default_rng(seed)
    pts = np.column_stack([rng.uniform(0, 400, 3000), rng.uniform(0, 100, 3000)])
    m = Machine(2)
    tup = coverplan.split.split(pts, m, "greedy").tuples
    tup = tup[rng.permutation(tup.shape[0])]
    return pts, m, tup, tuple_positions(pts, tup, m.sep, m.window)


def test_exchange_rounds_end_when_a_round_gains_little():
    pts, m, tup, pos = _shuffled_greedy_pairs(5)
    _, _, every = partner_exchange(pts, tup, pos, m, min_round_gain=0.0)
    _, _, cut = partner_exchange(pts, tup, pos, m, min_round_gain=0.05)
    assert every["rounds"] > cut["rounds"] >= 1
    assert 0 < cut["gain"] <= every["gain"]


def _step_of(steps: np.ndarray, head: int) -> dict:
    return {int(p): i for i, p in enumerate(steps[:, head]) if p >= 0}


def test_a_window_bounds_the_swaps_and_no_window_reaches_across_the_tour():
    # a serpentine order over 20 strips: a point's neighbours on the next strip are up to two strips'
    # length of steps away, beyond a window shorter than that
    rng = np.random.default_rng(11)
    pts = np.column_stack([rng.uniform(0, 300, 4000), rng.uniform(0, 300, 4000)])
    m = Machine(2)
    tup = coverplan.split.split(pts, m, "greedy").tuples
    pos = tuple_positions(pts, tup, m.sep, m.window)
    strip = np.floor(pos[:, 1] / 15.0)
    x = np.where(strip % 2 == 0, pos[:, 0], -pos[:, 0])
    order = np.lexsort((x, strip))
    steps, pos = tup[order], pos[order]
    before = [_step_of(steps, r) for r in range(2)]
    windowed = partner_exchange(pts, steps, pos, m, kc=20)
    anywhere = partner_exchange(pts, steps, pos, m)
    far = {}
    for name, (s2, p2, info) in (("windowed", windowed), ("anywhere", anywhere)):
        assert info["moves"] > 0
        assert_valid_plan(pts, Plan(m, pts.shape[0], s2, p2))
        jumps = [abs(i - before[r][p]) for r in range(2) for i, p in enumerate(s2[:, r]) if p >= 0]
        far[name] = max(min(j, steps.shape[0] - j) for j in jumps)
    # a point may move several times, but in windows of 20 it does not get a strip (~100 steps) away
    per_strip = steps.shape[0] / (strip.max() + 1)
    assert far["windowed"] < per_strip < far["anywhere"]
    assert anywhere[2]["gain"] > windowed[2]["gain"]


def test_candidate_lists_found_once_serve_every_round():
    from coverplan.order.repair import exchange_candidates

    pts, m, tup, pos = _shuffled_greedy_pairs(8)
    lists = exchange_candidates(pts, tup, workers=2)
    assert np.array_equal(lists, exchange_candidates(pts, tup, workers=1))
    s1, p1, i1 = partner_exchange(pts, tup, pos, m)
    s2, p2, i2 = partner_exchange(pts, tup, pos, m, candidates=lists)
    assert np.array_equal(s1, s2) and np.array_equal(p1, p2) and i1 == i2 and i1["moves"] > 0
    # a second round on the exchanged steps: the same points are in full steps, so the same lists
    assert np.array_equal(exchange_candidates(pts, s1), lists)
    s3, p3, _ = partner_exchange(pts, s1[::-1], p1[::-1], m, candidates=lists)
    s4, p4, _ = partner_exchange(pts, s1[::-1], p1[::-1], m)
    assert np.array_equal(s3, s4) and np.array_equal(p3, p4)
    assert_valid_plan(pts, Plan(m, pts.shape[0], s3, p3))


def _shuffled_pairs_on_a_panel(seed: int, n: int = 8000, k: int = 2):
    """``n`` random points on a 300 x 200 mm panel, their greedy ``k``-tuples in a random order, positions."""
    rng = np.random.default_rng(seed)
    pts = np.column_stack([rng.uniform(0, 300, n), rng.uniform(0, 200, n)])
    m = Machine(k)
    tup = coverplan.split.split(pts, m, "greedy").tuples
    tup = tup[rng.permutation(tup.shape[0])]
    return pts, m, tup, tuple_positions(pts, tup, m.sep, m.window)


def test_exchange_in_blocks_is_the_same_on_every_thread_count():
    pts, m, tup, pos = _shuffled_pairs_on_a_panel(3)
    assert tup.shape[0] >= 2 * 1000  # enough steps for two blocks
    before = closed_travel(pos)
    runs = [partner_exchange(pts, tup, pos, m, threads=t, deterministic=True) for t in (1, 2, 3)]
    s1, p1, i1 = runs[0]
    for s, p, i in runs[1:]:
        assert np.array_equal(s, s1) and np.array_equal(p, p1) and i == i1
    # two threads without deterministic: two blocks, the same as deterministic
    s2, p2, i2 = partner_exchange(pts, tup, pos, m, threads=2)
    assert np.array_equal(s2, s1) and np.array_equal(p2, p1) and i2 == i1
    assert i1["moves"] > 0 and abs(before - closed_travel(p1) - i1["gain"]) <= 1e-6 * before
    assert_valid_plan(pts, Plan(m, pts.shape[0], s1, p1))
    # swaps kept inside a block, then the serial sweeps over the rest: no less than the serial sweeps gain
    _, _, serial = partner_exchange(pts, tup, pos, m)
    assert i1["gain"] >= 0.98 * serial["gain"]


def test_exchange_in_blocks_keeps_the_constraints_with_dwells_on_three_heads():
    pts, m, tup, pos = _shuffled_pairs_on_a_panel(6, n=9000, k=3)
    dwell = np.random.default_rng(6).uniform(0.0, 0.05, pts.shape[0])
    scale = (1 / 500.0, 1 / 400.0)
    s2, p2, info = partner_exchange(pts, tup, pos, m, threads=2, dwell=dwell, axis_scale=scale)
    assert info["moves"] > 0 and s2.shape == tup.shape and (s2 >= 0).sum() == pts.shape[0]
    assert_valid_plan(pts, Plan(m, pts.shape[0], s2, p2))

    def cost(s, p):
        legs = np.abs(np.diff(np.vstack([p, p[:1]]), axis=0)).reshape(p.shape[0], -1, 2) * np.array(scale)
        return legs.max(axis=(1, 2)).sum() + np.where(s >= 0, dwell[np.maximum(s, 0)], 0).max(axis=1).sum()

    assert cost(s2, p2) < cost(tup, pos)
