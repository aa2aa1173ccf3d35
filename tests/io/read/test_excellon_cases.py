"""Drill files of every kind that used to be misread: each reads with the right count and
scale, or is refused with one line that names the override which reads it right."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest
from excellon_cases import INCH, board, body, number, tool_table

from coverplan.exceptions import InputError
from coverplan.io import read_points
from coverplan.io.read.excellon import overlap_fraction

XY, DIA = board()
NAMES = ["T1", "T2", "T3", "T4"]


def refused(path, **kw) -> str:
    with pytest.raises(InputError) as ei:
        read_points(path, **kw)
    msg = str(ei.value)
    assert "\n" not in msg and str(path) in msg
    return msg


def same_board(ps, xy=XY, dia=DIA):
    assert len(ps) == len(xy)
    np.testing.assert_allclose(ps.xy, xy, atol=2e-3)
    got = np.array([ps.tools[i]["diameter"] for i in ps.tool])
    np.testing.assert_allclose(got, dia, atol=0.015)  # inch tool tables round to 0.001 in


def suggested(msg: str) -> dict:
    """The overrides a refusal names, as read_points keywords."""
    kw = {}
    for opt, val in re.findall(r"--(number-format|zeros|units) (\S+)", msg):
        kw[{"number-format": "number_format"}.get(opt, opt)] = val
    return kw


def test_board_is_plausible_and_its_tenth_is_not():
    assert overlap_fraction(XY, DIA) < 0.1
    assert overlap_fraction(XY / 10, DIA) > 0.9


# ------------------------------------------------------------ T0 defined in the header


def t0_file(tmp_path):
    """Inch file whose header defines T0C0.006 as a real drill; holes before the first T1 use it."""
    rng = np.random.default_rng(0)
    pts = np.array([(5 + 1.5 * (k % 30), 4 + 1.5 * (k // 30)) for k in range(202)], dtype=float)
    pts += rng.uniform(-0.1, 0.1, pts.shape)
    tool = np.array([0] * 65 + [1] * 60 + [2] * 50 + [0] * 27)
    dia_in = np.array([0.006, 0.0315, 0.040])
    lines = ["M48", "INCH,TZ,00.0000", "T0C0.006", "T1C0.0315", "T2C0.040", "%", "G90"]
    last = None
    for (x, y), t in zip(pts / INCH, tool, strict=True):
        if t != last:
            lines.append(f"T{t}")
            last = t
        lines.append(f"X{number(x, 2, 4, 'leading')}Y{number(y, 2, 4, 'leading')}")
    lines += ["T0", "M30"]
    p = tmp_path / "t0.drl"
    p.write_text("\n".join(lines) + "\n")
    return p, np.round(pts / INCH, 4) * INCH, dia_in[tool] * INCH


def test_header_tool_t0_is_a_drill(tmp_path):
    p, pts, dia = t0_file(tmp_path)
    ps = read_points(p)
    assert len(ps) == 202
    same_board(ps, pts, dia)
    names = [ps.tools[i]["name"] for i in ps.tool]
    assert names[:65] == ["T00"] * 65 and names[-27:] == ["T00"] * 27


def test_gerbonara_alone_drops_the_t0_holes(tmp_path):
    """The difference this reader works around: gerbonara takes a defined T0 for 'unload'."""
    from gerbonara.excellon import ExcellonFile
    from gerbonara.graphic_objects import Flash

    p, _, _ = t0_file(tmp_path)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        raw = ExcellonFile.from_string(p.read_text())
    flashes = [o for o in raw.objects if isinstance(o, Flash)]
    assert len(flashes) == 202 - 65  # the 65 holes before the first T1 are lost
    assert len(read_points(p)) == 202


# ------------------------------------------------------------ bare INCH,TZ, 10x too small


def geda_old(tmp_path, name="old.cnc"):
    """Old gEDA: INCH,TZ, no number format, coordinates in mils (format 2.3)."""
    mil = XY / INCH
    lines = ["M48", "INCH,TZ", *tool_table(np.unique(DIA) / INCH, NAMES[:4], 3), "%"]
    lines += body(mil, DIA, NAMES, lambda v: number(v, 2, 3, "leading")) + ["M30"]
    p = tmp_path / name
    p.write_text("\n".join(lines) + "\n")
    return p


def test_bare_inch_tz_read_ten_times_too_small_is_refused(tmp_path):
    p = geda_old(tmp_path)
    msg = refused(p)
    assert "overlap" in msg and "--number-format 2.3" in msg
    ps = read_points(p, **suggested(msg))
    same_board(ps, np.round(XY / INCH, 3) * INCH)


# ------------------------------------------------------------ fixed width, 8 digits


def zuken(tmp_path):
    """Zuken-style: METRIC,LZ, every coordinate 8 digits (format 4.4), no format statement."""
    lines = ["M48", "VER,1", "FMAT,2", "METRIC,LZ", *tool_table(np.unique(DIA), NAMES, 2), "%"]
    lines += body(XY, DIA, NAMES, lambda v: number(v, 4, 4, "none")) + ["M30"]
    p = tmp_path / "zuken.ncd"
    p.write_text("\n".join(lines) + "\n")
    return p


def test_fixed_width_8_digits_without_format(tmp_path):
    p = zuken(tmp_path)
    msg = refused(p)
    assert "--number-format 4.4" in msg
    same_board(read_points(p, **suggested(msg)))


def test_fixed_width_8_digits_wrong_format_given(tmp_path):
    p = zuken(tmp_path)
    msg = refused(p, number_format="3.3")  # 10x too small
    assert "--number-format 4.4" in msg
    same_board(read_points(p, number_format="4.4"))


# ------------------------------------------------------------ statements real files carry


def test_veribest_reset_lone_slash_spaces_and_comments(tmp_path):
    lines = [
        "M48",
        ";VeriBest drill file",
        "INCH,TZ,00.0000",
        "R,H",
        *tool_table(np.unique(DIA) / INCH, NAMES),
        "(tool table done)",
        "%",
        "/",
        "G90",
    ]
    b = body(XY / INCH, DIA, NAMES, lambda v: number(v, 2, 4, "none"), sep=" ")
    b[3] = b[3] + " ; a comment after a statement"
    b.insert(6, "( a comment in the body )")
    lines += b + ["M30"]
    p = tmp_path / "veribest.drl"
    p.write_text("\n".join(lines) + "\n")
    ps = read_points(p)
    same_board(ps, np.round(XY / INCH, 4) * INCH)
    assert ps.meta["guessed"] is None


def test_space_inside_a_signed_coordinate(tmp_path):
    p = tmp_path / "sp.drl"
    p.write_text("M48\nINCH,TZ,00.0000\nT1C0.0315\n%\nT1\nX-001000 Y030000\nX010000 Y030000\nM30\n")
    ps = read_points(p)
    np.testing.assert_allclose(ps.xy, [[-2.54, 76.2], [25.4, 76.2]])


# ------------------------------------------------------------ PADS: zeros


def pads(tmp_path):
    """Headerless PADS file: no units, leading zeros kept, trailing zeros dropped (2.4)."""
    inch = np.round(XY / INCH, 4)
    lines = ["%"]
    last = None
    for (x, y), d in zip(inch, DIA, strict=True):
        t = int(np.searchsorted(np.unique(DIA), d)) + 1
        if t != last:
            lines.append(f"T{t}C{d / INCH:.3f}F095S3")
            last = t
        lines.append(f"X{number(x, 2, 4, 'trailing')}Y{number(y, 2, 4, 'trailing')}")
    lines.append("M30")
    p = tmp_path / "pads.drl"
    p.write_text("\n".join(lines) + "\n")
    return p, inch * INCH


def test_pads_without_zeros_is_refused_naming_zeros(tmp_path):
    p, inch = pads(tmp_path)
    msg = refused(p, number_format="2.4", units="inch")
    assert "--zeros trailing" in msg
    ps = read_points(p, **suggested(msg))
    assert len(ps) == len(XY)
    np.testing.assert_allclose(ps.xy, inch, atol=1e-6)


def test_pads_with_nothing_given_names_everything(tmp_path):
    p, inch = pads(tmp_path)
    msg = refused(p)
    kw = suggested(msg)
    assert kw["zeros"] == "trailing" and kw["units"] == "inch"
    np.testing.assert_allclose(read_points(p, **kw).xy, inch, atol=1e-6)


# ------------------------------------------------------------ not drill files


ROUTE = """%
G75
T01
G00X001000Y001000
M15
G01X019685Y001000
G01X019685Y011811
G01X001000Y011811
G01X001000Y001000
M16
M30
"""


@pytest.mark.parametrize("name", ["board.rou", "board-outline.txt"])
def test_route_file_is_said_to_be_one(tmp_path, name):
    p = tmp_path / name
    p.write_text(ROUTE)
    assert "route file" in refused(p)


GERBER = """G04 outline*
%FSLAX46Y46*%
%MOMM*%
%ADD10C,0.100000*%
D10*
X0Y0D02*
X50000000Y0D01*
X50000000Y30000000D01*
X0Y30000000D01*
X0Y0D01*
M02*
"""


def test_gerber_file_is_said_to_be_one(tmp_path):
    p = tmp_path / "board.drl"
    p.write_text(GERBER)
    assert "Gerber" in refused(p)
    assert "Gerber" in refused(p, fmt="excellon")


def test_holes_off_the_outline_beside(tmp_path):
    """Sparse holes read 10x too small pass the overlap test; the outline beside them does not."""
    xy = np.array([(5.0 + 10 * i, 5.0 + 10 * j) for i in range(5) for j in range(3)])
    lines = ["M48", "INCH,TZ", "T1C0.0315", "%", "T1"]
    lines += [f"X{number(x, 2, 3, 'leading')}Y{number(y, 2, 3, 'leading')}" for x, y in xy / INCH] + ["M30"]
    p = tmp_path / "sparse.drl"
    p.write_text("\n".join(lines) + "\n")
    assert len(read_points(p)) == 15  # without an outline it cannot tell
    (tmp_path / "sparse-Edge_Cuts.gm1").write_text(GERBER)
    msg = refused(p)
    assert "outline" in msg and "--number-format 2.3" in msg
    ps = read_points(p, number_format="2.3")
    np.testing.assert_allclose(ps.xy, np.round(xy / INCH, 3) * INCH, atol=1e-9)


# ------------------------------------------------------------ what was read is said


def test_format_after_units_is_not_called_implicit(tmp_path):
    p = tmp_path / "altium.drl"
    lines = ["M48", "INCH", ";FILE_FORMAT=2:3", *tool_table(np.unique(DIA) / INCH, NAMES), "%"]
    lines += body(XY / INCH, DIA, NAMES, lambda v: number(v, 2, 3, "leading")) + ["M30"]
    p.write_text("\n".join(lines) + "\n")
    ps = read_points(p)
    assert ps.meta["number_format"] == [2, 3] and ps.meta["number_format_source"] == "file"
    same_board(ps, np.round(XY / INCH, 3) * INCH)


def test_cli_records_what_was_read_and_says_guesses_when_quiet(tmp_path):
    p = tmp_path / "bare.drl"
    lines = ["M48", "INCH,TZ", *tool_table(np.unique(DIA) / INCH, NAMES), "%"]
    lines += body(XY / INCH, DIA, NAMES, lambda v: number(v, 2, 4, "leading")) + ["M30"]
    p.write_text("\n".join(lines) + "\n")
    out = tmp_path / "p.json"
    r = subprocess.run(
        [sys.executable, "-m", "coverplan", "plan", str(p), "-o", str(out), "-q", "--no-timings"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    guess = [ln for ln in r.stderr.splitlines() if "guessed" in ln]
    assert len(guess) == 1 and "2.4" in guess[0]
    inp = json.loads(out.read_text())["input"]
    assert inp["units"] == "inch" and inp["number_format"] == [2, 4] and inp["zeros"] == "leading"
    r = subprocess.run([sys.executable, "-m", "coverplan", "verify", str(p), str(out)], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.startswith("ok"), r.stdout + r.stderr


@pytest.mark.parametrize("case", ["route", "gerber"])
def test_cli_one_line_exit_2(tmp_path, case):
    p = tmp_path / ("x.rou" if case == "route" else "x.gbr")
    p.write_text(ROUTE if case == "route" else GERBER)
    r = subprocess.run(
        [sys.executable, "-m", "coverplan", "plan", str(p), "-o", str(tmp_path / "o.json")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("coverplan: error:")
    assert not (tmp_path / "o.json").exists()


def test_large_drills_in_stated_units_plan_with_a_warning(tmp_path):
    # the file states inch and a 0.5 in tool: nothing was guessed, so no refusal (and no advice
    # to read it in mm, which would contradict the file)
    f = tmp_path / "hit.drl"
    f.write_text("M48\nINCH,TZ\nT1C0.5\n%\nT1\nX0Y0\nM30\n")
    ps = read_points(f)
    assert len(ps) == 1 and ps.meta["units"] == "inch"
    np.testing.assert_allclose(ps.tools[0]["diameter"], 12.7)
    assert "12.7 mm" in ps.meta["doubt"]
    out = tmp_path / "p.json"
    r = subprocess.run(
        [sys.executable, "-m", "coverplan", "plan", str(f), "-o", str(out), "-q"], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert "error" not in r.stderr and "--units mm" not in r.stderr
    assert json.loads(out.read_text())["n_points"] == 1


def test_refusal_keeps_the_units_the_file_states(tmp_path):
    # 2.4 guessed for a metric file written 3.3: a refusal may change the guess, never the stated units
    lines = ["M48", "METRIC", "T1C0.8", "%", "T1"]
    lines += [f"X{int(x * 1000):06d}Y{int(y * 1000):06d}" for x, y in [(10, 10), (40, 10), (40, 35), (10, 35)] * 3]
    f = tmp_path / "m.drl"
    f.write_text("\n".join(lines + ["M30", ""]))
    try:
        ps = read_points(f)
    except InputError as e:
        assert "--units inch" not in str(e)
    else:
        assert ps.meta["units"] == "mm"


def test_hits_before_the_first_tool_take_the_only_tool(tmp_path):
    f = tmp_path / "pre.drl"
    f.write_text("M48\nMETRIC,TZ\nT1C0.8\n%\nX10.0Y10.0\nX40.0Y10.0\nT1\nX40.0Y35.0\nX10.0Y35.0\nM30\n")
    ps = read_points(f)
    assert len(ps) == 4  # were 2: gerbonara drops hits before a tool is selected
    assert "2 hits before the first tool selection drilled with T1" in ps.meta["implied"]
    out = tmp_path / "p.json"
    r = subprocess.run(
        [sys.executable, "-m", "coverplan", "plan", str(f), "-o", str(out), "-q"], capture_output=True, text=True
    )
    assert r.returncode == 0 and "drilled with T1" in r.stderr  # said even with -q


def test_hits_before_the_first_of_several_tools_are_refused(tmp_path):
    f = tmp_path / "pre.drl"
    f.write_text("M48\nMETRIC,TZ\nT1C0.8\nT2C1.0\n%\nX10.0Y10.0\nX40.0Y10.0\nT1\nX40.0Y35.0\nT2\nX10.0Y35.0\nM30\n")
    msg = refused(f)
    assert f"{f}:6:" in msg and "2 hits before the first tool selection" in msg


def test_zero_mm_drills_are_refused(tmp_path):
    f = tmp_path / "zero.drl"
    f.write_text("M48\nMETRIC,TZ\nT1C0.000\n%\nT1\nX10.0Y10.0\nX40.0Y10.0\nX40.0Y35.0\nX10.0Y35.0\nM30\n")
    assert "0 mm" in refused(f)


@pytest.mark.parametrize(
    "switch",
    [
        "M72\nX1.5Y0.4\nX0.4Y1.4\nM71\nX10.0Y35.0\n",  # inch in the middle, back to mm
        "M72\nX1.5Y0.4\nX0.4Y1.4\nX0.4Y1.6\n",  # M72 alone
        "INCH\nX1.5Y0.4\nX0.4Y1.4\nX0.4Y1.6\n",  # INCH in the body
    ],
)
def test_units_switched_mid_file_verify_as_planned(tmp_path, switch):
    f = tmp_path / "mix.drl"
    f.write_text("M48\nMETRIC,TZ\nT1C0.8\n%\nT1\nX10.0Y10.0\nX40.0Y10.0\n" + switch + "M30\n")
    ps = read_points(f)
    assert ps.meta["units"] is None and "inch" in ps.meta["unit_ranges"]
    assert ps.xy[2, 0] == pytest.approx(1.5 * 25.4)
    out = tmp_path / "p.json"
    run = [sys.executable, "-m", "coverplan"]
    r = subprocess.run([*run, "plan", str(f), "-o", str(out), "-q"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "unit_ranges" in json.loads(out.read_text())["input"]
    v = subprocess.run([*run, "verify", str(f), str(out)], capture_output=True, text=True)
    assert v.returncode == 0, v.stdout + v.stderr
