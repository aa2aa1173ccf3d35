"""Tests of coverplan.io.read.tsplib: TSPLIB files of any dimension read or refused with the line at fault,
tours written atomically, the ``coverplan tsp`` command on real files."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DATA as SHARED_DATA
from naive_tsp import cheb_length

from coverplan.exceptions import InputError
from coverplan.io.read.tsplib import read_tsplib
from coverplan.io.write.tour import run_tsp_command, write_tour

DATA = SHARED_DATA / "tsp"


@pytest.mark.skipif(not DATA.exists(), reason="shared TSP data not available")
@pytest.mark.parametrize("stem,d", [("pla_r1k_2d", 2), ("pla_r1k_4d", 4)])
def test_read_real_files(stem, d, tmp_path):
    name, c = read_tsplib(DATA / f"{stem}.tsp")
    assert name == stem
    assert c.shape[1] == d and c.shape[0] > 400
    assert np.all(c == np.round(c))
    res = run_tsp_command(DATA / f"{stem}.tsp", tmp_path / "t.tour", time_limit=0.5)
    assert res["nodes"] == len(c) and res["name"] == stem
    lines = (tmp_path / "t.tour").read_text().split("\n")
    i = lines.index("TOUR_SECTION")
    ids = [int(s) for s in lines[i + 1 : i + 1 + len(c)]]
    assert lines[i + 1 + len(c)] == "-1" and lines[i + 2 + len(c)] == "EOF"
    assert sorted(ids) == list(range(1, len(c) + 1))
    assert cheb_length(c, np.array(ids) - 1) == pytest.approx(res["length"])


def _write(tmp_path, text, name="bad.tsp"):
    p = tmp_path / name
    p.write_text(text)
    return p


HEAD = "NAME : t\nTYPE : TSP\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : {ewt}\nNODE_COORD_SECTION\n"


def test_read_formats(tmp_path):
    p = _write(tmp_path, HEAD.format(ewt="MAX_3D") + "1 0 0 0\n2 1 2 3\n3 4 5 6\nEOF\n", "a.tsp")
    name, c = read_tsplib(p)
    assert name == "t" and c.shape == (3, 3) and c[2, 1] == 5
    p = _write(tmp_path, HEAD.format(ewt="MAX_6D") + "3 1 1 1 1 1 1\n1 0 0 0 0 0 0\n2 1 2 3 4 5 6\nEOF\n", "b.tsp")
    _, c = read_tsplib(p)
    assert c.shape == (3, 6) and c[1, 5] == 6 and c[2, 0] == 1
    for ewt in ("EUC_2D", "CEIL_2D", "ATT"):
        p = _write(tmp_path, HEAD.format(ewt=ewt) + "1 0 0\n2 1.5e2 2\n3 4 5\n", f"{ewt}.tsp")
        _, c = read_tsplib(p)
        assert c.shape == (3, 2) and c[1, 0] == 150.0


@pytest.mark.parametrize(
    "text,line,frag",
    [
        (HEAD.format(ewt="MAX_2D") + "1 0 0\n2 1 1\nEOF\n", 3, "DIMENSION is 3"),
        (HEAD.format(ewt="MAX_2D") + "1 0 0\n2 1 x\n3 1 1\n", 7, "not a number"),
        (HEAD.format(ewt="MAX_2D") + "1 0 0\n2 1 1 1\n3 1 1\n", 7, "found 4 field(s)"),
        (HEAD.format(ewt="MAX_2D") + "1 0 0\n1 1 1\n3 1 1\n", 7, "duplicate"),
        (HEAD.format(ewt="MAX_2D") + "1 0 0\n5 1 1\n3 1 1\n", 7, "outside"),
        (HEAD.format(ewt="GEOM") + "1 0 0\n", 4, "has no coordinates"),
        ("NAME : t\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : MAX_2D\n", None, "no NODE_COORD_SECTION"),
        ("NAME : t\nDIMENSION : three\n", None, "EDGE_WEIGHT_TYPE"),
        ("NAME : t\nEDGE_WEIGHT_TYPE : MAX_2D\nDIMENSION : three\nNODE_COORD_SECTION\n1 0 0\n", 3, "integer"),
        (HEAD.format(ewt="MAX_2D") + "1 0 0\n2 inf 1\n3 1 1\n", 7, "finite"),
    ],
)
def test_read_bad_files(tmp_path, text, line, frag):
    p = _write(tmp_path, text)
    with pytest.raises(InputError) as ei:
        read_tsplib(p)
    msg = str(ei.value)
    assert str(p) in msg and frag in msg and (line is None or f":{line}:" in msg)


def test_read_missing_file(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_tsplib(tmp_path / "nope.tsp")


def test_write_tour_atomic(tmp_path):
    p = tmp_path / "x.tour"
    write_tour(p, np.array([2, 0, 1]), "x", 12.5)
    txt = p.read_text()
    assert "TOUR_SECTION\n3\n1\n2\n-1\nEOF\n" in txt and "DIMENSION : 3" in txt
    assert [f.name for f in tmp_path.iterdir()] == ["x.tour"]


@pytest.mark.parametrize("ids, message", [((1, 1, 3, 4), "duplicate node id 1"), ((1, 2, 3, 7), "outside 1..4")])
def test_plan_checks_node_ids_as_tsp_does(tmp_path, ids, message):
    from coverplan.io import read_points

    f = tmp_path / "d.tsp"
    rows = [(0, 0), (100, 1), (5, 30), (110, 31)]
    f.write_text(
        "NAME : d\nTYPE : TSP\nDIMENSION : 4\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n"
        + "".join(f"{i} {x} {y}\n" for i, (x, y) in zip(ids, rows, strict=True))
        + "EOF\n"
    )
    with pytest.raises(InputError, match=message):
        read_points(f)
