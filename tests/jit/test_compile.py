"""Where coverplan's kernels are cached: one folder per source digest, shared by every install of that source."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from coverplan.jit import compile as _jit


def _copy_package(tmp_path) -> Path:
    dst = tmp_path / "coverplan"
    shutil.copytree(_jit.PACKAGE, dst, ignore=shutil.ignore_patterns("__pycache__", "*.nb[ic]"))
    return dst


def _digest(package: Path) -> str:
    return _jit.source_digest.__wrapped__(package)


def test_a_copy_elsewhere_has_the_same_digest(tmp_path):
    assert _digest(_copy_package(tmp_path)) == _jit.source_digest()


def test_the_digest_follows_kernels_and_what_they_import_not_the_face(tmp_path):
    pkg = _copy_package(tmp_path)
    before = _digest(pkg)
    face = pkg / "cli" / "app.py"
    face.write_text(face.read_text() + "\n# the face changed\n")
    assert _digest(pkg) == before
    # a callee's module (the time model, called by the joint search's kernels) changed
    compiled = pkg / "kinematics" / "compiled.py"
    compiled.write_text(compiled.read_text() + "\n# a kernel changed\n")
    after_kernel = _digest(pkg)
    assert after_kernel != before
    # a module kernels import (constants frozen into compiled code) changed
    resources = pkg / "resources.py"
    resources.write_text(resources.read_text() + "\n# a constant's module changed\n")
    assert _digest(pkg) not in (before, after_kernel)


def _index_path(env) -> str:
    code = "from coverplan.machine import closed_chebyshev_travel as k; print(k._cache._cache_file._index_path)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    return r.stdout.strip()


def test_kernels_are_cached_in_the_users_cache_under_the_digest(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path / "xdg")
    tag = f"py{sys.version_info[0]}{sys.version_info[1]}-{_jit.source_digest()}"
    want = tmp_path / "xdg" / "coverplan" / "numba" / tag / "machine.closed_chebyshev_travel-"
    assert _index_path(env).startswith(str(want))


def test_a_given_numba_cache_dir_still_wins(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "given"), XDG_CACHE_HOME=str(tmp_path / "xdg"))
    assert _index_path(env).startswith(str(tmp_path / "given"))


def test_old_source_folders_are_pruned_to_the_newest(tmp_path):
    root = tmp_path / "numba"
    for i in range(_jit.KEEP + 3):
        d = root / f"py311-{i:016x}"
        d.mkdir(parents=True)
        os.utime(d, (1000 + i, 1000 + i))
    keep = root / "py311-current"
    keep.mkdir()
    _jit._prune(root, keep)
    left = sorted(p.name for p in root.iterdir())
    newest = [f"py311-{i:016x}" for i in range(4, _jit.KEEP + 3)]
    assert left == sorted([*newest, "py311-current"])
    assert len(left) == _jit.KEEP
