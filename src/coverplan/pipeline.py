"""The planner: split -> order -> insert -> evaluate, under one time budget.

``plan(points, machine)`` is the whole of the paper's pipeline.  Every stage
is deterministic for a given ``seed`` when no time limit bites.  With a
``time_limit`` the stages share it: the split gets up to 15 %, the ordering
the rest, minus 30 % for the single-head baseline when it is asked for; the
TSP engine is anytime, so the run ends close to the limit.
"""

from __future__ import annotations

import time

import numpy as np

from .evaluate import gain, single_robot_travel
from .machine import MAX_COORD, InputError, Machine
from .order import STRATEGIES, order_tuples
from .plan import Plan, check_plan
from .split import split as split_points


def as_points(points) -> np.ndarray:
    """Validate loose input once: (N, 2) finite float64 within ``MAX_COORD``."""
    try:
        pts = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InputError(f"points must be numbers: {e}") from None
    if pts.size == 0:
        pts = pts.reshape(0, 2)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise InputError(f"points must be an (N, 2) array of x, y, got shape {pts.shape}")
    if not np.isfinite(pts).all():
        bad = int(np.argmax(~np.isfinite(pts).all(axis=1)))
        raise InputError(f"point {bad} has a NaN or infinite coordinate")
    if pts.size and np.abs(pts).max() > MAX_COORD:
        raise InputError(f"coordinates beyond ±{MAX_COORD:g} mm are not supported")
    return np.ascontiguousarray(pts)


def plan(points, machine: Machine | None = None, *, split: str = "best", seed: int = 0,
         time_limit: float | None = None, baseline: bool = False, weight: float = 0.5,
         strategy: str = "auto", polish: bool = True, progress=None, input_meta: dict | None = None,
         check: bool = True) -> Plan:
    """Plan the processing of ``points`` by the heads of ``machine``.

    Parameters
    ----------
    points
        (N, 2) coordinates in mm (anything numpy turns into that).
    machine
        The machine; default ``Machine()`` (K = 2, Δ = 8, s_min = 96).
    split
        ``"best"`` (default), ``"greedy"`` or ``"exact"`` (K = 2 only).
    seed
        Same seed, same plan.
    time_limit
        Seconds for the whole run, or None to run every stage to its end.
    baseline
        Also plan one head over all points and report ``single_robot_travel``
        and the gain of Eq. 5 with ``weight``.
    strategy, polish
        Ordering options, see :func:`coverplan.order.order_tuples`.
    progress
        Optional ``progress(stage, fraction)`` callback.
    check
        Re-check the finished plan against the contract (raises on failure).

    Returns
    -------
    Plan
    """
    machine = machine or Machine()
    pts = as_points(points)
    if time_limit is not None and not time_limit > 0:
        raise InputError(f"time limit must be > 0 s, got {time_limit}")
    if not 0.0 <= weight <= 1.0:
        raise InputError(f"weight must be in [0, 1], got {weight}")
    if strategy not in STRATEGIES:
        raise InputError(f"strategy must be one of {', '.join(STRATEGIES)}, got {strategy!r}")
    n = pts.shape[0]
    if n == 0:
        raise InputError("there are no points to plan")
    start = time.perf_counter()
    timings: dict[str, float] = {}

    def share(f: float) -> float | None:
        if time_limit is None:
            return None
        return max(0.01, (time_limit - (time.perf_counter() - start)) * f)

    def stage(name: str, fraction: float) -> None:
        if progress is not None:
            progress(name, fraction)

    stage("split", 0.0)
    t = time.perf_counter()
    sp = split_points(pts, machine, method=split, seed=seed, time_limit=share(0.15))
    timings["split"] = time.perf_counter() - t
    stage("split", 1.0)

    stage("order", 0.0)
    t = time.perf_counter()
    order_share = 0.7 if baseline else 1.0
    steps, positions, oinfo = order_tuples(
        pts, sp.tuples, machine, seed=seed, time_limit=share(order_share),
        strategy=strategy, polish=polish,
        progress=None if progress is None else (lambda s, f: progress("order", f)))
    timings["order"] = time.perf_counter() - t - oinfo.get("seconds_insert", 0.0)
    timings["insert"] = oinfo.get("seconds_insert", 0.0)
    stage("order", 1.0)

    metrics: dict = {}
    p = Plan(machine=machine, n_points=n, steps=steps, positions=positions, metrics=metrics)
    metrics["tour_stages"] = {k: v for k, v in oinfo.items() if k.startswith("tour_")}
    metrics["order_strategy"] = oinfo.get("strategy")
    if baseline:
        stage("baseline", 0.0)
        t = time.perf_counter()
        single = single_robot_travel(
            pts, seed=seed, time_limit=share(1.0),
            progress=None if progress is None else (lambda s, f: progress("baseline", f)))
        timings["baseline"] = time.perf_counter() - t
        metrics["single_robot_travel"] = single
        metrics["weight"] = weight
        metrics["gain"] = gain(n, p.n_steps, p.travel, single, weight)
        stage("baseline", 1.0)
    # seconds go to timings, so that everything but `timings` is the same for the same seed
    p.split = {k: v for k, v in sp.to_dict().items() if not k.startswith("seconds")}
    for k, v in sp.to_dict().items():
        if k.startswith("seconds") and k != "seconds":
            timings["split_" + k[len("seconds_"):]] = v
    p.timings = timings
    p.input = dict(input_meta or {})
    p.input.setdefault("points", n)
    if check:
        problems = check_plan(pts, p.to_dict())
        if problems:  # a bug, never bad input: fail loudly rather than write it
            raise RuntimeError("the planner produced an invalid plan: " + "; ".join(problems))
    return p
