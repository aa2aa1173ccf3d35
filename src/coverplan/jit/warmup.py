"""The first run on an empty numba cache: the later stages' kernels compiled in a second process.

Numba compiles a kernel on its first call and caches it on disk (see
:mod:`coverplan.jit.cache`).  On an empty cache a plan spends most of its
time compiling, one kernel after another, on one core: the split's matching
and the TSP engine first, then the joint search, the idle-head placement and
the time model.  :func:`start` runs, beside the planning, a second Python
process for the same machine and choices: first the joint search alone on a
plan made by hand (:func:`warm_search`: the search's kernels, the longest
compile, start at once), then a small plan with the band greedy split and
tours short enough for Held-Karp (the kernels of the ordering, the small
plans' search and the guard, with the same types), while this process
compiles the split and the tour.  Before the joint search :func:`wait` waits
for the search's kernels, which then load from the cache instead of
compiling twice; the other stages' kernels are compiled by whichever process
needs them first.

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

import numpy as np

from coverplan.choices import OBJECTIVES
from coverplan.clock import Clock
from coverplan.jit.compile import cached
from coverplan.order._search_kernels import _sweep
from coverplan.order.search import _TWO_OPT_ROWS, joint_search

__all__ = [
    "POINTS",
    "WAIT_S",
    "finish",
    "search_kernels_cached",
    "search_plan",
    "start",
    "wait",
    "warm_plan",
    "warm_search",
    "wanted",
]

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
                [sys.executable, "-m", "coverplan.jit"],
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
    clock = Clock.of(WAIT_S)
    while proc.poll() is None and not clock.over() and not search_kernels_cached():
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


def search_plan(machine, rows: int):
    """A plan of ``machine`` made by hand, every head busy at every step: ``(points, steps, positions)``.

    Head r works a column ``r * s_min`` mm from head 0's, each point a little
    off it (less than Δ/2 in x and y), ``rows`` steps 3 mm apart: two heads
    ``d`` apart are ``d * s_min`` ± Δ/2 apart in x, more than every spacing
    rule asks, and a step spans less than Δ/2 in y.
    """
    k = max(1, int(machine.heads))
    rng = np.random.default_rng(1)
    jitter = rng.uniform(0.0, 0.5 * float(machine.delta), (rows, k, 2))
    x = np.broadcast_to(float(machine.s_min) * np.arange(k), (rows, k))
    y = np.broadcast_to(3.0 * np.arange(rows)[:, None], (rows, k))
    pts = (np.stack([x, y], -1) + jitter).reshape(-1, 2)
    steps = np.arange(rows * k, dtype=np.int64).reshape(rows, k)
    return pts, steps, pts[steps].reshape(rows, 2 * k)


def warm_search(machine, params) -> dict:
    """Run the joint search of ``params``' objective once on :func:`search_plan`: its kernels, compiled first.

    That plan needs no split, ordering or idle placement, so the joint search
    is the first thing this process compiles; the search normalises its
    arrays itself, so its kernels get the types of any plan's call.  The plan
    has more steps than the search's 2-opt and kicks take (those serve small
    plans only, and the small plan after this compiles them), so the kernels
    every plan's search needs come first.  Returns the search's ``info``.
    """
    pts, steps, positions = search_plan(machine, _TWO_OPT_ROWS + 1)
    objective = OBJECTIVES[params.objective].search
    spec = params.spec() if objective == "time" else None
    n = pts.shape[0]
    return joint_search(
        pts,
        steps,
        positions,
        machine,
        objective=objective,
        spec=spec,
        dwell=np.full(n, 0.01) if spec is not None else None,
        tool=np.zeros(n, dtype=np.int64) if spec is not None else None,
        single_travel=1e9 if objective == "gain" else None,
        seed=0,
    )[2]


def warm_plan(solve, machine, params) -> None:
    """The joint search's kernels first (:func:`warm_search`), then a plan with ``solve`` of :data:`POINTS` random
    points of a board a few head spacings across (the kernels of the other stages)."""
    warm_search(machine, params)
    w = max(4.0 * float(machine.s_min), 10.0 * float(machine.delta)) * max(1, int(machine.heads))
    rng = np.random.default_rng(0)
    xy = rng.uniform((0.0, 0.0), (w, 6.0 * float(machine.delta)), (POINTS, 2))
    solve(xy, machine, params)
