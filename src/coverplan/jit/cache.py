"""Where numba caches coverplan's kernels, and whether they are compiled yet.

Coverplan's kernels are cached in the user's cache folder, one folder per
source digest (:mod:`coverplan.jit.compile`); where that folder cannot be written,
numba caches a kernel beside its source (``__pycache__``) or under
``~/.cache/numba``.  A read-only install run with an unwritable HOME has none
of these (a home that cannot even be looked into counts as unwritable), and
numba stops with "cannot cache function ...: no locator available".  :func:`ensure_cache_dir` then points ``NUMBA_CACHE_DIR`` at a
folder that is writable (``$XDG_CACHE_HOME`` or ``~/.cache``, else the
temporary folder).

:func:`kernels_cached` tells whether the kernels a plan needs are in the
cache: on a cold cache the first run compiles them (tens of seconds, partly
in a second process: :mod:`coverplan.jit.warmup`) before and while it
plans, and a time limit cannot hold that run.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

#: Seconds the first run takes to compile the kernels of a plan (measured: the demo 13 s against 1.4 s warm on a
#: 2-vCPU AMD EPYC, benchmarks/bench_first_run.py; a slower processor takes up to twice that).
COMPILE_SECONDS = 15


def _writable(folder: Path, access=os.access) -> bool:
    """Whether ``folder`` can be made and written: its nearest existing ancestor is a writable folder.

    A folder that cannot even be looked at (a home of another user, mode 700: stat fails with EACCES)
    is not writable; the question never raises.
    """
    probe = folder
    try:
        while not probe.exists():
            if probe.parent == probe:
                return False
            probe = probe.parent
        return probe.is_dir() and access(probe, os.W_OK | os.X_OK)
    except OSError:
        return False


def choose_cache_dir(package: Path, home: Path | None, tmp: Path, access=os.access) -> Path | None:
    """The folder to give numba, or None when its own locations work (the package's or the user's cache)."""
    if _writable(package / "__pycache__", access):
        return None
    user = Path(os.environ.get("XDG_CACHE_HOME") or (home / ".cache" if home else tmp))
    if home is not None and _writable(user / "numba", access):
        return None
    for base in (user / "coverplan", tmp / f"coverplan-numba-{os.getuid() if hasattr(os, 'getuid') else 0}"):
        if _writable(base, access):
            return base
    return None


def ensure_cache_dir() -> Path | None:
    """Set ``NUMBA_CACHE_DIR`` when numba would find no writable cache location; returns the folder set."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    try:
        home = Path.home()
    except (RuntimeError, KeyError, OSError):
        home = None
    chosen = choose_cache_dir(Path(__file__).resolve().parents[1], home, Path(tempfile.gettempdir()))
    if chosen is not None:
        os.environ["NUMBA_CACHE_DIR"] = str(chosen)
        import sys

        if "numba" in sys.modules:  # already imported: its config was read
            # lazy: numba reads its configuration when first imported
            from numba.core import config

            config.CACHE_DIR = str(chosen)
    return chosen


def kernels_cached() -> bool:
    """Whether an earlier run cached the kernels every plan uses (the travel sum, the idle-head placement).

    Kernels of stages some plans skip (K > 2 splits, the time objective) may
    still compile on their first use; this catches the first run after an
    install or an upgrade, which compiles nearly all of them.
    """
    # lazy: the command line starts without numba and the planner
    from coverplan.jit.compile import cached
    from coverplan.machine import closed_chebyshev_travel, place_idle_x

    return cached(closed_chebyshev_travel, place_idle_x)
