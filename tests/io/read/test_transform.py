"""Registration (coverplan.io.read.transform): composition of scale, mirror, rotation and offset against a
hand computation, fiducial fits that recover a known transform or refuse a set that does not fit, and
plans made, verified and written in machine coordinates."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from conftest import DATA, assert_valid_plan

import coverplan
from coverplan import InputError, Transform
from coverplan.cli.inputs import FITS as CLI_FITS
from coverplan.cli.inputs import MAX_RESIDUAL_MM as CLI_MAX_RESIDUAL
from coverplan.io.read.transform import FITS, MAX_RESIDUAL_MM, apply_transform, read_fiducials, transform_of

BOARD = DATA / "excellon" / "boards" / "ulx3s-NPTH.drl"


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "coverplan", *map(str, args)], capture_output=True, text=True)


def test_cli_defaults_are_the_modules():
    assert CLI_FITS == FITS and CLI_MAX_RESIDUAL == MAX_RESIDUAL_MM


def test_compose_is_rotation_mirror_scale_then_offset_by_hand():
    t = Transform.compose(scale_ppm="100,-200", mirror="x", rotate=90, offset="10,20")
    # p = (1000, 500): S -> (1000.1, 499.9); M (x negated) -> (-1000.1, 499.9);
    # R 90° CCW: (x, y) -> (-y, x) = (-499.9, -1000.1); + t -> (-489.9, -980.1)
    got = t.apply([[1000.0, 500.0]])[0]
    assert got == pytest.approx([-489.9, -980.1], abs=1e-9)
    assert np.array(t.matrix) == pytest.approx(np.array([[0.0, -(1 - 200e-6)], [-(1 + 100e-6), 0.0]]), abs=1e-15)
    m = Transform.compose(mirror="y", offset=(3.0, -4.0))  # y negated, then moved
    assert m.apply([[2.0, 5.0]])[0].tolist() == [5.0, -9.0]
    r = Transform.compose(rotate=30)
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    assert r.apply([[1.0, 0.0]])[0] == pytest.approx([c, s], abs=1e-15)  # counter-clockwise
    assert Transform.compose(scale_ppm=100).apply([[1000.0, 1000.0]])[0] == pytest.approx([1000.1, 1000.1], abs=1e-9)


def test_bad_parts_are_refused():
    for kw in ({"mirror": "z"}, {"offset": "1"}, {"scale_ppm": "1,2,3"}, {"scale_ppm": 1e6}, {"rotate": "x"}):
        with pytest.raises(InputError):
            Transform.compose(**kw)


def _known():
    a = np.array([[math.cos(0.004), -math.sin(0.004)], [math.sin(0.004), math.cos(0.004)]]) @ np.diag(
        [1 + 80e-6, 1 - 35e-6]
    )
    a[0, 1] += 20e-6  # a little shear: an affine map, not a similarity
    return a, np.array([12.345, -6.789])


def test_three_fiducials_recover_a_known_affine_transform_to_1e_6_mm(tmp_path):
    a, t = _known()
    design = np.array([[5.0, 5.0], [295.0, 8.0], [150.0, 240.0]])
    measured = design @ a.T + t
    f = tmp_path / "fid.csv"
    rows = "\n".join(",".join(repr(float(v)) for v in (*d, *m)) for d, m in zip(design, measured, strict=True))
    f.write_text("design_x,design_y,measured_x,measured_y\n" + rows + "\n")
    fit = Transform.from_fiducials(f)
    assert fit.source["fit"] == "affine" and fit.source["fiducials"] == 3
    assert fit.source["residual_max"] < 1e-9
    probe = np.random.default_rng(3).uniform(-50, 350, (200, 2))
    assert np.abs(fit.apply(probe) - (probe @ a.T + t)).max() < 1e-6
    back = Transform.from_dict(json.loads(json.dumps(fit.to_dict())))  # the plan's record, exactly
    assert back.apply(probe).tolist() == fit.apply(probe).tolist()


def test_two_fiducials_give_the_similarity_through_both():
    t = Transform.compose(scale_ppm=150, rotate=-1.5, offset="3,4")
    design = np.array([[0.0, 0.0], [200.0, 100.0]])
    fit = Transform.from_fiducials(np.column_stack([design, t.apply(design)]))
    assert fit.source["fit"] == "similarity"
    assert np.abs(np.array(fit.matrix) - np.array(t.matrix)).max() < 1e-12
    assert np.abs(fit.t - t.t).max() < 1e-9


def test_least_squares_similarity_of_many_fiducials():
    t = Transform.compose(scale_ppm=-60, rotate=0.2, offset="-1,2")
    design = np.random.default_rng(1).uniform(0, 300, (6, 2))
    noisy = t.apply(design) + np.random.default_rng(2).normal(0, 0.002, design.shape)
    fit = Transform.from_fiducials(np.column_stack([design, noisy]), fit="similarity")
    assert 0 < fit.source["residual_rms"] < 0.01 and np.abs(fit.apply(design) - t.apply(design)).max() < 0.01


def test_fiducials_that_do_not_fit_are_refused():
    t = Transform.compose(rotate=0.1)
    design = np.array([[0.0, 0.0], [300.0, 0.0], [300.0, 200.0], [0.0, 200.0]])
    measured = t.apply(design)
    measured[2] += (0.3, -0.2)  # one mis-measured fiducial
    with pytest.raises(InputError, match="do not fit"):
        Transform.from_fiducials(np.column_stack([design, measured]))
    ok = Transform.from_fiducials(np.column_stack([design, measured]), max_residual=1.0)  # the limit overridden
    assert ok.source["residual_max"] < 1.0
    with pytest.raises(InputError, match="collinear"):
        Transform.from_fiducials(np.array([[0, 0, 0, 0], [1, 1, 1, 1], [2, 2, 2, 2.0]]))
    with pytest.raises(InputError, match="ppm"):  # measured in inch, designed in mm
        Transform.from_fiducials(np.column_stack([design, design / 25.4]))


def test_read_fiducials_names_the_bad_line(tmp_path):
    f = tmp_path / "f.csv"
    f.write_text("design_x,design_y,measured_x,measured_y\n1,2,3,4\n1,2,x,4\n")
    with pytest.raises(InputError, match=r"f.csv:3: 'x' is not a number"):
        read_fiducials(f)


def _small_board():
    ps = coverplan.read_points(DATA / "excellon" / "boards" / "olimex_teres-a64-main_revB-NPTH.drl")
    assert len(ps) == 10
    return ps


def test_solve_plans_in_machine_coordinates_and_outputs_follow(tmp_path):
    ps = _small_board()
    t = Transform.compose(rotate=90, offset="200,0")
    result = coverplan.solve(ps, coverplan.Machine(2, 8, 40), transform=t)
    plan = result.plan
    machine_xy = t.apply(ps.xy)
    assert_valid_plan(machine_xy, plan)
    assert transform_of(plan.input) == t
    coverplan.write_outputs(result, points_csv=tmp_path / "pts.csv", plan_json=tmp_path / "plan.json")
    written = np.loadtxt(tmp_path / "pts.csv", delimiter=",", skiprows=1)
    assert written.tolist() == machine_xy.tolist()  # the outputs are in machine coordinates
    with pytest.raises(InputError, match="already"):
        coverplan.solve(apply_transform(ps, t), coverplan.Machine(2, 8, 40), transform=t)


def test_read_points_takes_the_transform():
    t = Transform.compose(scale_ppm="100,0")
    ps = coverplan.read_points(BOARD, transform=t)
    raw = coverplan.read_points(BOARD)
    assert np.abs(ps.xy - raw.xy * [1 + 100e-6, 1.0]).max() < 1e-12
    assert ps.meta["transform"]["source"]["scale_ppm"] == [100.0, 0.0]


@pytest.mark.parametrize(
    "options", [("--scale-ppm", "100,0"), ("--rotate", "90"), ("--mirror", "x", "--offset", "120,-3")]
)
def test_cli_plans_and_verifies_the_transformed_points(tmp_path, options):
    board = DATA / "excellon" / "boards" / "olimex_a64-olinuxino_revG-NPTH.drl"
    out = tmp_path / "plan.json"
    r = _cli("plan", board, "-o", out, "-q", "--s-min", "40", "--gcode-out", tmp_path / "p.ngc", *options)
    assert r.returncode == 0, r.stderr
    raw = json.loads(out.read_text())
    design = coverplan.read_points(board).xy
    if options[0] == "--scale-ppm":
        by_hand = design * [1.0001, 1.0]
    elif options[0] == "--rotate":
        by_hand = np.column_stack([-design[:, 1], design[:, 0]])
    else:
        by_hand = np.column_stack([-design[:, 0] + 120.0, design[:, 1] - 3.0])
    assert_valid_plan(by_hand, raw)
    assert not coverplan.check_plan(by_hand, raw) and coverplan.check_plan(design, raw)  # not the design ones
    assert raw["input"]["transform"]["source"]["from"] == "options"
    v = _cli("verify", board, out)
    assert v.returncode == 0 and v.stdout.startswith("ok"), v.stdout + v.stderr
    raw["input"]["transform"]["offset"] = [5.0, 0.0]  # verify applies the recorded transform again
    out.write_text(json.dumps(raw))
    assert _cli("verify", board, out).returncode == 1
    g0 = [ln for ln in (tmp_path / "p.ngc").read_text().splitlines() if ln.startswith("G0 ")]
    assert g0, "a program"


def test_cli_fiducials_fit_and_refusal(tmp_path):
    board = DATA / "excellon" / "boards" / "olimex_a64-olinuxino_revG-NPTH.drl"
    a, t = _known()
    design = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 80.0], [0.0, 80.0]])
    good = tmp_path / "good.csv"
    measured = design @ a.T + t
    good.write_text(
        "design_x,design_y,measured_x,measured_y\n"
        + "\n".join(",".join(repr(float(v)) for v in (*d, *m)) for d, m in zip(design, measured, strict=True))
        + "\n"
    )
    out = tmp_path / "plan.json"
    r = _cli("plan", board, "-o", out, "-q", "--s-min", "40", "--fiducials", good)
    assert r.returncode == 0, r.stderr
    raw = json.loads(out.read_text())
    assert_valid_plan(coverplan.read_points(board).xy @ a.T + t, raw)
    assert raw["input"]["transform"]["source"]["fiducials"] == 4
    measured[1] += (0.0, 0.4)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(",".join(repr(float(v)) for v in (*d, *m)) for d, m in zip(design, measured, strict=True)))
    out2 = tmp_path / "plan2.json"
    r = _cli("plan", board, "-o", out2, "--fiducials", bad, "--gcode-out", tmp_path / "q.ngc")
    assert r.returncode == 2 and not r.stdout
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("coverplan: error: ") and "do not fit" in lines[0], r.stderr
    assert not out2.exists() and not (tmp_path / "q.ngc").exists() and not (tmp_path / "q-linuxcnc").exists()
    r = _cli("plan", board, "-o", out2, "--fiducials", bad, "--fiducial-tolerance", "1")  # overridden
    assert r.returncode == 0, r.stderr
    r = _cli("plan", board, "-o", out2, "--force", "--fiducials", good, "--rotate", "1")
    assert r.returncode == 2 and "without --rotate" in r.stderr
