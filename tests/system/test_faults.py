"""Seeded fault injection: tampered plans, duplicate-heavy inputs under short limits, signals.

Fast by default (a few dozen trials in all); ``COVERPLAN_FAULT_TRIALS=500``
runs the long version.  Every trial is seeded by its number, and a failure
names it, so it can be re-run alone.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import tamper
from conftest import _VERIFIER, VERIFY_SCRIPT, assert_valid_plan, wait_for_signal_handlers

import coverplan
from coverplan.exceptions import InputError
from coverplan.io import write_points_csv

TRIALS = int(os.environ.get("COVERPLAN_FAULT_TRIALS", "30"))


# ---------------------------------------------------------------- tampered plans


def test_tampered_plans_get_one_verdict():
    bases = tamper.base_plans(seed=3)
    dis, valid, invalid = tamper.disagreements(_VERIFIER, bases, trials=40 * TRIALS, seed=TRIALS)
    assert dis == [], dis[:10]
    assert valid > 0 and invalid > 0


# ---------------------------------------------------------------- degenerate inputs under short limits


def _degenerate(rng) -> tuple[str, np.ndarray]:
    n = int(rng.integers(2, 4000))
    kind = ["copies", "few", "column", "row", "band", "grid"][int(rng.integers(6))]
    if kind == "copies":
        xy = np.tile(rng.uniform(0, 300, 2), (n, 1))
    elif kind == "few":  # a handful of distinct points, each many times
        base = rng.uniform(0, 300, (int(rng.integers(1, 6)), 2))
        xy = base[rng.integers(0, base.shape[0], n)]
    elif kind == "column":
        xy = np.column_stack([np.full(n, rng.uniform(0, 300)), rng.uniform(0, 300, n)])
    elif kind == "row":
        xy = np.column_stack([rng.uniform(0, 450, n), np.full(n, rng.uniform(0, 300))])
    elif kind == "band":
        xy = np.column_stack([rng.uniform(0, 450, n), rng.uniform(0, 16, n)])
    else:
        g = np.arange(int(np.sqrt(n)) + 1) * float(rng.choice([0.0, 8.0, 16.0, 80.0, 96.0]))
        xy = np.array([(a, b) for a in g for b in g])[:n]
    return kind, xy


@pytest.mark.parametrize("trial", range(max(3, TRIALS // 3)))
def test_degenerate_input_under_a_short_limit(trial, cpu_clock):
    # the limit on the planner's clock, here the process's CPU seconds (the machine's load does not move it):
    # a stage that cannot be cut short on such an input (a quadratic query on copies) overruns it on any clock
    rng = np.random.default_rng(1000 + trial)
    kind, xy = _degenerate(rng)
    k = int(rng.integers(1, 9))
    limit = float(rng.choice([0.05, 0.2, 0.5, 1.0]))
    passes = rng.integers(0, 3, xy.shape[0]) if rng.random() < 0.3 else None
    t = cpu_clock()
    try:
        p = coverplan.solve(xy, coverplan.Machine(heads=k), time_limit=limit, seed=trial, passes=passes).plan
    except InputError as e:  # one clear error is the other allowed outcome
        assert "\n" not in str(e) and len(str(e)) < 300
        return
    spent = cpu_clock() - t
    assert spent <= 10 * limit + 5, f"trial {trial}: {kind} N={xy.shape[0]} K={k}: {spent:.1f} CPU s at {limit} s"
    assert_valid_plan(xy, p)
    assert not p.interrupted and p.n_points == xy.shape[0]


# ---------------------------------------------------------------- signals at random moments


def _traceback(stderr: str) -> bool:
    return "Traceback" in stderr or "internal error" in stderr


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
@pytest.mark.parametrize("trial", range(max(4, TRIALS // 5)))
def test_signal_at_a_random_moment(tmp_path, trial):
    rng = np.random.default_rng(2000 + trial)
    n = int(rng.integers(500, 6000))
    xy = np.column_stack([rng.uniform(0, 450, n), rng.uniform(0, 300, n)])
    if rng.random() < 0.3:
        xy[: n // 2] = xy[0]  # duplicate-heavy
    pts = tmp_path / "pts.csv"
    write_points_csv(pts, xy)
    out = tmp_path / "plan.json"
    sig = signal.SIGINT if rng.random() < 0.5 else signal.SIGTERM
    k = int(rng.choice([1, 2, 4, 8]))
    # any moment from the program's first line on (the command's imports included), however busy the machine
    when = float(rng.choice([rng.uniform(0.0, 0.5), rng.uniform(0.5, 4.0)]))
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "coverplan",
            "plan",
            str(pts),
            "-o",
            str(out),
            "-k",
            str(k),
            "--time-limit",
            "4",
            "--quiet",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    wait_for_signal_handlers(proc, signal.SIGINT, signal.SIGTERM)
    time.sleep(when)
    sent = proc.poll() is None
    if sent:
        proc.send_signal(sig)
    try:
        _, stderr = proc.communicate(timeout=600)  # a hang, not a slow machine: the run has a 4 s limit
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail(f"trial {trial}: {sig.name} at {when:.2f} s: still running after 600 s")
    what = f"trial {trial}: {sig.name} at {when:.2f} s, N={n}, K={k}: exit {proc.returncode}, stderr {stderr[-400:]!r}"
    assert not _traceback(stderr), what
    stray = [f.name for f in tmp_path.iterdir() if f.name not in ("pts.csv", "plan.json")]
    assert stray == [], what
    if proc.returncode == 0:  # finished before the signal could stop it
        assert out.exists(), what
        _contract_ok(pts, out, what)
        return
    assert proc.returncode == 130, what
    if out.exists():
        d = json.loads(out.read_text())
        assert d.get("interrupted") is True, what
        _contract_ok(pts, out, what)


def _contract_ok(pts, out, what):
    r = subprocess.run(
        [sys.executable, str(VERIFY_SCRIPT), str(pts), str(out)], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0, (what, r.stdout)


# ---------------------------------------------------------------- slots given through the API


def _slot_input(rng) -> tuple[str, coverplan.PointSet]:
    """A seeded point set with slots (rows of hits) and holes; ``kind`` a fault of its slots list, or ``"valid"``."""
    from coverplan.io.read.excellon import slot_hits

    n_holes = int(rng.integers(0, 80))
    xy = [np.column_stack([rng.uniform(0, 250, n_holes), rng.uniform(0, 80, n_holes)])]
    slots, start = [], n_holes
    for _ in range(int(rng.integers(1, 12))):
        a = rng.uniform(0, 250, 2)
        b = a + rng.uniform(-3, 3, 2)
        h = slot_hits([a, b], float(rng.choice([0.8, 1.0, 2.0])), 0.01)
        if len(h) < 2:
            continue
        xy.append(h)
        slots.append(list(range(start, start + len(h))))
        start += len(h)
    n = start
    kinds = ["valid", "shared", "one-hit", "outside", "negative", "repeated", "empty", "float"]
    kind = str(rng.choice(kinds, p=[0.3, 0.15, 0.15, 0.1, 0.1, 0.1, 0.05, 0.05]))
    if not slots:
        kind = "valid"
    i = int(rng.integers(len(slots))) if slots else 0
    if kind == "shared" and len(slots) >= 2:  # two slots share a point: a plan would drill it twice
        j = (i + 1) % len(slots)
        slots[j] = slots[j] + [slots[i][int(rng.integers(len(slots[i])))]]
    elif kind == "shared":
        kind = "repeated"
    if kind == "one-hit":
        slots.append([int(rng.integers(n))] if rng.random() < 0.5 else [slots[i][0]])
    elif kind == "outside":
        slots[i] = slots[i] + [n + int(rng.integers(0, 5))]
    elif kind == "negative":
        slots[i] = [-1 - int(rng.integers(0, 3))] + slots[i]
    elif kind == "repeated":
        slots[i] = slots[i] + [slots[i][0]]
    elif kind == "empty":
        slots.append([])
    elif kind == "float":
        slots[i] = [float(v) for v in slots[i]]
    tool = np.zeros(n, dtype=np.int64)
    return kind, coverplan.PointSet(xy=np.vstack(xy), tool=tool, tools=[], fmt="excellon", slots=slots)


@pytest.mark.parametrize("trial", range(max(12, TRIALS)))
def test_slot_inputs_through_the_api_plan_validly_or_refuse_in_one_line(trial):
    """Slots sharing a point, of one hit, with an index outside the points, ...: one clear error, never a plan
    that drills a point twice, never an error from inside the planner (an IndexError)."""
    rng = np.random.default_rng(4000 + trial)
    kind, ps = _slot_input(rng)
    k = int(rng.integers(1, 4))
    try:
        p = coverplan.solve(ps, coverplan.Machine(heads=k), time_limit=float(rng.choice([0.5, 2.0])), seed=trial).plan
    except (InputError, TypeError, ValueError) as e:
        assert kind != "valid", f"trial {trial}: a valid input refused: {e}"
        assert type(e) is not IndexError and "\n" not in str(e) and len(str(e)) < 300, f"trial {trial}: {e!r}"
        return
    assert kind == "valid", f"trial {trial}: slots that are {kind} were planned"
    assert_valid_plan(ps.xy, p)
    assert p.n_points == len(ps) and p.slots == [list(s) for s in ps.slots]
    assert sorted(int(v) for v in p.steps[p.steps >= 0]) == list(range(len(ps)))  # every point once


# ---------------------------------------------------------------- full and read-only filesystems


@pytest.fixture
def small_tmpfs(tmp_path):
    """A 256 KiB tmpfs (root only; skipped with the reason where it cannot be mounted)."""
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(mnt)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip()[:200]}")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def _plan_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "coverplan.cli.app", "plan", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=600,
    )


#: ``coverplan plan ARGS`` with the reading of the input and the planning replaced by one line on stderr, exit 1
_NO_WORK = """
import sys
import coverplan.io.read.recorded as recorded
import coverplan.planner as planner

def work(*args, **kwargs):
    sys.exit("coverplan: the work began")

recorded.read_input = planner.solve = work
from coverplan.cli.app import main
main(["plan", *sys.argv[1:]], prog_name="coverplan")
"""


def _plan_cli_without_work(*args):
    """``coverplan plan ARGS`` that exits 1 with "the work began" once it reads the input or plans."""
    return subprocess.run(
        [sys.executable, "-c", _NO_WORK, *map(str, args)], capture_output=True, text=True, timeout=600
    )


def test_full_filesystem_leaves_no_output_and_keeps_old_files(tmp_path, small_tmpfs):
    rng = np.random.default_rng(21)
    src = tmp_path / "p.csv"
    write_points_csv(src, rng.uniform(0, 300, (3000, 2)))
    old = small_tmpfs / "plan.json"
    old.write_text("old plan\n")
    # the page and the picture do not fit in 256 KiB: the run fails while writing, and leaves nothing of its own
    r = _plan_cli(
        src,
        "-o",
        old,
        "--html",
        small_tmpfs / "v.html",
        "--plot",
        small_tmpfs / "p.png",
        "--steps-csv",
        small_tmpfs / "s.csv",
        "--force",
        "-q",
    )
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert sorted(p.name for p in small_tmpfs.iterdir()) == ["plan.json"]
    assert old.read_text() == "old plan\n"


def test_read_only_filesystem_is_refused_before_any_work(tmp_path, small_tmpfs):
    rng = np.random.default_rng(22)
    src = tmp_path / "p.csv"
    write_points_csv(src, rng.uniform(0, 300, (500, 2)))
    r = subprocess.run(["mount", "-o", "remount,ro", str(small_tmpfs)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot remount read-only: {r.stderr.strip()[:200]}")
    r = _plan_cli(src, "-o", tmp_path / "plan.json", "--plot", small_tmpfs / "p.png", "-q")
    assert r.returncode == 2 and "not writable" in r.stderr, r.stderr
    assert not (tmp_path / "plan.json").exists() and list(small_tmpfs.iterdir()) == []
    # refused at the door: the same command with its reading and planning made to fail never gets there
    r = _plan_cli_without_work(src, "-o", tmp_path / "plan.json", "--plot", small_tmpfs / "p.png", "-q")
    assert r.returncode == 2 and "not writable" in r.stderr and "the work began" not in r.stderr, r.stderr


# ---------------------------------------------------------------- the survey's classes, seeded


def _survey_case(rng, d):
    """One seeded case of a class that once lost a file, gave a silent wrong result or an internal error.

    Returns ``(args, expect, keep)``: the command line, ``"plan"`` (exit 0) or
    ``"error"`` (exit 2, one line), and files that must be unchanged after.
    """
    from pathlib import Path

    kind = [
        "copies",
        "clusters",
        "explicit-units",
        "hits-before-tool",
        "tour-over-instance",
        "linuxcnc-over-input",
        "special-target",
        "symlink-loop",
        "long-name",
        "bad-toml",
        "max-memory-inf",
    ][int(rng.integers(11))]
    pts = d / "pts.csv"
    n = int(rng.integers(50, 3000))
    if kind == "copies":
        write_points_csv(pts, np.tile(rng.uniform(0, 300, 2), (n, 1)))
        return kind, ["plan", pts, "-o", d / "p.json", "-k", int(rng.integers(1, 9)), "--time-limit", "1"], "plan", []
    if kind == "clusters":
        c = rng.uniform(0, 300, (int(rng.integers(1, 20)), 2))
        write_points_csv(pts, c[rng.integers(0, c.shape[0], n)] + rng.uniform(0, 1, (n, 2)))
        return kind, ["plan", pts, "-o", d / "p.json", "-k", int(rng.integers(1, 9)), "--time-limit", "1"], "plan", []
    if kind == "explicit-units":
        f = d / "hit.drl"
        size = float(rng.choice([0.45, 0.5, 1.0]))
        f.write_text(
            f"M48\nINCH,TZ\nT1C{size}\n%\nT1\nX0Y0\n" + ("X010000Y005000\n" if rng.random() < 0.5 else "") + "M30\n"
        )
        return kind, ["plan", f, "-o", d / "p.json", "-q"], "plan", []
    if kind == "hits-before-tool":
        f = d / "pre.drl"
        tools = "T1C0.8\n" if rng.random() < 0.5 else "T1C0.8\nT2C1.0\n"
        f.write_text(f"M48\nMETRIC,TZ\n{tools}%\nX10.0Y10.0\nX40.0Y10.0\nT1\nX40.0Y35.0\nX10.0Y35.0\nM30\n")
        return kind, ["plan", f, "-o", d / "p.json", "-q"], "plan" if tools.count("T") == 1 else "error", []
    if kind == "tour-over-instance":
        f = d / "a.tsp"
        f.write_text(
            "NAME : a\nTYPE : TSP\nDIMENSION : 6\nEDGE_WEIGHT_TYPE : MAX_2D\nNODE_COORD_SECTION\n"
            + "".join(f"{i + 1} {rng.uniform(0, 99):.3f} {rng.uniform(0, 99):.3f}\n" for i in range(6))
            + "EOF\n"
        )
        return kind, ["tsp", f, "-o", f, "--force"], "error", [f]
    if kind == "linuxcnc-over-input":
        cfg = d / "g-linuxcnc"
        cfg.mkdir()
        name = str(rng.choice(["coverplan.ini", "tool.tbl", "logger.hal", "coverplan.hal"]))
        write_points_csv(cfg / name, rng.uniform(0, 200, (40, 2)))
        extra = ["--force"] if rng.random() < 0.5 else []
        return kind, ["plan", cfg / name, "-o", d / "p.json", "--gcode-out", d / "g.ngc", *extra], "error", [cfg / name]
    write_points_csv(pts, rng.uniform(0, 300, (n, 2)))
    if kind == "special-target":
        fifo = d / "fifo.json"
        os.mkfifo(fifo)
        return kind, ["plan", pts, "-o", fifo, "--force"], "error", []
    if kind == "symlink-loop":
        a, b = d / "a.csv", d / "b.csv"
        a.symlink_to(b)
        b.symlink_to(a)
        if rng.random() < 0.5:
            return kind, ["plan", a, "-o", d / "p.json"], "error", []
        return kind, ["plan", pts, "-o", d / "p.json", "--steps-csv", b], "error", []
    if kind == "long-name":
        return kind, ["plan", pts, "-o", d / ("p" * int(rng.integers(236, 300)))], "error", []
    if kind == "bad-toml":
        m = d / "m.toml"
        bad = str(rng.choice(['robots = "two"', "robots = 0", "robots = -2"]))
        m.write_text(f"[machine]\n{bad}\n[x]\nvmax = 500\namax = 5000\n[y]\nvmax = 300\namax = 3000\n")
        if rng.random() < 0.5:
            m.write_text("[x]\nvmax = 1e-300\namax = 1e-300\n[y]\nvmax = 1e-300\namax = 1e-300\n")
        return kind, ["plan", pts, "-o", d / "p.json", "--kinematics", m], "error", []
    return kind, ["plan", pts, "-o", d / "p.json", "--max-memory", "inf", "--time-limit", "1"], "plan", [Path(pts)]


@pytest.mark.parametrize("trial", range(max(11, TRIALS)))
def test_survey_class_under_a_seed(tmp_path, trial):
    from click.testing import CliRunner

    from coverplan.cli.app import main

    rng = np.random.default_rng(3000 + trial)
    kind, args, expect, keep = _survey_case(rng, tmp_path)
    before = {p: p.read_bytes() for p in keep}
    r = CliRunner().invoke(main, [str(a) for a in args])
    text = r.output or ""
    where = f"trial {trial} ({kind}): exit {r.exit_code}: {text[-300:]}"
    assert "internal error" not in text and "Traceback" not in text, where
    if expect == "plan":
        assert r.exit_code == 0, where
        from coverplan.io import read_points

        assert_valid_plan(read_points(args[1]).xy, json.loads((tmp_path / "p.json").read_text()))
    else:
        lines = [ln for ln in text.splitlines() if ln.strip()]
        assert r.exit_code == 2 and lines[-1].startswith("coverplan: error:"), where
        assert not (tmp_path / "p.json").exists(), where
    for p, data in before.items():
        assert p.read_bytes() == data, where  # no input replaced
    assert not [p for p in tmp_path.rglob(".*.tmp")], where  # no temporaries left
