"""The wheel installs with its demo data and runs from a read-only folder.

Builds the wheel, installs it (no dependencies: those of this environment are
used) into a fresh folder, mounts that folder read-only (a bind mount: root
ignores permission bits, a read-only file system it cannot) and runs
``coverplan demo`` from it twice at the same time: numba cannot write its cache
beside the package and must fall back to the user's cache, and two processes
compiling at once must both succeed.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from conftest import ROOT

pytestmark = pytest.mark.slow


def _can_mount_read_only(work: Path) -> bool:
    a, b = work / "probe_src", work / "probe_mnt"
    a.mkdir()
    b.mkdir()
    ok = subprocess.run(["mount", "--bind", str(a), str(b)], capture_output=True).returncode == 0
    if ok:
        subprocess.run(["umount", str(b)], capture_output=True)
    return ok


def test_wheel_runs_read_only_and_concurrently():
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("needs root (as CI runs) to mount the installed package read-only")
    work = Path(tempfile.mkdtemp(prefix="coverplan-wheel-"))
    mnt = work / "ro"
    mounted = False
    try:
        if not _can_mount_read_only(work):
            pytest.skip("bind mounts are not allowed here")
        dist, target, copy = work / "dist", work / "site", work / "source"
        # build from a copy, so that the build leaves nothing in the checkout
        shutil.copytree(
            ROOT,
            copy,
            ignore=shutil.ignore_patterns(
                ".git", "build", "*.egg-info", "__pycache__", ".pytest_cache", ".hypothesis", "benchmarks"
            ),
        )
        r = subprocess.run(
            [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(copy)],
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert r.returncode == 0, r.stderr
        wheel = next(dist.glob("coverplan-*.whl"))
        r = subprocess.run(
            [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target), str(wheel)],
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert r.returncode == 0, r.stderr
        assert (target / "coverplan" / "data" / "pcb3038.tsp").exists()
        assert (target / "coverplan" / "data" / "machines" / "laser.toml").exists()
        assert (target / "coverplan" / "data" / "viewer.html").exists()
        mnt.mkdir()
        assert subprocess.run(["mount", "--bind", str(target), str(mnt)]).returncode == 0
        mounted = True
        assert subprocess.run(["mount", "-o", "remount,bind,ro", str(mnt)]).returncode == 0
        with pytest.raises(OSError):
            (mnt / "coverplan" / "probe").write_text("x")
        home = work / "home"
        home.mkdir()
        # the install is checked as a user with this home would run it: none of the caller's cache settings
        env = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "XDG_", "PYTHON", "COVERPLAN_"))}
        env.update(HOME=str(home), PYTHONPATH=str(mnt), PYTHONDONTWRITEBYTECODE="1")
        code = (
            "import coverplan, sys; assert coverplan.__file__.startswith(sys.argv[1]), coverplan.__file__; "
            "from coverplan.cli.app import main; sys.argv = ['coverplan', 'demo', '--out', sys.argv[2], '-q']; main()"
        )
        procs = [
            subprocess.Popen(
                [sys.executable, "-c", code, str(mnt), str(home / f"demo{i}")],
                env=env,
                cwd=str(home),
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
            )
            for i in range(2)
        ]
        for p in procs:
            out, err = p.communicate(timeout=900)
            assert p.returncode == 0, err[-2000:]
            assert "wrote" in out
        for i in range(2):
            assert (home / f"demo{i}" / "plan.json").stat().st_size > 1000
        assert list(home.rglob("*.nbi")), "numba should have cached in the user's folder"
    finally:
        if mounted:
            subprocess.run(["umount", str(mnt)], capture_output=True)
        shutil.rmtree(work, ignore_errors=True)
