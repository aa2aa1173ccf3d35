"""Tests of the Excellon reader on the real drill files of ../shared/data/excellon."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from conftest import DATA as SHARED_DATA

from coverplan.exceptions import InputError
from coverplan.io import PointSet, read_points
from coverplan.io.read.excellon import parse_number_format

DATA = SHARED_DATA / "excellon"
needs_data = pytest.mark.skipif(not DATA.is_dir(), reason="shared Excellon data not present")

# file -> (holes, routed slots) as listed in SOURCES.md
BOARDS = {
    "limesdr-pcie_1v3-RoundHoles.TXT": (1839, 0),
    "limesdr-qpcie_1v2-RoundHoles.TXT": (4255, 0),
    "minnowboard-turbot_F200-ThruHolePlated.ncd": (1941, 0),
    "minnowboard-v1_revA-NCDRILL.drl": (2914, 0),
    "minnowmax_revA1-NCDRILL.drl": (1991, 0),
    "olimex_a20-olinuxino-lime2_revK2-Drill.xnc": (1382, 0),
    "olimex_a20-olinuxino-micro_revL1-Drill.xnc": (1860, 0),
    "olimex_a64-olinuxino_revG-NPTH.drl": (17, 0),
    "olimex_a64-olinuxino_revG-PTH.drl": (1248, 13),
    "olimex_stm32mp157-olinuxino-lime2_revB1-PTH.drl": (1264, 9),
    "olimex_teres-a64-main_revB-NPTH.drl": (10, 0),
    "olimex_teres-a64-main_revB-PTH.drl": (1322, 23),
    "opencellular_gsm900-frontend_life3-1-10.drl": (3420, 0),
    "opencellular_power-unit_revA-PTH.drl": (2534, 6),
    "ulx3s-NPTH.drl": (2, 0),
    "ulx3s-PTH.drl": (662, 0),
}
FORMATS = {
    "diptrace_mainboard.drl": 168,
    "eagle9_drills.xln": 39,
    "fritzing_combined.txt": 482,
    "geda_stepper-lights_controller.plated-drill.cnc": 267,
    "kicad4_chibi_2024.drl": 342,
    "pcad_ZXINET.DRL": 353,
    "pcbrnd_power-art.xln": 88,
    "siemens-xpedition_lasmo_ThruHolePlated.ncd": 294,
}
ORCAD = "orcad_arena_12-12_v6_L1-L6.drl"
PADS = "pads_oregonstate-marsrover-2011_Drill.drl"


def reference(name):
    """Holes of the derived CSV: x_mm, y_mm, diameter_mm."""
    p = DATA / "csv" / f"{name}.csv"
    return np.loadtxt(p, delimiter=",", skiprows=1, usecols=(0, 1, 2), ndmin=2)


def check_same_as_reference(ps, name):
    ref = reference(name)
    assert len(ps) == len(ref)
    np.testing.assert_allclose(ps.xy, ref[:, :2], atol=1e-3)
    dia = np.array([ps.tools[i]["diameter"] for i in ps.tool], dtype=float)
    np.testing.assert_allclose(dia, ref[:, 2], atol=1e-3)


def plausible(ps):
    ext = ps.xy.max(axis=0) - ps.xy.min(axis=0)
    assert 1.0 <= ext.max() <= 400.0, ext  # every real board here is < 40 cm
    assert np.isfinite(ps.xy).all()


@needs_data
@pytest.mark.parametrize("name", sorted(BOARDS))
def test_real_board(name):
    holes, slots = BOARDS[name]
    ps = read_points(DATA / "boards" / name)
    assert ps.fmt == "excellon"
    assert ps.meta["slots"] == len(ps.slots) == slots
    assert len(ps) == holes + ps.meta.get("slot_hits", 0)  # the holes, then every slot's hits
    assert sorted(i for s in ps.slots for i in s) == list(range(holes, len(ps)))
    assert ps.meta["units"] in ("mm", "inch")
    plausible(ps)
    holes_only = PointSet(xy=ps.xy[:holes], tool=ps.tool[:holes], tools=ps.tools)
    check_same_as_reference(holes_only, name)
    # tools: consistent indices, diameters in mm
    assert [t["index"] for t in ps.tools] == list(range(len(ps.tools)))
    assert ps.tool.min() >= 0 and ps.tool.max() < len(ps.tools)
    for t in ps.tools:
        assert t["name"].startswith("T")
        assert t["diameter"] is None or 0.05 < t["diameter"] < 10
        assert t["plated"] in (True, False, None)


@needs_data
@pytest.mark.parametrize("name", sorted(FORMATS))
def test_format_sample(name):
    ps = read_points(DATA / "formats" / name)
    assert len(ps) == FORMATS[name]
    plausible(ps)
    check_same_as_reference(ps, name)


@needs_data
def test_allegro_side_files_used():
    ps = read_points(DATA / "boards" / "minnowmax_revA1-NCDRILL.drl")
    assert ps.meta["side_file"].endswith("nc_param.txt")
    assert ps.meta["number_format"] == [3, 5]
    ps = read_points(DATA / "boards" / "minnowboard-v1_revA-NCDRILL.drl")
    assert ps.meta["side_file"].endswith("ncdrill.log")


@needs_data
def test_allegro_side_file_under_original_name(tmp_path):
    shutil.copy(DATA / "boards" / "minnowmax_revA1-NCDRILL.drl", tmp_path / "board.drl")
    with pytest.raises(InputError, match="number format"):
        read_points(tmp_path / "board.drl")
    shutil.copy(DATA / "boards" / "minnowmax_revA1-nc_param.txt", tmp_path / "nc_param.txt")
    assert len(read_points(tmp_path / "board.drl")) == 1991


@needs_data
def test_allegro_default_format_and_plating():
    ps = read_points(DATA / "boards" / "opencellular_gsm900-frontend_life3-1-10.drl")
    assert ps.meta["number_format"] == [2, 5]
    assert "Allegro" in ps.meta["number_format_source"]
    # plated flags kept from the dropped ';Tnn Holesize' comments: T08 is the one non-plated tool
    flags = {t["name"]: t["plated"] for t in ps.tools}
    assert flags["T08"] is False and flags["T02"] is True


@needs_data
def test_allegro_wrong_format_is_refused_with_advice():
    with pytest.raises(InputError) as ei:
        read_points(DATA / "boards" / "opencellular_gsm900-frontend_life3-1-10.drl", number_format="2.4")
    msg = str(ei.value)
    assert "opencellular_gsm900" in msg and "larger than 1.5 m" in msg
    assert "--number-format 2.5" in msg


@needs_data
def test_detected_by_content_any_name(tmp_path):
    shutil.copy(DATA / "boards" / "ulx3s-PTH.drl", tmp_path / "holes.dat")
    ps = read_points(tmp_path / "holes.dat")
    assert ps.fmt == "excellon" and len(ps) == 662


@needs_data
def test_units_override_is_applied_and_checked():
    # an inch file forced to mm has 0.03 mm drills: refused, naming the units that read it
    with pytest.raises(InputError) as ei:
        read_points(DATA / "boards" / "ulx3s-PTH.drl", units="mm")
    msg = str(ei.value)
    assert "drills" in msg and "--units inch" in msg and "\n" not in msg
    a = read_points(DATA / "boards" / "ulx3s-PTH.drl")
    b = read_points(DATA / "boards" / "ulx3s-PTH.drl", units="inch")
    np.testing.assert_allclose(b.xy, a.xy, rtol=1e-12)


@needs_data
def test_not_fixed_files_give_clear_error():
    for name in (ORCAD, PADS):
        with pytest.raises(InputError) as ei:
            read_points(DATA / "formats" / name)
        msg = str(ei.value)
        assert name in msg and "\n" not in msg
        assert "--number-format" in msg


@needs_data
def test_orcad_with_override():
    ps = read_points(DATA / "formats" / ORCAD, number_format="3.3")
    assert len(ps) == 859  # 668 + 180 + 8 + 1 + 2, the header's quantities
    ext = ps.xy.max(axis=0) - ps.xy.min(axis=0)
    assert 200 < ext.max() < 250
    assert {t["plated"] for t in ps.tools} == {True, False}


@needs_data
def test_pads_with_overrides():
    ps = read_points(DATA / "formats" / PADS, number_format=(2, 4), zeros="trailing", units="inch")
    assert len(ps) == 606  # every coordinate line of the file
    assert len(ps.tools) == 9
    plausible(ps)
    with pytest.raises(InputError, match="units"):
        read_points(DATA / "formats" / PADS, number_format="2.4", zeros="trailing")


# ------------------------------------------------------------ synthetic files

HEADER = "M48\nINCH,TZ\nT01C.0100\n%\nG90\nT01\n"


def test_g85_slot_is_drilled_as_hits(tmp_path):
    p = tmp_path / "s.drl"
    p.write_text("M48\nMETRIC,TZ\nT1C0.8\n%\nG90\nT1\nX1.0Y1.0\nX10.0Y5.0G85X11.0Y5.0\nX20.0Y20.0\nM30\n")
    ps = read_points(p)
    assert ps.meta["slots"] == 1 and ps.slots == [list(range(2, len(ps)))]
    np.testing.assert_allclose(ps.xy[:2], [[1, 1], [20, 20]])  # the holes first, the slot after
    hits = ps.xy[2:]
    np.testing.assert_allclose(hits[[0, -1]], [[10, 5], [11, 5]])  # from its start to its end
    np.testing.assert_allclose(hits[:, 1], 5.0)


def test_routed_slots_are_drilled_as_hits(tmp_path):
    p = tmp_path / "r.drl"
    p.write_text(
        "M48\nMETRIC\nT1C0.8\n%\nG90\nG05\nT1\nX1.0Y1.0\nX5.0Y1.0\n"
        "G00X10.0Y10.0\nM15\nG01X12.0Y10.0\nM16\nG05\n"
        "G00X20.0Y10.0\nM15\nG01X22.0Y10.0\nM16\nG05\nM30\n"
    )
    ps = read_points(p)
    assert ps.meta["slots"] == 2 and len(ps.slots) == 2
    np.testing.assert_allclose(ps.xy[ps.slots[1]][[0, -1]], [[20, 10], [22, 10]])


def test_modal_coordinates(tmp_path):
    p = tmp_path / "m.drl"
    p.write_text("M48\nMETRIC,LZ\n;FILE_FORMAT=4:4\nT1C0.5\n%\nT01\nX00100000Y00200000\nX00300000\nY00400000\nM30\n")
    ps = read_points(p)
    np.testing.assert_allclose(ps.xy, [[10, 20], [30, 20], [30, 40]])


def test_too_big_board(tmp_path):
    p = tmp_path / "big.drl"
    p.write_text(HEADER + "X5500Y561900\nX5500Y011900\nX905500Y011900\nM30\n")
    with pytest.raises(InputError) as ei:
        read_points(p)
    msg = str(ei.value)
    assert "big.drl" in msg and "larger than 1.5 m" in msg and "--number-format 2.5" in msg
    ps = read_points(p, number_format="2.5")
    assert (ps.xy.max(axis=0) - ps.xy.min(axis=0)).max() < 1500


def test_too_small_board(tmp_path):
    p = tmp_path / "small.drl"
    p.write_text(HEADER + "X0010Y0010\nX0012Y0013\nM30\n")
    with pytest.raises(InputError) as ei:
        read_points(p)
    msg = str(ei.value)
    assert "small.drl" in msg and "smaller than 1 mm" in msg and "--number-format" in msg


def test_zeros_override(tmp_path):
    p = tmp_path / "z.drl"
    p.write_text("M48\nINCH\nT01C.0100\n%\nT01\nX1Y2\nX10000Y20000\nM30\n")
    lead = read_points(p, number_format="2.4", zeros="leading", fmt="excellon")
    np.testing.assert_allclose(lead.xy / 25.4, [[0.0001, 0.0002], [1, 2]])
    with pytest.raises(InputError, match="one point"):  # both holes at (10, 20) inch
        read_points(p, number_format="2.4", zeros="trailing")


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("M48\nMETRIC\nT1C0.8\n%\nT1\nX1.0Y1.0\nQ99 what\nM30\n", ":7:"),
        ("M48\nMETRIC\nT1C0.8\n%\nT7\nX1.0Y1.0\nM30\n", ":5:"),
        ("M48\nMETRIC\nT1C0.8\n%\nT1\nM30\n", "no drill holes"),
        ("M48\nMETRIC\nT1C0.8\n%\nG93X5Y5\nT1\nX1.0Y1.0\nM30\n", ":5:"),
    ],
)
def test_unreadable_excellon(tmp_path, text, fragment):
    p = tmp_path / "bad.drl"
    p.write_text(text)
    with pytest.raises(InputError) as ei:
        read_points(p)
    msg = str(ei.value)
    assert "bad.drl" in msg and fragment in msg and "\n" not in msg


def test_override_validation(tmp_path):
    p = tmp_path / "a.drl"
    p.write_text("M48\nMETRIC\nT1C0.8\n%\nT1\nX1.0Y1.0\nX5.0Y5.0\nM30\n")
    for kw in ({"units": "furlong"}, {"zeros": "middle"}, {"number_format": "2"}, {"number_format": (9, 9)}):
        with pytest.raises(InputError):
            read_points(p, **kw)
    assert parse_number_format("2.5") == (2, 5)
    assert parse_number_format((3, 3)) == (3, 3)


# ------------------------------------------------------------ fuzz

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

SEED = (
    "M48\nINCH,TZ\nT01C.0100\nT02C0.0315\n%\nG90\nT01\nX5500Y561900\nX15500\nY11900\n"
    "T02\nX10.0Y5.0G85X11.0Y5.0\nG00X1.0Y1.0\nM15\nG01X2.0Y1.0\nM16\nM30\n"
)


@st.composite
def mutated_drill(draw):
    chars = list(SEED)
    for _ in range(draw(st.integers(1, 8))):
        pos = draw(st.integers(0, len(chars) - 1))
        ch = draw(
            st.sampled_from(list("0123456789.-+XYTCGMR%;,\n ") + ["G85", "M48", "METRIC", "T99", "FMAT,3", "ICI,ON"])
        )
        op = draw(st.sampled_from(["ins", "del", "rep"]))
        if op == "ins":
            chars.insert(pos, ch)
        elif op == "del":
            del chars[pos]
        else:
            chars[pos] = ch
    return "".join(chars)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=mutated_drill())
def test_fuzz_excellon_pointset_or_inputerror(tmp_path, text):
    p = tmp_path / "fuzz.drl"
    p.write_text(text)
    try:
        ps = read_points(p, fmt="excellon", number_format="2.5")
    except InputError as e:
        assert "\n" not in str(e)
        return
    assert len(ps) >= 1 and np.isfinite(ps.xy).all()


# ------------------------------------------------------------ slots


def test_slot_pitch_leaves_the_cusp():
    from coverplan.io.read.excellon import slot_pitch

    for dia, cusp in ((1.0, 0.01), (0.6, 0.002), (2.4, 0.05)):
        p = slot_pitch(dia, cusp)
        r = dia / 2
        assert r - np.sqrt(r * r - (p / 2) ** 2) == pytest.approx(cusp)  # two circles p apart: cusp on the edge
    assert slot_pitch(1.0, 5.0) == pytest.approx(1.0)  # a cusp beyond the radius: the hits touch


def test_slot_hits_equally_spaced_with_both_ends():
    from coverplan.io.read.excellon import slot_hits, slot_pitch

    hits = slot_hits([(0, 0), (3, 4)], 1.0, 0.01)
    d = np.hypot(*np.diff(hits, axis=0).T)
    np.testing.assert_allclose(hits[[0, -1]], [[0, 0], [3, 4]])
    np.testing.assert_allclose(d, d[0])
    assert d[0] <= slot_pitch(1.0, 0.01) and len(hits) == int(np.ceil(5 / slot_pitch(1.0, 0.01))) + 1
    corner = slot_hits([(0, 0), (1, 0), (1, 1)], 0.5, 0.01)  # a polyline: segments share their vertex
    assert (np.all(corner == [1, 0], axis=1)).sum() == 1
    assert len(slot_hits([(2, 2), (2, 2)], 1.0)) == 1


def test_kicad_oval_holes_in_rout_mode(tmp_path):
    from excellon_cases import OVALS, kicad_with_ovals

    from coverplan.io.read.excellon import slot_pitch

    p = tmp_path / "kicad-PTH.drl"
    p.write_text(kicad_with_ovals())
    ps = read_points(p)
    assert ps.meta["slots"] == 2 and len(ps.slots) == 2  # the zero-length one is a hole
    assert len(ps) == 3 + 1 + sum(len(s) for s in ps.slots)
    assert any("zero-length slot" in n and ":" in n for n in ps.meta["slot_notes"])
    by_dia = {ps.tools[ps.tool[s[0]]]["diameter"]: s for s in ps.slots}
    for (x0, y0), (x1, y1), d in OVALS[:2]:
        s = by_dia[d]
        hits = ps.xy[s]
        np.testing.assert_allclose(hits[[0, -1]], [[x0, y0], [x1, y1]], atol=1e-9)
        assert (ps.tool[s] == ps.tool[s[0]]).all()
        length = np.hypot(x1 - x0, y1 - y0)
        assert len(s) == int(np.ceil(length / slot_pitch(d, 0.01) - 1e-9)) + 1
    finer = read_points(p, slot_cusp=0.001)
    assert finer.meta["slot_cusp"] == 0.001 and len(finer) > len(ps)


def test_g85_slots_of_real_boards_as_hits(data_dir):
    from coverplan.io.read.excellon import slot_pitch

    ps = read_points(data_dir / "excellon" / "boards" / "opencellular_power-unit_revA-PTH.drl")
    assert ps.meta["slots_g85"] == 6 == len(ps.slots)
    for s in ps.slots:
        hits = ps.xy[s]
        d = np.hypot(*np.diff(hits, axis=0).T)
        dia = ps.tools[ps.tool[s[0]]]["diameter"]
        assert (d <= slot_pitch(dia, 0.01) + 1e-9).all() and np.ptp(d) < 1e-9
        assert np.ptp(hits[:, 0]) < 1e-9  # vertical slots: G85 from (x, y0) to (x, y1)


ARC_FILE = (
    "M48\nMETRIC\nT1C0.8\nT3C1.0\n%\nG90\nG05\nT1\nX1.0Y1.0\nT3\nG00X10.0Y10.0\nM15\nG03X12.0Y10.0I1.0J0.0\nM16\nG05\n"
)
ARC_FILE += "G00X20.0Y10.0\nM15\nG01X21.0Y10.0\nM16\nG05\nM30\n"


def test_rout_arcs_refused_naming_the_line_or_left_out(tmp_path):
    p = tmp_path / "arc.drl"
    p.write_text(ARC_FILE)
    with pytest.raises(InputError, match=r"arc\.drl:13: a rout arc \(G02/G03\) with T3 .*--skip-routes"):
        read_points(p)
    (tmp_path / "s.drl").write_text("M48\nMETRIC\nT1C0.8\n%\nG90\nT1\nX1.0Y1.0\nX2.0Y5.0\nM30\n")
    ps = read_points(p, skip_routes=True)
    assert ps.meta["skip_routes"] is True and "skip_routes" not in read_points(p.with_name("s.drl")).meta
    assert len(ps.meta["left_out"]) == 1 and "arc.drl:13" in ps.meta["left_out"][0]
    assert len(ps.slots) == 1  # the straight rout after it is still read
    np.testing.assert_allclose(ps.xy[ps.slots[0]][[0, -1]], [[20, 10], [21, 10]])


def test_slot_tool_without_diameter_is_refused(tmp_path):
    p = tmp_path / "nodia.drl"
    p.write_text("M48\nMETRIC\nT1C0.8\nT2C0.0\n%\nG90\nG05\nT1\nX1.0Y1.0\nT2\nX5.0Y5.0G85X6.0Y5.0\nM30\n")
    with pytest.raises(InputError, match=r"nodia\.drl:11: a slot drilled with T02, which has no diameter"):
        read_points(p)


def test_bad_slot_cusp(tmp_path):
    p = tmp_path / "s.drl"
    p.write_text("M48\nMETRIC\nT1C0.8\n%\nG90\nT1\nX1.0Y1.0\nX10.0Y5.0G85X11.0Y5.0\nM30\n")
    for bad in (0, -1, float("nan"), "x"):
        with pytest.raises(InputError, match="slot cusp"):
            read_points(p, slot_cusp=bad)
    csv = tmp_path / "p.csv"
    csv.write_text("x,y\n1,2\n")
    with pytest.raises(InputError, match="Excellon files only"):
        read_points(csv, slot_cusp=0.01)


def test_file_of_slots_only(tmp_path):
    p = tmp_path / "slots.drl"
    p.write_text("M48\nMETRIC\nT1C0.8\n%\nG90\nT1\nX10.0Y5.0G85X11.0Y5.0\nX30.0Y5.0G85X30.0Y7.0\nM30\n")
    ps = read_points(p)
    assert len(ps.slots) == 2 and len(ps) == sum(len(s) for s in ps.slots)


def test_kicad_file_of_oval_holes_only(tmp_path):
    from excellon_cases import kicad_with_ovals

    p = tmp_path / "board-NPTH.drl"
    p.write_text(kicad_with_ovals(holes=()))
    ps = read_points(p)  # routs back in drill mode after each: not a route file
    assert len(ps.slots) == 2 and len(ps) == sum(len(s) for s in ps.slots) + 1
