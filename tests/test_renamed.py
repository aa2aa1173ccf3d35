"""The old spellings of renamed names still work: a DeprecationWarning in Python, a hidden alias on the command line.

The names: ``heads`` (was ``robots``), ``optimum_up_to`` / ``optimum`` (the
joint optimum of tiny sets, was ``exact``), ``kinematics`` (was
``machine_spec`` and the command line's ``--machine``).  The files keep their
keys (the plan's ``robots`` and ``exact``).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import assert_valid_plan

from coverplan import InputError, Machine, SolveParams, solve
from coverplan.cli import main
from coverplan.io import write_points_csv
from coverplan.kinematics import MachineSpec, preset

PTS = np.array([[0.0, 0.0], [100.0, 1.0], [5.0, 30.0], [110.0, 31.0], [40.0, 80.0], [150.0, 82.0]])


def test_machine_robots_is_heads():
    with pytest.warns(DeprecationWarning, match="'robots' is deprecated, use 'heads'"):
        m = Machine(robots=3, delta=5.0)
    assert m == Machine(heads=3, delta=5.0) and m.heads == 3
    with pytest.warns(DeprecationWarning, match="use 'heads'"):
        assert m.robots == 3
    with pytest.raises(TypeError, match="both 'robots' and 'heads'"), pytest.warns(DeprecationWarning):
        Machine(robots=2, heads=2)
    with pytest.raises(InputError, match="heads must be"):
        Machine(heads=0)


def test_machine_spec_robots_is_heads():
    with pytest.warns(DeprecationWarning, match="use 'heads'"):
        s = MachineSpec(x=preset("laser").x, y=preset("laser").y, robots=2)
    assert s.heads == 2 and s.machine().heads == 2


def test_solve_params_exact_is_optimum_up_to():
    with pytest.warns(DeprecationWarning, match="'exact' is deprecated, use 'optimum_up_to'"):
        p = SolveParams(exact=8)
    assert p == SolveParams(optimum_up_to=8)
    with pytest.warns(DeprecationWarning, match="use 'optimum_up_to'"):
        assert p.exact == 8
    with pytest.raises(InputError, match="optimum_up_to must be"):
        SolveParams(optimum_up_to=-1)


def test_solve_exact_override_and_plan_exact():
    new = solve(PTS, Machine(heads=2), optimum_up_to=8, threads=1)
    with pytest.warns(DeprecationWarning, match="use 'optimum_up_to'"):
        old = solve(PTS, Machine(heads=2), exact=8, threads=1)
    assert_valid_plan(PTS, new)
    new.timings = old.timings = {}
    assert new.to_json_text() == old.to_json_text()
    assert new.metrics.optimum is not None and '"exact"' in new.to_json_text()  # the file's key stays
    with pytest.warns(DeprecationWarning, match="use 'optimum'"):
        assert old.metrics.exact == new.metrics.optimum
    with pytest.warns(DeprecationWarning, match="use 'optimum'"):
        assert old.exact == new.optimum


def test_run_sweep_old_keywords(tmp_path):
    from coverplan.sweep import run_sweep

    src = tmp_path / "p.csv"
    write_points_csv(src, PTS)
    with pytest.warns(DeprecationWarning, match="'robots' is deprecated"), pytest.raises(InputError, match="heads"):
        run_sweep([src], robots=[0], s_min=[96], delta=[8], out=tmp_path / "o", serial=True)
    with pytest.warns(DeprecationWarning, match="'machine_spec' is deprecated, use 'kinematics'"):
        with pytest.raises(InputError, match="heads"):
            run_sweep([src], heads=[0], s_min=[96], delta=[8], out=tmp_path / "o", serial=True, machine_spec="laser")


@pytest.mark.parametrize("command", ["plan", "sweep", "demo", "verify"])
def test_old_flags_are_hidden_from_help(command):
    text = CliRunner().invoke(main, [command, "--help"]).output
    assert "--robots" not in text and "--machine" not in text
    assert ("--kinematics" in text) == (command != "demo")
    assert ("--heads" in text) == (command != "verify")


def test_old_flags_plan_the_same(tmp_path):
    src = tmp_path / "p.csv"
    write_points_csv(src, PTS)
    runner = CliRunner()
    common = ["plan", str(src), "--no-timings", "-q", "--threads", "1", "--objective", "time"]
    new = runner.invoke(main, [*common, "-o", str(tmp_path / "new.json"), "--heads", "3", "--kinematics", "laser"])
    old = runner.invoke(main, [*common, "-o", str(tmp_path / "old.json"), "--robots", "3", "--machine", "laser"])
    assert new.exit_code == old.exit_code == 0, new.output + old.output
    plan = json.loads((tmp_path / "new.json").read_text())
    assert plan["machine"]["robots"] == 3 and "time" in plan["metrics"]  # the file's key stays
    assert (tmp_path / "new.json").read_bytes() == (tmp_path / "old.json").read_bytes()
    v = runner.invoke(main, ["verify", str(src), str(tmp_path / "old.json"), "--machine", "laser"])
    assert v.exit_code == 0 and "motion=ok" in v.output, v.output
