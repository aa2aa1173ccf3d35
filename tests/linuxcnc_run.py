"""Run a plan's G-code program on LinuxCNC's simulator, headless, and read the controller's fire log.

Used by the slow LinuxCNC tests and by ``benchmarks/bench_linuxcnc.py``.  The configuration is the
sample one :func:`coverplan.io.write.gcode.write_gcode` writes beside the program, with one change: the
INI's ``[DISPLAY] DISPLAY`` is ``tests/linuxcnc_sim.py`` (run by Debian's ``/usr/bin/python3``: it
takes the machine out of E-stop, turns it on, homes, and runs the program in AUTO to its end
through the ``linuxcnc`` module).  Its ``logger.hal`` writes the fire log
(:mod:`coverplan.io.read.firelog`).  Run as root, LinuxCNC's ``rtapi_app`` needs ``RTAPI_UID`` (a user to
drop to: ``nobody``) and a ``RTAPI_FIFO_PATH`` that user can write.
"""

from __future__ import annotations

import json
import os
import pwd
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEBIAN_PYTHON = "/usr/bin/python3"
DRIVER = ROOT / "tests" / "linuxcnc_sim.py"


def missing() -> str | None:
    """Why LinuxCNC cannot run here, or None."""
    if not os.path.exists(DEBIAN_PYTHON):
        return f"{DEBIAN_PYTHON} is missing"
    if shutil.which("linuxcnc") is None or shutil.which("halcmd") is None:
        return "LinuxCNC is not installed (apt-get install linuxcnc-uspace): no linuxcnc / halcmd on PATH"
    r = subprocess.run([DEBIAN_PYTHON, "-c", "import linuxcnc"], capture_output=True, text=True)
    if r.returncode != 0:
        return (
            f"{DEBIAN_PYTHON} cannot import LinuxCNC's linuxcnc module: " + (r.stderr.strip() or "?").splitlines()[-1]
        )
    return None


def another_running() -> bool:
    """True when another LinuxCNC runs here (one controller at a time shares its memory): a ``milltask`` that
    is not a zombie.  The task of a run that has ended is reparented to PID 1 and stays a zombie until that
    reaps it, which may be seconds later: it holds nothing and is not another LinuxCNC."""
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            text = stat.read_text()
        except OSError:  # the process ended while we looked
            continue
        name, _, rest = text.partition("(")[2].rpartition(")")
        if name == "milltask" and rest.split()[:1] != ["Z"]:
            return True
    return False


@dataclass
class Run:
    """One run: the display's ``result`` (None when LinuxCNC never started it), LinuxCNC's output,
    the fire log's path and why LinuxCNC could not start (when it could not)."""

    result: dict | None
    output: str
    log: Path
    why_not: str


def derive_sim(cfg: Path) -> None:
    """The sample INI with the headless driver as its display (everything else as written)."""
    ini = cfg / "coverplan.ini"
    text = ini.read_text()
    if not re.search(r"^DISPLAY = axis$", text, re.M):
        raise AssertionError("the sample INI names its display")
    ini.write_text(re.sub(r"^DISPLAY = axis$", f"DISPLAY = {DRIVER}", text, flags=re.M))


def prepare(work: Path) -> None:
    """A work folder LinuxCNC's dropped-to user can use."""
    os.chmod(work, 0o777)
    (work / "fifo").mkdir(exist_ok=True)
    os.chmod(work / "fifo", 0o1777)


def run_linuxcnc(cfg: Path, program: Path, work: Path, timeout: float) -> Run:
    """Run ``program`` with the (derived) configuration in ``cfg``; ``timeout`` s for the program."""
    from coverplan.io.write.gcode import FIRE_LOG

    result = work / "result.json"
    if result.exists():
        result.unlink()
    os.chmod(cfg, 0o777)  # the logger (run as the dropped-to user) writes its log here
    env = dict(
        os.environ,
        COVERPLAN_SIM_PROGRAM=str(program),
        COVERPLAN_SIM_RESULT=str(result),
        COVERPLAN_SIM_TIMEOUT=str(timeout),
        HOME=str(work),  # linuxcnc_print.txt and linuxcnc_debug.txt go here
    )
    env.pop("DISPLAY", None)
    if os.geteuid() == 0:  # rtapi_app refuses root without a user to drop to
        env["RTAPI_UID"] = str(pwd.getpwnam("nobody").pw_uid)
        env["RTAPI_FIFO_PATH"] = str(work / "fifo" / "rtapi_fifo")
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
        os.killpg(proc.pid, 15)  # the run this function started, and only it
        out, _ = proc.communicate(timeout=60)
        raise AssertionError(f"LinuxCNC did not finish within {timeout + 120:g} s:\n{out[-2000:]}") from None
    res = json.loads(result.read_text()) if result.exists() else None
    return Run(res, out, cfg / FIRE_LOG, "" if res is not None else why_not_started(work, out))


def why_not_started(home: Path, out: str) -> str:
    """The lines of LinuxCNC's output that say why it could not start."""
    text = out
    for name in ("linuxcnc_print.txt", "linuxcnc_debug.txt"):
        f = home / name
        if f.exists():
            text += "\n" + f.read_text(errors="replace")
    keys = ("fail", "error", "refus", "cannot", "can't", "not ", "denied", "exited")
    lines = [ln.strip() for ln in text.splitlines() if any(k in ln.lower() for k in keys)]
    return "; ".join(dict.fromkeys(lines))[:1500] or text.strip()[-1500:]
