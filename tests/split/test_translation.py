"""Pairs of a step-and-repeat shift: found where a panel repeats a board, nowhere else."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_valid_plan

import coverplan
import coverplan.split as split_module
from coverplan.split import split
from coverplan.split.translation import dominant_translation, translation_pairs

M2 = coverplan.Machine(2)


def _board(n: int, seed: int, width: float = 90.0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0, [width, 60.0], (n, 2)).round(3)


def _panel(board: np.ndarray, columns: int, pitch: float) -> np.ndarray:
    return np.vstack([board + [c * pitch, 0.0] for c in range(columns)])


def test_the_pitch_of_a_panel_is_the_dominant_shift():
    pts = _panel(_board(300, 1), 3, 110.0)
    found = dominant_translation(pts, M2)
    assert found is not None
    shift, partners = found
    assert shift == pytest.approx(110.0, abs=1e-3)
    assert partners == 600  # every hole of the first two copies has its copy one pitch to the right


@pytest.mark.parametrize(
    "pts",
    [
        np.random.default_rng(3).uniform(0, [400.0, 200.0], (3000, 2)),  # no repetition at all
        np.stack(np.meshgrid(np.arange(0, 300, 2.0), np.arange(0, 40, 2.0)), -1).reshape(-1, 2),  # a grid
        _board(300, 2),  # one board: narrower than the pair spacing
    ],
    ids=["random", "grid", "one-board"],
)
def test_no_dominant_shift_where_nothing_or_everything_repeats(pts):
    assert dominant_translation(pts, M2) is None


def test_pairs_follow_the_chains_two_by_two():
    board = _board(200, 4)
    pts = _panel(board, 3, 110.0)
    pairs = translation_pairs(pts, 110.0)
    assert pairs.shape == (200, 2)  # copies 0 and 1 paired, copy 2 left: chains of three
    assert np.unique(pairs).size == pairs.size
    np.testing.assert_allclose(pts[pairs[:, 1]] - pts[pairs[:, 0]], [[110.0, 0.0]] * 200, atol=1e-9)
    assert set(np.unique(pairs)) == set(range(400))


def test_duplicate_holes_are_paired_once():
    pts = np.array([[0.0, 0.0], [0.0, 0.0], [110.0, 0.0]])
    pairs = translation_pairs(pts, 110.0)
    assert pairs.shape == (1, 2) and pairs[0, 1] == 2


def test_the_split_keeps_a_maximum_matching_and_shortens_the_tour(monkeypatch):
    # boards wider than twice the pair spacing: the copy left over pairs within itself
    pts = _panel(_board(400, 5, width=190.0), 3, 200.0)
    with_shift = split(pts, M2)
    record = with_shift.info["translation"]
    assert record["shift_mm"] == pytest.approx(200.0, abs=1e-3) and record["used"]
    assert record["kept"] >= 0.9 * record["parallel_pairs"]
    assert with_shift.certified
    plan = coverplan.solve(pts, M2, search="none").plan
    assert_valid_plan(pts, plan)
    monkeypatch.setattr(split_module, "dominant_shift", lambda *a, **k: None)
    without = split(pts, M2)
    assert "translation" not in without.info
    assert without.pairs == with_shift.pairs  # the same number of steps
    plain = coverplan.solve(pts, M2, search="none").plan
    assert plan.n_steps == plain.n_steps
    assert plan.travel < 0.95 * plain.travel


def test_a_shift_whose_pairs_do_not_survive_is_not_used(monkeypatch):
    # boards narrower than twice the spacing: the third copy cannot pair within itself, so completing
    # the matching cuts through the parallel pairs, and the greedy's start is used instead
    pts = _panel(_board(400, 5), 3, 110.0)
    s = split(pts, M2)
    record = s.info["translation"]
    assert not record["used"] and record["kept"] < 0.9 * record["parallel_pairs"]
    monkeypatch.setattr(split_module, "dominant_shift", lambda *a, **k: None)
    plain = split(pts, M2)
    np.testing.assert_array_equal(s.tuples, plain.tuples)


def test_shift_histogram_of_copies_stays_small():
    # 10^5 copies on one row: every sample point has all of them in its row (4000 x 10^5 = 4 * 10^8 pairs if
    # each were read); the histogram reads at most PAIRS of them, evenly spaced along each row
    from coverplan.split import translation
    from coverplan.split.translation import dominant_shift

    copies = np.tile([[10.0, 20.0]], (100000, 1))
    assert dominant_shift(copies, coverplan.Machine(2)) is None
    _, counts = translation._shift_counts(copies, -1.0, 0)  # every shift kept (>= -1 mm): the pairs read
    assert 0 < counts.sum() <= translation.PAIRS  # a hundredth of the 4000 x 10^5 pairs in the sample's rows
    # a row of distinct points is read the same way, and its shifts are still found
    row = np.column_stack([np.arange(100000) * 0.01, np.full(100000, 20.0)])
    shifts, counts = translation._shift_counts(row, 0.0, 0)
    assert 0 < counts.sum() <= translation.PAIRS and shifts.max() > 900.0


@pytest.mark.parametrize("threads", [1, 2])
def test_a_panel_paired_whole_by_its_shift_needs_neither_greedy_nor_graph(threads):
    # an even number of copies: every hole has its partner one pitch away, floor(N/2) pairs, so a maximum
    # matching as it stands (20 000 holes: on two threads the geometry is built beside the shift)
    pts = _panel(_board(5000, 6), 4, 110.0)
    s = split(pts, M2, threads=threads)
    record = s.info["translation"]
    assert record["used"] and record["kept"] == record["parallel_pairs"] == pts.shape[0] // 2
    assert s.certified and s.pairs == s.upper_bound == pts.shape[0] // 2
    assert s.info["candidate_edges"] == 0 and "greedy_pairs" not in s.info
    np.testing.assert_allclose(np.abs(np.diff(pts[s.tuples][:, :, 0], axis=1)), 110.0, atol=1e-9)
    plan = coverplan.solve(pts, M2, search="none", threads=threads).plan
    assert_valid_plan(pts, plan)
    assert plan.n_steps == pts.shape[0] // 2
    # the same split as the way through the greedy (taken under a limit)
    slow = split(pts, M2, time_limit=600.0, threads=threads)
    assert slow.info["greedy_pairs"] <= slow.pairs
    np.testing.assert_array_equal(s.tuples, slow.tuples)
