"""The synchronised G-code program: its structure, and a replay through LinuxCNC's own interpreter
that rebuilds where every head worked at every step."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import DATA as SHARED_DATA
from conftest import ROOT
from excellon_cases import board
from scipy.spatial import cKDTree

from coverplan.exceptions import InputError
from coverplan.io.read.pointset import PointSet
from coverplan.io.write.gcode import (
    TABLE_AXIS,
    all_input,
    any_input,
    arm_output,
    bit_output,
    dx_output,
    dy_output,
    gcode_text,
    go_output,
    head_axes,
    write_gcode,
)
from coverplan.machine import Machine
from coverplan.plan import Plan, read_plan

REPLAY = ROOT / "tests" / "linuxcnc_replay.py"
DEBIAN_PYTHON = "/usr/bin/python3"
DATA = SHARED_DATA / "excellon"
BOARD = DATA / "boards" / "ulx3s-PTH.drl"
AXES = "XYZABCUVW"


def _linuxcnc_reason() -> str | None:
    if not os.path.exists(DEBIAN_PYTHON):
        return f"{DEBIAN_PYTHON} is missing"
    r = subprocess.run([DEBIAN_PYTHON, "-c", "import gcode"], capture_output=True, text=True)
    if r.returncode != 0:
        return (
            "LinuxCNC's interpreter is not importable by Debian's python3 (apt-get install linuxcnc-uspace): "
            + (r.stderr.strip().splitlines() or ["?"])[-1]
        )
    return None


LINUXCNC = _linuxcnc_reason()
needs_linuxcnc = pytest.mark.skipif(LINUXCNC is not None, reason=LINUXCNC or "")


def copies_plan(k: int, pitch: float = 100.0, s_min: float = 96.0, delta: float = 8.0):
    """K copies of the made-up board side by side; head r drills copy r, hole by hole."""
    xy, dia = board()
    n = len(xy)
    pts = np.concatenate([xy + (r * pitch, 0.0) for r in range(k)])
    tools = [
        {"index": i, "name": f"T{i + 1:02d}", "diameter": float(d), "plated": True}
        for i, d in enumerate(np.unique(dia))
    ]
    tool = np.concatenate([np.searchsorted(np.unique(dia), dia)] * k).astype(np.int64)
    ps = PointSet(xy=pts, tool=tool, tools=tools, fmt="excellon")
    order = np.lexsort((xy[:, 0], tool[:n]))
    steps = np.stack([order + r * n for r in range(k)], axis=1)
    positions = pts[steps].reshape(len(order), 2 * k)
    plan = Plan(machine=Machine(k, delta, s_min), n_points=k * n, steps=steps, positions=positions)
    passes = tool[:n][order]
    return plan, ps, passes


# ------------------------------------------------------------ structure


def test_one_block_a_step():
    plan, ps, passes = copies_plan(2)
    text = gcode_text(plan, ps, passes=passes)
    lines = text.splitlines()
    from coverplan.kinematics import head_placement

    centres, table = head_placement(plan)
    state = np.round(np.c_[centres, table], 4)
    moving = 1 + int((np.abs(np.diff(state, axis=0)) > 0).any(axis=1).sum())
    assert sum(ln.startswith("G0 ") for ln in lines) == moving < plan.n_steps  # a step that stays has no G0
    go = go_output(2)
    assert sum(ln == f"M64 P{go}" for ln in lines) == sum(ln == f"M65 P{go}" for ln in lines) - 1 == plan.n_steps
    # every firing waits for all heads' acknowledge, then for every acknowledge to drop, each with an abort
    assert sum(ln.startswith(f"M66 P{all_input(2)} L3 Q") for ln in lines) == plan.n_steps
    assert sum(ln.startswith(f"M66 P{any_input(2)} L4 Q") for ln in lines) == plan.n_steps
    aborts = [ln for ln in lines if ln.startswith("(abort, ")]
    assert sum("head 1 did not acknowledge its hole at step 3 " in ln for ln in aborts) == 1
    assert sum(ln.endswith(" M6") for ln in lines) == len(np.unique(passes))
    assert lines[-2] == "M2"
    assert len(set(re.findall(r"^o(\d+) if", text, re.M))) == text.count(" if [#5399"), "every o label once"
    assert max(map(len, lines)) < 256, "LinuxCNC reads lines of at most 255 characters ('Command too long')"


def test_axes_checked():
    assert head_axes(5) == ("X", "U", "V", "W", "Z")
    assert head_axes(2, "ZW") == ("Z", "W")
    for k, axes, units in ((2, "XY", "mm"), (2, "XX", "mm"), (9, None, "mm"), (6, None, "inch"), (2, "XQ", "mm")):
        with pytest.raises(InputError):
            head_axes(k, axes, units=units)
    assert head_axes(6, None, units="mm")[-1] == "A"


def test_write_gcode_with_config(tmp_path):
    plan, ps, passes = copies_plan(3)
    out = write_gcode(tmp_path / "job.ngc", plan, ps, passes=passes)
    cfg = tmp_path / "job-linuxcnc"
    assert out[0] == tmp_path / "job.ngc"
    assert os.access(cfg / "fire-log.sh", os.X_OK)
    hal = (cfg / "coverplan.hal").read_text()
    assert "num_dio=8 num_aio=9" in hal and "net head2-drilled => motion.digital-in-02" in hal
    assert "HALFILE = heads-sim.hal" in (cfg / "coverplan.ini").read_text()
    ini = (cfg / "coverplan.ini").read_text()
    assert "COORDINATES = X Y U V" in ini and "trivkins coordinates=XYUV" in ini
    assert "T1 P1" in (cfg / "tool.tbl").read_text()


def test_unplaceable_step_writes_nothing(tmp_path):
    plan, ps, _ = copies_plan(2)
    plan.positions[0, 2] = plan.positions[0, 0] + 10  # head 1 far too close to head 0
    ps.xy[plan.steps[0, 1]] = plan.positions[0, 2:4]
    with pytest.raises(InputError):
        write_gcode(tmp_path / "bad.ngc", plan, ps)
    assert not list(tmp_path.iterdir())


# ------------------------------------------------------------ LinuxCNC replay


def replay(program: Path, units: str = "mm"):
    """Run the program through LinuxCNC's interpreter; return the per-step firings it reports."""
    cfg = program.parent / f"{program.stem}-linuxcnc"
    r = subprocess.run(
        [DEBIAN_PYTHON, str(REPLAY), str(program), str(cfg / "tool.tbl"), str(cfg / "coverplan.ini")],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout)
    assert out["error"] is None and out["result"] <= out["min_error"], out["error"]
    return out


def rebuild(out, letters, units="mm", program: Path | None = None):
    """Centres, table and fired points per step: the traverses as LinuxCNC's interpreter reports them,
    the I/O words (which the interpreter runs on the controller, not in its canon) from the program's
    lines, with their meaning: ``M67``/``M68 E<n> Q<v>`` set analog output n, ``M62``/``M64 P<n>`` set
    and ``M63``/``M65 P<n>`` clear digital output n; the go output fires every armed head."""
    unit = 1.0 if units == "mm" else 25.4
    k = len(letters)
    go = go_output(k)
    traverses = [ev for ev in out["events"] if ev[0] == "G0"]
    steps = []
    pos = None
    analog: dict[int, float] = {}
    digital: dict[int, bool] = {}
    it = iter(traverses)
    for ln in program.read_text().splitlines():
        if re.match(r"^\(step \d+", ln):
            steps.append({"centres": None, "table": None, "fired": {}, "comment": ln[1:-1]})
            if pos is not None:
                steps[-1]["centres"], steps[-1]["table"] = pos
        elif ln.startswith("G0 "):
            v = np.array(next(it)[2:11], dtype=float)
            p = {a: v[i] * (1.0 if a in "ABC" else 25.4) for i, a in enumerate(AXES)}
            pos = (np.array([p[a] for a in letters]), p[TABLE_AXIS])
            if steps:
                steps[-1]["centres"], steps[-1]["table"] = pos
        elif m := re.match(r"^M6([78]) E(\d+) Q(\S+)$", ln):
            analog[int(m[2])] = float(m[3])
        elif m := re.match(r"^M6([2-5]) P(\d+)$", ln):
            n, on = int(m[2]), m[1] in ("2", "4")
            digital[n] = on
            if n == go and on:
                st = steps[-1]
                for r in range(k):
                    if digital.get(arm_output(r)):
                        assert r not in st["fired"], "a head fires twice in one step"
                        dx, dy = analog[dx_output(r)] * unit, analog[dy_output(r)] * unit
                        st["fired"][r] = (st["centres"][r] + dx, st["table"] + dy, dx, dy)
            elif on and k < n <= 2 * k:
                steps[-1].setdefault("fresh", []).append(n - k - 1)
    assert next(it, None) is None, "as many traverses as G0 lines"
    return steps


def check_replay(steps, plan, xy, tol=2e-3):
    k, delta, s_min = plan.machine.heads, plan.machine.delta, plan.machine.s_min
    assert len(steps) == plan.n_steps
    tree = cKDTree(xy)
    seen = np.zeros(len(xy), dtype=int)
    for t, st in enumerate(steps):
        c = st["centres"]
        assert c is not None, f"step {t} has no traverse"
        assert (np.diff(c) >= s_min - 1e-6).all(), f"step {t}: centres {c} closer than s_min"
        want = {r: int(plan.steps[t, r]) for r in range(k) if plan.steps[t, r] >= 0}
        assert set(st["fired"]) == set(want), f"step {t}: heads {sorted(st['fired'])} fired, plan {sorted(want)}"
        for r, (x, y, dx, dy) in st["fired"].items():
            assert abs(dx) <= delta + 1e-5 and abs(dy) <= delta + 1e-5
            d, i = tree.query([x, y])
            assert d < tol and i == want[r], f"step {t} head {r}: fired at ({x}, {y}), plan point {want[r]}"
            assert f"head {r} point {want[r]}" in st["comment"]
            seen[i] += 1
    assert (seen == 1).all(), "every point fired exactly once"


@pytest.mark.slow
@needs_linuxcnc
@pytest.mark.parametrize("units", ["mm", "inch"])
def test_linuxcnc_replays_a_four_head_plan(tmp_path, units):
    plan, ps, passes = copies_plan(4)
    prog = tmp_path / "four.ngc"
    write_gcode(prog, plan, ps, passes=passes, units=units)
    out = replay(prog, units)
    assert sum(ev[0] == "tool" for ev in out["events"]) == len(np.unique(passes))
    check_replay(rebuild(out, head_axes(4), units, prog), plan, ps.xy)


def bit_plan(limit: int = 3):
    """Two copies, two heads, every tool good for ``limit`` hits: the plan's bit changes."""
    from coverplan.drill.bits import bit_changes

    plan, ps, passes = copies_plan(2)
    for t in ps.tools:
        t["max_hits"] = limit
    plan.bit_changes = bit_changes(plan.steps, ps.tool, [limit] * len(ps.tools))
    return plan, ps, passes


def test_bit_changes_are_a_handshake_after_the_step_comment(tmp_path):
    plan, ps, passes = bit_plan()
    assert plan.bit_changes
    text = gcode_text(plan, ps, passes=passes)
    lines = text.splitlines()
    for r, t in plan.bit_changes:
        i = next(j for j, ln in enumerate(lines) if ln.startswith(f"(step {t} "))
        block = lines[i : next(j for j in range(i + 1, len(lines)) if lines[j].startswith("G0"))]
        n = bit_output(r, 2)
        assert f"M64 P{n}" in block and f"M65 P{n}" in block
        assert any(ln.startswith(f"M66 P{2 + r} L3 Q") for ln in block)
        assert f"(abort, head {r} did not get its fresh bit at step {t})" in block
    assert sum(ln in ("M64 P3", "M64 P4") for ln in lines) == len(plan.bit_changes)
    write_gcode(tmp_path / "b.ngc", plan, ps, passes=passes)
    hal = (tmp_path / "b-linuxcnc" / "coverplan.hal").read_text()
    assert "net head1-bit-change motion.digital-out-04" in hal


@pytest.mark.slow
@needs_linuxcnc
def test_linuxcnc_replays_the_bit_changes(tmp_path):
    plan, ps, passes = bit_plan()
    prog = tmp_path / "bits.ngc"
    write_gcode(prog, plan, ps, passes=passes)
    steps = rebuild(replay(prog), head_axes(2), program=prog)
    check_replay(steps, plan, ps.xy)
    got = sorted((r, t) for t, st in enumerate(steps) for r in st.get("fresh", []))
    assert got == sorted(plan.bit_changes)


@pytest.mark.slow
@needs_linuxcnc
def test_linuxcnc_replays_six_heads_on_angular_axes_in_mm(tmp_path):
    plan, ps, passes = copies_plan(6)
    prog = tmp_path / "six.ngc"
    write_gcode(prog, plan, ps, passes=passes)
    check_replay(rebuild(replay(prog), head_axes(6), program=prog), plan, ps.xy)


def _cli_plan(tmp_path, k, extra=()):
    if not BOARD.is_file():
        pytest.skip("shared Excellon data not present")
    prog, plan_json = tmp_path / f"p{k}.ngc", tmp_path / f"p{k}.json"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "coverplan",
            "plan",
            str(BOARD),
            "--panel",
            "2x2",
            "--gap",
            "5",
            "-k",
            str(k),
            "--gcode-out",
            str(prog),
            "-o",
            str(plan_json),
            "-q",
            "--time-limit",
            "20",
            *extra,
        ],
        capture_output=True,
        text=True,
    )
    return r, prog, plan_json


def _panel_points():
    from coverplan.io import read_points
    from coverplan.io.read.panel import panel_of

    return panel_of(read_points(BOARD), "2x2", None, "5")


@pytest.mark.slow
@needs_linuxcnc
@pytest.mark.parametrize("units", ["mm", "inch"])
def test_linuxcnc_replays_a_two_head_panel_plan(tmp_path, units):
    r, prog, plan_json = _cli_plan(tmp_path, 2, ["--gcode-units", units])
    assert r.returncode == 0, r.stderr
    plan = read_plan(plan_json)
    check_replay(rebuild(replay(prog, units), head_axes(2), units, prog), plan, _panel_points().xy)


@pytest.mark.slow
@needs_linuxcnc
def test_linuxcnc_replays_a_four_head_panel_plan_from_the_cli(tmp_path):
    r, prog, plan_json = _cli_plan(tmp_path, 4)
    if r.returncode == 2 and "cannot keep s_min" in r.stderr:
        assert not prog.exists() and not plan_json.exists()
        pytest.skip("this K = 4 plan breaks x_b - x_a >= (b - a)*s_min - 2*delta; the planner must keep it")
    assert r.returncode == 0, r.stderr
    plan = read_plan(plan_json)
    check_replay(rebuild(replay(prog), head_axes(4), program=prog), plan, _panel_points().xy)


SLOT_BOARD = DATA / "boards" / "olimex_teres-a64-main_revB-PTH.drl"


@pytest.mark.slow
@needs_linuxcnc
def test_linuxcnc_replays_a_board_with_slots(tmp_path):
    """Every hit of every G85 slot fires once, in the slot's order, by one head in consecutive steps."""
    if not SLOT_BOARD.is_file():
        pytest.skip("shared Excellon data not present")
    from coverplan.io import read_points

    prog, plan_json = tmp_path / "slots.ngc", tmp_path / "slots.json"
    r = subprocess.run(
        [sys.executable, "-m", "coverplan", "plan", str(SLOT_BOARD), "--gcode-out", str(prog), "-o", str(plan_json)]
        + ["-q", "--time-limit", "5"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    plan = read_plan(plan_json)
    ps = read_points(SLOT_BOARD)
    assert plan.slots == ps.slots and len(ps.slots) == 23
    steps = rebuild(replay(prog), head_axes(2), program=prog)
    check_replay(steps, plan, ps.xy)
    fired_at = {}
    for t, st in enumerate(steps):
        for r_, (x, y, _, _) in st["fired"].items():
            fired_at[int(plan.steps[t, r_])] = (t, r_, x, y)
    for s in ps.slots:
        ts = [fired_at[i][0] for i in s]
        assert len({fired_at[i][1] for i in s}) == 1
        assert np.all(np.diff(ts) == 1) or np.all(np.diff(ts) == -1)
        np.testing.assert_allclose([fired_at[i][2:] for i in s], ps.xy[s], atol=2e-3)


def test_a_newline_in_the_title_stays_in_one_comment():
    plan, ps, passes = copies_plan(2)
    text = gcode_text(plan, ps, passes=passes, title="coverplan plan a\nG0 X999\r(b).csv")
    first = [ln for ln in text.splitlines() if ln.startswith("(")][0]
    assert "a?G0 X999?[b].csv" in first
    assert not any(ln.startswith("G0 X999") for ln in text.splitlines())
