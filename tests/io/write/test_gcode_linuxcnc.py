"""The G-code program run on LinuxCNC itself: the simulator, headless, with the sample configuration.

``--gcode-out`` writes the program and a sample configuration beside it (INI, the machine's HAL, the
simulated heads' HAL, the fire logger's HAL, tool table).  Here that configuration is started with
Debian's ``linuxcnc`` (``linuxcnc-uspace``: POSIX threads, no realtime kernel), derived for a run
without a screen (``tests/linuxcnc_run.py``): ``[DISPLAY] DISPLAY`` is ``tests/linuxcnc_sim.py``.
The controller's fire log (:mod:`coverplan.io.read.firelog`, written by a HAL sampler in the servo
thread) must be the plan's holes: every hole fired once, by its head, in the plan's order, at its
point (centre + dx, table + dy within 2 µm), the heads of a step in one servo period, every acknowledge its
hole's drilling seconds after the firing.  Quantities read from the log are the controller's (servo periods),
never the wall clock.

The machine here is the ``mechanical`` preset with short process times (:data:`SHORT`, a machine TOML read as
``--kinematics FILE`` reads it): its axis limits, settle and controller, but 4 ms a hole and 0.1 s a tool change,
so that a real board takes the controller under a minute, not the preset's 3 to 5 (those full runs, with the
plan's makespan against the controller's seconds, are ``benchmarks/bench_linuxcnc.py``).
"""

from __future__ import annotations

import configparser
import re
import shutil
import tempfile
from dataclasses import replace
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from conftest import DATA, assert_valid_plan
from linuxcnc_run import another_running, derive_sim, missing, prepare, run_linuxcnc

from coverplan.io.write.gcode import TABLE_AXIS, head_axes, write_gcode
from coverplan.kinematics.spec import point_dwell

BOARDS = DATA / "excellon" / "boards"
MISSING = missing()
needs_linuxcnc = pytest.mark.skipif(MISSING is not None, reason=MISSING or "")

#: The process times that the runs on the simulator change in the ``mechanical`` preset (s): a hole and a tool
#: change (the preset's 0.150 and 8.0).  The settle after a move stays the preset's 20 ms: the simulated machine's
#: servo thread is not realtime here, and with a settle of one servo period (1 ms) a firing was logged, in two runs
#: of six, with a head 2 µm short of its centre (about the last servo period's travel of its move).
SHORT = {"dwell": 0.004, "tool_change": 0.1}


def _short_mechanical(folder: Path):
    """The ``mechanical`` preset with the :data:`SHORT` process times: its TOML with those numbers changed,
    written to ``folder`` and read back as ``--kinematics FILE`` reads it."""
    from coverplan.kinematics import preset, resolve_machine_spec

    text = (resources.files("coverplan") / "data" / "machines" / "mechanical.toml").read_text(encoding="utf-8")
    for key, value in SHORT.items():
        text, n = re.subn(rf"^{key} = [0-9.]+", f"{key} = {value!r}", text, flags=re.M)
        assert n == 1, f"the preset's TOML has one {key}"
    path = folder / "mechanical-short.toml"
    path.write_text(text, encoding="utf-8")
    spec = resolve_machine_spec(path)
    assert spec == replace(preset("mechanical"), **SHORT), "the preset, but for the process times"
    return spec


def _plan(file: str, k: int, s_min: float, first: int | None = None):
    import coverplan
    from coverplan.io.read.pointset import PointSet

    if not (BOARDS / file).is_file():
        pytest.skip("shared Excellon data not present")
    ps = coverplan.read_points(BOARDS / file)
    if first is not None:  # the board's first holes: a short run
        ps = PointSet(xy=ps.xy[:first], tool=ps.tool[:first], tools=ps.tools, fmt=ps.fmt)
    plan = coverplan.solve(
        ps, coverplan.Machine(heads=k, delta=8.0, s_min=s_min), split="greedy", search="none", seed=0
    ).plan
    assert_valid_plan(ps.xy, plan)
    return ps, plan


def _window(ps, plan, *, idle: int, length: int):
    """A stretch of ``plan`` (its points only) that starts with steps where head ``idle`` has nothing to do."""
    from coverplan.io.read.pointset import PointSet
    from coverplan.plan import Plan

    busy = plan.steps[:, idle] >= 0
    t0 = next(t for t in range(plan.n_steps - 3) if not busy[t : t + 3].any() and busy[t : t + length].any())
    steps = plan.steps[t0 : t0 + length]
    keep = np.unique(steps[steps >= 0])
    new = np.full(ps.n, -1, dtype=np.int64)
    new[keep] = np.arange(keep.size)
    sub = PointSet(xy=ps.xy[keep], tool=ps.tool[keep], tools=ps.tools, fmt=ps.fmt)
    steps = np.where(steps >= 0, new[np.maximum(steps, 0)], -1)
    return sub, Plan(machine=plan.machine, n_points=keep.size, steps=steps, positions=plan.positions[t0 : t0 + length])


def _run(plan, ps, spec, *, break_head: int | None = None, timeout: float = 1800):
    """Write, derive and run the program; returns (run, the fire log or None)."""
    import fcntl

    from coverplan.io.read.firelog import read_fire_log

    # one controller at a time shares LinuxCNC's memory: the suite's own runs (pytest-xdist workers) wait
    # for each other on this lock; a LinuxCNC started by anything else makes the test skip
    lock = open(Path(tempfile.gettempdir()) / "coverplan-linuxcnc.lock", "w")  # noqa: SIM115 (held for the run)
    fcntl.flock(lock, fcntl.LOCK_EX)
    if another_running():
        lock.close()
        pytest.skip("another LinuxCNC is running on this machine (one controller at a time shares its memory)")
    work = Path(tempfile.mkdtemp(prefix="coverplan-linuxcnc-"))
    try:
        prepare(work)
        program = work / "board.ngc"
        write_gcode(program, plan, ps, spec=spec, passes=plan.step_pass, title="a board on LinuxCNC")
        cfg = work / "board-linuxcnc"
        derive_sim(cfg)
        if break_head is not None:  # the head's acknowledge net loses its writer: the head never acknowledges
            sim = cfg / "heads-sim.hal"
            line = f"net head{break_head}-drilled head{break_head}-sim.out"
            text = sim.read_text()
            assert line in text
            sim.write_text(text.replace(line + "\n", ""))
        run = run_linuxcnc(cfg, program, work, timeout=timeout)
        if run.result is None:  # the display never ran: LinuxCNC itself could not start here
            pytest.skip("LinuxCNC's simulator could not start in this container: " + run.why_not)
        rows = run.log.read_text().splitlines()[1:] if run.log.exists() else []
        log = read_fire_log(run.log) if rows else None  # None: the logger wrote no row (the run says why)
        ini = (cfg / "coverplan.ini").read_text()
        return run, log, ini
    finally:
        shutil.rmtree(work, ignore_errors=True)
        lock.close()


def _check_log(log, plan, ps, spec):
    """Every hole fired once, by its head, in the plan's order, at its point; the heads of a step together;
    every acknowledge the hole's drilling seconds (``spec``'s) after its firing."""
    from coverplan.io.read.firelog import fire_events, step_events
    from coverplan.kinematics import head_placement

    k = plan.machine.heads
    letters = head_axes(k)
    ev = fire_events(log)
    axes = ev.joint_axes
    centres, table = head_placement(plan)
    period = float(np.min(np.diff(np.unique(log.col("t")))))  # the servo period, on the controller's clock
    drill_s = point_dwell(spec, ps.n, tool=ps.tool, tools=ps.tools)
    for r in range(k):
        rows = np.flatnonzero(plan.steps[:, r] >= 0)
        holes = plan.steps[rows, r]
        assert len(ev.fire[r]) == len(holes), f"head {r} fired {len(ev.fire[r])} times, the plan has {len(holes)}"
        assert len(ev.ack[r]) == len(holes), f"head {r} acknowledged {len(ev.ack[r])} times"
        # the simulated head counts its drilling seconds from the servo period it sees the firing in
        lag = ev.ack[r] - ev.fire[r]
        assert (lag <= drill_s[holes] + 1e-6).all() and (lag >= drill_s[holes] - 1.001 * period).all(), (
            f"head {r} acknowledges its holes {lag.min():.4f}..{lag.max():.4f} s after firing them, the holes' "
            f"drilling seconds are {drill_s[holes].min():g}..{drill_s[holes].max():g}"
        )
        centre = ev.joints[r][:, axes.index(letters[r])]
        table_y = ev.joints[r][:, axes.index(TABLE_AXIS)]
        np.testing.assert_allclose(centre, centres[rows, r], atol=1e-3)  # the controller's own positions
        np.testing.assert_allclose(table_y, table[rows], atol=1e-3)
        miss = np.hypot(centre + ev.dx[r] - ps.xy[holes, 0], table_y + ev.dy[r] - ps.xy[holes, 1])
        assert miss.max() < 2e-3, (r, float(miss.max()))
    st = step_events(log)
    assert len(st.t) == plan.n_steps
    assert (st.heads == (plan.steps >= 0)).all(), "every step's heads fired, and only they"
    assert st.spread.max() <= period * 1.001, "the heads of a step fire within one servo period"
    assert (st.done > st.t).all() and (st.t[1:] > st.done[:-1]).all(), "a step fires after the last one is done"


CASES = [
    ("ulx3s-PTH.drl", 2, 40.0),
    ("olimex_stm32mp157-olinuxino-lime2_revB1-PTH.drl", 3, 40.0),
]


@pytest.mark.slow
@needs_linuxcnc
@pytest.mark.parametrize("file, k, s_min", CASES, ids=["ulx3s-K2", "stm32mp157-K3"])
def test_a_real_board_runs_on_the_linuxcnc_simulator(file, k, s_min, tmp_path):
    ps, plan = _plan(file, k, s_min)
    busy = (plan.steps >= 0).sum(axis=1)
    # these boards are 83-91 mm wide: with s_min 40 mm, three heads work together only at their edges
    assert (busy == k).sum() >= 5 and (busy >= 2).sum() > 100, "a program where the heads work together"
    assert len(set(ps.tool[plan.steps[plan.steps >= 0]].tolist())) > 5, "a program with tool changes"
    spec = _short_mechanical(tmp_path)
    run, log, ini = _run(plan, ps, spec)
    _check_ini(ini, spec, k)
    res = run.result
    assert res["error"] is None, f"{res}\n{run.output[-1500:]}"
    assert res["stage"] == "done" and not res["errors"], res
    assert log is not None, "the fire log"
    _check_log(log, plan, ps, spec)


@pytest.mark.slow
@needs_linuxcnc
def test_a_head_that_never_acknowledges_stops_the_run_naming_head_and_step(tmp_path):
    from coverplan.kinematics.spec import ControllerSpec

    ps, plan = _window(*_plan("ulx3s-PTH.drl", 2, 40.0), idle=1, length=40)
    assert_valid_plan(ps.xy, plan)
    t1 = int(np.flatnonzero(plan.steps[:, 1] >= 0)[0])  # head 1's first step
    assert t1 >= 2
    spec = replace(_short_mechanical(tmp_path), controller=ControllerSpec(ack_timeout=0.5))
    run, log, _ = _run(plan, ps, spec, break_head=1, timeout=600)
    res = run.result
    msgs = " | ".join(res["errors"])
    assert f"head 1 did not acknowledge its hole at step {t1} " in msgs, (res, run.output[-1500:])
    assert log is not None
    from coverplan.io.read.firelog import fire_events

    ev = fire_events(log)
    assert len(ev.fire[1]) == 1 and len(ev.ack[1]) == 0, "head 1 fired once and never acknowledged"
    assert len(ev.fire[0]) == int((plan.steps[: t1 + 1, 0] >= 0).sum()), "nothing fired after the stop"


def _check_ini(text: str, spec, k: int, scale: float = 1.0) -> None:
    """The INI's axis and joint limits, periods and path speed cap are ``spec``'s (``scale``: program units a mm)."""
    from coverplan.kinematics.spec import ControllerSpec

    ini = configparser.ConfigParser(strict=False, inline_comment_prefixes=None)
    ini.read_string(text)
    coords = ini["TRAJ"]["COORDINATES"].split()
    assert sorted(coords) == sorted((TABLE_AXIS, *head_axes(k)))
    for j, a in enumerate(coords):
        lim = spec.y if a == TABLE_AXIS else spec.x
        for sec in (f"AXIS_{a}", f"JOINT_{j}"):
            assert float(ini[sec]["MAX_VELOCITY"]) == pytest.approx(lim.vmax * scale, rel=1e-9)
            assert float(ini[sec]["MAX_ACCELERATION"]) == pytest.approx(lim.amax * scale, rel=1e-9)
    ctl = spec.controller or ControllerSpec()
    assert int(ini["EMCMOT"]["SERVO_PERIOD"]) == round(ctl.servo_period * 1e9)
    assert float(ini["TASK"]["CYCLE_TIME"]) == pytest.approx(ctl.task_cycle)
    # the path speed cap of a coordinated traverse never binds: above the axes' root sum square
    xyz = [a for a in coords if a in "XYZ"]
    rss = np.sqrt(sum(((spec.y if a == TABLE_AXIS else spec.x).vmax * scale) ** 2 for a in xyz))
    assert float(ini["TRAJ"]["MAX_LINEAR_VELOCITY"]) >= rss


def test_the_ini_limits_are_the_machine_spec(tmp_path):
    """The controller's axis and joint limits are the kinematics the plan was timed with."""
    from coverplan.kinematics import AxisLimits, preset
    from coverplan.kinematics.spec import ControllerSpec

    ps, plan = _plan("ulx3s-PTH.drl", 3, 40.0, first=80)
    for units, scale in (("mm", 1.0), ("inch", 1 / 25.4)):
        for spec in (
            preset("mechanical"),
            preset("laser"),
            replace(
                preset("mechanical"),
                x=AxisLimits(433.3, 4321.0, 1e5),
                controller=ControllerSpec(servo_period=0.0005, task_cycle=0.002),
            ),
        ):
            prog = tmp_path / f"b-{units}.ngc"
            write_gcode(prog, plan, ps, spec=spec, units=units)
            text = (tmp_path / f"b-{units}-linuxcnc" / "coverplan.ini").read_text()
            _check_ini(text, spec, 3, scale)
            if spec.x.jerk is not None:
                assert "# NOT EXPRESSED: the x (heads) jerk limit 100000 mm/s^3" in text
            else:
                assert "NOT EXPRESSED" not in text


def test_without_kinematics_the_ini_says_its_limits_are_placeholders(tmp_path):
    ps, plan = _plan("ulx3s-PTH.drl", 2, 40.0, first=40)
    write_gcode(tmp_path / "b.ngc", plan, ps)
    text = (tmp_path / "b-linuxcnc" / "coverplan.ini").read_text()
    assert "NOT EXPRESSED: no machine kinematics were given: these limits are placeholders" in text


def test_coverplan_plan_writes_the_configuration_of_its_kinematics(tmp_path):
    """`coverplan plan --kinematics … --gcode-out` configures LinuxCNC with the spec it timed the plan on."""
    import subprocess
    import sys

    board = BOARDS / "ulx3s-PTH.drl"
    if not board.is_file():
        pytest.skip("shared Excellon data not present")
    (tmp_path / "m.toml").write_text(
        "[x]\nvmax = 410.0\namax = 3900.0\n[y]\nvmax = 250.0\namax = 2100.0\n"
        "[process]\nsettle = 0.03\ndwell = 0.2\n[controller]\nstep_s = 0.01\ntask_cycle = 0.002\n"
    )
    r = subprocess.run(
        [sys.executable, "-m", "coverplan", "plan", str(board), "-o", str(tmp_path / "p.json"), "--kinematics",
         str(tmp_path / "m.toml"), "--gcode-out", str(tmp_path / "b.ngc"), "-q", "--time-limit", "5"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    ini = configparser.ConfigParser(strict=False)
    ini.read_string((tmp_path / "b-linuxcnc" / "coverplan.ini").read_text())
    assert float(ini["AXIS_X"]["MAX_VELOCITY"]) == 410.0 and float(ini["JOINT_0"]["MAX_ACCELERATION"]) == 3900.0
    assert float(ini["AXIS_Y"]["MAX_VELOCITY"]) == 250.0 and float(ini["AXIS_Y"]["MAX_ACCELERATION"]) == 2100.0
    assert float(ini["TASK"]["CYCLE_TIME"]) == 0.002
    text = (tmp_path / "b.ngc").read_text()
    assert "\nG4 P0.03\n" in text and "\nM67 E2 Q0.2\n" in text  # the settle, and head 0's drilling seconds


@pytest.mark.slow
@needs_linuxcnc
def test_bit_changes_run_with_the_same_handshake(tmp_path):
    """Worn bits: the program asks each head's bit changer and waits for it; the controller's log has every
    change before its step, and the machine stands for the changer's seconds."""
    from coverplan.drill.bits import bit_changes
    from coverplan.io.read.firelog import fire_events, step_events

    ps, plan = _window(*_plan("ulx3s-PTH.drl", 2, 40.0), idle=1, length=40)
    plan.bit_changes = bit_changes(plan.steps, ps.tool, [6] * len(ps.tools))
    assert len({t for _, t in plan.bit_changes}) >= 3
    spec = replace(_short_mechanical(tmp_path), bit_change_s=0.4)
    run, log, _ = _run(plan, ps, spec, timeout=600)
    assert run.result["error"] is None and not run.result["errors"], run.result
    _check_log(log, plan, ps, spec)
    ev, st = fire_events(log), step_events(log)
    for r in range(2):
        assert len(ev.bit[r]) == len(ev.bit_ok[r]) == sum(1 for h, _ in plan.bit_changes if h == r)
    stops = sorted({t for _, t in plan.bit_changes})
    assert np.flatnonzero(st.bit_stop).tolist() == stops, "every change just before its step, no other"
    gaps = st.t[1:] - st.done[:-1]
    assert (gaps[np.array(stops) - 1] >= 0.4).all(), "the machine stands while the bits change"
