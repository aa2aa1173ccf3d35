"""Seeded fault trials: no input is lost, no stale output is left, one input is never planned twice.

One trial function a class, each randomised over the options and paths of
its class with a seed per trial (``COVERPLAN_FAULT_TRIALS`` scales the count,
as in ``test_faults.py``; a failure names its trial, to be re-run alone):

1. no output of a call replaces or removes a file the call reads (drill
   files, machine TOML, tool map, fiducials), named by the same path, a
   symlink or a hard link, with or without ``--force``;
2. an option file that is not a regular file (a FIFO, a device, a socket) or
   is too large is refused with one line, never waited on or read whole;
3. one input file given twice (a symlink, a hard link) is refused, a
   byte-identical copy is said in one line and planned;
4. a folder coverplan writes a set of files into holds one set: an earlier
   set's leftovers of coverplan's own names are removed in the same commit
   (said in one line), a failed commit leaves the old set whole, and no file
   of another name is touched;
5. a tool of 0 mm is refused naming it; an output name whose temporary fits is
   written; several input files are each named in the head programs; a
   read-only install with a home that cannot be looked into runs.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import socket
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import assert_valid_plan

from coverplan.cli.app import main
from coverplan.io import read_points, write_points_csv
from coverplan.io.write import files as files_mod

TRIALS = int(os.environ.get("COVERPLAN_FAULT_TRIALS", "30"))

MACHINE_TOML = "[x]\nvmax = 500\namax = 5000\n[y]\nvmax = 300\namax = 3000\n"


def cli(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def _text(r) -> str:
    return r.output or ""


def one_error(r, where: str, *needles) -> str:
    """Exit 2 and one ``coverplan: error:`` line (holding ``needles``), no traceback."""
    text = _text(r)
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert r.exit_code == 2, f"{where}: exit {r.exit_code}: {text[-500:]}"
    assert "Traceback" not in text and "internal error" not in text, f"{where}: {text[-500:]}"
    assert lines and lines[-1].startswith("coverplan: error:"), f"{where}: {text[-500:]}"
    for n in needles:
        assert n in lines[-1], f"{where}: {n!r} not in {lines[-1]!r}"
    return lines[-1]


def _points(path: Path, rng, n: int | None = None) -> Path:
    n = int(rng.integers(30, 120)) if n is None else n
    write_points_csv(path, np.column_stack([rng.uniform(0, 300, n), rng.uniform(0, 200, n)]))
    return path


def _drill(path: Path, rng, *, sizes=None, zero_tool: int | None = None, zero_text: str = "0.000") -> Path:
    """A small metric Excellon file: 1-3 tools, holes on a 5 mm grid (no overlaps), decimal coordinates."""
    sizes = (
        list(sizes)
        if sizes is not None
        else list(rng.choice([0.3, 0.5, 0.8, 1.0], int(rng.integers(1, 4)), replace=False))
    )
    cells = rng.choice(20 * 12, size=int(rng.integers(8, 40)), replace=False)
    head = ["M48", "; made by a test", "METRIC,TZ"]
    for i, s in enumerate(sizes):
        head.append(f"T{i + 1}C{zero_text if i == zero_tool else f'{float(s):.3f}'}")
    body = ["%"]
    for i, part in enumerate(np.array_split(cells, len(sizes))):
        body.append(f"T{i + 1}")
        body += [f"X{5.0 * (c % 20) + 3:.3f}Y{5.0 * (c // 20) + 3:.3f}" for c in part]
    path.write_text("\n".join(head + body + ["M30"]) + "\n")
    return path


def _link(src: Path, dst: Path, how: str) -> Path:
    """``dst`` naming ``src``: "path" (the same name, spelled through ``..``), "symlink" or "hardlink"."""
    if how == "path":
        return src.parent / ".." / src.parent.name / src.name
    dst.parent.mkdir(parents=True, exist_ok=True)
    if how == "symlink":
        dst.symlink_to(src)
    else:
        os.link(src, dst)
    return dst


def _snapshot(folder: Path) -> dict:
    return {p: p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file() and not p.is_symlink()}


def _no_temporaries(folder: Path, where: str) -> None:
    left = [p.name for p in folder.rglob(".*") if ".coverplan-" in p.name]
    assert left == [], f"{where}: temporaries left: {left}"


# ---------------------------------------------------------------- 1. no output replaces an input


_SUFFIXES = {"--plot": (".png", ".svg", ".pdf"), "--report": (".md", ".csv", ".json")}
_PLAN_OUTPUTS = {  # option: a name it may take (its suffix)
    "-o": "out.json",
    "--points-out": "points.csv",
    "--steps-csv": "steps.csv",
    "--html": "page.html",
    "--plot": "pic.png",
    "--report": "report.md",
    "--gcode-out": "prog.ngc",
}


def _class1_case(rng, d: Path):
    """``(where, args, protected, force)``: a call one of whose outputs names one of its inputs."""
    command = str(rng.choice(["plan", "plan", "plan", "plan", "sweep", "tsp", "demo"]))
    how = str(rng.choice(["path", "symlink", "hardlink"]))
    force = bool(rng.random() < 0.7)
    if command == "tsp":
        inst = d / "a.tsp"
        inst.write_text(
            "NAME : a\nTYPE : TSP\nDIMENSION : 8\nEDGE_WEIGHT_TYPE : MAX_2D\nNODE_COORD_SECTION\n"
            + "".join(f"{i + 1} {rng.uniform(0, 99):.3f} {rng.uniform(0, 99):.3f}\n" for i in range(8))
            + "EOF\n"
        )
        tour = _link(inst, d / "tour.txt", how)
        return f"tsp {how}", ["tsp", inst, "-o", tour, *(["--force"] if force else [])], [inst], force
    if command == "demo":
        from importlib import resources

        data = Path(str(resources.files("coverplan") / "data" / "pcb3038.tsp"))
        out = d / "demo"
        name = str(rng.choice(["plan.json", "points.csv", "plan.png"]))
        _link(data, out / name, "symlink" if how == "path" else how if _same_device(data, d) else "symlink")
        return f"demo {name}", ["demo", "--out", out, "-q"], [data], True
    pts = _points(d / "pts.csv", rng)
    machine = d / "machine.toml"
    machine.write_text(MACHINE_TOML)
    if command == "sweep":
        out = d / "sw"
        (out / "tasks").mkdir(parents=True)  # a sweep's folder: its own tables are written over without --force
        victim = str(rng.choice(["drill", "kinematics"]))
        src = pts if victim == "drill" else machine
        target = str(
            rng.choice(["results.csv", "results.parquet", "plots/pts.png", "plots/corpus.png", "plots/old.png"])
        )
        _link(src, out / target, "symlink" if how == "path" else how)
        args = ["sweep", pts, "--heads", "1,2", "--out", out, "--serial", "-q", "--kinematics", machine]
        return f"sweep {victim} as {target} ({how})", args + (["--force"] if force else []), [src], True
    # plan: the victim is a drill file, the machine TOML, the tool map or the fiducials
    victim = str(rng.choice(["drill", "kinematics", "tool-map", "fiducials"]))
    extra: list = []
    if victim == "drill":
        src = pts if rng.random() < 0.5 else _drill(d / "board.drl", rng)
        inputs = [src]
    else:
        inputs = [pts]
        if victim == "kinematics":
            src = machine
            extra = ["--kinematics", machine]
        elif victim == "tool-map":
            src = d / str(rng.choice(["bits.csv", "bits.toml"]))
            src.write_text("size\n1.0\n" if src.suffix == ".csv" else "[[bit]]\nsize = 1.0\n")
            extra = ["--tool-map", src, "--drill-tolerance", "10"]
        else:
            src = d / "fid.csv"
            src.write_text("design_x,design_y,measured_x,measured_y\n0,0,0.01,0\n100,0,100.01,0\n0,80,0.01,80\n")
            extra = ["--fiducials", src]
    where_kind = str(rng.choice(["file", "file", "excellon", "linuxcnc", "earlier"]))
    outs = {"-o": d / "p.json"}
    if where_kind == "file":
        opt = str(rng.choice(list(_PLAN_OUTPUTS)))
        suffix = Path(_PLAN_OUTPUTS[opt]).suffix
        if how == "path" and (opt not in _SUFFIXES or src.suffix in _SUFFIXES[opt]):
            outs[opt] = _link(src, src, "path")
        else:  # an output of fixed suffixes names the input through a link of that suffix
            outs[opt] = _link(src, d / ("alias" + suffix), "symlink" if how == "path" else how)
        where = f"plan {victim} as {opt} ({how})"
    elif where_kind == "excellon":
        k = int(rng.integers(1, 4))
        heads = d / "heads"
        _link(src, heads / f"head{int(rng.integers(0, k))}.drl", "symlink" if how == "path" else how)
        outs["--excellon-out"] = heads
        extra += ["-k", k]
        where = f"plan {victim} as a head program ({how})"
    elif where_kind == "linuxcnc":
        k = int(rng.integers(1, 4))
        cfg = d / "g-linuxcnc"
        name = str(rng.choice(["coverplan.ini", "coverplan.hal", "tool.tbl", *[f"M{100 + r}" for r in range(k)]]))
        _link(src, cfg / name, "symlink" if how == "path" else how)
        outs["--gcode-out"] = d / "g.ngc"
        extra += ["-k", k]
        where = f"plan {victim} as LinuxCNC {name} ({how})"
    else:  # a file of an earlier set this run would remove
        k = int(rng.integers(1, 3))
        heads = d / "heads"
        _link(src, heads / f"head{k + int(rng.integers(0, 3))}.drl", "symlink" if how == "path" else how)
        outs["--excellon-out"] = heads
        extra += ["-k", k]
        force = True
        where = f"plan {victim} as an earlier head program ({how})"
    args = ["plan", *inputs, *[a for kv in outs.items() for a in kv], *extra, "-q"]
    return where, args + (["--force"] if force else []), [src], force


def _same_device(a: Path, b: Path) -> bool:
    try:
        return os.stat(a).st_dev == os.stat(b).st_dev
    except OSError:
        return False


@pytest.mark.parametrize("trial", range(max(24, TRIALS)))
def test_no_output_replaces_or_removes_an_input(tmp_path, trial):
    rng = np.random.default_rng(6100 + trial)
    where, args, protected, force = _class1_case(rng, tmp_path)
    where = f"trial {trial}: {where}{' --force' if force else ''}"
    before = {p: p.read_bytes() for p in protected}
    stat_before = {p: os.stat(p).st_ino for p in protected}
    r = cli(*args)
    line = one_error(r, where)
    # with --force only the input check stands in the way; without it an existing target is refused first
    assert "is the input" in line or (not force and "exists already" in line), f"{where}: {line}"
    for p, data in before.items():
        assert p.read_bytes() == data and os.stat(p).st_ino == stat_before[p], f"{where}: {p} changed"
    assert not (tmp_path / "p.json").exists(), where
    _no_temporaries(tmp_path, where)


@pytest.mark.parametrize("trial", range(4))
def test_an_input_beside_the_outputs_under_its_own_name_is_kept_and_the_plan_written(tmp_path, trial):
    # the control of the trial above: the same option files and folders, no output naming them
    rng = np.random.default_rng(6200 + trial)
    pts = _points(tmp_path / "pts.csv", rng)
    machine = tmp_path / "machine.toml"
    machine.write_text(MACHINE_TOML)
    k = int(rng.integers(1, 4))
    (tmp_path / "heads").mkdir()
    keep = tmp_path / "heads" / "head-notes.drl"  # not of the head programs' pattern
    shutil.copy(pts, keep)
    r = cli(
        "plan", pts, "-o", tmp_path / "p.json", "--kinematics", machine, "-k", k,
        "--excellon-out", tmp_path / "heads", "--gcode-out", tmp_path / "g.ngc", "-q",
    )  # fmt: skip
    assert r.exit_code == 0, _text(r)
    assert keep.read_bytes() == pts.read_bytes() and machine.read_text() == MACHINE_TOML
    assert_valid_plan(read_points(pts).xy, json.loads((tmp_path / "p.json").read_text()))


# ---------------------------------------------------------------- 2. option files: regular, bounded


def _special(kind: str, d: Path) -> Path:
    if kind == "fifo":
        p = d / "special.csv"
        os.mkfifo(p)
        return p
    if kind == "socket":
        p = d / "special.sock"
        s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        s.bind(str(p))
        s.close()
        return p
    return Path({"zero": "/dev/zero", "null": "/dev/null", "urandom": "/dev/urandom"}[kind])


@pytest.fixture(scope="module")
def small_plan(tmp_path_factory):
    d = tmp_path_factory.mktemp("plan")
    pts = _points(d / "pts.csv", np.random.default_rng(5), 40)
    r = cli("plan", pts, "-o", d / "p.json", "-q")
    assert r.exit_code == 0, _text(r)
    return pts, d / "p.json"


@pytest.mark.skipif(sys.platform == "win32", reason="FIFOs and devices")
@pytest.mark.parametrize("trial", range(max(10, TRIALS // 2)))
def test_an_option_file_that_is_not_a_regular_file_is_refused_unread(tmp_path, trial, small_plan):
    rng = np.random.default_rng(6300 + trial)
    kind = str(rng.choice(["fifo", "fifo", "zero", "null", "urandom", "socket", "large"]))
    if kind == "large":  # a regular file, but more than any option file: refused from its size
        special = tmp_path / "large.csv"
        with open(special, "wb") as f:
            f.truncate(5 * 2**20)
    else:
        special = _special(kind, tmp_path)
    pts, plan = small_plan
    option = str(rng.choice(["--tool-map", "--fiducials", "--kinematics", "sweep --kinematics", "verify --kinematics"]))
    if option == "sweep --kinematics":
        args = ["sweep", pts, "--heads", "1", "--out", tmp_path / "sw", "--serial", "--kinematics", special]
    elif option == "verify --kinematics":
        args = ["verify", pts, plan, "--kinematics", special]
    else:
        args = ["plan", pts, "-o", tmp_path / "p.json", option, special, "-q"]
    where = f"trial {trial}: {kind} as {option}"
    # a separate process: a reader that waits on the FIFO fails the trial instead of hanging the suite
    try:
        r = subprocess.run(
            [sys.executable, "-m", "coverplan.cli.app", *map(str, args)], capture_output=True, text=True, timeout=120
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"{where}: still reading after 120 s")
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("coverplan: error:"), (where, r.stderr)
    why = "more than" if kind == "large" else "not a regular file"
    assert why in lines[0] and str(special) in lines[0], (where, lines[0])
    assert not (tmp_path / "p.json").exists() and not (tmp_path / "sw").exists(), where


# ---------------------------------------------------------------- 3. one input given twice


@pytest.mark.parametrize("trial", range(max(10, TRIALS // 2)))
def test_one_input_given_twice_is_refused_or_said(tmp_path, trial):
    rng = np.random.default_rng(6400 + trial)
    excellon = bool(rng.random() < 0.5)
    first = _drill(tmp_path / "a.drl", rng) if excellon else _points(tmp_path / "a.csv", rng)
    other = _drill(tmp_path / "b.drl", rng) if excellon else _points(tmp_path / "b.csv", rng)
    how = str(rng.choice(["path", "symlink", "hardlink", "copy", "copy"]))
    if how == "copy":
        second = tmp_path / ("copy" + first.suffix)
        shutil.copy(first, second)
    else:
        second = _link(first, tmp_path / ("second" + first.suffix), how)
    files = [first, second] + ([other] if rng.random() < 0.5 else [])
    order = list(rng.permutation(len(files)))
    files = [files[i] for i in order]
    where = f"trial {trial}: {how} of {first.name} in {[f.name for f in files]}"
    command = "verify" if (how != "copy" and rng.random() < 0.3) else "plan"
    if command == "verify":
        distinct = [f for f in files if f != second] + ([] if other in files else [other])
        made = cli("plan", *distinct, "-o", tmp_path / "made.json", "-q")
        assert made.exit_code == 0, _text(made)
        r = cli("verify", *files, tmp_path / "made.json")
        one_error(r, where, "twice")
        return
    out = tmp_path / "p.json"
    r = cli("plan", *files, "-o", out, "-q", "--excellon-out", tmp_path / "heads")
    if how != "copy":
        line = one_error(r, where, "twice")
        assert (first.name if how == "path" else str(first)) in line, f"{where}: {line}"
        assert how == "path" or str(second) in line, f"{where}: {line}"
        assert not out.exists() and not (tmp_path / "heads").exists(), where
        return
    assert r.exit_code == 0, f"{where}: {_text(r)}"
    said = [ln for ln in _text(r).splitlines() if "the same bytes as" in ln]
    assert len(said) == 1 and str(second) in said[0] and str(first) in said[0], f"{where}: {_text(r)}"
    xy = read_points([str(f) for f in files]).xy
    assert_valid_plan(xy, json.loads(out.read_text()))


# ---------------------------------------------------------------- 4. a folder holds one set


def _plant_others(folder: Path, rng) -> list[Path]:
    """Files beside a set whose names coverplan never gives its own: they must stay."""
    folder.mkdir(parents=True, exist_ok=True)
    names = ["notes.txt", "head2.drl.bak", "head.drl", "headx.drl", "HEAD3.DRL", "old-head1.drl", "M1000", "M99"]
    kept = []
    for name in rng.choice(names, int(rng.integers(1, 4)), replace=False):
        p = folder / str(name)
        p.write_text(f"kept {name}\n")
        kept.append(p)
    if rng.random() < 0.4:
        d = folder / "head9.drl"  # a folder of a set's name: not a file, never removed
        d.mkdir()
        kept.append(d)
    return kept


def _set_names(folder: Path, pattern: str) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if re.fullmatch(pattern, p.name) and p.is_file())


@pytest.mark.parametrize("trial", range(max(10, TRIALS // 2)))
def test_a_folder_written_again_holds_one_set(tmp_path, trial, monkeypatch):
    rng = np.random.default_rng(6500 + trial)
    pts = _points(tmp_path / "pts.csv", rng)
    k1 = int(rng.integers(2, 6))
    k2 = int(rng.integers(1, k1))
    heads, prog = tmp_path / "heads", tmp_path / "g.ngc"
    cfg = tmp_path / "g-linuxcnc"
    outs = ["--excellon-out", heads] if rng.random() < 0.7 else []
    if not outs or rng.random() < 0.5:
        outs += ["--gcode-out", prog]
    where = f"trial {trial}: K {k1} then {k2}, {outs[::2]}"
    r = cli("plan", pts, "-o", tmp_path / "p.json", "-k", k1, *outs, "-q")
    assert r.exit_code == 0, f"{where}: {_text(r)}"
    others = _plant_others(heads, rng) + _plant_others(cfg, rng) if "--gcode-out" in outs else _plant_others(heads, rng)
    if "--gcode-out" in outs:  # an older configuration's per-head M-code scripts: a set this program no longer writes
        for r in range(k1):
            (cfg / f"M{100 + r}").write_text("#!/bin/sh\n")
    others_before = {p: (p.read_bytes() if p.is_file() else None) for p in others}
    old = _snapshot(tmp_path)
    fault = str(rng.choice(["none", "none", "no-force", "rename", "remove"]))
    if fault == "no-force":  # only the earlier set's leftovers exist: still files, still --force
        for f in [heads / f"head{r}.drl" for r in range(k2)]:
            f.unlink(missing_ok=True)
        for f in ["coverplan.ini", "coverplan.hal", "heads-sim.hal", "logger.hal", "fire-log.sh", "tool.tbl"]:
            (cfg / f).unlink(missing_ok=True)
        (tmp_path / "p.json").unlink()
        (tmp_path / "g.ngc").unlink(missing_ok=True)
        old = _snapshot(tmp_path)
        r = cli("plan", pts, "-o", tmp_path / "p.json", "-k", k2, *outs, "-q")
        one_error(r, where, "earlier", "--force")
        assert _snapshot(tmp_path) == old, where
        return
    if fault in ("rename", "remove"):  # the commit fails after every temporary is written: the old set stays
        real = os.replace
        seen = []

        def failing(a, b, *x, **kw):  # one failure: the first new file's rename, or setting aside a second file
            new_file = ".coverplan-" in Path(a).name and ".coverplan-" not in Path(b).name
            seen.append(new_file)
            if not failed and ((fault == "rename" and new_file) or (fault == "remove" and seen.count(False) == 2)):
                failed.append(b)
                raise OSError(28, "No space left on device")
            return real(a, b, *x, **kw)

        failed: list = []

        monkeypatch.setattr(files_mod.os, "replace", failing)
    r = cli("plan", pts, "-o", tmp_path / "p.json", "-k", k2, *outs, "--force", "-q")
    monkeypatch.undo()
    for p, data in others_before.items():
        assert p.exists() and (data is None or p.read_bytes() == data), f"{where}: {p} touched"
    _no_temporaries(tmp_path, where)
    if fault != "none":
        one_error(r, where)
        assert _snapshot(tmp_path) == old, f"{where}: the old set changed after a failed commit"
        return
    assert r.exit_code == 0, f"{where}: {_text(r)}"
    said = [ln for ln in _text(r).splitlines() if ln.startswith("coverplan: removed")]
    expect = []
    if "--excellon-out" in outs:
        assert _set_names(heads, r"head[0-9]+\.drl") == sorted(f"head{r}.drl" for r in range(k2)), where
        expect += [heads / f"head{r}.drl" for r in range(k2, k1)]
    if "--gcode-out" in outs:
        assert _set_names(cfg, r"M1[0-9][0-9]") == [], where
        expect += [cfg / f"M{100 + r}" for r in range(k1)]
    assert len(said) == 1 and all(str(f) in said[0] for f in expect), f"{where}: {said}"
    assert_valid_plan(read_points(pts).xy, json.loads((tmp_path / "p.json").read_text()))


@pytest.mark.parametrize("trial", range(3))
def test_a_sweep_folder_written_again_holds_one_set(tmp_path, trial):
    rng = np.random.default_rng(6600 + trial)
    names = ["a", "b", "c"][: int(rng.integers(2, 4))]
    inputs = [_points(tmp_path / f"{n}.csv", rng, int(rng.integers(20, 50))) for n in names]
    out = tmp_path / "sw"
    r = cli("sweep", *inputs, "--heads", "1,2", "--out", out, "--serial", "-q")
    assert r.exit_code == 0, _text(r)
    stale_parquet = rng.random() < 0.5
    if stale_parquet and not (out / "results.parquet").exists():  # as if written by an install with pyarrow
        (out / "results.parquet").write_bytes(b"PAR1 old")
    (out / "plots" / "notes.txt").write_text("mine\n")
    keep = list(rng.choice(len(inputs), int(rng.integers(1, len(inputs))), replace=False))
    again = [inputs[i] for i in sorted(keep)]
    r = cli("sweep", *again, "--heads", "1,2", "--out", out, "--serial", "-q")
    assert r.exit_code == 0, _text(r)
    want = sorted([f"{p.stem}.png" for p in again] + ["corpus.png"])
    assert sorted(p.name for p in (out / "plots").glob("*.png")) == want
    assert (out / "plots" / "notes.txt").read_text() == "mine\n"
    said = [ln for ln in _text(r).splitlines() if ln.startswith("coverplan: removed")]
    gone = [out / "plots" / f"{p.stem}.png" for p in inputs if p not in again]
    assert len(said) == 1 and all(str(g) in said[0] for g in gone), said
    import importlib.util

    if importlib.util.find_spec("pyarrow") is None:
        assert not (out / "results.parquet").exists()
    rows = (out / "results.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 2 * len(again)
    _no_temporaries(tmp_path, f"trial {trial}")


# ---------------------------------------------------------------- 5. left over: 0 mm tools, long names, input names


@pytest.mark.parametrize("trial", range(max(8, TRIALS // 3)))
def test_a_tool_of_0_mm_is_refused_naming_it(tmp_path, trial):
    rng = np.random.default_rng(6700 + trial)
    sizes = list(rng.choice([0.3, 0.5, 0.8, 1.0, 1.2], int(rng.integers(1, 5)), replace=False))
    zero = int(rng.integers(0, len(sizes)))
    text = str(rng.choice(["0.0", "0.000", "00.00", "0."]))
    bad = _drill(tmp_path / "bad.drl", rng, sizes=sizes, zero_tool=zero, zero_text=text)
    other = [_drill(tmp_path / "ok.drl", rng)] if rng.random() < 0.4 else []
    files = [*other, bad] if rng.random() < 0.5 else [bad, *other]
    where = f"trial {trial}: T{zero + 1}C{text} of {len(sizes)} tools in {[f.name for f in files]}"
    r = cli("plan", *files, "-o", tmp_path / "p.json", "-q")
    one_error(r, where, f"T{zero + 1:02d}", "bad.drl", "0 mm")
    assert not (tmp_path / "p.json").exists(), where
    # the same file with the tool's size given plans
    good = _drill(tmp_path / "good.drl", np.random.default_rng(6700 + trial), sizes=sizes)
    r = cli("plan", good, "-o", tmp_path / "p.json", "-q")
    assert r.exit_code == 0, f"{where}: {_text(r)}"
    assert_valid_plan(read_points(good).xy, json.loads((tmp_path / "p.json").read_text()))


@pytest.mark.parametrize("trial", range(max(10, TRIALS // 3)))
def test_a_long_output_name_is_written_when_its_temporary_fits(tmp_path, trial):
    # lengths about the longest name whose temporary fits: below it written, above it refused before any work
    rng = np.random.default_rng(6800 + trial)
    pts = _points(tmp_path / "pts.csv", rng, 40)
    limit = files_mod._name_max(tmp_path)
    opts = [*_PLAN_OUTPUTS, "--excellon-out"]
    opt = opts[int(rng.integers(len(opts)))]
    if opt == "--excellon-out":  # a folder the commit makes: its own name must fit
        length = limit + int(rng.integers(-3, 3))
        target = tmp_path / ("h" * length)
        fits = length <= limit
    else:
        suffix = Path(_PLAN_OUTPUTS[opt]).suffix
        overhead = len(os.fsencode(files_mod.temporary_name(Path("x")))) - 1
        length = limit - overhead + int(rng.integers(-8, 4))
        target = tmp_path / ("n" * (length - len(suffix)) + suffix)
        fits = len(os.fsencode(files_mod.temporary_name(target))) <= limit
    args = ["plan", pts, "-q"] + (["-o", target] if opt == "-o" else ["-o", tmp_path / "p.json", opt, target])
    where = f"trial {trial}: {opt} of {length} bytes (fits: {fits})"
    r = cli(*args)
    if not fits:
        one_error(r, where, "too long")
        assert not os.path.exists(target) and not (tmp_path / "p.json").exists(), where
        return
    assert r.exit_code == 0, f"{where}: {_text(r)}"
    assert os.path.exists(target), where
    _no_temporaries(tmp_path, where)


@pytest.mark.parametrize("trial", range(max(6, TRIALS // 5)))
def test_every_input_file_is_named_in_the_head_programs(tmp_path, trial):
    rng = np.random.default_rng(6900 + trial)
    n = int(rng.integers(1, 4))
    names = [f"board{i}-{'PTH' if i % 2 == 0 else 'NPTH'}.drl" for i in range(n)]
    files = [_drill(tmp_path / name, rng) for name in names]
    k = int(rng.integers(1, 4))
    merge = ["--merge-files"] if n > 1 and rng.random() < 0.5 else []
    r = cli("plan", *files, "-o", tmp_path / "p.json", "-k", k, *merge, "--excellon-out", tmp_path / "heads", "-q")
    assert r.exit_code == 0, _text(r)
    for h in range(k):
        lines = (tmp_path / "heads" / f"head{h}.drl").read_text().splitlines()
        assert [ln for ln in lines if ln.startswith("; input:")] == [f"; input: {name}" for name in names]
    assert_valid_plan(read_points([str(f) for f in files]).xy, json.loads((tmp_path / "p.json").read_text()))


def _can_drop_dac() -> bool:
    if os.geteuid() != 0 or shutil.which("setpriv") is None:
        return False
    r = subprocess.run(["setpriv", "--bounding-set=-dac_override,-dac_read_search", "--", "true"], capture_output=True)
    return r.returncode == 0


_NO_DAC = [
    "setpriv",
    "--bounding-set=-dac_override,-dac_read_search",
    "--inh-caps=-dac_override,-dac_read_search",
    "--",
]


@pytest.mark.skipif(not _can_drop_dac(), reason="needs root and setpriv to run without overriding file modes")
@pytest.mark.parametrize("trial", range(3))
def test_a_read_only_install_with_a_home_that_cannot_be_looked_into_runs(tmp_path, trial):
    # the package copied and made read-only, run by root without the right to override file modes: the
    # package's __pycache__ cannot be written, nor (in each trial its own way) the home's cache
    rng = np.random.default_rng(7000 + trial)
    import coverplan

    site = tmp_path / "site"
    shutil.copytree(Path(coverplan.__file__).parent, site / "coverplan", ignore=shutil.ignore_patterns("__pycache__"))
    locked = tmp_path / "locked"
    locked.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    kind = ["home", "inside", "xdg"][trial % 3] if trial < 3 else str(rng.choice(["home", "inside", "xdg"]))
    if kind == "home":
        env["HOME"] = str(locked)  # the home itself cannot be looked into
    elif kind == "inside":
        env["HOME"] = str(locked / "user")  # a home under a folder that cannot be looked into
    else:
        env["HOME"] = str(tmp_path)
        env["XDG_CACHE_HOME"] = str(locked / "cache")
    env.update(PYTHONPATH=str(site), PYTHONDONTWRITEBYTECODE="1", MPLCONFIGDIR=str(tmp_path / "mpl"))
    for p in [site, *site.rglob("*")]:
        p.chmod(p.stat().st_mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
    locked.chmod(0)
    code = (
        "import sys, coverplan, os; assert coverplan.__file__.startswith(sys.argv[1]); "
        "from coverplan.jit.cache import kernels_cached; kernels_cached(); print(os.environ.get('NUMBA_CACHE_DIR'))"
    )
    try:
        r = subprocess.run(
            [*_NO_DAC, sys.executable, "-c", code, str(site)], env=env, cwd=tmp_path, capture_output=True, text=True,
            timeout=600,
        )  # fmt: skip
    finally:
        locked.chmod(0o700)
        for p in [site, *site.rglob("*")]:
            p.chmod(p.stat().st_mode | stat.S_IWUSR)
    assert r.returncode == 0 and "Traceback" not in r.stderr, (kind, r.stderr[-2000:])
    chosen = r.stdout.strip().splitlines()[-1]
    assert chosen.startswith(os.path.realpath(os.environ.get("TMPDIR", "/tmp"))) or chosen.startswith("/tmp"), (
        kind,
        chosen,
    )
