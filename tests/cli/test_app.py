"""The command line: plan / verify / demo, exit codes, no half-written files."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import VERIFY_SCRIPT

from coverplan.io import write_points_csv


def run(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "coverplan.cli.app", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=600,
    )


def contract_verify(points_csv, plan_json):
    return subprocess.run(
        [sys.executable, str(VERIFY_SCRIPT), str(points_csv), str(plan_json)],
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.fixture
def csv_points(tmp_path):
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(0, 300, 400), rng.uniform(0, 200, 400)])
    path = tmp_path / "pts.csv"
    write_points_csv(path, pts)
    return path


@pytest.mark.parametrize("k", [1, 2, 3, 4, 6, 8])
def test_plan_then_both_verifiers(tmp_path, csv_points, k):
    out = tmp_path / f"plan{k}.json"
    png = tmp_path / f"plan{k}.png"
    r = run("plan", csv_points, "-o", out, "--heads", k, "--baseline", "--plot", png, "--quiet")
    assert r.returncode == 0, r.stderr
    d = json.loads(out.read_text())
    assert d["machine"]["robots"] == k and d["n_points"] == 400
    assert d["metrics"]["single_robot_travel"] > 0 and d["metrics"]["gain"] > 0
    assert set(d["timings"]) >= {"read", "split", "order", "insert", "baseline"}
    if k == 2:
        assert {"method", "pairs", "singletons"} <= set(d["split"])
    assert png.stat().st_size > 10_000
    v = contract_verify(csv_points, out)
    assert v.returncode == 0, v.stdout
    r = run("verify", csv_points, out)
    assert r.returncode == 0 and r.stdout.startswith("ok"), r.stdout + r.stderr


def test_verify_catches_a_tampered_plan(tmp_path, csv_points):
    out = tmp_path / "plan.json"
    assert run("plan", csv_points, "-o", out, "-q").returncode == 0
    d = json.loads(out.read_text())
    d["steps"][0], d["steps"][1] = d["steps"][1], d["steps"][0]  # positions no longer match
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(d))
    r = run("verify", csv_points, bad)
    assert r.returncode == 1 and "FAIL" in r.stdout
    assert contract_verify(csv_points, bad).returncode == 1


def test_tsplib_input_with_fit(tmp_path, data_dir):
    out = tmp_path / "p.json"
    r = run("plan", data_dir / "tsplib" / "pcb442.tsp", "-o", out, "--fit", "450", "-q")
    assert r.returncode == 0, r.stderr
    d = json.loads(out.read_text())
    assert d["n_points"] == 442 and d["input"]["fit"] == 450
    assert run("verify", data_dir / "tsplib" / "pcb442.tsp", out).returncode == 0


def test_summary_and_progress_are_printed(tmp_path, csv_points):
    r = run("plan", csv_points, "-o", tmp_path / "p.json", "--baseline")
    assert r.returncode == 0
    assert "gain" in r.stdout and "steps" in r.stdout


BAD_INPUTS = {
    "empty.csv": (b"", "no points"),
    "header_only.csv": (b"x,y\n", "no points"),
    "text.csv": (b"x,y\n1,2\n3,abc\n", "text.csv:3:"),
    "nan.csv": (b"1,2\nnan,3\n", "nan.csv:2:"),
    "inf.csv": (b"1,2\n4,inf\n", "inf.csv:2:"),
    "one_column.csv": (b"1\n2\n3\n", "column"),
    "bad_header.tsp": (b"NAME : x\nTYPE : TSP\nDIMENSION : 2\nEDGE_WEIGHT_TYPE : EXPLICIT\nEOF\n", "EDGE_WEIGHT_TYPE"),
}


@pytest.mark.parametrize("name", sorted(BAD_INPUTS))
def test_bad_input_exit_2_one_line_no_file(tmp_path, name):
    data, needle = BAD_INPUTS[name]
    src = tmp_path / name
    src.write_bytes(data)
    out = tmp_path / "plan.json"
    r = run("plan", src, "-o", out, "-q")
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("coverplan: error:"), r.stderr
    assert name in lines[0] and needle.lower() in lines[0].lower(), lines[0]
    assert "Traceback" not in r.stderr
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == [name]  # no temp files either


def test_unreadable_path_and_bad_options(tmp_path, csv_points):
    out = tmp_path / "plan.json"
    for args in (
        ["plan", tmp_path / "missing.csv", "-o", out],
        ["plan", tmp_path, "-o", out],
        ["plan", csv_points, "-o", out, "--delta", "0"],
        ["plan", csv_points, "-o", out, "--s-min", "-1"],
        ["plan", csv_points, "-o", out, "--heads", "0"],
        ["plan", csv_points, "-o", out, "--time-limit", "0"],
        ["plan", csv_points, "-o", out, "--heads", "3", "--split", "exact"],
        ["plan", csv_points, "-o", tmp_path / "nodir" / "p.json"],
    ):
        r = run(*args, "-q")
        assert r.returncode == 2, (args, r.stderr)
        assert r.stderr.startswith("coverplan: error:") and "Traceback" not in r.stderr
        assert not out.exists()


def test_existing_output_needs_force(tmp_path, csv_points):
    out = tmp_path / "plan.json"
    out.write_text("keep me")
    r = run("plan", csv_points, "-o", out, "-q")
    assert r.returncode == 2 and "--force" in r.stderr
    assert out.read_text() == "keep me"
    assert run("plan", csv_points, "-o", out, "-q", "--force").returncode == 0
    assert json.loads(out.read_text())["format"] == "coverplan-plan/1"


def test_demo(tmp_path):
    r = run("demo", "--out", tmp_path / "demo")
    assert r.returncode == 0, r.stderr
    d = tmp_path / "demo"
    assert (d / "plan.png").stat().st_size > 10_000
    v = contract_verify(d / "points.csv", d / "plan.json")
    assert v.returncode == 0, v.stdout
    plan = json.loads((d / "plan.json").read_text())
    assert plan["n_points"] == 3038 and plan["metrics"]["gain"] > 1.2
    assert "gain" in r.stdout
    assert Path(d / "points.csv").read_text().splitlines()[0] == "x,y"


def test_excellon_panel_tools_and_outputs(tmp_path, data_dir):
    board = data_dir / "excellon" / "boards" / "olimex_a64-olinuxino_revG-PTH.drl"
    out = tmp_path / "plan.json"
    r = run(
        "plan",
        board,
        "-o",
        out,
        "--panel",
        "2x2",
        "--gap",
        "5",
        "--steps-csv",
        tmp_path / "steps.csv",
        "--excellon-out",
        tmp_path / "heads",
        "--html",
        tmp_path / "view.html",
        "-q",
        "--split",
        "greedy",
    )
    assert r.returncode == 0, r.stderr
    d = json.loads(out.read_text())
    assert d["n_points"] == 4 * (1248 + 112)  # each board's holes and the hits of its 13 slots
    assert len(d["slots"]) == 4 * 13
    sp = d["step_pass"]
    assert len(sp) == len(d["steps"]) and sp == sorted(sp) and len(d["pass_tools"]) == len(set(sp)) > 1
    rows = (tmp_path / "steps.csv").read_text().splitlines()
    assert len(rows) == len(d["steps"]) + 1 and rows[0].startswith("step,pass,tool,x0,y0,point0")
    assert sorted(p.name for p in (tmp_path / "heads").iterdir()) == ["head0.drl", "head1.drl"]
    assert (tmp_path / "view.html").stat().st_size > 10_000
    assert run("verify", board, out).returncode == 0  # verify re-reads the panel the plan records
    merged = tmp_path / "merged.json"
    assert run("plan", board, "-o", merged, "--tools", "merge", "-q", "--split", "greedy").returncode == 0
    assert "step_pass" not in json.loads(merged.read_text())


def test_pitch_without_panel_is_an_error(tmp_path, csv_points):
    r = run("plan", csv_points, "-o", tmp_path / "p.json", "--pitch", "10,10", "-q")
    assert r.returncode == 2 and "--panel" in r.stderr


def test_tsp_command_writes_a_tour(tmp_path, data_dir):
    tour = tmp_path / "t.tour"
    r = run("tsp", data_dir / "tsp" / "pla_r1k_4d.tsp", "-o", tour, "--time-limit", "1")
    assert r.returncode == 0, r.stderr
    assert "nodes 492" in r.stdout
    lines = tour.read_text().split("TOUR_SECTION")[1].split()
    ids = [int(x) for x in lines if x.lstrip("-").isdigit()]
    assert ids[-1] == -1 and sorted(ids[:-1]) == list(range(1, 493))
    assert run("tsp", data_dir / "tsp" / "pla_r1k_4d.tsp", "-o", tour).returncode == 2  # exists: needs --force


def test_machine_time_metrics_objective_and_motion_check(tmp_path, data_dir):
    src = data_dir / "tsplib" / "pcb442.tsp"
    out = tmp_path / "p.json"
    r = run(
        "plan",
        src,
        "--fit",
        "450",
        "-o",
        out,
        "--baseline",
        "--kinematics",
        "laser",
        "--objective",
        "time",
        "-q",
        "--steps-csv",
        tmp_path / "steps.csv",
        "--plot",
        tmp_path / "gantt.png",
    )
    assert r.returncode == 0, r.stderr
    t = json.loads(out.read_text())["metrics"]["time"]
    assert 0 < t["overlapped"] <= t["synchronous"] and t["single_head"] > t["synchronous"]
    rows = [ln.split(",") for ln in (tmp_path / "steps.csv").read_text().splitlines()]
    assert rows[0][3:5] == ["start", "end"]
    ends = [float(r[4]) for r in rows[1:]]
    # overlapped: a step of one head may end before the previous step of the other head does
    assert abs(max(ends) - t["overlapped"]) < 1e-3 * t["overlapped"] + 1e-6
    assert (tmp_path / "gantt.png").stat().st_size > 10_000
    r = run("verify", src, out, "--kinematics", "mechanical")
    assert r.returncode == 0 and "motion=ok" in r.stdout, r.stdout + r.stderr
    r = run("plan", src, "--fit", "450", "-o", tmp_path / "q.json", "--objective", "time", "-q")
    assert r.returncode == 2 and "--kinematics" in r.stderr


def test_sweep_serial(tmp_path, data_dir):
    out = tmp_path / "sweep"
    sweep = ["sweep", data_dir / "tsplib" / "pcb442.tsp", "--fit", "450", "--heads", "1,2", "--s-min", "80,96"]
    sweep += ["--out", out, "--split", "greedy", "--serial", "-q"]
    r = run(*sweep)
    assert r.returncode == 0, r.stderr
    rows = (out / "results.csv").read_text().splitlines()
    assert len(rows) == 1 + 4
    r = run(*sweep)
    assert "0 run now, 4 stored before" in r.stdout
    assert run("sweep", tmp_path / "missing.csv", "--out", out, "--heads", "x", "-q").returncode == 2


def _names(folder):
    return sorted(p.name for p in folder.iterdir())


def test_outputs_are_checked_before_any_work(tmp_path, csv_points):
    heads = tmp_path / "heads"
    heads.mkdir()
    (heads / "head0.drl").write_text("keep me\n")
    r = run("plan", csv_points, "-o", tmp_path / "p.json", "--excellon-out", heads)
    assert r.returncode == 2 and "head0.drl" in r.stderr and "--force" in r.stderr
    assert (heads / "head0.drl").read_text() == "keep me\n" and not (tmp_path / "p.json").exists()
    r = run("plan", csv_points, "-o", tmp_path / "k.json", "--html", tmp_path / "k.json")
    assert r.returncode == 2 and "two outputs" in r.stderr and not (tmp_path / "k.json").exists()
    before = csv_points.read_bytes()
    r = run("plan", csv_points, "-o", csv_points, "--force")
    assert r.returncode == 2 and "is the input" in r.stderr and csv_points.read_bytes() == before
    r = run("plan", csv_points, "-o", tmp_path / "q.json", "--plot", tmp_path / "q.gif")
    assert r.returncode == 2 and ".png" in r.stderr and not (tmp_path / "q.json").exists()
    r = run("plan", csv_points, "-o", "")
    assert r.returncode == 2 and "file name" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_unwritable_picture_folder_leaves_nothing(tmp_path, csv_points):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        r = run("plan", csv_points, "-o", tmp_path / "p.json", "--plot", ro / "p.png")
        assert r.returncode == 2 and "not writable" in r.stderr
        assert not (tmp_path / "p.json").exists()
    finally:
        ro.chmod(0o755)


def test_a_failing_output_leaves_none_of_the_run(tmp_path, csv_points, monkeypatch):
    # all outputs committed together: a failure while writing any of them leaves none, and old files intact
    import numpy as np

    import coverplan
    from coverplan.io import read_points
    from coverplan.io.write import files

    ps = read_points(csv_points)
    result = coverplan.solve(ps, coverplan.Machine(2))
    (tmp_path / "old.json").write_text("old\n")
    real_open = open
    calls = {"n": 0}

    def failing_open(path, mode="r", *a, **kw):
        if "w" in mode and ".coverplan-" in str(path):
            calls["n"] += 1
            if calls["n"] == 3:
                raise OSError(28, "No space left on device")
        return real_open(path, mode, *a, **kw)

    monkeypatch.setattr(files, "open", failing_open, raising=False)
    with pytest.raises(coverplan.InputError, match="No space left"):
        coverplan.write_outputs(
            result, plan_json=tmp_path / "old.json", steps_csv=tmp_path / "s.csv", html=tmp_path / "v.html", force=True
        )
    assert _names(tmp_path) == ["old.json", "pts.csv"]
    assert (tmp_path / "old.json").read_text() == "old\n"
    monkeypatch.undo()
    written = coverplan.write_outputs(
        result,
        plan_json=tmp_path / "old.json",
        steps_csv=tmp_path / "s.csv",
        excellon_dir=tmp_path / "heads",
        force=True,
    )
    assert [w.name for w in written] == ["old.json", "s.csv", "head0.drl", "head1.drl"]
    assert np.isclose(coverplan.read_plan(tmp_path / "old.json").travel, result.plan.travel)


def test_stale_temporaries_of_a_killed_run_are_removed(tmp_path, csv_points):
    import subprocess as sp

    dead = sp.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    stale = tmp_path / f".p.json.coverplan-{int(dead.stdout)}.tmp"
    stale.write_text("half")
    r = run("plan", csv_points, "-o", tmp_path / "p.json", "-q")
    assert r.returncode == 0 and not stale.exists() and (tmp_path / "p.json").exists()


SLOT_BOARDS = [
    "olimex_teres-a64-main_revB-PTH.drl",
    "olimex_a64-olinuxino_revG-PTH.drl",
    "olimex_stm32mp157-olinuxino-lime2_revB1-PTH.drl",
    "opencellular_power-unit_revA-PTH.drl",
]


def _read_back_heads(folder, k):
    """Every hit of the heads' Excellon programs as gerbonara reads them, mm, per head in order."""
    from gerbonara import ExcellonFile
    from gerbonara.graphic_objects import Flash
    from gerbonara.utils import MM

    out = []
    for r in range(k):
        f = ExcellonFile.open(folder / f"head{r}.drl")
        assert not [o for o in f.objects if not isinstance(o, Flash)]
        out.append(np.array([(MM(o.x, o.unit), MM(o.y, o.unit)) for o in f.objects]).reshape(-1, 2))
    return out


@pytest.mark.parametrize("name", SLOT_BOARDS)
def test_boards_with_slots_drill_every_hole_and_hit(tmp_path, data_dir, name):
    from scipy.spatial import cKDTree

    from coverplan.io import read_points

    board = data_dir / "excellon" / "boards" / name
    out, pts, heads = tmp_path / "plan.json", tmp_path / "points.csv", tmp_path / "heads"
    r = run("plan", board, "-o", out, "--points-out", pts, "--excellon-out", heads, "--time-limit", "5")
    assert r.returncode == 0, r.stderr
    assert "left out" not in r.stderr + r.stdout and "slots" in r.stdout
    d = json.loads(out.read_text())
    ps = read_points(board)
    assert d["n_points"] == len(ps) and d["slots"] == ps.slots and len(ps.slots) > 0
    assert d["input"]["slot_cusp"] == 0.01 and d["input"]["slots"] == len(ps.slots)
    np.testing.assert_array_equal(np.loadtxt(pts, delimiter=",", skiprows=1), ps.xy)
    v = contract_verify(pts, out)
    assert v.returncode == 0, v.stdout
    r = run("verify", board, out)
    assert r.returncode == 0 and r.stdout.startswith("ok"), r.stdout + r.stderr
    # the heads' programs, read back by gerbonara: every hole and every hit once, each slot by one head in a row
    back = _read_back_heads(heads, 2)
    tree = cKDTree(ps.xy)
    seen = np.zeros(len(ps), dtype=int)
    where = {}
    for h, xy in enumerate(back):
        dist, idx = tree.query(xy)
        assert (dist < 1e-3).all()
        np.add.at(seen, idx, 1)
        for pos, i in enumerate(idx.tolist()):
            where[i] = (h, pos)
    assert (seen == 1).all()
    for s in ps.slots:
        hs = {where[i][0] for i in s}
        at = [where[i][1] for i in s]
        assert len(hs) == 1 and (np.all(np.diff(at) == 1) or np.all(np.diff(at) == -1))


def test_slot_options_are_recorded_and_verify_reads_as_plan_did(tmp_path):
    from excellon_cases import kicad_with_ovals

    drl = tmp_path / "board-PTH.drl"
    drl.write_text(kicad_with_ovals())
    out, pts = tmp_path / "plan.json", tmp_path / "pts.csv"
    r = run("plan", drl, "-o", out, "--points-out", pts, "--slot-cusp", "0.002", "--time-limit", "2")
    assert r.returncode == 0, r.stderr
    assert "zero-length slot" in r.stderr  # said on stderr, drilled as one hole
    d = json.loads(out.read_text())
    assert d["input"]["slot_cusp"] == 0.002 and len(d["slots"]) == 2
    assert contract_verify(pts, out).returncode == 0
    r = run("verify", drl, out)  # re-read with the recorded cusp
    assert r.returncode == 0, r.stdout + r.stderr
    r = run("verify", drl, out, "--slot-cusp", "0.01")  # other hits: the plan does not fit them
    assert r.returncode == 1
    d["slots"] = d["slots"][:1]  # a slot missing from the block
    (tmp_path / "short.json").write_text(json.dumps(d))
    r = run("verify", drl, tmp_path / "short.json")
    assert r.returncode == 1 and "slots block" in r.stdout


def test_rout_arcs_refused_or_left_out_with_skip_routes(tmp_path):
    drl = tmp_path / "arcs.drl"
    drl.write_text(
        "M48\nMETRIC\nT1C0.8\nT3C1.0\n%\nG90\nG05\nT1\nX1.0Y1.0\nX150.0Y1.0\nT3\n"
        "G00X10.0Y10.0\nM15\nG02X12.0Y10.0I1.0J0.0\nM16\nG05\nG00X20.0Y10.0\nM15\nG01X21.0Y10.0\nM16\nG05\nM30\n"
    )
    out = tmp_path / "plan.json"
    r = run("plan", drl, "-o", out, "--points-out", tmp_path / "p.csv")
    assert r.returncode == 2 and not out.exists() and not (tmp_path / "p.csv").exists()
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("coverplan: error: ") and "arcs.drl:14" in lines[0]
    r = run("plan", drl, "-o", out, "--skip-routes", "--time-limit", "2")
    assert r.returncode == 0, r.stderr
    assert "left out" in r.stdout and "arcs.drl:14" in r.stderr
    d = json.loads(out.read_text())
    assert d["input"]["skip_routes"] is True and len(d["input"]["left_out"]) == 1 and len(d["slots"]) == 1
    r = run("verify", drl, out)  # re-read leaving the arc out, as the plan did
    assert r.returncode == 0, r.stdout + r.stderr


def test_points_out_is_checked_before_any_work(tmp_path, csv_points):
    out = tmp_path / "plan.json"
    r = run("plan", csv_points, "-o", out, "--points-out", csv_points, "--force")
    assert r.returncode == 2 and "is the input" in r.stderr and not out.exists()
    r = run("plan", csv_points, "-o", out, "--points-out", tmp_path / "plan.json")
    assert r.returncode == 2 and "named for two outputs" in r.stderr and not out.exists()
    r = run("plan", csv_points, "-o", out, "--points-out", tmp_path / "missing" / "p.csv")
    assert r.returncode == 2 and "does not exist" in r.stderr and not out.exists()
    r = run("plan", csv_points, "-o", out, "--points-out", tmp_path / "p.csv", "-q")
    assert r.returncode == 0, r.stderr
    np.testing.assert_array_equal(
        np.loadtxt(tmp_path / "p.csv", delimiter=",", skiprows=1), np.loadtxt(csv_points, delimiter=",", skiprows=1)
    )
    assert contract_verify(tmp_path / "p.csv", out).returncode == 0


def test_the_command_line_starts_without_numba():
    # `coverplan --help` and a bad option answer at once: the planner's kernels load only when a plan is made
    code = "import sys, coverplan.cli.app; print('numba' in sys.modules, 'coverplan.plan' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False"]
