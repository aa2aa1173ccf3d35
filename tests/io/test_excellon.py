"""Tests of the Excellon reader on the real drill files of ../shared/data/excellon."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from conftest import DATA as SHARED_DATA

from coverplan.io import PointSet, read_points
from coverplan.io.excellon import parse_number_format
from coverplan.machine import InputError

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
    assert len(ps) == holes + ps.meta["slot_hits"]  # the holes, then every slot's hits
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
