"""Panels (coverplan.io.read.panel): copies of a board at a pitch or a gap, their holes and tools, and the
parsing of ``--panel`` and ``--pitch`` / ``--gap`` values."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DATA

from coverplan import InputError
from coverplan.io import read_points
from coverplan.io.read.panel import panelise, parse_pair, parse_panel
from coverplan.io.read.pointset import PointSet

BOARDS = DATA / "excellon" / "boards"


def small_board():
    xy = np.array([[1.0, 2.0], [11.0, 2.0], [6.0, 7.0]])  # extent 10 x 5
    tools = [
        {"index": 0, "name": "T01", "diameter": 0.3, "plated": True},
        {"index": 1, "name": "T02", "diameter": 1.0, "plated": True},
    ]
    return PointSet(xy=xy, tool=np.array([0, 1, 0]), tools=tools, source="b.drl", fmt="excellon", meta={"units": "mm"})


def test_panel_pitch_counts_and_offsets():
    ps = small_board()
    p = panelise(ps, 3, 2, pitch=(20.0, 15.0))
    assert len(p) == 18
    for j in range(2):
        for i in range(3):
            c = j * 3 + i
            np.testing.assert_allclose(p.xy[3 * c : 3 * c + 3], ps.xy + [20.0 * i, 15.0 * j])
            assert p.tool[3 * c : 3 * c + 3].tolist() == [0, 1, 0]
    assert p.tools == ps.tools
    assert p.meta["units"] == "mm"
    assert p.meta["panel"]["nx"] == 3 and p.meta["panel"]["ny"] == 2
    assert p.meta["panel"]["pitch"] == [20.0, 15.0] and p.meta["panel"]["board_points"] == 3
    assert "panel" not in ps.meta and len(ps) == 3  # input untouched


def test_panel_gap():
    ps = small_board()
    p = panelise(ps, 2, 3, gap=2.5)
    assert len(p) == 18
    np.testing.assert_allclose(p.meta["panel"]["pitch"], [12.5, 7.5])
    np.testing.assert_allclose(p.xy[3:6], ps.xy + [12.5, 0.0])
    np.testing.assert_allclose(p.xy[6:9], ps.xy + [0.0, 7.5])
    q = panelise(ps, 2, 1, gap=(1.0, 99.0))
    np.testing.assert_allclose(q.xy.max(axis=0), [11.0 + 11.0, 7.0])
    one = panelise(ps, 1, 1, gap=3)
    np.testing.assert_allclose(one.xy, ps.xy)


def test_panel_single_row_ignores_other_axis_extent():
    ps = small_board()
    p = panelise(ps, 4, 1, pitch=(10.5, 0.0))  # py below the y extent is fine with one row
    assert len(p) == 12


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"pitch": (5.0, 20.0)}, "pitch x = 5 mm is smaller than the board's x extent"),
        ({"pitch": (20.0, 3.0)}, "pitch y = 3 mm is smaller"),
        ({"pitch": (-1.0, 20.0)}, "finite and >= 0"),
        ({"pitch": (float("nan"), 20.0)}, "finite"),
        ({"gap": -2.0}, "finite and >= 0"),
        ({"gap": float("inf")}, "finite"),
        ({"gap": 1.0, "pitch": (20.0, 20.0)}, "not both"),
        ({"gap": "abc"}, "not a number"),
    ],
)
def test_panel_bad_spacing(kw, match):
    with pytest.raises(InputError, match=match):
        panelise(small_board(), 2, 2, **kw)


def test_panel_touching_copies_with_coincident_holes_refused():
    ps = PointSet(
        xy=np.array([[0.0, 0.0], [10.0, 0.0]]),
        tool=np.zeros(2, int),
        tools=[{"index": 0, "name": "T01", "diameter": 1.0, "plated": None}],
    )
    with pytest.raises(InputError, match="on top of each other"):
        panelise(ps, 2, 1, gap=0)
    assert len(panelise(ps, 2, 1, gap=0.1)) == 4


@pytest.mark.parametrize("nx, ny", [(0, 2), (2, 0), (-1, 1), (1.5, 2), (True, 2)])
def test_panel_bad_counts(nx, ny):
    with pytest.raises(InputError, match="whole number >= 1"):
        panelise(small_board(), nx, ny, gap=1)


def test_panel_real_board_3x4():
    ps = read_points(BOARDS / "ulx3s-PTH.drl")
    p = panelise(ps, 3, 4, gap=5.0)
    assert len(p) == 12 * len(ps)
    ext = ps.xy.max(axis=0) - ps.xy.min(axis=0)
    np.testing.assert_allclose(p.xy.max(axis=0) - p.xy.min(axis=0), [3 * ext[0] + 10, 4 * ext[1] + 15])
    assert np.bincount(p.tool).tolist() == (np.bincount(ps.tool) * 12).tolist()


def test_parse_panel_and_pair():
    assert parse_panel("3x4") == (3, 4)
    assert parse_panel(" 2 X 5 ") == (2, 5)
    assert parse_pair("10,20") == (10.0, 20.0)
    assert parse_pair(" 1.5 , 0 ") == (1.5, 0.0)
    assert parse_pair("7", allow_single=True) == (7.0, 7.0)
    for bad in ("3", "3x", "0x2", "ax2", "3x4x5", "-1x2", ""):
        with pytest.raises(InputError, match="panel"):
            parse_panel(bad)
    for bad in ("10", "10,", "a,b", "1,2,3", "-1,2", "nan,1", "inf,2"):
        with pytest.raises(InputError):
            parse_pair(bad, name="pitch")


def test_slots_are_stepped_with_their_board():
    xy = np.array([[0.0, 0.0], [5.0, 5.0], [5.1, 5.0], [5.2, 5.0]])
    ps = PointSet(xy=xy, tool=np.zeros(4, dtype=np.int64), tools=[], slots=[[1, 2, 3]])
    pan = panelise(ps, 2, 2, gap=1.0)
    assert pan.slots == [[1, 2, 3], [5, 6, 7], [9, 10, 11], [13, 14, 15]]
    for c, s in enumerate(pan.slots):
        np.testing.assert_allclose(pan.xy[s] - pan.xy[4 * c], xy[1:] - xy[0])
