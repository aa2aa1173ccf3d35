"""Tests of :mod:`coverplan.kinematics.spec`: presets, machine files, per-point dwell."""

from __future__ import annotations

import pytest

from coverplan import kinematics as km
from coverplan.exceptions import InputError

from .helpers import spec


def test_presets_load_with_stated_numbers():
    las, mec = km.preset("laser"), km.preset("mechanical")
    assert (las.x.vmax, las.x.amax, las.y.vmax, las.y.amax) == (1000, 10000, 500, 5000)
    assert (las.settle, las.dwell) == (0.005, 0.002)
    assert (mec.x.vmax, mec.y.vmax, mec.settle, mec.dwell, mec.tool_change) == (500, 300, 0.02, 0.15, 8.0)
    assert (mec.bit_change_s, las.bit_change_s) == (6.0, 0.0)
    # the mechanical machine is run by LinuxCNC (its measured controller); the laser preset has none
    assert las.controller is None and mec.controller.coordinated
    assert (mec.controller.step_s, mec.controller.head_s, mec.controller.move_s) == (0.0144, 0.0020, 0.0028)
    assert km.resolve_machine_spec("laser") == las
    with pytest.raises(InputError, match="unknown machine preset"):
        km.preset("plasma")


def _toml(tmp_path, text):
    p = tmp_path / "m.toml"
    p.write_text(text)
    return p


GOOD = """
[machine]
name = "t"
delta = 5.0
[x]
vmax = 100
amax = 1000
jerk = 50000
[y]
vmax = 50.0
amax = 500.0
[process]
settle = 0.01
dwell = {default = 0.1, T02 = 0.3}
tool_change = 2
"""


def test_load_machine_spec_good(tmp_path):
    s = km.load_machine_spec(_toml(tmp_path, GOOD))
    assert s.x.jerk == 50000 and s.y.jerk is None and s.delta == 5.0 and s.s_min is None
    assert s.dwell == {"default": 0.1, "T02": 0.3}
    d = km.point_dwell(s, 3, tool=[0, 1, 1], tools=[{"name": "T01"}, {"name": "T02"}])
    assert d.tolist() == [0.1, 0.3, 0.3]
    assert s.machine(3).delta == 5.0 and s.machine(3).s_min == 96.0


@pytest.mark.parametrize(
    "text, message",
    [
        ("[x]\nvmax = 1\namax = 1\n", r"missing section \[y\]"),
        ("[x]\nvmax = 1\n[y]\nvmax = 1\namax = 1\n", "missing key x.amax"),
        ("[x]\nvmax = 1\namax = 1\nspeed = 3\n[y]\nvmax = 1\namax = 1\n", "unknown key x.speed"),
        ("[x]\nvmax = -1\namax = 1\n[y]\nvmax = 1\namax = 1\n", r"\[x\] vmax must be a finite number > 0"),
        ("[x]\nvmax = 'fast'\namax = 1\n[y]\nvmax = 1\namax = 1\n", "vmax must be a number"),
        (
            "[x]\nvmax = 1\namax = 1\n[y]\nvmax = 1\namax = 1\n[process]\nsettle = -0.1\n",
            "settle must be a finite number >= 0",
        ),
        ("[x]\nvmax = 1\namax = 1\n[y]\nvmax = 1\namax = 1\n[machine]\ndelta = 0\n", "delta must be > 0"),
        ("[x]\nvmax = 1\namax = 1\n[y]\nvmax = 1\namax = 1\n[z]\nvmax = 1\n", "unknown section or key 'z'"),
        ("[x\nvmax = 1\n", "invalid TOML"),
        ('[machine]\nrobots = "two"\n[x]\nvmax = 1\namax = 1\n[y]\nvmax = 1\namax = 1\n', "robots must be a whole"),
        ("[machine]\nrobots = 0\n[x]\nvmax = 1\namax = 1\n[y]\nvmax = 1\namax = 1\n", "robots must be a whole .* 0"),
        ("[x]\nvmax = 1e-300\namax = 1e-300\n[y]\nvmax = 1e-300\namax = 1e-300\n", r"\[x\] vmax must be between"),
        ("x = 3\n", "unknown section or key 'x'|must be a table"),
    ],
)
def test_load_machine_spec_errors_are_clear(tmp_path, text, message):
    with pytest.raises(InputError, match=message) as e:
        km.load_machine_spec(_toml(tmp_path, text))
    assert str(tmp_path) in str(e.value)


def test_load_machine_spec_missing_file(tmp_path):
    with pytest.raises(InputError, match="no such machine file"):
        km.load_machine_spec(tmp_path / "nope.toml")


def test_dwell_table_without_default_names_the_tool(tmp_path):
    s = spec(dwell={"T01": 0.1})
    with pytest.raises(InputError, match="no entry for tool T02"):
        km.point_dwell(s, 2, tool=[0, 1], tools=[{"name": "T01"}, {"name": "T02"}])
    with pytest.raises(InputError, match="dwell of point 1"):
        km.point_dwell(s, 2, dwell=[0.1, -1.0])


def test_a_controller_section(tmp_path):
    s = km.load_machine_spec(_toml(tmp_path, GOOD + "[controller]\nstep_s = 0.02\ncoordinated = true\n"))
    assert s.controller == km.spec.ControllerSpec(step_s=0.02, coordinated=True)
    assert km.load_machine_spec(_toml(tmp_path, GOOD)).controller is None


@pytest.mark.parametrize(
    "body, message",
    [
        ("step_s = -1", "controller.step_s must be a finite number >= 0"),
        ("coordinated = 1", "controller.coordinated must be true or false"),
        ("servo_period = 0", "controller.servo_period must be a number of seconds > 0"),
        ("cycles = 3", "unknown key controller.cycles"),
    ],
)
def test_a_bad_controller_section_names_the_key(tmp_path, body, message):
    with pytest.raises(InputError, match=message):
        km.load_machine_spec(_toml(tmp_path, GOOD + f"[controller]\n{body}\n"))
