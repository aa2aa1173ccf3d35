"""The two flows of :func:`coverplan.solve`: the steps objectives (travel, gain) and the time objective.

Each is a short sequence of stages ``plan = stage(run, plan, ...)`` within
the run's :class:`~coverplan.planner.budget.Budget`.  A stage added after the
joint search goes in :func:`steps_flow` (and :func:`time_flow` if it
applies to time) between the search and the guarantee.  The drilled slots
are around a whole flow: :func:`with_slots` runs it on the points in no slot
and inserts each slot's run after it
(:func:`~coverplan.planner.stages.slot_stage`); it is the outermost flow,
and ends with the contract check of the plan that is returned
(:func:`~coverplan.planner.stages.contract_stage`).
"""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import replace

from coverplan.plan import Plan
from coverplan.planner.baseline import SingleHeadBaseline, thread_shares, with_baseline
from coverplan.planner.budget import Budget
from coverplan.planner.pipeline import pipeline_plan
from coverplan.planner.run import Run
from coverplan.planner.sequence import one_head_plan
from coverplan.planner.stages import (
    contract_stage,
    guard_needless,
    guard_stage,
    joint_on_time,
    joint_stage,
    optimum_stage,
    polish_stage,
    slot_free_run,
    slot_stage,
    time_candidates,
    with_baseline_of,
)

__all__ = ["steps_flow", "time_flow", "with_slots"]


def steps_flow(run: Run, budget: Budget) -> Plan:
    """Travel and gain: the pipeline, the joint search, the polish of its sequence in the time it left, the exact
    plan of tiny sets, the guarantee.

    With 2 or more threads and a baseline, the single-head baseline runs on
    its own thread beside the K-head work from the end of the split (which
    uses every core) on, and is waited for where its result is needed: before
    the joint search on gain, else before the guarantee.
    """
    params = run.params
    search = params.search == "joint"
    first = budget.part("pipeline_before_search" if search else None)
    _, base_threads = thread_shares(run.threads, params.wants_baseline)
    beside = None
    if base_threads:
        beside = SingleHeadBaseline.of(run, first, base_threads)
    with nullcontext() if beside is None else beside.cancelled_on_error():
        p = pipeline_plan(
            run,
            first,
            baseline=params.wants_baseline and beside is None,
            threads=run.threads,
            progress=run.progress,
            after_split=None if beside is None else beside.start,
        )
        if beside is not None and run.objective.needs_baseline:  # the search on gain needs the single-head travel
            p = _add_beside(run, p, beside, budget)
        optimum = bool(params.optimum_up_to) and p.n_points <= params.optimum_up_to and params.objective == "travel"
        optimum = optimum and not run.several_passes
        if search and run.machine.heads > 1 and not p.interrupted:
            keep = budget.guard_reserve(p.n_points, run.machine.heads, quick=guard_needless(run, p))
            end = "search_before_optimum" if optimum else "search"
            p = joint_stage(run, p, budget.clock(end, keep=keep + budget.reserve()))
        if search and not optimum and not p.interrupted:  # what the search left of its share
            keep = budget.guard_reserve(p.n_points, run.machine.heads, quick=guard_needless(run, p))
            p = polish_stage(run, p, budget.clock("search", keep=keep + budget.reserve()), budget.pace())
        if optimum:
            p = optimum_stage(run, p, budget)
    if beside is not None and not run.objective.needs_baseline:
        p = _add_beside(run, p, beside, budget)
    return guard_stage(run, p, budget)


def _add_beside(run: Run, p: Plan, beside: SingleHeadBaseline, budget: Budget) -> Plan:
    """Wait for the baseline running beside and give ``p`` its results (not when ``p`` was interrupted)."""
    if p.interrupted:
        beside.result()
        return p
    return with_baseline(p, run.xy, beside, float(run.params.weight), budget)


def time_flow(run: Run, budget: Budget) -> Plan:
    """Two orders, each improved on true move times; the faster wins, so never slower than ``travel``.

    Then (``search="joint"``) the joint search on time from the winner and from
    the single-head plan, and the guarantee: never slower than one head.
    """
    search = run.params.search == "joint"
    cands = time_candidates(run, budget, "time_candidates_search" if search else "time_candidates_alone")
    p = min(cands, key=lambda c: (c[0], c[1]))[2]
    winner_is_first = p is cands[0][2]
    stopped = p.interrupted or any(c[2].interrupted for c in cands) or budget.stopped()
    order = "travel" if winner_is_first else "axis-scaled"
    p = replace(p, metrics=replace(p.metrics, time_order=order), interrupted=stopped)
    if not winner_is_first:  # the baseline was planned with the first candidate
        p = with_baseline_of(p, cands[0][2], float(run.params.weight))
    one = None
    if p.single_order is not None and run.machine.heads > 1:
        one = one_head_plan(run.xy, p.single_order, p.machine)
    if search and run.machine.heads > 1 and not p.interrupted:  # one head: the baseline's own plan
        p = joint_on_time(run, p, one, budget)
    return guard_stage(run, p, budget, one=one)


def with_slots(run: Run, flow, budget: Budget) -> Plan:
    """The plan of ``flow`` (:func:`steps_flow` or :func:`time_flow`) for ``run`` within ``budget``, with its
    drilled slots, checked against the contract (:func:`~coverplan.planner.stages.contract_stage`): no plan leaves
    unchecked.

    Without slots, the flow's plan.  With them, the flow plans the points in
    no slot within the limit less the ``slots`` share (times the slots' part
    of the points), and each slot's hits go in as one head's run
    (:func:`~coverplan.planner.stages.slot_stage`) until the limit less the
    reserve for the plan's assembly and check.
    """
    if not run.ps.slots:
        return contract_stage(run, flow(run, budget))
    others, keep = slot_free_run(run)
    # the slot stage's share, by the slots' part of the points; it ends where the reserve for the whole plan's
    # assembly begins, the flow of the other points before it
    part = budget.share("slots") * max(0.1, (run.n - keep.size) / run.n)
    p = None if others is None else flow(others, budget.part(weight=1.0 - part).with_points(others.n))
    return contract_stage(run, slot_stage(run, p, keep, budget.clock(keep=budget.reserve())))
