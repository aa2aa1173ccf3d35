"""The G-code program run on LinuxCNC itself: the simulator, headless, with the sample configuration.

``--gcode-out`` writes the program and a sample configuration beside it (INI, HAL, tool table, the
user M-code scripts ``M100``, ``M101``).  Here that configuration is started with Debian's
``linuxcnc`` (``linuxcnc-uspace``: POSIX threads, no realtime kernel), derived for a run without a
screen: ``[DISPLAY] DISPLAY`` is ``tests/linuxcnc_sim.py`` (it drives the controller through the
``linuxcnc`` Python module: E-stop reset, machine on, home, AUTO run to the end), and each user
M-code script is wrapped so that, after the sample script itself has run (it sets the head's HAL
signals), it appends ``head P Q`` and the joints' positions to a log.  The log must be the plan's
holes: every firing once, per head in the plan's order, each at its point.
"""

from __future__ import annotations

import json
import os
import pwd
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest
from conftest import DATA, ROOT, assert_valid_plan
from scipy.spatial import cKDTree

from coverplan.io.write.gcode import MCODE_BASE, TABLE_AXIS, head_axes, write_gcode

DEBIAN_PYTHON = "/usr/bin/python3"
DRIVER = ROOT / "tests" / "linuxcnc_sim.py"
BOARD = DATA / "excellon" / "boards" / "ulx3s-PTH.drl"
AXES = "XYZABCUVW"


def _missing() -> str | None:
    if shutil.which("linuxcnc") is None or shutil.which("halcmd") is None:
        return "LinuxCNC is not installed (apt-get install linuxcnc-uspace): no linuxcnc / halcmd on PATH"
    r = subprocess.run([DEBIAN_PYTHON, "-c", "import linuxcnc"], capture_output=True, text=True)
    if r.returncode != 0:
        return (
            f"{DEBIAN_PYTHON} cannot import LinuxCNC's linuxcnc module: " + (r.stderr.strip() or "?").splitlines()[-1]
        )
    return None


MISSING = _missing() if os.path.exists(DEBIAN_PYTHON) else f"{DEBIAN_PYTHON} is missing"


def _wrap_mcodes(cfg: Path, k: int, log: Path) -> None:
    """Each ``M1rr`` becomes: the sample script, then one log line ``r P Q joint0 joint1 ...``."""
    joints = " ".join(f"$(halcmd -s getp joint.{j}.pos-fb)" for j in range(k + 1))
    for r in range(k):
        m = cfg / f"M{MCODE_BASE + r}"
        sample = cfg / f"sample-M{MCODE_BASE + r}"
        m.rename(sample)
        m.write_text(f'#!/bin/sh\n"{sample}" "$@" || exit 1\necho "{r} $1 $2 {joints}" >> "{log}"\n')
        m.chmod(0o755)


def _derive_sim(cfg: Path) -> None:
    """The sample INI with the headless driver as its display (everything else as written)."""
    ini = cfg / "coverplan.ini"
    text = ini.read_text()
    assert re.search(r"^DISPLAY = axis$", text, re.M), "the sample INI names its display"
    ini.write_text(re.sub(r"^DISPLAY = axis$", f"DISPLAY = {DRIVER}", text, flags=re.M))


def _run_linuxcnc(cfg: Path, program: Path, result: Path, home: Path, timeout: float) -> subprocess.CompletedProcess:
    env = dict(
        os.environ,
        COVERPLAN_SIM_PROGRAM=str(program),
        COVERPLAN_SIM_RESULT=str(result),
        COVERPLAN_SIM_TIMEOUT=str(timeout),
        HOME=str(home),  # linuxcnc_print.txt and linuxcnc_debug.txt go here
    )
    env.pop("DISPLAY", None)
    if os.geteuid() == 0:  # rtapi_app refuses root without a user to drop to
        env["RTAPI_UID"] = str(pwd.getpwnam("nobody").pw_uid)
        env["RTAPI_FIFO_PATH"] = str(home / "fifo" / "rtapi_fifo")
    proc = subprocess.Popen(
        ["linuxcnc", str(cfg / "coverplan.ini")],
        cwd=cfg,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        out, _ = proc.communicate(timeout=timeout + 120)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, 15)  # the run this test started, and only it
        out, _ = proc.communicate(timeout=60)
        pytest.fail(f"LinuxCNC did not finish within {timeout + 120:g} s:\n{out[-2000:]}")
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, "")


def _why_not_started(home: Path, out: str) -> str:
    """The lines of LinuxCNC's output that say why it could not start."""
    text = out
    for name in ("linuxcnc_print.txt", "linuxcnc_debug.txt"):
        f = home / name
        if f.exists():
            text += "\n" + f.read_text(errors="replace")
    keys = ("fail", "error", "refus", "cannot", "can't", "not ", "denied", "exited")
    lines = [ln.strip() for ln in text.splitlines() if any(k in ln.lower() for k in keys)]
    return "; ".join(dict.fromkeys(lines))[:1500] or text.strip()[-1500:]


@pytest.mark.slow
@pytest.mark.skipif(MISSING is not None, reason=MISSING or "")
def test_a_real_board_runs_on_the_linuxcnc_simulator():
    import coverplan
    from coverplan.kinematics import head_placement

    if shutil.which("linuxcnc") and subprocess.run(["pgrep", "-x", "milltask"], capture_output=True).returncode == 0:
        pytest.skip("another LinuxCNC is running on this machine (one controller at a time shares its memory)")
    ps = coverplan.read_points(BOARD)
    machine = coverplan.Machine(heads=2, delta=8.0, s_min=40.0)
    plan = coverplan.solve(ps, machine, split="greedy", search="none", time_limit=20, seed=0).plan
    assert_valid_plan(ps.xy, plan)
    steps = np.asarray(plan.steps).reshape(-1, 2)
    assert ((steps >= 0).sum(axis=1) == 2).sum() > 100, "a program where both heads work together"
    work = Path(tempfile.mkdtemp(prefix="coverplan-linuxcnc-"))
    try:
        os.chmod(work, 0o755)
        (work / "fifo").mkdir()
        os.chmod(work / "fifo", 0o1777)  # rtapi_app runs as the dropped-to user
        program = work / "board.ngc"
        write_gcode(program, plan, ps, title="ulx3s-PTH on two heads")
        cfg = work / "board-linuxcnc"
        log, result = work / "fired.log", work / "result.json"
        _wrap_mcodes(cfg, 2, log)
        _derive_sim(cfg)
        run = _run_linuxcnc(cfg, program, result, work, timeout=900)
        if not result.exists():  # the display never ran: LinuxCNC itself could not start here
            pytest.skip("LinuxCNC's simulator could not start in this container: " + _why_not_started(work, run.stdout))
        res = json.loads(result.read_text())
        assert res["error"] is None, f"{res}\n{run.stdout[-1500:]}"
        assert res["stage"] == "done" and not res["errors"], res

        letters = head_axes(2)
        coords = [a for a in AXES if a in (TABLE_AXIS, *letters)]  # joint j is the j-th of XYZABCUVW used
        rows = [ln.split() for ln in log.read_text().splitlines()] if log.exists() else []
        fired = [(int(r[0]), float(r[1]), float(r[2]), *map(float, r[3:])) for r in rows]
        expected = [(r, int(steps[t, r])) for t in range(len(steps)) for r in range(2) if steps[t, r] >= 0]
        assert len(fired) == len(expected) == ps.n, (len(fired), len(expected))
        centres, table = head_placement(plan)
        t_of = [t for t in range(len(steps)) for r in range(2) if steps[t, r] >= 0]
        for (head, dx, dy, *joint), (r, p), t in zip(fired, expected, t_of, strict=True):
            assert head == r
            centre = joint[coords.index(letters[r])]
            table_y = joint[coords.index(TABLE_AXIS)]
            assert abs(centre - centres[t, r]) < 1e-3 and abs(table_y - table[t]) < 1e-3  # the controller's own
            assert np.hypot(centre + dx - ps.xy[p, 0], table_y + dy - ps.xy[p, 1]) < 2e-3, (t, r, p)
        # per head, the holes the controller drilled (the nearest hole of each firing) in the plan's order
        at = np.array([(j[coords.index(letters[h])] + dx, j[coords.index(TABLE_AXIS)] + dy) for h, dx, dy, *j in fired])
        dist, hole = cKDTree(ps.xy).query(at)
        assert dist.max() < 2e-3 and sorted(hole.tolist()) == list(range(ps.n)), "every hole fired once"
        for r in range(2):
            drilled = [int(q) for (h, *_), q in zip(fired, hole, strict=True) if h == r]
            assert drilled == [int(q) for q in steps[:, r] if q >= 0]
    finally:
        shutil.rmtree(work, ignore_errors=True)
