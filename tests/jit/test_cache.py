"""Numba's cache location for read-only installs, and the cold-cache notice of time-limited runs."""

from __future__ import annotations

import os
import subprocess
import sys

from coverplan.jit.cache import choose_cache_dir


def _only(*writable):
    allowed = [str(w) for w in writable]

    def access(path, mode):
        return any(str(path).startswith(a) for a in allowed)

    return access


def test_writable_package_keeps_numbas_own_cache(tmp_path):
    pkg = tmp_path / "site" / "coverplan"
    pkg.mkdir(parents=True)
    assert choose_cache_dir(pkg, tmp_path / "home", tmp_path / "tmp", access=_only(pkg)) is None


def test_read_only_install_with_unwritable_home_gets_the_temporary_folder(tmp_path, monkeypatch):
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    pkg, home, tmp = tmp_path / "site" / "coverplan", tmp_path / "home", tmp_path / "tmp"
    for d in (pkg, home, tmp):
        d.mkdir(parents=True)
    got = choose_cache_dir(pkg, home, tmp, access=_only(tmp))
    assert got is not None and str(got).startswith(str(tmp))
    # a writable home: numba's own user-wide cache works, nothing to set
    assert choose_cache_dir(pkg, home, tmp, access=_only(home, tmp)) is None


def test_cold_cache_is_detected_and_said(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    code = "from coverplan.jit.cache import kernels_cached; print(kernels_cached())"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert r.stdout.strip() == "False", r.stderr


def test_a_given_numba_cache_dir_is_kept(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "given"))
    code = "import coverplan, os; print(os.environ['NUMBA_CACHE_DIR'])"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert r.stdout.strip() == str(tmp_path / "given")
