"""The drill options end to end: a panel with bit life, programs read back, the report recomputed, bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import DATA, assert_valid_plan

from coverplan.drill.toolmap import apply_mapping
from coverplan.io import read_points
from coverplan.io.read.panel import panelise
from coverplan.plan import Plan, read_plan

BOARD = DATA / "excellon" / "boards" / "olimex_a20-olinuxino-micro_revL1-Drill.xnc"
STOCK = "0.3,0.35,0.4,0.5,0.6,0.7,0.8,0.9,1.0,1.1,1.2,1.3,1.5,1.6,2.0,2.5,3.0,3.2,3.5"


def run(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "coverplan.cli.app", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=900,
    )


def head_bits(path):
    """Hits of each bit of a head program read back with gerbonara: a run of hits between tool selections."""
    from gerbonara import ExcellonFile

    f = ExcellonFile.open(path)
    runs, last = [], None
    for o in f.objects:
        if o.tool is not last:
            runs.append(0)
            last = o.tool
        runs[-1] += 1
    return runs, f


@pytest.fixture(scope="module")
def panel_job(tmp_path_factory):
    d = tmp_path_factory.mktemp("panel")
    r = run(
        "plan", BOARD, "-o", d / "plan.json", "--panel", "3x2", "--gap", "5",
        "--drills", STOCK, "--drill-tolerance", "0.15", "--plating-allowance", "0.1", "--plated", "yes",
        "--max-hits", "500", "--kinematics", "mechanical", "--objective", "time", "--baseline",
        "--time-limit", "20", "--excellon-out", d / "heads", "--gcode-out", d / "job.ngc",
        "--report", d / "report.json", "--quiet", "--no-timings",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    return d


def test_panel_bits_never_exceed_500_hits_and_changes_are_shared(panel_job):
    d = panel_job
    plan_d = json.loads((d / "plan.json").read_text())
    ps = panelise(read_points(BOARD), 3, 2, gap=5)
    assert_valid_plan(ps.xy, plan_d)
    plan = Plan.from_dict(plan_d)
    k = plan.machine.heads
    total = 0
    for r in range(k):
        runs, f = head_bits(d / "heads" / f"head{r}.drl")
        assert max(runs) <= 500
        total += sum(runs)
        assert sum(runs) == int((plan.steps[:, r] >= 0).sum())
    assert total == plan.n_points
    changes = plan_d["bit_changes"]
    assert len(changes) >= 8
    by_step = {}
    for c in changes:
        by_step.setdefault(c["step"], []).append(c["head"])
    shared = sum(len(h) for h in by_step.values() if len(h) == k)
    assert shared >= 0.9 * len(changes)
    # the G-code replaces the bits where the plan does
    from coverplan.io.write.gcode import bit_output

    text = (d / "job.ngc").read_text()
    assert sum(text.count(f"\nM64 P{bit_output(r, k)}\n") for r in range(k)) == len(changes)
    assert sum(text.count(f"(abort, head {r} did not get its fresh bit at step ") for r in range(k)) == len(changes)
    assert "head<r>-bit-change" in (d / "job-linuxcnc" / "coverplan.hal").read_text()


def test_the_time_objective_counts_the_bit_changes(panel_job):
    from coverplan import kinematics as km

    d = panel_job
    plan = read_plan(d / "plan.json")
    ps = apply_mapping(panelise(read_points(BOARD), 3, 2, gap=5), plan.tools)
    spec = km.preset("mechanical")
    with_bits = km.time_plan(plan, spec, points=ps)
    without = km.time_plan(plan, spec, points=ps, bit_changes=[])
    stops = len({t for _, t in plan.bit_changes})
    assert with_bits.makespan == pytest.approx(without.makespan + stops * spec.bit_change_s)
    assert plan.metrics.time.synchronous == pytest.approx(with_bits.makespan, rel=1e-9)


def test_every_hole_is_drilled_by_a_bit_within_tolerance(panel_job):
    plan = read_plan(panel_job / "plan.json")
    for m in plan.tools.map:
        assert abs(m["bit_size"] - (m["size"] + (0.1 if m["plated"] else 0.0))) <= 0.15 + 1e-6
    assert len(plan.tools.bits) < len(read_points(BOARD).tools)  # sizes that share a bit share a pass
    assert plan.pass_tools == [b["bit"] for b in plan.tools.bits]


def test_the_report_agrees_with_the_plan_and_the_programs(panel_job):
    d = panel_job
    rep = json.loads((d / "report.json").read_text())
    plan = read_plan(d / "plan.json")
    k = plan.machine.heads
    sp = plan.step_pass
    pos = plan.positions
    move = np.abs(np.roll(pos, -1, axis=0) - pos).max(axis=1)
    assert len(rep["passes"]) == len(np.unique(sp))
    for row in rep["passes"]:
        rows = np.flatnonzero(sp == row["pass_id"])
        assert row["holes"] == int((plan.steps[rows] >= 0).sum())
        assert row["hits_per_head"] == [int((plan.steps[rows, r] >= 0).sum()) for r in range(k)]
        assert row["bit_changes"] == sum(1 for _, t in plan.bit_changes if sp[t] == row["pass_id"])
        assert row["travel"] == pytest.approx(float(move[rows].sum()))
        bit = next(b for b in plan.tools.bits if b["bit"] == row["bit"])
        assert row["tools"] == bit["serves"] and row["size"] == bit["size"]
    tt = rep["totals"]
    assert tt["travel"] == pytest.approx(plan.metrics.travel)
    assert sum(p["travel"] for p in rep["passes"]) == pytest.approx(plan.metrics.travel)
    assert tt["bit_changes"] == len(plan.bit_changes)
    assert tt["seconds"]["total"] == pytest.approx(plan.metrics.time.synchronous, rel=1e-9)
    assert tt["seconds"]["single_head"] == pytest.approx(plan.metrics.time.single_head)
    # hits per bit of each head, as its program has them
    for r in range(k):
        runs, _ = head_bits(d / "heads" / f"head{r}.drl")
        assert rep["hits_per_bit"][r] == runs


@pytest.mark.parametrize("name", ["olimex_teres-a64-main_revB-NPTH.drl", "olimex_a64-olinuxino_revG-PTH.drl"])
def test_report_formats_and_the_narrow_board_estimate(tmp_path, name):
    board = DATA / "excellon" / "boards" / name
    for suffix in ("md", "csv"):
        out = tmp_path / f"r.{suffix}"
        args = ["-o", tmp_path / f"p{suffix}.json", "--baseline", "--report", out, "--quiet", "--time-limit", "3"]
        r = run("plan", board, *args)
        assert r.returncode == 0, r.stderr
        text = out.read_text()
        if suffix == "md":
            assert "the geometry caps the gain" in text
            panel = [ln for ln in text.splitlines() if ln.startswith("- a 2 x 1 panel")]
            if panel:  # the what-if splits fit in the limit's share of the report
                assert float(panel[0].rsplit("step gain ", 1)[1].rstrip(")")) > 1.5  # the copies pair
            else:  # on a busy machine they may not: left out, and the report says so
                assert "not computed: their splits did not fit in the time limit" in text
        else:
            lines = text.splitlines()
            assert lines[0].startswith("pass,bit,size_mm") and lines[-1].startswith("total,")


@pytest.mark.parametrize(
    ("args", "files", "match"),
    [
        (["--tool-map", "map.csv"], {"map.csv": "size,max_hits\nhuge,100\n"}, "bit size must be a number"),
        (["--tool-map", "map.csv"], {"map.csv": "size,max_hits\n0.3,0\n"}, "whole number of hits > 0"),
        (["--drills", "0.3,0.4", "--max-hits", "0"], {}, "--max-hits must be a whole number of hits > 0"),
        (["--drills", "0.3,0.4", "--max-hits", "-3"], {}, "--max-hits must be a whole number of hits > 0"),
        (["--drills", "0.3,0.4", "--drill-tolerance", "0.05"], {}, "as near to the 0.3 mm bit as to the 0.4 mm bit"),
        (["--drills", "0.3,0.5"], {}, "hole size 0.8 mm of tool T02 has no bit within 0.05 mm"),
        (["--plating-allowance", "0.1"], {}, "need the bits"),
        (["--drills", "0.35,0.8", "--report", "r.txt"], {}, "a job report is written as .md, .csv, .json"),
    ],
)
def test_bad_drill_input_is_one_line_exit_2_nothing_written(tmp_path, args, files, match):
    (tmp_path / "b.drl").write_text(
        "M48\nMETRIC,TZ\nT1C0.350\nT2C0.800\n%\nT1\nX1.0Y1.0\nX120.0Y1.0\nT2\nX3.0Y3.0\nM30\n"
    )
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    before = set(p.name for p in tmp_path.iterdir())
    r = (
        run("plan", "b.drl", "-o", "p.json", "--report", "r.md", *args, cwd=tmp_path)
        if "--report" not in args
        else (run("plan", "b.drl", "-o", "p.json", *args, cwd=tmp_path))
    )
    assert r.returncode == 2, r.stderr
    err = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(err) == 1 and err[0].startswith("coverplan: error:") and match in err[0], r.stderr
    assert set(p.name for p in tmp_path.iterdir()) == before


def test_the_options_module_starts_without_the_readers_and_numba():
    code = "import sys, coverplan.cli.drills; print('coverplan.io' in sys.modules, 'numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout.strip()
    assert out == "False False"


def test_several_files_keep_their_own_tools_and_passes_on_the_bits(tmp_path):
    """PTH and NPTH of one board share tool names (both have a T01): each hole still gets the bit of its own
    file's tool, and the bits of each file are passes of that file's group, in the order the files are given."""
    boards = DATA / "excellon" / "boards"
    pth, npth = boards / "ulx3s-PTH.drl", boards / "ulx3s-NPTH.drl"
    out, pts = tmp_path / "p.json", tmp_path / "points.csv"
    stock = "0.3,0.4,0.5,0.6,0.7,0.8,0.9,1.0,1.1,1.2,1.3,1.5,1.7,2.0,2.2,2.5,3.0,3.2"
    r = run("plan", pth, npth, "--drills", stock, "--drill-tolerance", "0.15", "-o", out, "--points-out", pts, "-q")
    assert r.returncode == 0, r.stderr
    d = json.loads(out.read_text())
    ps = read_points([pth, npth])
    assert_valid_plan(ps.xy, d)
    bit_size = {b["bit"]: b["size"] for b in d["tools"]["bits"]}
    bit_of = {m["tool"]: m["bit"] for m in d["tools"]["map"]}
    finished = np.array([ps.tools[t]["diameter"] for t in ps.tool])
    label = [f"{t['file'].rsplit('/', 1)[-1]}:{t['name']}" for t in ps.tools]
    drilled = np.array([bit_size[bit_of[label[t]]] for t in ps.tool])
    assert np.all(np.abs(drilled - finished) <= 0.15 + 1e-9)  # the NPTH T01 (1.7 mm) is not the PTH T01 (0.2 mm)
    names = d["pass_tools"]
    first_npth = min(i for i, n in enumerate(names) if n.startswith("ulx3s-NPTH"))
    assert all(n.startswith("ulx3s-PTH") for n in names[:first_npth])
    assert all(n.startswith("ulx3s-NPTH") for n in names[first_npth:])


def test_feed_and_speed_of_the_tool_map_are_in_the_head_programs(tmp_path):
    """The tool map's plunge feed and spindle speed are the F and S words of each head's tool definitions,
    as gerbonara's tool-definition parser reads them (it matches them, reads their values and drops them)."""
    import re

    from gerbonara.excellon import ExcellonParser

    board = DATA / "excellon" / "boards" / "ulx3s-PTH.drl"
    if not board.is_file():
        pytest.skip("shared Excellon data not present")
    (tmp_path / "map.csv").write_text(
        "size,max_hits,dwell,feed,speed\n0.3,,,400,60000\n0.4,,,500,\n0.8,,,,35000\n"
        "1.0,,,700,30000\n1.2,,,,\n1.6,,,800,25000\n2.0,,,900,20000\n3.2,,,1000,15000\n"
    )
    r = run(
        "plan", board, "-o", tmp_path / "p.json", "--tool-map", tmp_path / "map.csv", "--drill-tolerance", "0.25",
        "--excellon-out", tmp_path / "heads", "--quiet", "--time-limit", "5",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    plan = read_plan(tmp_path / "p.json")
    bits = {b["bit"]: b for b in plan.tools.bits}
    regex = next(rx for rx, fn in ExcellonParser.exprs.mapping.items() if fn.__name__ == "parse_normal_tooldef")
    seen = {}
    orig = ExcellonParser.exprs.mapping[regex]

    def spy(parser, match):  # what gerbonara's own parser reads from the definition, before it drops F and S
        words = re.findall("[BCFHSTZ][.0-9]+", match[2])
        seen[int(match[1])] = {w[0]: parser.settings.parse_gerber_value(w[1:]) for w in words}
        return orig(parser, match)

    ExcellonParser.exprs.mapping[regex] = spy
    try:
        for h in range(plan.machine.heads):
            seen.clear()
            runs, f = head_bits(tmp_path / "heads" / f"head{h}.drl")
            assert sum(runs) == int((plan.steps[:, h] >= 0).sum())
            text = (tmp_path / "heads" / f"head{h}.drl").read_text()
            for code, params in seen.items():
                b = bits[f"T{code:02d}"]
                assert params["C"] == pytest.approx(b["size"])
                assert params.get("F") == (pytest.approx(b["feed"]) if b.get("feed") is not None else None)
                want_s = b["speed"] / 1000 if b.get("speed") is not None else None
                assert params.get("S") == (pytest.approx(want_s) if want_s is not None else None)
            assert seen and any("F" in p for p in seen.values()) and any("S" in p for p in seen.values()), text[:600]
    finally:
        ExcellonParser.exprs.mapping[regex] = orig


def test_the_summary_counts_bit_changes_and_says_what_linuxcnc_cannot_hold(tmp_path):
    board = DATA / "excellon" / "boards" / "ulx3s-PTH.drl"
    if not board.is_file():
        pytest.skip("shared Excellon data not present")
    (tmp_path / "m.toml").write_text(
        "[x]\nvmax = 500.0\namax = 5000.0\njerk = 100000.0\n[y]\nvmax = 300.0\namax = 3000.0\n"
        "[process]\ndwell = 0.15\nbit_change_s = 6.0\n"
    )
    r = run(
        "plan", board, "-o", tmp_path / "p.json", "--max-hits", "40", "--kinematics", tmp_path / "m.toml",
        "--time-limit", "5", "--no-timings",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    plan = read_plan(tmp_path / "p.json")
    stops = len({int(t) for _, t in plan.bit_changes})
    assert plan.bit_changes and f"{len(plan.bit_changes)} fresh bits in {stops} stops of the machine" in r.stdout
    assert "jerk limits (x 100000 mm/s^3) not expressed" in r.stdout
