"""One registry per concept: the CLI, the sweep and SolveParams read their choices from coverplan.choices."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from coverplan import InputError, SolveParams, choices
from coverplan.cli.app import main


def _choices_of(command: str, option: str) -> list:
    cmd = main.commands[command]
    (param,) = [p for p in cmd.params if option in p.opts]
    return list(param.type.choices)


@pytest.mark.parametrize(
    ("command", "option", "registry"),
    [
        ("plan", "--objective", choices.OBJECTIVES),
        ("plan", "--split", choices.SPLIT_METHODS),
        ("plan", "--tools", choices.TOOL_MODES),
        ("plan", "--format", choices.INPUT_FORMATS),
        ("verify", "--format", choices.INPUT_FORMATS),
        ("sweep", "--split", choices.SPLIT_METHODS),
        ("sweep", "--tools", choices.TOOL_MODES),
    ],
)
def test_the_cli_offers_the_registry(command, option, registry):
    assert _choices_of(command, option) == list(registry)


def test_the_sweep_offers_the_objectives_marked_for_it():
    from coverplan.sweep import OBJECTIVES

    want = [k for k, o in choices.OBJECTIVES.items() if o.in_sweep]
    assert list(OBJECTIVES) == want == _choices_of("sweep", "--objective")


def test_the_implementations_name_the_registries():
    from coverplan.io import FORMATS
    from coverplan.io.write.outputs import write_outputs
    from coverplan.order.search import OBJECTIVES as SEARCH_OBJECTIVES
    from coverplan.split import METHODS

    assert set(METHODS) == set(choices.SPLIT_METHODS)
    assert set(FORMATS) == set(choices.INPUT_FORMATS)
    assert "targets" in inspect.signature(write_outputs).parameters  # every output by its registry name
    assert {o.search for o in choices.OBJECTIVES.values()} <= set(SEARCH_OBJECTIVES)


@pytest.mark.parametrize(
    ("field", "registry"),
    [("objective", choices.OBJECTIVES), ("split", choices.SPLIT_METHODS), ("tools", choices.TOOL_MODES)],
)
def test_solve_params_takes_the_registry_and_nothing_else(field, registry):
    for name in registry:
        extra = {"kinematics": "laser"} if field == "objective" and choices.OBJECTIVES[name].needs_kinematics else {}
        assert getattr(SolveParams(**{field: name}, **extra), field) == name
    with pytest.raises(InputError, match=field):
        SolveParams(**{field: "none-such"})


def test_an_objective_that_needs_kinematics_is_refused_without():
    for name, o in choices.OBJECTIVES.items():
        if o.needs_kinematics:
            with pytest.raises(InputError, match="--kinematics"):
                SolveParams(objective=name)


def test_every_registry_entry_names_a_function_that_exists():
    for f in choices.INPUT_FORMATS.values():
        assert callable(choices._load(f.reader))
    for o in choices.OUTPUTS.values():
        assert callable(choices._load(o.render))
        assert o.files is None or callable(choices._load(o.files))


def read_xyz_points(path, text):
    """A test input format: one "x y z" line a point (z dropped)."""
    from coverplan.io.read.pointset import PointSet, _default_tools

    xy = np.array([[float(v) for v in ln.split()[:2]] for ln in text.splitlines() if ln.strip()])
    return PointSet(xy=xy, tool=np.zeros(len(xy), dtype=np.int64), tools=_default_tools(), source=str(path), fmt="xyz")


def render_count(job, target):
    """A test output: the number of steps."""
    return [(target, f"{job.plan.n_steps}\n".encode())]


def test_a_new_input_format_and_output_are_one_registry_entry_each(tmp_path, monkeypatch):
    from coverplan import Machine, read_points, solve, write_outputs

    here = "tests.test_choices" if __name__ == "tests.test_choices" else __name__
    monkeypatch.setitem(choices.INPUT_FORMATS, "xyz", choices.InputFormat("x y z", "XYZ", f"{here}:read_xyz_points"))
    monkeypatch.setitem(
        choices.OUTPUTS, "count", choices.Output("the step count", "step count", f"{here}:render_count")
    )
    src = tmp_path / "p.xyz"
    src.write_text("0 0 1\n100 0 2\n5 40 3\n")
    ps = read_points(src, fmt="xyz")
    assert ps.xy.tolist() == [[0.0, 0.0], [100.0, 0.0], [5.0, 40.0]]
    result = solve(ps, Machine(heads=2), threads=1)
    p = result.plan
    (written,) = write_outputs(result, count=tmp_path / "n.txt")
    assert written.read_text() == f"{p.n_steps}\n"
    with pytest.raises(TypeError, match="unknown outputs"):
        write_outputs(result, counts=tmp_path / "m.txt")
