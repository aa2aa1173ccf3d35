"""Outputs of a plan (coverplan.io.write.outputs): steps CSV, per-head Excellon files (read back with gerbonara)."""

from __future__ import annotations

import csv
import re
import warnings

import numpy as np
import pytest
from conftest import DATA, assert_valid_plan

from coverplan import InputError, Machine, Plan
from coverplan.io import read_points
from coverplan.io.read.pointset import PointSet
from coverplan.io.write.outputs import tool_codes, write_excellon_heads, write_steps_csv

BOARDS = DATA / "excellon" / "boards"


# ---------------------------------------------------------------------------
# plans built by hand (valid by construction) and by the planner
# ---------------------------------------------------------------------------


def plan_k1(xy: np.ndarray, order=None) -> Plan:
    """K = 1: the points in ``order`` (default input order)."""
    order = np.arange(len(xy)) if order is None else np.asarray(order)
    return Plan(Machine(heads=1), len(xy), order.reshape(-1, 1), xy[order])


def plan_k2_alternating(xy: np.ndarray, order=None) -> Plan:
    """K = 2, one busy head per step (alternating), the idle one 1000 mm beside it."""
    n = len(xy)
    order = np.arange(n) if order is None else np.asarray(order)
    steps = np.full((n, 2), -1, dtype=np.int64)
    pos = np.zeros((n, 4))
    for t, p in enumerate(order):
        x, y = xy[p]
        if t % 2 == 0:
            steps[t, 0] = p
            pos[t] = [x, y, x + 1000.0, y]
        else:
            steps[t, 1] = p
            pos[t] = [x - 1000.0, y, x, y]
    return Plan(Machine(heads=2), n, steps, pos)


def pairs_board():
    """Points in pairs 120 mm apart (same y) plus two singletons; a K = 2 plan with both kinds of step."""
    rng = np.random.default_rng(3)
    left = np.column_stack([rng.uniform(0, 50, 6), rng.uniform(0, 40, 6)])
    right = left + [120.0, 0.0]
    lone = np.array([[10.0, 60.0], [170.0, 70.0]])
    xy = np.vstack([left, right, lone])  # 0..5 left, 6..11 right, 12, 13 singletons
    steps = [[i, i + 6] for i in range(6)] + [[12, -1], [-1, 13]]
    pos = [[*xy[i], *xy[i + 6]] for i in range(6)]
    pos += [[*xy[12], *(xy[12] + [200.0, 0.0])], [*(xy[13] - [200.0, 0.0]), *xy[13]]]
    return xy, Plan(Machine(heads=2), len(xy), steps, pos)


def planner_plan(xy: np.ndarray, k: int) -> Plan:
    """A plan from coverplan's planner; skips while its TSP engine is not there."""
    import coverplan
    import coverplan.tsp as tsp

    if not callable(getattr(tsp, "solve", None)):
        pytest.skip("coverplan.tsp.solve is not available yet: the planner cannot run")
    return coverplan.solve(xy, Machine(heads=k)).plan


# ---------------------------------------------------------------------------
# steps CSV
# ---------------------------------------------------------------------------


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.reader(fh))


def test_steps_csv_matches_plan(tmp_path):
    xy, plan = pairs_board()
    assert_valid_plan(xy, plan)
    passes = np.array([0, 0, 0, 1, 1, 1, 2, 2])
    out = tmp_path / "steps.csv"
    write_steps_csv(out, plan, xy, passes=passes, tools=["T01", "T02", "T03"])
    rows = read_csv(out)
    assert rows[0] == ["step", "pass", "tool", "x0", "y0", "point0", "x1", "y1", "point1"]
    body = rows[1:]
    assert len(body) == plan.n_steps
    for t, row in enumerate(body):
        assert int(row[0]) == t
        assert int(row[1]) == passes[t]
        assert row[2] == ["T01", "T02", "T03"][passes[t]]
        for r in range(2):
            x, y, p = row[3 + 3 * r : 6 + 3 * r]
            assert float(x) == pytest.approx(plan.positions[t, 2 * r], abs=1e-6)
            assert float(y) == pytest.approx(plan.positions[t, 2 * r + 1], abs=1e-6)
            want = plan.steps[t, r]
            assert p == ("" if want < 0 else str(want))
    # the idle head of the two singleton steps is empty, the busy one named
    assert body[6][5] == "12" and body[6][8] == ""
    assert body[7][5] == "" and body[7][8] == "13"


def test_steps_csv_tools_from_pointset(tmp_path):
    xy, plan = pairs_board()
    tool = np.zeros(len(xy), dtype=np.int64)
    tool[6] = 1  # step 0 mixes T01 and T05
    ps = PointSet(
        xy=xy,
        tool=tool,
        tools=[
            {"index": 0, "name": "T01", "diameter": 0.3, "plated": True},
            {"index": 1, "name": "T05", "diameter": 0.8, "plated": True},
        ],
    )
    out = tmp_path / "s.csv"
    write_steps_csv(out, plan, ps)
    rows = read_csv(out)[1:]
    assert rows[0][1] == "0" and rows[0][2] == "T01+T05"
    assert rows[1][2] == "T01"
    assert all(r[1] == "0" for r in rows)


def test_steps_csv_k1_real_board(tmp_path):
    ps = read_points(BOARDS / "ulx3s-NPTH.drl")
    order = np.arange(len(ps))[::-1]
    plan = plan_k1(ps.xy, order)
    out = tmp_path / "s.csv"
    write_steps_csv(out, plan, ps)
    rows = read_csv(out)
    assert rows[0] == ["step", "pass", "tool", "x0", "y0", "point0"]
    got = np.array([[float(r[3]), float(r[4])] for r in rows[1:]])
    assert [int(r[5]) for r in rows[1:]] == order.tolist()
    np.testing.assert_allclose(got, ps.xy[order], atol=1e-6)


def test_steps_csv_rejects_bad_passes(tmp_path):
    xy, plan = pairs_board()
    with pytest.raises(InputError, match="one pass index per step"):
        write_steps_csv(tmp_path / "s.csv", plan, xy, passes=[0, 1])
    with pytest.raises(InputError, match="passes"):
        write_steps_csv(tmp_path / "s.csv", plan, xy, passes=np.zeros(8, int) + 2, tools=["a"])
    with pytest.raises(InputError, match="points"):
        write_steps_csv(tmp_path / "s.csv", plan, xy[:-1])
    assert not (tmp_path / "s.csv").exists()


# ---------------------------------------------------------------------------
# Excellon per head, read back with gerbonara
# ---------------------------------------------------------------------------


def gerbonara_holes(path):
    """(xy mm, diameters mm, plated flags) of a drill file, in file order, read by gerbonara."""
    from gerbonara.excellon import ExcellonFile
    from gerbonara.graphic_objects import Flash
    from gerbonara.utils import MM

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        f = ExcellonFile.open(path)
    objs = list(f.objects)
    assert all(isinstance(o, Flash) for o in objs)
    xy = np.array([[MM(o.x, o.unit), MM(o.y, o.unit)] for o in objs], dtype=float).reshape(-1, 2)
    dia = np.array([MM(o.tool.diameter, o.tool.unit) for o in objs], dtype=float)
    plated = [o.tool.plated for o in objs]
    return xy, dia, plated


def check_heads(files, plan, ps):
    """Every head's file holds its holes, in processing order, with their tools."""
    assert [f.name for f in files] == [f"head{r}.drl" for r in range(plan.machine.heads)]
    total = 0
    for r, f in enumerate(files):
        want = plan.steps[plan.steps[:, r] >= 0, r]
        xy, dia, plated = gerbonara_holes(f)
        assert xy.shape == (len(want), 2)
        np.testing.assert_allclose(xy, ps.xy[want], atol=1e-3)
        want_dia = np.array([ps.tools[ps.tool[p]]["diameter"] for p in want], dtype=float)
        np.testing.assert_allclose(dia, want_dia, atol=1e-3)
        for p, pl in zip(want, plated, strict=True):
            known = ps.tools[ps.tool[p]]["plated"]
            if known is not None:
                assert pl == known
        # one tool change exactly where the tool changes
        text = f.read_text()
        body = text.split("\n%\n", 1)[1]
        changes = len(re.findall(r"^T\d+$", body, re.MULTILINE))
        seq = ps.tool[want]
        assert changes == (int((np.diff(seq) != 0).sum()) + 1 if len(seq) else 0)
        assert text.startswith("M48\n") and text.rstrip().endswith("M30")
        assert f"head {r} of {plan.machine.heads}" in text
        assert f"K={plan.machine.heads}" in text and "delta=" in text and "s_min=" in text
        assert f"{plan.n_steps} steps" in text and "travel" in text
        assert "METRIC" in text
        total += len(want)
    assert total == len(ps)


@pytest.mark.parametrize(
    "board", ["ulx3s-PTH.drl", "olimex_a64-olinuxino_revG-NPTH.drl", "minnowmax_revA1-NCDRILL.drl"]
)
@pytest.mark.parametrize("k", [1, 2])
def test_excellon_heads_hand_plans_real_boards(tmp_path, board, k):
    ps = read_points(BOARDS / board)
    order = np.random.default_rng(7).permutation(len(ps))
    plan = plan_k1(ps.xy, order) if k == 1 else plan_k2_alternating(ps.xy, order)
    assert_valid_plan(ps.xy, plan)
    files = write_excellon_heads(tmp_path / "out" / "nested", plan, ps, machine_name="test-rig")
    check_heads(files, plan, ps)
    assert "test-rig" in files[0].read_text()


@pytest.mark.parametrize("k", [1, 2])
def test_excellon_heads_planner_real_board(tmp_path, k):
    ps = read_points(BOARDS / "ulx3s-PTH.drl")
    plan = planner_plan(ps.xy, k)
    assert_valid_plan(ps.xy, plan)
    files = write_excellon_heads(tmp_path, plan, ps)
    check_heads(files, plan, ps)


def test_excellon_k1_is_a_reordered_drill_file_readable_by_coverplan(tmp_path):
    ps = read_points(BOARDS / "ulx3s-NPTH.drl")
    order = np.arange(len(ps))[::-1]
    (f,) = write_excellon_heads(tmp_path, plan_k1(ps.xy, order), ps)
    back = read_points(f)
    np.testing.assert_allclose(back.xy, ps.xy[order], atol=1e-3)
    assert back.meta["units"] in ("mm", "metric")
    assert len(back.tools) == len({ps.tool[i] for i in range(len(ps))})


def test_excellon_tools_plating_and_unknown_diameter(tmp_path):
    xy = np.array([[0.0, 0.0], [1.0, 0.5], [2.0, 1.0], [3.0, 1.5], [4.0, 0.0]])
    tools = [
        {"index": 0, "name": "T07", "diameter": 0.8, "plated": True},
        {"index": 1, "name": "T02", "diameter": 3.2, "plated": False},
        {"index": 2, "name": "T09", "diameter": 1.1, "plated": True},
    ]
    ps = PointSet(xy=xy, tool=np.array([0, 1, 0, 2, 1]), tools=tools)
    plan = plan_k1(xy, [1, 4, 0, 2, 3])
    (f,) = write_excellon_heads(tmp_path, plan, ps, passes=[0, 0, 1, 1, 2])
    check_heads([f], plan, ps)
    text = f.read_text()
    assert re.search(r"^T07C0\.8000$", text, re.M) and re.search(r"^T02C3\.2000$", text, re.M)
    assert text.count("; pass ") == 3
    # duplicate numbers are renumbered 1..n
    assert tool_codes([{"name": "T1"}, {"name": "T01"}]) == [1, 2]
    assert tool_codes(tools) == [7, 2, 9]
    ps2 = PointSet(
        xy=xy[:2], tool=np.array([0, 0]), tools=[{"index": 0, "name": "T01", "diameter": None, "plated": None}]
    )
    (f2,) = write_excellon_heads(tmp_path / "b", plan_k1(xy[:2]), ps2)
    got, _, _ = gerbonara_holes(f2)
    np.testing.assert_allclose(got, xy[:2], atol=1e-3)
    assert "diameter unknown" in f2.read_text()


def test_excellon_empty_head_and_errors(tmp_path):
    xy, plan = pairs_board()
    ps = PointSet(
        xy=xy,
        tool=np.zeros(len(xy), dtype=np.int64),
        tools=[{"index": 0, "name": "T01", "diameter": 0.5, "plated": None}],
    )
    n = len(xy)
    only0 = Plan(
        Machine(heads=2), n, np.column_stack([np.arange(n), np.full(n, -1)]), np.column_stack([xy, xy + [1000.0, 0.0]])
    )
    assert_valid_plan(xy, only0)
    files = write_excellon_heads(tmp_path, only0, ps)
    xy1, _, _ = gerbonara_holes(files[1])
    assert xy1.shape == (0, 2)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(InputError, match="not a directory"):
        write_excellon_heads(blocker, plan, ps)
    with pytest.raises(InputError, match="points"):
        write_excellon_heads(tmp_path, plan, PointSet(xy=xy[:3], tool=np.zeros(3, int), tools=ps.tools))


def test_points_csv_and_head_programs_of_a_plan_with_slots(tmp_path):
    import subprocess
    import sys

    from conftest import VERIFY_SCRIPT
    from excellon_cases import kicad_with_ovals

    from coverplan.io.write.outputs import write_outputs
    from coverplan.planner import solve

    drl = tmp_path / "b.drl"
    drl.write_text(kicad_with_ovals())
    ps = read_points(drl)
    result = solve(ps, time_limit=2)
    written = write_outputs(
        result, plan_json=tmp_path / "p.json", points_csv=tmp_path / "pts.csv", excellon_dir=tmp_path / "heads"
    )
    assert tmp_path / "pts.csv" in written
    np.testing.assert_array_equal(np.loadtxt(tmp_path / "pts.csv", delimiter=",", skiprows=1), ps.xy)
    v = subprocess.run([sys.executable, str(VERIFY_SCRIPT), str(tmp_path / "pts.csv"), str(tmp_path / "p.json")])
    assert v.returncode == 0
    text = "".join((tmp_path / "heads" / f"head{r}.drl").read_text() for r in range(2))
    assert text.count("; slot: ") == len(ps.slots) == 2
    with pytest.raises(InputError, match="is the input"):
        write_outputs(result, points_csv=drl, inputs=[drl], force=True)


# ---------------------------------------------------------------- the one target check


def _targets(tmp_path, **kw):
    from coverplan.io.write.outputs import output_targets

    return output_targets(heads=2, **kw)


def test_linuxcnc_configuration_is_checked_against_inputs(tmp_path):
    cfg = tmp_path / "g-linuxcnc"
    cfg.mkdir()
    ini = cfg / "coverplan.ini"
    ini.write_text("an input the user keeps here\n")
    with pytest.raises(InputError, match="is the input"):
        _targets(tmp_path, gcode=tmp_path / "g.ngc", inputs=[ini], force=True)
    assert ini.read_text() == "an input the user keeps here\n"


@pytest.mark.parametrize("other", ["steps_csv", "html", "plan_json"])
def test_linuxcnc_configuration_is_distinct_from_other_outputs(tmp_path, other):
    name = {"steps_csv": "coverplan.ini", "html": "logger.hal", "plan_json": "tool.tbl"}[other]
    with pytest.raises(InputError, match="two outputs"):
        _targets(tmp_path, gcode=tmp_path / "g.ngc", **{other: tmp_path / "g-linuxcnc" / name}, create_folders=True)


def test_linuxcnc_configuration_files_need_force(tmp_path):
    (tmp_path / "g-linuxcnc").mkdir()
    (tmp_path / "g-linuxcnc" / "tool.tbl").write_text("T1 P1\n")
    with pytest.raises(InputError, match="exists already"):
        _targets(tmp_path, gcode=tmp_path / "g.ngc")
    _targets(tmp_path, gcode=tmp_path / "g.ngc", force=True)


def test_special_files_are_never_replaced(tmp_path):
    import os

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="not a regular file"):
        _targets(tmp_path, plan_json=fifo, force=True)
    with pytest.raises(InputError, match="not a regular file"):
        _targets(tmp_path, plan_json="/dev/null", force=True)


def test_tsp_tour_never_replaces_the_instance(tmp_path):
    from coverplan.io.write.tour import run_tsp_command

    inst = tmp_path / "a.tsp"
    inst.write_text(
        "NAME : a\nTYPE : TSP\nDIMENSION : 5\nEDGE_WEIGHT_TYPE : MAX_2D\nNODE_COORD_SECTION\n"
        + "".join(f"{i + 1} {i * 3.0} {i % 2}\n" for i in range(5))
        + "EOF\n"
    )
    before = inst.read_text()
    with pytest.raises(InputError, match="is the input"):
        run_tsp_command(inst, output=inst, force=True)
    assert inst.read_text() == before
