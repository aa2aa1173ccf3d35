"""One registry per concept: the CLI, the sweep and SolveParams read their choices from coverplan.choices."""

from __future__ import annotations

import inspect

import pytest

from coverplan import InputError, SolveParams, choices
from coverplan.cli import main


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
    from coverplan.io.outputs import write_outputs
    from coverplan.order.search import OBJECTIVES as SEARCH_OBJECTIVES
    from coverplan.split import METHODS

    assert set(METHODS) == set(choices.SPLIT_METHODS)
    assert set(FORMATS) == set(choices.INPUT_FORMATS)
    assert set(choices.OUTPUTS) <= set(inspect.signature(write_outputs).parameters)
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
            with pytest.raises(InputError, match="--machine"):
                SolveParams(objective=name)
