"""The tool map: finished sizes onto the shop's bits, plating, hit limits, the record."""

from __future__ import annotations

import numpy as np
import pytest

from coverplan.drill.toolmap import (
    Bit,
    ToolMap,
    ToolMapping,
    apply_mapping,
    map_tools,
    parse_drills,
    plated_from_name,
    prepare_bits,
    read_tool_map,
)
from coverplan.exceptions import InputError
from coverplan.io import PointSet, read_points


def points(diameters, counts, plated=None, source=""):
    tools = [
        {"index": i, "name": f"T{i + 1:02d}", "diameter": d, "plated": None if plated is None else plated[i]}
        for i, d in enumerate(diameters)
    ]
    tool = np.repeat(np.arange(len(diameters)), counts)
    rng = np.random.default_rng(1)
    xy = rng.uniform(0, 100, (tool.size, 2))
    return PointSet(xy=xy, tool=tool.astype(np.int64), tools=tools, source=source, fmt="excellon")


STOCK = parse_drills("0.3,0.4,0.5,0.8,1.0")


def test_nearest_bit_within_tolerance_and_sizes_sharing_a_bit_share_one_tool():
    ps = points([0.28, 0.33, 0.79, 0.81, 0.95], [3, 4, 5, 6, 2], plated=[False] * 5)
    out, rec = map_tools(ps, ToolMap(STOCK, tolerance=0.05))
    assert [t["diameter"] for t in out.tools] == [0.3, 0.8, 1.0]
    assert [r["serves"] for r in rec.bits] == [["T01", "T02"], ["T03", "T04"], ["T05"]]
    # every hole is drilled by a bit within tolerance of its size
    fin = np.array([0.28, 0.33, 0.79, 0.81, 0.95])[ps.tool]
    bit = np.array([t["diameter"] for t in out.tools])[out.tool]
    assert np.all(np.abs(bit - fin) <= 0.05 + 1e-9)
    assert out.xy is ps.xy and out.meta["tool_map"]


def test_plating_allowance_only_for_plated_holes():
    ps = points([0.3, 0.3], [2, 2], plated=[True, False])
    out, rec = map_tools(ps, ToolMap(STOCK, tolerance=0.02, plating_allowance=0.1))
    assert [m["bit_size"] for m in rec.map] == [0.4, 0.3]
    assert [m["plated_from"] for m in rec.map] == ["file", "file"]


def test_a_size_without_a_bit_names_the_size():
    ps = points([0.65], [3], plated=[False])
    with pytest.raises(InputError, match=r"hole size 0\.65 mm .* no bit within 0\.05 mm \(the nearest is 0\.5 mm\)"):
        map_tools(ps, ToolMap(STOCK))


def test_a_size_as_near_to_two_bits_is_refused():
    ps = points([0.35], [3], plated=[False])
    with pytest.raises(InputError, match="as near to the 0.3 mm bit as to the 0.4 mm bit"):
        map_tools(ps, ToolMap(STOCK, tolerance=0.05))


def test_unknown_plating_with_an_allowance_asks_for_the_option_and_the_option_answers():
    ps = points([0.3], [3])
    with pytest.raises(InputError, match="--plated yes or no"):
        map_tools(ps, ToolMap(STOCK, plating_allowance=0.1))
    _, rec = map_tools(ps, ToolMap(STOCK, plating_allowance=0.1, plated=True))
    assert rec.map[0]["plated_from"] == "option" and rec.map[0]["bit_size"] == 0.4


@pytest.mark.parametrize(
    ("name", "plated"),
    [("board-PTH.drl", True), ("board-NPTH.drl", False), ("x_ThruHolePlated.ncd", True), ("board.drl", None)],
)
def test_plating_from_the_file_name_is_the_fallback(name, plated):
    assert plated_from_name(name) is plated
    ps = points([0.3], [2], source=f"/some/{name}")
    if plated is not None:
        _, rec = map_tools(ps, ToolMap(STOCK, plating_allowance=0.1, plated=not plated))
        assert rec.map[0]["plated"] is plated and rec.map[0]["plated_from"] == "name"


def test_hit_limits_bit_then_option_then_h_word():
    ps = points([0.3, 0.8], [2, 2], plated=[False, False])
    ps.tools[0]["max_hits"] = 300
    bits = (Bit(0.3), Bit(0.8, max_hits=200))
    out, _ = map_tools(ps, ToolMap(bits))
    assert [t["max_hits"] for t in out.tools] == [300, 200]
    out, _ = map_tools(ps, ToolMap(bits, max_hits=100))
    assert [t["max_hits"] for t in out.tools] == [100, 200]
    # no stock: the file's tools, the option over the H word
    out, rec = prepare_bits(ps, ToolMap(max_hits=50))
    assert [t["max_hits"] for t in out.tools] == [50, 50] and [t["name"] for t in out.tools] == ["T01", "T02"]
    out, rec = prepare_bits(ps, None)
    assert [t["max_hits"] for t in out.tools] == [300, None]
    plain = points([0.3], [2])
    assert prepare_bits(plain, None) == (plain, None)


def test_the_record_maps_the_file_points_again():
    ps = points([0.28, 0.33, 0.79], [3, 4, 5], plated=[False] * 3)
    out, rec = map_tools(ps, ToolMap(STOCK))
    back = ToolMapping.from_dict(rec.to_dict())
    again = apply_mapping(ps, back)
    assert np.array_equal(again.tool, out.tool) and again.tools == out.tools
    assert apply_mapping(out, back) is out


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("0.3,,0.4", "empty size"),
        ("0.3,abc", "must be a number"),
        ("0.3,-0.4", "must be > 0"),
        ("0.3,0.3", "twice"),
    ],
)
def test_bad_drill_lists(text, match):
    with pytest.raises(InputError, match=match):
        ToolMap(parse_drills(text))


def test_tool_map_files(tmp_path):
    f = tmp_path / "bits.csv"
    f.write_text("# shop bits\nsize,max_hits,dwell\n0.3,800,0.2\n0.8,,\n")
    d = read_tool_map(f)
    assert d["bits"] == (Bit(0.3, 800, 0.2), Bit(0.8))
    t = tmp_path / "bits.toml"
    t.write_text("tolerance = 0.1\n[[bit]]\nsize = 0.3\nmax_hits = 200\nfeed = 1200\n[[bit]]\nsize = 0.5\n")
    d = read_tool_map(t)
    assert d["tolerance"] == 0.1 and d["bits"][0] == Bit(0.3, 200, feed=1200.0)


@pytest.mark.parametrize(
    ("name", "text", "match"),
    [
        ("a.csv", "size,max_hits\nbig,10\n", "row 2: bit size must be a number"),
        ("a.csv", "size,max_hits\n0.3,0\n", "whole number of hits > 0"),
        ("a.csv", "size,max_hits\n0.3,-5\n", "whole number of hits > 0"),
        ("a.csv", "diameter\n0.3\n", "'size'"),
        ("a.csv", "size,colour\n0.3,red\n", "unknown column 'colour'"),
        ("a.csv", "size\n", "lists no bits"),
        ("a.toml", "[[bit]]\nsize = 0.3\nmax_hits = 0\n", "whole number of hits > 0"),
        ("a.toml", "bits = 3\n", "unknown key 'bits'"),
    ],
)
def test_bad_tool_maps(tmp_path, name, text, match):
    f = tmp_path / name
    f.write_text(text)
    with pytest.raises(InputError, match=match):
        read_tool_map(f)


def test_excellon_h_word_is_the_hit_limit(tmp_path):
    f = tmp_path / "h.drl"
    f.write_text("M48\nMETRIC,TZ\nT1C0.300H500\nT2C0.800\n%\nT1\nX1.0Y1.0\nX2.0Y1.0\nT2\nX3.0Y3.0\nM30\n")
    ps = read_points(f)
    assert ps.tools[0]["max_hits"] == 500 and "max_hits" not in ps.tools[1]


def test_kicad_plating_attribute_is_read(data_dir):
    ps = read_points(data_dir / "excellon" / "boards" / "ulx3s-NPTH.drl")
    out, rec = map_tools(ps, ToolMap(parse_drills("1.0,1.7,3.0"), tolerance=0.05, plating_allowance=0.1))
    assert {m["plated"] for m in rec.map} == {False} and {m["plated_from"] for m in rec.map} == {"file"}


def test_a_bit_dwell_becomes_the_points_dwell():
    ps = points([0.31, 0.79], [3, 2], plated=[False, False])
    out, rec = map_tools(ps, ToolMap((Bit(0.3, dwell=0.2), Bit(0.8, dwell=0.5))))
    assert out.dwell.tolist() == [0.2, 0.2, 0.2, 0.5, 0.5]
    assert [b["dwell"] for b in rec.bits] == [0.2, 0.5]
    with pytest.raises(InputError, match="dwell for some bits but not for all"):
        map_tools(ps, ToolMap((Bit(0.3, dwell=0.2), Bit(0.8))))
