"""Inputs and options that used to end in an internal error or an unclear message: one clear line, exit 2.

Each case runs the command line in-process (click's CliRunner) and expects
``coverplan: error: ...`` as the only line on stderr, exit code 2 and no
output written; a few cases must instead plan (exit 0).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import assert_valid_plan

from coverplan import SolveParams
from coverplan.cli.app import main
from coverplan.io import read_points, write_points_csv
from coverplan.machine import InputError


@pytest.fixture
def pts(tmp_path):
    rng = np.random.default_rng(3)
    path = tmp_path / "pts.csv"
    write_points_csv(path, np.column_stack([rng.uniform(0, 300, 40), rng.uniform(0, 200, 40)]))
    return path


def cli(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def one_error(r, *needles):
    text = r.output or ""
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert r.exit_code == 2, (r.exit_code, text)
    assert "internal error" not in text and "Traceback" not in text, text
    assert lines and lines[-1].startswith("coverplan: error:"), text
    for n in needles:
        assert n in lines[-1], text
    return lines[-1]


def test_max_memory_inf_means_no_limit(tmp_path, pts):
    out = tmp_path / "p.json"
    r = cli("plan", pts, "-o", out, "--max-memory", "inf", "-q", "--time-limit", "2")
    assert r.exit_code == 0, r.output
    assert out.exists()


def test_symlink_loop_input(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    a.symlink_to(b)
    b.symlink_to(a)
    one_error(cli("plan", a, "-o", tmp_path / "p.json"), "a.csv")
    assert not (tmp_path / "p.json").exists()


def test_output_name_too_long(tmp_path, pts):
    one_error(cli("plan", pts, "-o", tmp_path / ("p" * 256)), "too long")


def test_output_name_whose_temporary_is_too_long(tmp_path, pts):
    # 250 characters fit, but the temporary written beside it would not
    one_error(cli("plan", pts, "-o", tmp_path / ("p" * 245 + ".json")), "too long")
    assert [p.name for p in tmp_path.iterdir()] == ["pts.csv"]


def test_scheduler_not_an_address(tmp_path, pts):
    one_error(
        cli("sweep", pts, "--heads", "1,2", "--out", tmp_path / "o", "--scheduler", "not-an-address"), "scheduler"
    )


def test_negative_workers_refused(tmp_path, pts):
    one_error(cli("sweep", pts, "--heads", "1,2", "--out", tmp_path / "o", "--workers", "-3"), "workers")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("value", ["1", b"1", [1]])
def test_solve_params_time_limit_must_be_a_number(value):
    with pytest.raises(InputError, match="time limit"):
        SolveParams(time_limit=value)


def test_brackets_in_file_names_are_plain_text(tmp_path, pts):
    src = tmp_path / "bad[x].csv"
    src.write_text(pts.read_text())
    r = cli("plan", src, "-o", tmp_path / "p[1].json", "--time-limit", "1")
    assert r.exit_code == 0, r.output
    assert "bad[x].csv" in r.output.replace("\n", "").replace("│", "").replace(" ", "")


@pytest.fixture
def slotted(tmp_path):
    path = tmp_path / "s.drl"
    path.write_text(
        "M48\nMETRIC\nT1C1.0\n%\nG90\nG05\nT1\nX1.0Y1.0\nX10.0Y5.0G85X16.0Y5.0\nX30.0Y5.0G85X30.0Y11.0\n"
        "X50.0Y5.0G85X50.0Y8.0\nM30\n"
    )
    return path


@pytest.mark.parametrize("cusp", ["1e-300", "5e-324", "1e-12", "9e-7"])
def test_a_slot_cusp_below_the_floor_is_refused(tmp_path, slotted, cusp):
    # below 1e-6 mm the hits were millions (or a division by zero): one line, nothing written
    r = cli("plan", slotted, "-o", tmp_path / "p.json", "--slot-cusp", cusp)
    one_error(r, "slot cusp must be at least 1e-06 mm")
    assert not (tmp_path / "p.json").exists()


def test_a_slot_of_too_many_hits_is_refused(tmp_path):
    path = tmp_path / "long.drl"
    path.write_text("M48\nMETRIC\nT1C1.0\n%\nG90\nG05\nT1\nX1.0Y1.0\nX10.0Y5.0G85X310.0Y5.0\nM30\n")
    one_error(cli("plan", path, "-o", tmp_path / "p.json", "--slot-cusp", "1e-6"), "long.drl:9", "more than 100000")


def test_the_slots_hits_are_bounded_by_max_memory(tmp_path, slotted):
    one_error(
        cli("plan", slotted, "-o", tmp_path / "p.json", "--slot-cusp", "1e-6", "--max-memory", "210"),
        "hits would be more than",
        "--slot-cusp",
    )


def test_verify_a_plan_that_records_a_cusp_below_the_floor(tmp_path, slotted):
    out = tmp_path / "p.json"
    assert cli("plan", slotted, "-o", out, "-q", "--time-limit", "2").exit_code == 0
    d = json.loads(out.read_text())
    assert_valid_plan(read_points(slotted).xy, d)
    d["input"]["slot_cusp"] = 1e-12
    out.write_text(json.dumps(d))
    one_error(cli("verify", slotted, out), "slot cusp must be at least")
