"""Several files of one job in one call (coverplan.io.read.combine): the points file by file, each file its
own group of tool passes in the order given or equal drill sizes merged, the plan's record of the files,
verify reading them all again, and units that conflict."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import DATA, assert_valid_plan

import coverplan
from coverplan import InputError
from coverplan.io import combine
from coverplan.io.read.pointset import PointSet
from coverplan.planner import tool_passes

BOARDS = DATA / "excellon" / "boards"
PTH = BOARDS / "olimex_a64-olinuxino_revG-PTH.drl"
NPTH = BOARDS / "olimex_a64-olinuxino_revG-NPTH.drl"


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "coverplan", *map(str, args)], capture_output=True, text=True)


def _tool_changes(program) -> int:
    """The program's tool changes: its ``T<n> M6`` lines (the handshake's M62-M68 words are not M6)."""
    return sum(line.endswith(" M6") for line in program.read_text().splitlines())


def _said(text: str) -> str:
    """The summary table's text with its borders and line wrapping taken out."""
    return " ".join(text.replace("│", " ").split())


def _set(name, xy, dias, tool, plated):
    tools = [{"index": i, "name": f"T{i + 1:02d}", "diameter": d, "plated": plated} for i, d in enumerate(dias)]
    return PointSet(xy=np.array(xy, float), tool=np.array(tool), tools=tools, source=name, fmt="excellon")


def _two():
    a = _set("a.drl", [[0, 0], [1, 0], [2, 0]], [0.8, 0.3], [0, 1, 0], True)
    b = _set("b.drl", [[5, 5], [6, 5]], [0.3, 3.0], [1, 0], False)
    return a, b


def test_combine_keeps_each_file_its_points_and_passes_in_order():
    a, b = _two()
    c = combine([a, b])
    assert c.xy.tolist() == a.xy.tolist() + b.xy.tolist()
    files = c.meta["files"]
    assert [(f["path"], f["first"], f["stop"], f["points"]) for f in files] == [("a.drl", 0, 3, 3), ("b.drl", 3, 5, 2)]
    assert [c.tools[t]["diameter"] for t in c.tool] == [0.8, 0.3, 0.8, 3.0, 0.3]
    passes, names = tool_passes(c)
    # a's passes first (0.3 then 0.8), then b's (0.3 then 3.0): the files in the order given
    assert passes.tolist() == [1, 0, 1, 3, 2]
    assert names == ["a.drl:T02", "a.drl:T01", "b.drl:T01", "b.drl:T02"]


def test_merge_files_makes_one_pass_per_drill_size():
    a, b = _two()
    c = combine([a, b], merge_files=True)
    assert len(c.tools) == 3 and c.meta["merge_files"]
    passes, _ = tool_passes(c)
    assert passes.tolist() == [1, 0, 1, 2, 0]  # 0.3 mm of both files together, then 0.8, then 3.0
    merged = c.tools[c.tool[1]]
    assert merged["files"] == [0, 1] and merged["plated"] is None  # plated in a, not in b


def test_a_list_of_point_sets_is_one_plan():
    a, b = _two()
    plan = coverplan.solve([a, b], coverplan.Machine(2, 2, 3)).plan
    c = combine([a, b])
    assert_valid_plan(c.xy, plan)
    assert [f["points"] for f in plan.input["files"]] == [3, 2]
    first_b = min(i for i, p in enumerate(plan.step_pass) if p >= 2)
    assert all(p >= 2 for p in plan.step_pass[first_b:])  # b's steps after all of a's


def test_combine_offsets_each_files_slots_and_a_transform_keeps_them():
    from coverplan.io.read.transform import Transform, apply_transform

    a, b = _two()
    a.slots, b.slots = [[0, 2]], [[1, 0]]
    c = combine([a, b])
    assert c.slots == [[0, 2], [4, 3]]  # b's slot hits are b's points 1 and 0: 3 + 1, 3 + 0
    assert c.xy[c.slots[1]].tolist() == [[6, 5], [5, 5]]
    t = apply_transform(c, Transform.compose(rotate=90.0))
    assert t.slots == c.slots


def test_combine_refuses_what_it_cannot_join():
    a, b = _two()
    with pytest.raises(InputError):
        combine([])
    with pytest.raises(InputError, match="combined already"):
        combine([combine([a, b]), a])


def test_read_points_of_several_files_reads_each_in_its_own_units(tmp_path):
    inch = tmp_path / "inch.drl"
    mm = tmp_path / "mm.drl"
    inch.write_text("M48\nINCH,TZ\nT1C0.0315\n%\nG90\nG05\nT1\nX1.0Y1.0\nX2.0Y1.0\nM30\n")
    mm.write_text("M48\nMETRIC,TZ\nT1C3.0\n%\nG90\nG05\nT1\nX10.0Y30.0\nM30\n")
    ps = coverplan.read_points([inch, mm])
    assert ps.xy.tolist() == [[25.4, 25.4], [50.8, 25.4], [10.0, 30.0]]
    assert [f["units"] for f in ps.meta["files"]] == ["inch", "mm"]
    with pytest.raises(InputError, match="states inch but --units mm"):
        coverplan.read_points([inch, mm], units="mm")
    r = _cli("plan", inch, mm, "--units", "mm", "-o", tmp_path / "p.json")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "states inch" in r.stderr
    assert not (tmp_path / "p.json").exists()
    r = _cli("plan", inch, inch, "-o", tmp_path / "p.json")
    assert r.returncode == 2 and "twice" in r.stderr


@pytest.fixture(scope="module")
def pth_npth(tmp_path_factory):
    d = tmp_path_factory.mktemp("pth_npth")
    out = {}
    for merge in (False, True):
        plan = d / f"plan{int(merge)}.json"
        args = ["plan", PTH, NPTH, "-o", plan, "--time-limit", "10", "--gcode-out", d / f"p{int(merge)}.ngc"]
        args += ["--excellon-out", d / f"heads{int(merge)}"] + (["--merge-files"] if merge else [])
        r = _cli(*args)
        assert r.returncode == 0, r.stderr
        out[merge] = (plan, json.loads(plan.read_text()), r, d / f"p{int(merge)}.ngc")
    return out


@pytest.mark.slow
def test_pth_and_npth_of_one_board_are_one_plan_and_one_program(pth_npth):
    plan, raw, r, prog = pth_npth[False]
    pth, npth = coverplan.read_points(PTH), coverplan.read_points(NPTH)
    xy = np.concatenate([pth.xy, npth.xy])
    assert_valid_plan(xy, raw)
    files = raw["input"]["files"]
    assert [(f["first"], f["stop"], f["units"], f["format"]) for f in files] == [
        (0, len(pth), "inch", "excellon"),
        (len(pth), len(pth) + len(npth), "inch", "excellon"),
    ]
    assert "each file its own tool passes, in this order" in _said(r.stdout)
    # every PTH pass before every NPTH pass; within a file the drills smallest first
    names = raw["pass_tools"]
    assert [n.split(":")[0] for n in names] == [PTH.name] * len(pth.tools) + [NPTH.name] * len(npth.tools)
    steps = np.asarray(raw["steps"]).reshape(-1, 2)
    file_of = np.where(np.arange(len(xy)) < len(pth), 0, 1)
    step_file = [max(file_of[p] for p in row if p >= 0) for row in steps]
    assert step_file == sorted(step_file) and min(file_of[p] for p in steps[-1] if p >= 0) == 1
    assert _tool_changes(prog) == len(pth.tools) + len(npth.tools)  # one program, every tool
    v = _cli("verify", PTH, NPTH, plan)
    assert v.returncode == 0 and v.stdout.startswith("ok"), v.stdout + v.stderr
    v = _cli("verify", PTH, plan)
    assert v.returncode == 2 and "2 files, 1 given" in v.stderr


@pytest.mark.slow
def test_merge_files_drills_equal_sizes_of_both_files_together(pth_npth):
    plan, raw, r, prog = pth_npth[True]
    pth, npth = coverplan.read_points(PTH), coverplan.read_points(NPTH)
    assert_valid_plan(np.concatenate([pth.xy, npth.xy]), raw)
    sizes = {round(t["diameter"], 3) for t in pth.tools} | {round(t["diameter"], 3) for t in npth.tools}
    assert len(raw["pass_tools"]) == len(sizes) < len(pth.tools) + len(npth.tools)
    assert raw["input"]["merge_files"] and "merged across the files" in _said(r.stdout)
    assert _tool_changes(prog) == len(sizes)
    v = _cli("verify", PTH, NPTH, plan)
    assert v.returncode == 0, v.stdout + v.stderr


def test_slots_of_several_files_are_drilled_and_verified_with_their_cusp(tmp_path):
    """A board's PTH file with G85 slots and its NPTH file in one call, at a cusp of its own: every slot is one
    head's run of the combined plan, and verify reads both files again with the cusp the plan records."""
    pth = BOARDS / "olimex_teres-a64-main_revB-PTH.drl"
    npth = BOARDS / "olimex_teres-a64-main_revB-NPTH.drl"
    out, pts = tmp_path / "p.json", tmp_path / "points.csv"
    r = _cli("plan", pth, npth, "--slot-cusp", "0.02", "-o", out, "--points-out", pts, "--time-limit", "5")
    assert r.returncode == 0, r.stderr
    d = json.loads(out.read_text())
    want = coverplan.read_points([pth, npth], slot_cusp=0.02)
    assert d["input"]["slot_cusp"] == 0.02 and want.slots and d["slots"] == want.slots
    assert d["n_points"] == len(want) < len(coverplan.read_points([pth, npth]))  # a deeper cusp: fewer hits
    assert_valid_plan(want.xy, d)
    v = _cli("verify", pth, npth, out)
    assert v.returncode == 0, v.stdout + v.stderr
