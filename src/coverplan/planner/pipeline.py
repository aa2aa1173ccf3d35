"""The paper's pipeline: split -> order -> insert -> assemble, pass after pass, under one budget.

:func:`pipeline_plan` is the whole of it (with the single-head baseline
when asked for; the contract check is the flows' last stage).  Every stage is deterministic
for a given seed when no time limit bites.  With a limit the stages share
it: the split gets its ``split`` share of what is left, the ordering the
rest (minus the baseline's part when it is planned after the ordering on
one thread; with more it runs beside the split and the ordering, on the
same budget); the TSP engine is anytime, so the run ends close to the limit.
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from contextlib import nullcontext
from dataclasses import replace

import numpy as np

from coverplan.machine import Machine
from coverplan.order import order_tuples
from coverplan.plan import PassRecord, Plan, SplitRecord
from coverplan.planner.baseline import SingleHeadBaseline, thread_shares, with_baseline
from coverplan.planner.budget import MIN_STAGE_S, Budget
from coverplan.planner.run import Run, pass_indices
from coverplan.split import split as split_points
from coverplan.tsp._segments import SEG_MIN

__all__ = ["SIDE_BY_SIDE_STEPS", "k_head_plan", "pipeline_plan"]

SIDE_BY_SIDE_STEPS = 2 * SEG_MIN
"""Passes of fewer steps than this (too short a tour for the TSP engine's
segments) are ordered side by side, one a thread; longer ones one after
another, each on every thread."""


def pipeline_plan(
    run: Run, budget: Budget, *, baseline: bool, threads: int, axis_weights=None, progress=None, after_split=None
) -> Plan:
    """The pipeline's plan of ``run`` within ``budget``: every pass split, ordered, chained.

    ``baseline``: also plan one head over all points (``single_robot_travel``
    and the gain of Eq. 5); with 2 or more threads on its own thread beside
    the K-head ordering, started once the split is done (the split uses
    every core; see :func:`~coverplan.planner.baseline.thread_shares`).
    ``axis_weights``: ``(wx, wy)`` of the time objective's axis-scaled order.
    ``after_split()``: called once every pass is split (e.g. to start a
    baseline that runs beside the ordering).
    A stop before the split of every pass is done raises KeyboardInterrupt:
    no valid plan exists yet; after it the plan has ``interrupted`` set.
    """
    tsp_threads, base_threads = thread_shares(threads, baseline)
    base = None
    if base_threads:
        base = SingleHeadBaseline.of(run, budget, base_threads)
        after_split = _both(after_split, base.start)
    order_share = "order_before_baseline" if baseline and base is None else "order"
    with nullcontext() if base is None else base.cancelled_on_error():
        p = k_head_plan(
            run,
            budget,
            threads=tsp_threads,
            axis_weights=axis_weights,
            progress=progress,
            order_share=order_share,
            baseline_timing=baseline,
            after_split=after_split,
        )
    if baseline:
        if base is None and not budget.stopped():
            base = SingleHeadBaseline.of(run, budget, tsp_threads)
        if base is not None:
            p = with_baseline(p, run.xy, base, float(run.params.weight), budget, progress)
    block = dict(run.input_meta or {})
    block.setdefault("points", run.n)
    return replace(p, interrupted=budget.stopped(), input=block)


def _both(first, second):
    """A call of ``first`` (when there is one), then of ``second``."""
    if first is None:
        return second

    def both():
        first()
        second()

    return both


def k_head_plan(
    run: Run,
    budget: Budget,
    *,
    threads: int,
    axis_weights,
    progress,
    order_share: str = "order",
    baseline_timing=False,
    after_split=None,
) -> Plan:
    """The K-head plan of every pass, split then ordered, chained into one (no baseline, no final check).

    ``order_share`` names the share of the time left the ordering of the
    passes takes (``order_before_baseline``: the rest is left to a baseline
    planned after it); ``baseline_timing`` gives
    the timings a ``baseline`` entry in its place; ``after_split()`` is
    called between the split of every pass and the ordering.
    """
    pts, machine = run.xy, run.machine
    timings: dict[str, float] = {"split": 0.0, "order": 0.0, "insert": 0.0}
    if baseline_timing:
        timings["baseline"] = 0.0
    pass_ids, indices = pass_indices(run.passes)
    splits = split_passes(run, indices, budget, progress=progress, timings=timings, threads=threads)
    if budget.stopped():
        raise KeyboardInterrupt("stopped before a plan existed")
    if after_split is not None:
        after_split()
    options = dict(
        seed=int(run.params.seed),
        axis_weights=axis_weights,
        threads=threads,
        deterministic=run.params.deterministic,
    )
    small = [i for i, sp in enumerate(splits) if sp.tuples.shape[0] < SIDE_BY_SIDE_STEPS]
    if threads >= 2 and len(small) >= 2:
        ordered = _order_side_by_side(
            run,
            indices,
            splits,
            small,
            budget,
            order_share=order_share,
            progress=progress,
            timings=timings,
            options=options,
        )
    else:
        ordered = [None] * len(indices)
    left = sum(idx.size for i, idx in enumerate(indices) if ordered[i] is None)
    for i, (idx, sp) in enumerate(zip(indices, splits, strict=True)):
        if ordered[i] is not None:
            continue
        frac = idx.size / left  # this pass's share of the time that is left
        left -= idx.size
        clock = budget.clock(order_share, weight=frac, keep=budget.reserve())
        sub = _pass_progress(progress, i, len(indices))
        ordered[i] = order_pass(
            pts, idx, sp, machine, clock=clock, progress=sub, pace=budget.pace(), timings=timings, **options
        )
    if progress is not None:
        progress("split", 1.0)
        progress("order", 1.0)
    return assemble(machine, pts.shape[0], pass_ids, indices, splits, ordered, timings)


def _order_side_by_side(run, indices, splits, small, budget, *, order_share, progress, timings, options):
    """The passes ``small`` ordered on a pool of threads, one TSP thread each; the others' entries None.

    Their order is the one of one thread (their tours are too short for the
    engine's segments), so the plan does not depend on the thread count.
    With a time limit they share their part of it by points: each pass gets
    that part times the workers times its share of the points, all ending
    by the part's end (each at least :data:`~coverplan.planner.budget.MIN_STAGE_S`).
    """
    pts, machine = run.xy, run.machine
    workers = min(int(options["threads"]), len(small))
    total = sum(indices[i].size for i in small)
    whole = budget.clock(order_share, weight=total / pts.shape[0], keep=budget.reserve())
    part = whole.left()  # None without a limit
    own = dict(options, threads=1, pace=budget.pace())

    def one(i):
        idx = indices[i]
        clock = whole if part is None else whole.part(part * workers * idx.size / total, least=MIN_STAGE_S)
        mine = {"order": 0.0, "insert": 0.0}
        return order_pass(pts, idx, splits[i], machine, clock=clock, progress=None, timings=mine, **own), mine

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


def split_passes(run: Run, indices, budget: Budget, *, progress, timings: dict, threads: int = 1) -> list:
    """The split of every pass (all of them before any ordering: then a valid plan exists), each on
    ``threads`` threads, polling the budget's stop."""
    pts = run.xy
    splits = []
    left = pts.shape[0]
    for i, idx in enumerate(indices):
        t = time.perf_counter()
        if progress is not None:
            progress("split", i / len(indices))
        # the split's share of what is left, shared by the passes still to split by their sizes
        clock = budget.clock("split", weight=idx.size / left, keep=budget.reserve())
        seed = int(run.params.seed)
        sp = split_points(pts[idx], run.machine, method=run.params.split, seed=seed, threads=threads, clock=clock)
        splits.append(sp)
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


def assemble(machine: Machine, n: int, pass_ids, indices, splits, ordered, timings: dict) -> Plan:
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
