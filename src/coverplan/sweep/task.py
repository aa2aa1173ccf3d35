"""One task of a sweep, as a worker runs it: read the input once, plan it with :func:`coverplan.solve`.

The inputs and their single-head baselines are cached per process, so a
worker reads an input once however many machines it plans it for.
"""

from __future__ import annotations

import functools
import os
import socket
import time

import numpy as np

from coverplan.exceptions import InputError
from coverplan.io import read_points
from coverplan.machine import Machine
from coverplan.metrics import gain
from coverplan.plan import Plan
from coverplan.planner import SolveParams, solve, tool_passes
from coverplan.planner.baseline import SingleHeadBaseline
from coverplan.planner.budget import Budget
from coverplan.planner.timing import makespan
from coverplan.sweep.store import COLUMNS


@functools.lru_cache(maxsize=32)
def _load(path: str, fit: float | None, tools: str, content: str | None = None):
    """Read an input once per process and content (``content``: its digest, a cache key): (xy, passes or None,
    format, PointSet, seconds)."""
    t0 = time.perf_counter()
    ps = read_points(path, fit=fit)
    passes, _ = tool_passes(ps, tools)
    return ps.xy, passes, ps.fmt, ps, time.perf_counter() - t0


@functools.lru_cache(maxsize=32)
def _baseline(path: str, fit: float | None, tools: str, seed: int, time_limit: float | None, content=None):
    """The single-head tour of an input (pass by pass), once per process: (order, travel, seconds)."""
    xy, passes, _, _, _ = _load(path, fit, tools, content)
    n = xy.shape[0]
    passes = np.zeros(n, np.int64) if passes is None else passes
    base = SingleHeadBaseline(xy, passes, seed=seed, budget=Budget(time_limit, n), threads=1, deterministic=False)
    order, travel, seconds = base.tour()
    return order, float(travel), seconds


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().name)
    except (ImportError, ValueError, AttributeError):
        return f"{socket.gethostname()}:{os.getpid()}"


def _time_columns(plan, xy, ps, order, spec, row: dict) -> None:
    """Makespans of the K-head plan (as :func:`coverplan.solve` timed it) and of the single-head tour."""
    single = Plan(
        machine=Machine(1, plan.machine.delta, plan.machine.s_min),
        n_points=xy.shape[0],
        steps=order.reshape(-1, 1),
        positions=xy[order],
    )
    sync, over = plan.metrics.time.synchronous, plan.metrics.time.overlapped
    one = makespan(single, ps, spec)
    row.update(
        makespan=sync,
        makespan_overlapped=over,
        single_makespan=one,
        time_geometry=plan.machine.spacing,
        time_gain=one / sync if sync > 0 else None,
        time_gain_overlapped=one / over if over > 0 else None,
    )


def _run_task(task: dict) -> dict:
    """Plan one (input, machine) combination; never raises (errors go to the row's ``error``)."""
    t_start = time.perf_counter()
    row = {c: None for c in COLUMNS}
    row.update(
        {
            k: task.get(k)
            for k in (
                "task",
                "input",
                "name",
                "fit",
                "robots",
                "s_min",
                "delta",
                "spacing",
                "split",
                "seed",
                "objective",
            )
        }
    )
    row["worker"] = _worker_name()
    try:
        hits = _load.cache_info().hits
        xy, passes, fmt, ps, read_s = _load(task["path"], task["fit"], task["tools"], task.get("content"))
        row["read_cached"] = _load.cache_info().hits > hits
        row["t_read"] = 0.0 if row["read_cached"] else read_s
        row.update(format=fmt, points=int(xy.shape[0]))
        machine = Machine(task["robots"], task["delta"], task["s_min"], spacing=task.get("spacing", "gantry"))
        params = SolveParams(
            split=task["split"],
            objective=task["objective"],
            kinematics=task["spec"],
            tools=task["tools"],
            seed=task["seed"],
            time_limit=task["time_limit"],
            weight=task["weight"],
            threads=task.get("threads", 1),
            deterministic=True,  # the table does not depend on how the sweep shared the cores
        )
        p = solve(ps, machine, params, passes=passes).plan
        hits = _baseline.cache_info().hits
        order, single, base_s = _baseline(
            task["path"], task["fit"], task["tools"], task["seed"], task["time_limit"], task.get("content")
        )
        row["t_baseline"] = 0.0 if _baseline.cache_info().hits > hits else base_s
        row.update(
            steps=int(p.n_steps),
            full=None if p.split is None else p.split.full,
            singletons=None if p.split is None else p.split.singletons,
            travel=float(p.travel),
            single_robot_travel=single,
            gain=gain(int(xy.shape[0]), int(p.n_steps), float(p.travel), single, task["weight"]),
        )
        for k in ("split", "order", "insert"):
            row[f"t_{k}"] = float(p.timings.get(k, 0.0))
        if task["spec"] is not None:
            t0 = time.perf_counter()
            _time_columns(p, xy, ps, order, task["spec"], row)
            row["t_time"] = time.perf_counter() - t0
    except InputError as e:
        row["error"] = str(e)
    except Exception as e:  # noqa: BLE001 - a failing task is recorded, never fatal
        row["error"] = f"{type(e).__name__}: {e}"
    if row["split"] is None:
        row["split"] = task["split"]
    row["seconds"] = time.perf_counter() - t_start
    return row
