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

from .machine import InputError, Machine, as_points
from .metrics import gain, single_robot_order
from .order import STRATEGIES, order_tuples
from .plan import FORMAT, Plan, check_plan, closed_travel
from .split import split as split_points

# Peak memory model, calibrated on benchmarks/bench_scale.py runs (see RESULTS.md): a fixed part
# (interpreter, numpy, numba and the compiled kernels) and bytes per point, growing with K
# (positions of 2K coordinates, candidate lists of the TSP engine, the plan itself).
MEMORY_BASE_MB = 200.0
MEMORY_PER_POINT_BYTES = 1200.0

# CPU seconds per point of the plan's assembly and final check (no limit can cut them short), kept
# out of the stages' shares; see benchmarks/RESULTS.md, "Time limits".
RESERVE_S_PER_POINT = 1.0e-6


def estimate_memory_mb(n_points: int, robots: int) -> float:
    """A conservative estimate of the planner's peak memory in MB for ``n_points`` and K heads."""
    return MEMORY_BASE_MB + n_points * MEMORY_PER_POINT_BYTES * (1.0 + robots / 4.0) / 2**20


def available_memory_mb() -> float | None:
    """MemAvailable of /proc/meminfo in MB, or None where it cannot be read."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def check_memory(n_points: int, robots: int, limit_mb: float | None = None) -> float:
    """Refuse, before any work, an input whose estimated peak memory exceeds ``limit_mb``.

    ``limit_mb`` None means the memory available on this machine now.  Returns the estimate.
    """
    need = estimate_memory_mb(n_points, robots)
    limit = available_memory_mb() if limit_mb is None else float(limit_mb)
    if limit is not None and need > limit:
        what = "--max-memory" if limit_mb is not None else "the memory available now"
        raise InputError(
            f"{n_points} points with K = {robots} need about {need:.0f} MB (estimate), more than "
            f"{what} ({limit:.0f} MB); raise --max-memory or plan a smaller set"
        )
    return need


def plan(
    points,
    machine: Machine | None = None,
    *,
    split: str = "best",
    seed: int = 0,
    time_limit: float | None = None,
    baseline: bool = False,
    weight: float = 0.5,
    strategy: str = "auto",
    polish: bool = True,
    passes=None,
    progress=None,
    input_meta: dict | None = None,
    check: bool = True,
    stop=None,
    axis_weights=None,
    threads: int = 1,
    deterministic: bool = False,
) -> Plan:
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
    passes
        Optional (N,) int, the pass of each point (e.g. its drill tool): the
        passes are planned one after another in increasing order, each as its
        own split and tour, and chained into one plan.  The single-head
        baseline runs the same passes.  ``plan.extra["step_pass"]`` then holds
        the pass of each step.
    progress
        Optional ``progress(stage, fraction)`` callback.
    stop
        Optional ``stop() -> bool`` polled during optimisation (the CLI sets
        it on SIGINT/SIGTERM).  Once true, every running stage returns its
        best result so far, the baseline is skipped, and the plan -- still
        complete and valid -- has ``extra["interrupted"] = True``.  A stop
        before the split of every pass is done raises KeyboardInterrupt: no
        valid plan exists yet.
    axis_weights
        ``(wx, wy)`` for ``--objective time``, see :func:`coverplan.order.order_tuples`.
    check
        Re-check the finished plan against the contract (raises on failure).
    threads, deterministic
        Threads for the planning: with 2 or more the single-head baseline
        runs beside the K-head ordering (each its own TSP, single-threaded
        with 2 threads, so that the plan is the one of ``threads=1`` when no
        time limit bites), and with 4 or more each TSP also gets threads of
        its own (the same plan for every thread count only with
        ``deterministic``, see :func:`coverplan.tsp.solve`).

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
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) < 2**63:
        raise InputError(f"seed must be a whole number in [0, 2**63), got {str(seed)[:60]}")
    seed = int(seed)
    if passes is None:
        passes = np.zeros(n, dtype=np.int64)
    passes = np.asarray(passes)
    if passes.ndim != 1 or passes.shape[0] != n:
        raise InputError(f"passes must be a 1-D array of one pass per point ({n}), got shape {passes.shape}")
    if passes.dtype.kind not in "iu" or (passes.dtype.kind == "u" and passes.size and passes.max() > 2**62):
        raise InputError(f"passes must be whole numbers, got an array of {passes.dtype}")
    passes = passes.astype(np.int64)
    pass_ids = np.unique(passes)
    start = time.perf_counter()
    timings: dict[str, float] = {"split": 0.0, "order": 0.0, "insert": 0.0}
    if baseline:
        timings["baseline"] = 0.0

    cpu0 = time.process_time()

    def pace() -> float:
        """Wall / CPU seconds of this run so far (>= 1): how much slower than on an idle core it goes."""
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu0
        return 1.0 if wall < 0.05 or cpu <= 0 else min(8.0, max(1.0, wall / cpu))

    def reserve() -> float:
        """The assembly and final check after the last stage, at this run's pace."""
        return 0.0 if time_limit is None else min(0.25 * time_limit, RESERVE_S_PER_POINT * n * pace())

    def budget(f: float, keep: float = 0.0) -> float | None:
        if time_limit is None:
            return None
        return max(0.01, (time_limit - (time.perf_counter() - start) - keep) * f)

    def stage(name: str, fraction: float) -> None:
        if progress is not None:
            progress(name, fraction)

    all_steps, all_pos, step_pass, splits, oinfos, single_orders = [], [], [], [], [], []
    left = n
    for i, pid in enumerate(pass_ids):  # split every pass first: then a valid plan exists
        idx = np.flatnonzero(passes == pid)
        t = time.perf_counter()
        stage("split", i / len(pass_ids))
        # 15 % of what is left, shared by the passes still to split by their sizes
        splits.append(
            split_points(
                pts[idx], machine, method=split, seed=seed, time_limit=budget(0.15 * idx.size / left, reserve())
            )
        )
        left -= idx.size
        timings["split"] += time.perf_counter() - t
    if stop is not None and stop():
        raise KeyboardInterrupt("stopped before a plan existed")
    tsp_threads, base_threads = _thread_shares(threads, baseline)
    base_future = None
    if base_threads:  # the single-head baseline on its own thread, beside the K-head ordering

        def run_baseline():
            orders, t_b, left_b = [], time.perf_counter(), n
            for pid in pass_ids:
                if stop is not None and stop():
                    return None
                idx = np.flatnonzero(passes == pid)
                frac, left_b = idx.size / left_b, left_b - idx.size
                orders.append(
                    idx[
                        single_robot_order(
                            pts[idx],
                            seed=seed,
                            time_limit=budget(frac, reserve()),
                            stop=stop,
                            threads=base_threads,
                            deterministic=deterministic,
                        )
                    ]
                )
            return orders, time.perf_counter() - t_b

        from concurrent.futures import ThreadPoolExecutor

        pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="coverplan-baseline")
        base_future = pool.submit(run_baseline)
    left = n
    for i, pid in enumerate(pass_ids):
        idx = np.flatnonzero(passes == pid)
        frac = idx.size / left  # this pass's share of the time that is left
        left -= idx.size
        keep = reserve()
        lo, span = i / len(pass_ids), 1 / len(pass_ids)

        def sub(name, lo=lo, span=span):
            return None if progress is None else (lambda s, f: progress(name, lo + span * f))

        sub_pts, sp = pts[idx], splits[i]
        t = time.perf_counter()
        steps, positions, oinfo = order_tuples(
            sub_pts,
            sp.tuples,
            machine,
            seed=seed,
            time_limit=budget((0.7 if baseline and not base_future else 1.0) * frac, keep),
            strategy=strategy,
            polish=polish,
            progress=sub("order"),
            stop=stop,
            axis_weights=axis_weights,
            pace=pace(),
            threads=tsp_threads,
            deterministic=deterministic,
        )
        timings["order"] += time.perf_counter() - t - oinfo.get("seconds_insert", 0.0)
        timings["insert"] += oinfo.get("seconds_insert", 0.0)
        if all_pos:  # chain the passes: start this pass's closed tour at the step nearest the last one
            first = int(np.argmin(np.abs(positions - all_pos[-1][-1]).max(axis=1)))
            steps, positions = np.roll(steps, -first, axis=0), np.roll(positions, -first, axis=0)
        all_steps.append(np.where(steps >= 0, idx[np.maximum(steps, 0)], -1))
        all_pos.append(positions)
        step_pass.append(np.full(steps.shape[0], pid, dtype=np.int64))
        oinfos.append(oinfo)
        if baseline and not base_future and not (stop is not None and stop()):
            t = time.perf_counter()
            single_orders.append(
                idx[
                    single_robot_order(
                        sub_pts,
                        seed=seed,
                        time_limit=budget(frac, keep),
                        progress=sub("baseline"),
                        stop=stop,
                        threads=tsp_threads,
                        deterministic=deterministic,
                    )
                ]
            )
            timings["baseline"] += time.perf_counter() - t
    if base_future is not None:
        got = base_future.result()
        pool.shutdown()
        if got is not None:
            single_orders, timings["baseline"] = got
    for j in range(1, len(single_orders)):  # chained like the K-head passes: start nearest the last point
        o = single_orders[j]
        single_orders[j] = np.roll(o, -int(np.argmin(np.abs(pts[o] - pts[single_orders[j - 1][-1]]).max(axis=1))))
    stage("split", 1.0)
    stage("order", 1.0)
    metrics: dict = {}
    p = Plan(machine=machine, n_points=n, steps=np.vstack(all_steps), positions=np.vstack(all_pos), metrics=metrics)
    metrics["tour_stages"] = _sum_stages([{k: v for k, v in o.items() if k.startswith("tour_")} for o in oinfos])
    metrics["order_strategy"] = oinfos[0].get("strategy") if len(oinfos) == 1 else [o.get("strategy") for o in oinfos]
    metrics["exchange_moves"] = int(sum(o.get("exchange_moves", 0) for o in oinfos))
    interrupted = stop is not None and stop()
    if interrupted:
        p.extra["interrupted"] = True
    if baseline and len(single_orders) == len(pass_ids) and not interrupted:
        p.single_order = np.concatenate(single_orders)  # not serialised: for a K = 1 plan of the baseline
        single = closed_travel(pts[p.single_order])
        metrics["single_robot_travel"] = single
        metrics["weight"] = weight
        metrics["gain"] = gain(n, p.n_steps, p.travel, single, weight)
        stage("baseline", 1.0)
    p.split = _merge_splits(splits, timings)
    if len(pass_ids) > 1:
        p.extra["step_pass"] = np.concatenate(step_pass)
        p.extra["passes"] = [
            {
                "pass": int(pid),
                "points": int((passes == pid).sum()),
                "steps": int(sp.tuples.shape[0]),
                "pairs" if machine.robots == 2 else "full": sp.full,
            }
            for pid, sp in zip(pass_ids, splits, strict=True)
        ]
    p.timings = timings
    p.input = dict(input_meta or {})
    p.input.setdefault("points", n)
    if check:  # on the arrays themselves: as to_dict() would write them, without the lists
        problems = check_plan(
            pts,
            {
                "format": FORMAT,
                "machine": machine.to_dict(),
                "n_points": n,
                "steps": p.steps,
                "positions": p.positions,
                "metrics": {"steps": p.n_steps, "travel": p.travel},
            },
        )
        if problems:  # a bug, never bad input: fail loudly rather than write it
            raise RuntimeError("the planner produced an invalid plan: " + "; ".join(problems))
    return p


def _thread_shares(threads: int, baseline: bool) -> tuple[int, int]:
    """Threads of the K-head ordering's TSP and of the baseline thread (0: no baseline thread)."""
    threads = max(1, int(threads))
    if not baseline or threads < 2:
        return threads, 0
    if threads < 4:
        return 1, 1
    return threads - threads // 2, threads // 2


def _sum_stages(stages: list[dict]) -> dict:
    """Per-stage tour lengths, summed over passes (the stages every pass has)."""
    keys = set.intersection(*(set(s) for s in stages)) if stages else set()
    return {k: float(sum(s[k] for s in stages)) for k in sorted(keys)}


def _merge_splits(splits, timings: dict) -> dict:
    """One split record for the plan; seconds go to ``timings`` so plans are the same for one seed."""
    dicts = [sp.to_dict() for sp in splits]
    for d in dicts:
        for k, v in d.items():
            if k.startswith("seconds_"):
                key = "split_" + k[len("seconds_") :]
                timings[key] = timings.get(key, 0.0) + float(v)
    if len(dicts) == 1:
        return {k: v for k, v in dicts[0].items() if not k.startswith("seconds")}
    out = {"method": dicts[0]["method"] if len({d["method"] for d in dicts}) == 1 else "mixed"}
    for key in ("pairs", "full", "singletons", "tuples"):
        if key in dicts[0]:
            out[key] = int(sum(d[key] for d in dicts))
    if all("upper_bound" in d for d in dicts):
        out["upper_bound"] = int(sum(d["upper_bound"] for d in dicts))
    if all("certified" in d for d in dicts):
        out["certified"] = all(d["certified"] for d in dicts)
    by = {}
    for d in dicts:
        for k, v in d.get("by_size", {}).items():
            by[k] = by.get(k, 0) + v
    out["by_size"] = by
    out["passes"] = len(dicts)
    return out
