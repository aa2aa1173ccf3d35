"""Inputs and options that used to end in an internal error or an unclear message: one clear line, exit 2.

Each case runs the command line in-process (click's CliRunner) and expects
``coverplan: error: ...`` as the only line on stderr, exit code 2 and no
output written; a few cases must instead plan (exit 0).
"""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from coverplan import SolveParams
from coverplan.cli.app import main
from coverplan.io import write_points_csv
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
