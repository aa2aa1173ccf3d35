"""Tests of :mod:`coverplan.sweep.grid`: parameter grids, and a bad grid refused before any work."""

from __future__ import annotations

import pytest

from coverplan.exceptions import InputError
from coverplan.sweep import parse_values, run_sweep


def test_parse_values_ranges_and_lists():
    assert parse_values("60:120:12") == [60, 72, 84, 96, 108, 120]
    assert parse_values("1,2,3,4", kind=int) == [1, 2, 3, 4]
    assert parse_values("1:4", kind=int) == [1, 2, 3, 4]
    assert parse_values("4, 8") == [4.0, 8.0]
    assert parse_values("0.1:0.3:0.1") == [0.1, 0.2, 0.3]
    assert parse_values("60:100:12") == [60, 72, 84, 96]  # stop off the grid: not included
    assert parse_values("2,2,1", kind=int) == [2, 1]


@pytest.mark.parametrize("text", ["", "1,,2", "a,b", "60:120:0", "120:60:12", "1:2:3:4", "1.5", "nan"])
def test_parse_values_refuses_bad_text(text):
    with pytest.raises(InputError):
        parse_values(text, kind=int, name="heads")


def test_bad_grid_and_options_raise_before_running(tmp_path, boards):
    with pytest.raises(InputError, match="heads"):
        run_sweep(boards[:1], heads=[0], s_min=[96], delta=[8], out=tmp_path / "o", serial=True)
    with pytest.raises(InputError, match="time"):
        run_sweep(boards[:1], heads=[2], s_min=[96], delta=[8], out=tmp_path / "o", serial=True, objective="time")
    with pytest.raises(InputError, match="no inputs"):
        run_sweep([], heads=[2], s_min=[96], delta=[8], out=tmp_path / "o", serial=True)
    assert not (tmp_path / "o").exists()
