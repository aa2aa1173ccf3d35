"""``coverplan calibrate``: the machine's time constants fitted to a fire log, and the log's format."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from conftest import DATA, assert_valid_plan

import coverplan
from coverplan import Machine
from coverplan.io.read.firelog import HEADER, flag_signals, log_columns, read_fire_log, step_events
from coverplan.io.read.pointset import PointSet
from coverplan.io.write.gcode import head_axes
from coverplan.kinematics import AxisLimits, head_placement, load_machine_spec, preset, time_plan
from coverplan.kinematics.calibrate import calibrate, spec_toml
from coverplan.kinematics.spec import ControllerSpec


def _points(n: int, seed: int) -> PointSet:
    rng = np.random.default_rng(seed)
    tools = [{"index": i, "name": f"T{i + 1:02d}", "diameter": 0.3 + 0.2 * i, "plated": None} for i in range(2)]
    return PointSet(xy=rng.uniform(0, [400, 300], (n, 2)), tool=rng.integers(0, 2, n), tools=tools)


def synthetic_log(path, plan, ps, spec) -> float:
    """A fire log of ``plan`` run on a machine that is ``spec`` exactly: the rows the HAL logger would
    write, with the times of :func:`time_plan` (the model, not the fit's own formula).  Returns the makespan."""
    k = plan.machine.heads
    rep = time_plan(plan, spec, policy="synchronous", points=ps)
    centres, table = head_placement(plan)
    letters = head_axes(k)
    cols = log_columns(k, letters)
    names = [c.name for c in cols]
    coords = [a for a in "XYZABCUVW" if a in ("Y", *letters)]
    busy = plan.steps >= 0
    state = dict.fromkeys(names, 0.0)
    rows = []

    bits = [name for name, _ in flag_signals(k)]

    def emit(t):
        state["t"] = t
        for g in range((len(bits) + 15) // 16):
            state[f"flags{g}"] = sum(int(state.get(b, 0)) << (i - 16 * g) for i, b in enumerate(bits) if i // 16 == g)
        rows.append([len(rows)] + [state[n] for n in names])

    for t in range(plan.n_steps):
        tool = int(ps.tool[plan.steps[t][busy[t]][0]]) + 1
        state["tool"] = tool
        for a in coords:
            state[f"j{a}"] = table[t] if a == "Y" else centres[t, letters.index(a)]
        for r in np.flatnonzero(busy[t]):
            p = plan.steps[t, r]
            state[f"fire{r}"] = 1
            state[f"dx{r}"] = ps.xy[p, 0] - centres[t, r]
            state[f"dy{r}"] = ps.xy[p, 1] - table[t]
        emit(rep.dwell_start[t, 0])
        for r in sorted(np.flatnonzero(busy[t]), key=lambda r: rep.dwell_end[t, r]):
            state[f"drilled{r}"] = 1
            emit(rep.dwell_end[t, r])
        end = rep.dwell_end[t][busy[t]].max()
        for r in range(k):
            state[f"fire{r}"] = 0
        emit(end + 1e-6)
        for r in range(k):
            state[f"drilled{r}"] = 0
        emit(end + 2e-6)
    text = [f"{HEADER} sample " + " ".join(names)]
    text += [" ".join(f"{v:.6f}" if isinstance(v, float) else str(int(v)) for v in row) for row in rows]
    path.write_text("\n".join(text) + "\n")
    return rep.makespan


TRUE_CTL = ControllerSpec(step_s=0.0234, head_s=0.0041, move_s=0.0032, coordinated=True)


def _true_spec():
    """A machine unlike the preset it is calibrated from: slower axes, longer dwell, its controller's seconds."""
    base = preset("mechanical")
    return replace(
        base,
        x=AxisLimits(430.0, 4100.0),
        y=AxisLimits(260.0, 2300.0),
        dwell=0.173,
        controller=TRUE_CTL,
    )


BOARD = DATA / "excellon" / "boards" / "ulx3s-PTH.drl"


def _plan(seed=5, n=None, k=2):
    """A real board (its tool passes: one tool a step, as the G-code program wants), or ``n`` random points
    with a narrow strip where one head works alone."""
    if n is None:
        if not BOARD.is_file():
            pytest.skip("shared Excellon data not present")
        ps = coverplan.read_points(BOARD)
        plan = coverplan.solve(ps, Machine(k, 8.0, 40.0), split="greedy", search="none", threads=1, seed=seed).plan
    else:
        ps = _points(n, seed)
        ps.xy[: n // 3, 0] *= 0.1
        plan = coverplan.solve(ps, Machine(k), search="none", threads=1, seed=seed).plan
    assert_valid_plan(ps.xy, plan)
    return ps, plan


def test_calibrate_recovers_known_constants_from_a_synthetic_log(tmp_path):
    ps, plan = _plan(n=300)  # moves long enough to reach every axis's speed
    assert ((plan.steps >= 0).sum(axis=1) == 1).sum() >= 5, "single-head steps: head_s is identifiable"
    true = _true_spec()
    log = tmp_path / "fire.log"
    synthetic_log(log, plan, ps, true)
    out = tmp_path / "fitted.toml"
    r = subprocess.run(
        [sys.executable, "-m", "coverplan", "calibrate", str(log), "--kinematics", "mechanical", "-o", str(out)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    fitted = load_machine_spec(out)
    c = fitted.controller
    for name in ("step_s", "head_s", "move_s"):
        assert getattr(c, name) == pytest.approx(getattr(TRUE_CTL, name), rel=0.01), name
    assert fitted.dwell == pytest.approx(true.dwell, rel=0.01)
    assert fitted.settle == pytest.approx(true.settle, rel=0.01)
    assert fitted.tool_change == pytest.approx(true.tool_change, rel=0.01)
    for ax in ("x", "y"):
        for lim in ("vmax", "amax"):
            assert getattr(getattr(fitted, ax), lim) == pytest.approx(getattr(getattr(true, ax), lim), rel=0.01)
    assert "held out" in r.stdout and "x.vmax: the log's moves give" in r.stdout
    # the held-out part of the log is predicted (it is the same machine): well within 1 %
    cal = calibrate([read_fire_log(log)], preset("mechanical"))
    assert cal.held_steps > 0 and abs(cal.held_error) < 0.01


def test_the_fitted_spec_times_another_plan_as_the_machine_does(tmp_path):
    """Fitted on one plan's log, the spec predicts another plan's makespan on the same machine."""
    true = _true_spec()
    ps_a, plan_a = _plan(seed=5, n=300)
    ps_b, plan_b = _plan(seed=9, n=240)
    synthetic_log(tmp_path / "a.log", plan_a, ps_a, true)
    truth_b = synthetic_log(tmp_path / "b.log", plan_b, ps_b, true)
    cal = calibrate([read_fire_log(tmp_path / "a.log"), read_fire_log(tmp_path / "b.log")], preset("mechanical"))
    assert abs(cal.held_error) < 0.01  # the second log held out
    pred = time_plan(plan_b, cal.spec, policy="synchronous", points=ps_b).makespan
    assert pred == pytest.approx(truth_b, rel=0.01)
    plain = time_plan(plan_b, preset("mechanical"), policy="synchronous", points=ps_b).makespan
    assert abs(plain / truth_b - 1) > 0.05  # the preset alone is not this machine


def test_spec_toml_reads_back_equal(tmp_path):
    spec = replace(_true_spec(), dwell={"T01": 0.1, "default": 0.2}, name='a "quoted" name')
    f = tmp_path / "m.toml"
    f.write_text(spec_toml(spec, "a comment\nof two lines"))
    assert load_machine_spec(f) == spec


def test_a_real_board_s_short_moves_check_the_accelerations_only(tmp_path):
    ps, plan = _plan()
    synthetic_log(tmp_path / "f.log", plan, ps, _true_spec())
    cal = calibrate([read_fire_log(tmp_path / "f.log")], preset("mechanical"))
    assert not cal.limits["x.vmax"][2] and cal.spec.x.vmax == preset("mechanical").x.vmax  # kept, and said so
    assert cal.limits["x.amax"][2] and cal.spec.x.amax == pytest.approx(4100.0, rel=0.01)
    assert "x.vmax: not determined by the log's moves, kept 500" in cal.summary()
    assert abs(cal.held_error) < 0.01


def test_step_events_group_the_heads_of_a_step(tmp_path):
    ps, plan = _plan(n=90)
    synthetic_log(tmp_path / "f.log", plan, ps, _true_spec())
    st = step_events(read_fire_log(tmp_path / "f.log"))
    assert len(st.t) == plan.n_steps
    assert (st.heads == (plan.steps >= 0)).all() and st.spread.max() == 0.0


@pytest.mark.parametrize(
    "text, message",
    [
        ("", "not a coverplan fire log"),
        ("t tool fire0\n1 2 3\n", "not a coverplan fire log"),
        (f"{HEADER} t tool flags0\n", "must start with sample t tool"),
        (f"{HEADER} sample t tool flags0\n", "has no rows"),
        (f"{HEADER} sample t tool flags0\n0 0.1 1\n", "line 2: 3 numbers, the header names 4"),
        (f"{HEADER} sample t tool flags0\n0 0.1 1 x\n", "line 2: not a number"),
        (f"{HEADER} sample t tool flags0\noverrun\n", "line 2: the logger lost samples"),
        (f"{HEADER} sample t tool dx0 dy0 jX jY\n0 0.1 1 0 0 0 0\n", "1 heads need 1 flags columns, got 0"),
    ],
)
def test_a_bad_log_is_one_line_and_exit_2(tmp_path, text, message):
    log = tmp_path / "bad.log"
    log.write_text(text)
    out = tmp_path / "fitted.toml"
    r = subprocess.run(
        [sys.executable, "-m", "coverplan", "calibrate", str(log), "--kinematics", "mechanical", "-o", str(out)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert r.stderr.startswith("coverplan: error: ") and len(r.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_calibrate_refuses_a_bad_hold_out_and_an_existing_output(tmp_path):
    ps, plan = _plan(n=90)
    log = tmp_path / "f.log"
    synthetic_log(log, plan, ps, _true_spec())
    out = tmp_path / "fitted.toml"
    base = [sys.executable, "-m", "coverplan", "calibrate", str(log), "--kinematics", "mechanical", "-o", str(out)]
    r = subprocess.run([*base, "--hold-out", "1.5"], capture_output=True, text=True)
    assert r.returncode == 2 and "--hold-out" in r.stderr and not out.exists()
    out.write_text("keep\n")
    r = subprocess.run(base, capture_output=True, text=True)
    assert r.returncode == 2 and out.read_text() == "keep\n"
    assert subprocess.run([*base, "--force"], capture_output=True, text=True).returncode == 0
    assert load_machine_spec(out).controller is not None
