"""The planner: split -> order -> insert -> evaluate, under one time budget.

``plan(points, machine)`` is the whole of the paper's pipeline.  Every stage
is deterministic for a given ``seed`` when no time limit bites.  With a
``time_limit`` the stages share it: the split gets up to 15 %, the ordering
the rest, minus 30 % for the single-head baseline when it is asked for and
planned after the ordering (one thread; with more it runs beside the split
and the ordering, on the same clock); the TSP engine is anytime, so the run
ends close to the limit.
"""

from __future__ import annotations

import time
from contextlib import contextmanager, nullcontext

import numpy as np

from .machine import InputError, Machine, as_points
from .metrics import gain, single_robot_order
from .order import STRATEGIES, order_tuples
from .plan import FORMAT, PassRecord, Plan, SplitRecord, check_plan, closed_travel
from .split import split as split_points
from .tsp._segments import SEG_MIN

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
        baseline runs the same passes.  ``plan.step_pass`` then holds the
        pass of each step and ``plan.passes`` one record a pass.
    progress
        Optional ``progress(stage, fraction)`` callback.
    stop
        Optional ``stop() -> bool`` polled during optimisation (the CLI sets
        it on SIGINT/SIGTERM).  Once true, every running stage returns its
        best result so far, the baseline is skipped, and the plan -- still
        complete and valid -- has ``interrupted`` set.  A stop before the
        split of every pass is done raises KeyboardInterrupt: no valid plan
        exists yet.
    axis_weights
        ``(wx, wy)`` for ``--objective time``, see :func:`coverplan.order.order_tuples`.
    check
        Re-check the finished plan against the contract (raises on failure).
    threads, deterministic
        Threads for the planning: the K-head ordering's TSP works on all of
        them (tour segments improved side by side), and with 2 or more the
        single-head baseline runs beside the K-head split and ordering (on
        :func:`thread_shares`).  The plan is the same for every thread count
        only with ``deterministic`` (see :func:`coverplan.tsp.solve`).

    Returns
    -------
    Plan
    """
    machine = machine or Machine()
    pts, seed, passes = _checked_inputs(points, time_limit, weight, strategy, seed, passes)
    clock = Clock(time_limit, pts.shape[0])
    tsp_threads, base_threads = thread_shares(threads, baseline)
    base = None
    if base_threads:
        base = SingleHeadBaseline(
            pts, passes, seed=seed, clock=clock, stop=stop, threads=base_threads, deterministic=deterministic
        ).start()
    with nullcontext() if base is None else base.cancelled_on_error():
        p = k_head_plan(
            pts,
            machine,
            passes,
            clock,
            split=split,
            seed=seed,
            strategy=strategy,
            polish=polish,
            progress=progress,
            stop=stop,
            axis_weights=axis_weights,
            threads=tsp_threads,
            deterministic=deterministic,
            order_share=0.7 if baseline and base is None else 1.0,
            baseline_timing=baseline,
        )
    if baseline:
        if base is None and not _stopped(stop):
            base = SingleHeadBaseline(
                pts, passes, seed=seed, clock=clock, stop=stop, threads=tsp_threads, deterministic=deterministic
            )
        if base is not None:
            add_baseline(p, pts, base, weight, stop, progress)
    p.interrupted = _stopped(stop)
    p.input = dict(input_meta or {})
    p.input.setdefault("points", pts.shape[0])
    if check:
        check_finished(pts, p)
    return p


def _stopped(stop) -> bool:
    return stop is not None and bool(stop())


def _checked_inputs(points, time_limit, weight, strategy, seed, passes) -> tuple[np.ndarray, int, np.ndarray]:
    """The points as (N, 2) float64, the seed and the (N,) int64 pass of each point; InputError for bad ones."""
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
    if passes is None:
        passes = np.zeros(n, dtype=np.int64)
    passes = np.asarray(passes)
    if passes.ndim != 1 or passes.shape[0] != n:
        raise InputError(f"passes must be a 1-D array of one pass per point ({n}), got shape {passes.shape}")
    if passes.dtype.kind not in "iu" or (passes.dtype.kind == "u" and passes.size and passes.max() > 2**62):
        raise InputError(f"passes must be whole numbers, got an array of {passes.dtype}")
    return pts, int(seed), passes.astype(np.int64)


class Clock:
    """The time budget of one run: the seconds left, the pace of this machine, the reserve for the assembly.

    Parameters
    ----------
    time_limit
        Seconds for the run from now, or None (every budget is then None: no limit).
    n_points
        N, which sizes the reserve for the plan's assembly and final check.
    """

    def __init__(self, time_limit: float | None, n_points: int) -> None:
        self.time_limit = time_limit
        self.n_points = n_points
        self.start = time.perf_counter()
        self.cpu0 = time.process_time()

    def pace(self) -> float:
        """Wall / CPU seconds of this run so far (>= 1): how much slower than on an idle core it goes."""
        wall, cpu = time.perf_counter() - self.start, time.process_time() - self.cpu0
        return 1.0 if wall < 0.05 or cpu <= 0 else min(8.0, max(1.0, wall / cpu))

    def reserve(self) -> float:
        """The assembly and final check after the last stage, at this run's pace."""
        if self.time_limit is None:
            return 0.0
        return min(0.25 * self.time_limit, RESERVE_S_PER_POINT * self.n_points * self.pace())

    def budget(self, fraction: float, keep: float = 0.0) -> float | None:
        """``fraction`` of the seconds left once ``keep`` is set aside (at least 0.01 s), or None without a limit."""
        if self.time_limit is None:
            return None
        return max(0.01, (self.time_limit - (time.perf_counter() - self.start) - keep) * fraction)


def pass_indices(passes: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    """The passes in increasing order and, for each, the indices of its points."""
    pass_ids = np.unique(passes)
    return pass_ids, [np.flatnonzero(passes == pid) for pid in pass_ids]


BASELINE_THREAD_SHARE = 4
"""Beside the K-head work the baseline's TSP gets one thread in this many (at least one)."""


def thread_shares(threads: int, baseline: bool) -> tuple[int, int]:
    """Threads of the K-head ordering's TSP and of the baseline thread (0: no baseline thread).

    The K-head ordering is the long stage (at 2e5 points its TSP, polish and
    partner exchange take 3-4 times the single-head tour), so it gets every
    thread; the baseline runs beside it on a quarter of them (at least one),
    sharing the cores until it is done.
    """
    threads = max(1, int(threads))
    if not baseline or threads < 2:
        return threads, 0
    return threads, max(1, threads // BASELINE_THREAD_SHARE)


class SingleHeadBaseline:
    """The single-head baseline: one head's tour over the points of each pass, by the same TSP engine.

    :meth:`start` runs it on a thread of its own, beside the K-head work
    (then its TSP stops at the engine's budget without a limit, which the
    limit only cuts short); without it, :meth:`result` runs it where it is
    asked for.  Each pass gets its share (by points) of what is left of
    ``clock``.

    Parameters
    ----------
    pts
        (N, 2) coordinates.
    passes
        (N,) int64 pass of each point.
    seed, stop, threads, deterministic
        As for :func:`coverplan.metrics.single_robot_order`.
    clock
        The run's :class:`Clock`.
    """

    def __init__(self, pts, passes, *, seed: int, clock: Clock, stop, threads: int, deterministic: bool) -> None:
        self.pts, self.passes, self.seed, self.clock = pts, passes, seed, clock
        self.stop, self.threads, self.deterministic = stop, threads, deterministic
        self.seconds = 0.0
        self._future = self._pool = None
        self._cancelled = False

    def start(self) -> SingleHeadBaseline:
        """Run on a thread of its own from now; :meth:`result` then waits for it."""
        from concurrent.futures import ThreadPoolExecutor

        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="coverplan-baseline")
        self._future = self._pool.submit(self._orders, None, anytime=False)  # extra kicks would take cores
        return self

    def result(self, progress=None) -> list[np.ndarray] | None:
        """The order of each pass's points (input indices), or None when stopped before every pass was planned.

        ``progress(fraction)`` is called when the baseline runs here, not on its thread.
        """
        if self._future is None:
            return self._orders(progress, anytime=True)
        try:
            return self._future.result()
        finally:
            self._pool.shutdown()

    def cancel(self) -> None:
        """Stop it as soon as its TSP polls, and wait for its thread (when the K-head work failed)."""
        self._cancelled = True
        if self._future is not None:
            self._future.exception()
            self._pool.shutdown()

    @contextmanager
    def cancelled_on_error(self):
        """Within this block, an exception (an interruption included) cancels the baseline before it propagates."""
        try:
            yield self
        except BaseException:
            self.cancel()
            raise

    def _should_stop(self) -> bool:
        return self._cancelled or _stopped(self.stop)

    def _orders(self, progress, *, anytime: bool) -> list[np.ndarray] | None:
        t0 = time.perf_counter()
        _, indices = pass_indices(self.passes)
        orders, left = [], self.pts.shape[0]
        for i, idx in enumerate(indices):
            if self._should_stop():
                return None
            frac, left = idx.size / left, left - idx.size
            sub = None if progress is None else (lambda s, f, i=i: progress((i + f) / len(indices)))
            order = single_robot_order(
                self.pts[idx],
                seed=self.seed,
                time_limit=self.clock.budget(frac, self.clock.reserve()),
                progress=sub,
                stop=self._should_stop,
                threads=self.threads,
                deterministic=self.deterministic,
                anytime=anytime,
            )
            orders.append(idx[order])
            self.seconds = time.perf_counter() - t0
        return orders


def chain_orders(pts: np.ndarray, orders: list[np.ndarray]) -> np.ndarray:
    """The passes' single-head orders as one, each closed tour started at its point nearest the last one."""
    orders = list(orders)
    for j in range(1, len(orders)):
        o = orders[j]
        orders[j] = np.roll(o, -int(np.argmin(np.abs(pts[o] - pts[orders[j - 1][-1]]).max(axis=1))))
    return np.concatenate(orders)


def add_baseline(p: Plan, pts: np.ndarray, baseline: SingleHeadBaseline, weight: float, stop, progress=None) -> bool:
    """Wait for (or run) ``baseline`` and give ``p`` its single-head order, travel and gain; False when stopped."""
    stage = None if progress is None else (lambda f: progress("baseline", f))
    orders = baseline.result(stage)
    p.timings["baseline"] = baseline.seconds
    if orders is None or _stopped(stop):
        return False
    p.single_order = chain_orders(pts, orders)  # not serialised: for a K = 1 plan of the baseline
    p.metrics.single_robot_travel = closed_travel(pts[p.single_order])
    p.metrics.weight = weight
    p.metrics.gain = gain(p.n_points, p.n_steps, p.travel, p.metrics.single_robot_travel, weight)
    if progress is not None:
        progress("baseline", 1.0)
    return True


def k_head_plan(
    pts: np.ndarray,
    machine: Machine,
    passes: np.ndarray,
    clock: Clock,
    *,
    split: str,
    seed: int,
    strategy: str,
    polish: bool,
    progress,
    stop,
    axis_weights,
    threads: int,
    deterministic: bool,
    order_share: float = 1.0,
    baseline_timing: bool = False,
) -> Plan:
    """The K-head plan of every pass, split then ordered, chained into one (no baseline, no final check).

    ``order_share`` is the part of each pass's time the ordering takes (the
    rest is left to a baseline planned after it); ``baseline_timing`` gives
    the timings a ``baseline`` entry in its place.
    """
    timings: dict[str, float] = {"split": 0.0, "order": 0.0, "insert": 0.0}
    if baseline_timing:
        timings["baseline"] = 0.0
    pass_ids, indices = pass_indices(passes)
    splits = split_passes(pts, machine, indices, clock, method=split, seed=seed, progress=progress, timings=timings)
    if _stopped(stop):
        raise KeyboardInterrupt("stopped before a plan existed")
    options = dict(
        seed=seed,
        strategy=strategy,
        polish=polish,
        stop=stop,
        axis_weights=axis_weights,
        threads=threads,
        deterministic=deterministic,
    )
    small = [i for i, sp in enumerate(splits) if sp.tuples.shape[0] < SIDE_BY_SIDE_STEPS]
    if threads >= 2 and len(small) >= 2:
        ordered = _order_side_by_side(
            pts, machine, indices, splits, small, clock, order_share, progress, timings, options
        )
    else:
        ordered = [None] * len(indices)
    left = sum(idx.size for i, idx in enumerate(indices) if ordered[i] is None)
    for i, (idx, sp) in enumerate(zip(indices, splits, strict=True)):
        if ordered[i] is not None:
            continue
        frac = idx.size / left  # this pass's share of the time that is left
        left -= idx.size
        budget = clock.budget(order_share * frac, clock.reserve())
        sub = _pass_progress(progress, i, len(indices))
        ordered[i] = order_pass(
            pts, idx, sp, machine, time_limit=budget, progress=sub, pace=clock.pace(), timings=timings, **options
        )
    if progress is not None:
        progress("split", 1.0)
        progress("order", 1.0)
    return assemble(machine, pts.shape[0], pass_ids, indices, splits, ordered, timings)


SIDE_BY_SIDE_STEPS = 2 * SEG_MIN
"""Passes of fewer steps than this (too short a tour for the TSP engine's
segments) are ordered side by side, one a thread; longer ones one after
another, each on every thread."""


def _order_side_by_side(pts, machine, indices, splits, small, clock, order_share, progress, timings, options):
    """The passes ``small`` ordered on a pool of threads, one TSP thread each; the others' entries None.

    Their order is the one of one thread (their tours are too short for the
    engine's segments), so the plan does not depend on the thread count.
    With a time limit they share their part of it by points: each pass gets
    that part times the workers times its share of the points, all ending
    by the part's end.
    """
    from concurrent.futures import ThreadPoolExecutor

    workers = min(int(options["threads"]), len(small))
    total = sum(indices[i].size for i in small)
    part = clock.budget(order_share * total / pts.shape[0], clock.reserve())
    end = None if part is None else time.perf_counter() + part
    own = dict(options, threads=1, pace=clock.pace())

    def one(i):
        idx = indices[i]
        limit = None
        if end is not None:
            limit = max(0.01, min(part * workers * idx.size / total, end - time.perf_counter()))
        mine = {"order": 0.0, "insert": 0.0}
        return order_pass(pts, idx, splits[i], machine, time_limit=limit, progress=None, timings=mine, **own), mine

    ordered: list = [None] * len(indices)
    t, inserts = time.perf_counter(), 0.0
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="coverplan-pass") as pool:
        futures = {i: pool.submit(one, i) for i in sorted(small, key=lambda i: -indices[i].size)}
        for done, i in enumerate(small):
            ordered[i], mine = futures[i].result()
            inserts += mine["insert"]
            if progress is not None:
                progress("order", (done + 1) / len(indices))
    timings["order"] += max(0.0, time.perf_counter() - t - inserts)
    timings["insert"] += inserts
    return ordered


def _pass_progress(progress, i: int, n_passes: int):
    """``progress`` of the stages of pass ``i``, their fractions mapped into the whole run."""
    if progress is None:
        return None
    return lambda s, f: progress("order", (i + f) / n_passes)


def split_passes(pts, machine, indices, clock: Clock, *, method: str, seed: int, progress, timings: dict) -> list:
    """The split of every pass (all of them before any ordering: then a valid plan exists)."""
    splits = []
    left = pts.shape[0]
    for i, idx in enumerate(indices):
        t = time.perf_counter()
        if progress is not None:
            progress("split", i / len(indices))
        # 15 % of what is left, shared by the passes still to split by their sizes
        budget = clock.budget(0.15 * idx.size / left, clock.reserve())
        splits.append(split_points(pts[idx], machine, method=method, seed=seed, time_limit=budget))
        left -= idx.size
        timings["split"] += time.perf_counter() - t
    return splits


def order_pass(pts, idx, sp, machine, *, timings: dict, **options) -> tuple[np.ndarray, np.ndarray, dict]:
    """Steps (input indices), positions and the ordering's report of one pass; its seconds go to ``timings``."""
    t = time.perf_counter()
    steps, positions, oinfo = order_tuples(pts[idx], sp.tuples, machine, **options)
    timings["order"] += time.perf_counter() - t - oinfo.get("seconds_insert", 0.0)
    timings["insert"] += oinfo.get("seconds_insert", 0.0)
    return np.where(steps >= 0, idx[np.maximum(steps, 0)], -1), positions, oinfo


def assemble(machine, n, pass_ids, indices, splits, ordered, timings) -> Plan:
    """One plan of the ordered passes: each closed tour started at its step nearest the last one."""
    all_steps, all_pos = [], []
    for steps, positions, _ in ordered:
        if all_pos:
            first = int(np.argmin(np.abs(positions - all_pos[-1][-1]).max(axis=1)))
            steps, positions = np.roll(steps, -first, axis=0), np.roll(positions, -first, axis=0)
        all_steps.append(steps)
        all_pos.append(positions)
    p = Plan(machine=machine, n_points=n, steps=np.vstack(all_steps), positions=np.vstack(all_pos))
    oinfos = [o for _, _, o in ordered]
    p.metrics.tour_stages = _sum_stages([{k: v for k, v in o.items() if k.startswith("tour_")} for o in oinfos])
    p.metrics.order_strategy = oinfos[0].get("strategy") if len(oinfos) == 1 else [o.get("strategy") for o in oinfos]
    p.metrics.exchange_moves = int(sum(o.get("exchange_moves", 0) for o in oinfos))
    p.split = _merge_splits(splits, timings)
    if len(pass_ids) > 1:
        p.step_pass = np.concatenate(
            [np.full(s.shape[0], pid, dtype=np.int64) for pid, (s, _, _) in zip(pass_ids, ordered, strict=True)]
        )
        p.passes = [
            PassRecord(pass_id=int(pid), points=int(idx.size), steps=int(sp.tuples.shape[0]), full=sp.full)
            for pid, idx, sp in zip(pass_ids, indices, splits, strict=True)
        ]
    p.timings = timings
    return p


def check_finished(pts: np.ndarray, p: Plan) -> None:
    """Re-check ``p`` against the contract, on the arrays themselves (as ``to_dict()`` would write them)."""
    problems = check_plan(
        pts,
        {
            "format": FORMAT,
            "machine": p.machine.to_dict(),
            "n_points": p.n_points,
            "steps": p.steps,
            "positions": p.positions,
            "metrics": {"steps": p.n_steps, "travel": p.travel},
        },
    )
    if problems:  # a bug, never bad input: fail loudly rather than write it
        raise RuntimeError("the planner produced an invalid plan: " + "; ".join(problems))


def _sum_stages(stages: list[dict]) -> dict:
    """Per-stage tour lengths, summed over passes (the stages every pass has)."""
    keys = set.intersection(*(set(s) for s in stages)) if stages else set()
    return {k: float(sum(s[k] for s in stages)) for k in sorted(keys)}


def _merge_splits(splits, timings: dict) -> SplitRecord:
    """One split record for the plan; seconds go to ``timings`` so plans are the same for one seed."""
    dicts = [sp.to_dict() for sp in splits]
    for d in dicts:
        for k, v in d.items():
            if k.startswith("seconds_"):
                key = "split_" + k[len("seconds_") :]
                timings[key] = timings.get(key, 0.0) + float(v)
    if len(dicts) == 1:
        return SplitRecord.from_dict({k: v for k, v in dicts[0].items() if not k.startswith("seconds")})
    by: dict[str, int] = {}
    for sp in splits:
        for k, v in sp.counts().items():
            by[str(k)] = by.get(str(k), 0) + v
    return SplitRecord(
        method=splits[0].method if len({sp.method for sp in splits}) == 1 else "mixed",
        full=int(sum(sp.full for sp in splits)),
        singletons=int(sum(sp.singletons for sp in splits)),
        tuples=int(sum(sp.tuples.shape[0] for sp in splits)),
        by_size=by,
        upper_bound=int(sum(sp.upper_bound for sp in splits))
        if all(sp.upper_bound is not None for sp in splits)
        else None,
        certified=all(sp.certified for sp in splits) if all(sp.certified is not None for sp in splits) else None,
        passes=len(splits),
    )
