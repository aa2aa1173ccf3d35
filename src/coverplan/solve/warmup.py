"""The first run on an empty numba cache: the later stages' kernels compiled in a second process.

Numba compiles a kernel on its first call and caches it on disk (see
:mod:`coverplan._numba_cache`).  On an empty cache a plan spends most of its
time compiling, one kernel after another, on one core: the split's matching
and the TSP engine first, then the joint search, the idle-head placement and
the time model.  :func:`start` runs, beside the planning, a small plan of the
same machine and choices in a second Python process, with the band greedy
split and tours short enough for Held-Karp: it compiles the joint search's
kernels and those after it, with the same types, while this process compiles
the split and the tour.  Before the joint search :func:`wait` waits for that
process, and the kernels then load from the cache instead of compiling twice.

The warm-up starts only when the search's kernels are not cached yet, the
run may use 2 or more threads and ``COVERPLAN_WARMUP`` is not ``0``; it never
changes a plan (it only fills the cache) and a failure in it is silent: the
planning then compiles what it needs itself, as it would without it.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import threading
import time
from dataclasses import replace

__all__ = ["POINTS", "WAIT_S", "finish", "search_kernels_cached", "start", "wait", "warm_plan", "wanted"]

POINTS = 9
"""Points of the warm-up's plan: every tour of it (over its steps, the one-head guard's over its points)
short enough for Held-Karp (:data:`coverplan.tsp.solver.EXACT_MAX_N`), so that it never compiles the TSP
engine this process compiles; enough for the joint search to compile every move."""

WAIT_S = 120.0
"""The longest :func:`wait` waits for the warm-up (a process that hangs is left behind, never waited for)."""

_lock = threading.Lock()
_process: subprocess.Popen | None = None
_started = False


def search_kernels_cached() -> bool:
    """Whether the joint search's kernels are in numba's cache (an earlier run compiled them)."""
    from .._jit import cached
    from ..order._search_kernels import _sweep

    return cached(_sweep)


def wanted(threads: int) -> bool:
    """Whether a warm-up would help this run: 2 or more threads, not turned off, the search not cached."""
    if threads < 2 or os.environ.get("COVERPLAN_WARMUP", "1") == "0":
        return False
    return not search_kernels_cached()


def start(machine, params, threads: int) -> bool:
    """Start the warm-up of ``machine`` and ``params`` in a second process when :func:`wanted`; once a process.

    Returns whether one was started.
    """
    global _process, _started
    with _lock:
        if _started or not wanted(threads):
            return False
        _started = True
        try:
            job = pickle.dumps((machine, _warm_params(params)))
        except Exception:  # a choice that does not pickle: the run compiles alone
            return False
        try:
            proc = subprocess.Popen(
                [sys.executable, "-m", "coverplan.solve"],
                stdin=subprocess.PIPE,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,  # a Ctrl-C at the terminal is the planning's, not the warm-up's
                env={**os.environ, "COVERPLAN_WARMUP": "0"},  # its own plan starts no warm-up
            )
            proc.stdin.write(job)
            proc.stdin.close()
        except OSError:
            return False
        _process = proc
        return True


def wait(stop=None) -> None:
    """Wait until the warm-up has cached the joint search's kernels or ended.

    At most :data:`WAIT_S`; at once when ``stop()`` turns true.  The
    warm-up's plan goes on after its search (the guard's one-head tour, the
    check): those kernels this process compiles itself or finds cached.
    """
    global _process
    with _lock:
        proc = _process
    if proc is None:
        return
    end = time.monotonic() + WAIT_S
    while proc.poll() is None and time.monotonic() < end and not search_kernels_cached():
        if stop is not None and stop():
            return
        time.sleep(0.05)
    with _lock:
        if _process is proc and proc.poll() is not None:
            _process = None


def finish() -> None:
    """End a warm-up still running (when the plan is done it compiles nothing this process needs)."""
    global _process
    with _lock:
        proc, _process = _process, None
    if proc is not None and proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()


def _warm_params(params):
    """``params`` for the warm-up's plan: the same objective, search and model; a cheap split; no extras."""
    return replace(
        params,
        split="greedy",
        time_limit=None,
        threads=1,
        baseline=False,
        report=False,
        drills=None,
        max_memory_mb=None,
        transform=None,
    )


def warm_plan(solve, machine, params) -> None:
    """Plan with ``solve`` :data:`POINTS` random points of a board a few head spacings across."""
    import numpy as np

    w = max(4.0 * float(machine.s_min), 10.0 * float(machine.delta)) * max(1, int(machine.heads))
    rng = np.random.default_rng(0)
    xy = rng.uniform((0.0, 0.0), (w, 6.0 * float(machine.delta)), (POINTS, 2))
    solve(xy, machine, params)
