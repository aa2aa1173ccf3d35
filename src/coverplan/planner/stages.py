"""The stages after the pipeline, each ``stage(run, plan, ...) -> plan``: a new plan, the given one untouched.

- :func:`joint_stage`: the joint local search of partners and order on the objective;
- :func:`polish_stage`: the searched sequence reordered, its steps fixed, in the time the search left;
- :func:`optimum_stage`: the joint optimum of a tiny set, when it is better;
- :func:`guard_stage`: never worse than one head on the objective;
- :func:`time_candidates`: the two candidate orders of the time objective;
- :func:`slot_stage`: a plan of the points in no slot (made by a whole flow on
  :func:`slot_free_run`) with each drilled slot's hits inserted as one head's run;
- :func:`contract_stage`: the plan that is returned, checked against every rule
  of the contract (the slots' included, against the input's slots);
- :func:`bits_stage`: the finished plan's tool map record and bit changes.

A new stage is a function here with the same shape, called from
:mod:`coverplan.planner.flows`; its time is a :class:`~coverplan.clock.Clock`
the flow asks the run's :class:`~coverplan.planner.budget.Budget` for by the
name of its share (:data:`~coverplan.planner.budget.SHARES`).
"""

from __future__ import annotations

import math
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

import numpy as np

from coverplan.clock import Clock
from coverplan.drill.bits import limit_bit_changes, tool_limits
from coverplan.jit.warmup import wait
from coverplan.metrics import closed_travel, gain
from coverplan.optimum import MAX_POINTS, joint_optimum
from coverplan.order.idle import smooth_idle, sync_tuples
from coverplan.order.search import joint_search
from coverplan.order.slots import compile_kernels, split_off_slots, with_slot_runs
from coverplan.order.tuples import polish_sequence
from coverplan.plan import FORMAT, JointSearchRecord, OptimumCheck, Plan, check_plan
from coverplan.plan.sequence import with_sequence
from coverplan.planner.baseline import SingleHeadBaseline
from coverplan.planner.budget import Budget
from coverplan.planner.pipeline import pipeline_plan
from coverplan.planner.run import Run
from coverplan.planner.sequence import one_head_plan, with_gain
from coverplan.planner.timing import dwell_tool, seconds, time_local_search

__all__ = [
    "bits_stage",
    "contract_stage",
    "guard_needless",
    "optimum_stage",
    "guard_stage",
    "joint_stage",
    "polish_stage",
    "single_head_order",
    "slot_free_run",
    "slot_stage",
    "time_candidates",
]


def objective_key(run: Run, plan: Plan) -> tuple:
    """Smaller is better: the run's objective of ``plan`` (its registry entry's sort key)."""
    return run.objective.key(plan, lambda p: seconds(p, run.ps, run.spec))


def joint_stage(run: Run, p: Plan, clock: Clock, *, objective: str | None = None) -> Plan:
    """The joint local search from ``p`` on the objective until ``clock`` is over; never worse on it.

    The wait for a first run's warm-up is not counted in the search's time
    (its limit does not hold on a cold cache anyway): the search gets the
    time it was given.
    """
    t = time.perf_counter()
    wait(clock.stop)  # a first run's warm-up compiles the search's kernels: load them rather than compile them again
    clock = clock.later(time.perf_counter() - t)
    ps, spec = run.ps, run.spec
    objective = objective or run.objective.search
    single = p.metrics.single_robot_travel
    if objective == "gain" and single is None:
        objective = "steps-then-travel"
    dw = tl = limits = None
    if objective == "time":
        dw, tl = dwell_tool(ps, spec, p.n_points)
        limits = _hit_limits(ps, tl) if p.bit_changes is None else None
    t0 = time.perf_counter()
    span = clock.left()  # the search's own time, which the smoothing after it may exceed by a share
    S, P, info = joint_search(
        ps.xy,
        p.steps,
        p.positions,
        p.machine,
        objective=objective,
        spec=spec,
        dwell=dw,
        tool=tl,
        limits=limits,
        passes=run.passes,
        weight=float(run.params.weight),
        single_travel=single,
        seed=int(run.params.seed),
        threads=run.threads,
        clock=clock,
    )
    if objective != "time" and info["moves"]:  # no move: the ordered plan, smoothed already
        grace = 0.0 if span is None else Budget.share("search_smoothing") * span
        _smooth_idle_heads(S, P, p.machine, clock.later(grace))
    timings = {**p.timings, "search": p.timings.get("search", 0.0) + time.perf_counter() - t0}
    moves = int(info["moves"])
    if moves and objective == "time" and not _faster(S, P, p, run):
        moves = 0  # the estimate is confirmed, or nothing
    out = with_sequence(p, S, P, run.passes, run.params.weight) if moves else replace(p, metrics=replace(p.metrics))
    out.timings = timings
    out.metrics.joint_search = JointSearchRecord(
        moves,
        int(info["sweeps"]),
        int(info["evaluations"]),
        kicks=int(info.get("kicks", 0)),
        kicks_improving=int(info.get("kicks_improving", 0)),
        two_opt=int(info.get("two_opt", 0)),
    )
    return out


def polish_stage(run: Run, p: Plan, clock: Clock, pace: float = 1.0) -> Plan:
    """``p`` with its steps reordered by the TSP engine until ``clock`` is over when that shortens it, else ``p``.

    The time a limit gave the joint search and the search did not use (it ends
    when a sweep finds no move) goes to the order of the steps as they are:
    the number of steps stays, so every objective of the steps flow (travel,
    steps then travel, gain) is never worse.  One pass only (the passes' order
    is fixed); no limit, or too little of it, leaves ``p`` as it is.
    ``pace``: the run's wall / CPU seconds (the smoothing after the polish is
    kept out of its time at this pace).
    """
    if clock.deadline is None or p.interrupted or run.several_passes or p.n_steps <= 3:
        return p
    t0 = time.perf_counter()
    S, P, info = polish_sequence(
        run.xy,
        p.steps,
        p.positions,
        p.machine,
        seed=int(run.params.seed),
        threads=run.threads,
        deterministic=run.params.deterministic,
        pace=pace,
        clock=clock,
    )
    better = info["polished"] and closed_travel(P) < p.travel
    out = with_sequence(p, S, P, run.passes, run.params.weight) if better else replace(p, metrics=replace(p.metrics))
    out.timings = {**p.timings, "polish": p.timings.get("polish", 0.0) + time.perf_counter() - t0}
    return out


def _smooth_idle_heads(S, P, machine, clock: Clock) -> None:
    """Idle heads re-placed between both neighbours, in place (on the search's own arrays), until ``clock`` is
    over: never longer."""
    if S.shape[0] > 1:
        busy = S >= 0
        seq = np.arange(S.shape[0], dtype=np.int64)
        sep = np.ascontiguousarray(machine.sep, dtype=np.float64)
        smooth_idle(seq, P, busy, sep, float(machine.window), 2, clock)
        sync_tuples(S, busy)


def _hit_limits(ps, tool: np.ndarray) -> np.ndarray | None:
    """The hit limit of each tool index of ``ps`` (the limits :func:`~coverplan.planner.timing.seconds` counts the
    stops of), or None without any."""
    if not ps.tools or not any(t.get("max_hits") for t in ps.tools):
        return None
    return tool_limits(ps.tools, max(len(ps.tools), int(np.max(tool, initial=-1)) + 1))


def _faster(S, P, p: Plan, run: Run) -> bool:
    """The sequence ``S``, ``P`` has a shorter synchronous makespan than ``p``."""
    trial = Plan(machine=p.machine, n_points=p.n_points, steps=S, positions=P)
    return seconds(trial, run.ps, run.spec) < seconds(p, run.ps, run.spec)


def optimum_stage(run: Run, p: Plan, budget: Budget) -> Plan:
    """``p``, or the joint optimum of a tiny set when it is better (fewest steps, then travel)."""
    if p.n_points > MAX_POINTS:
        return p
    t0 = time.perf_counter()
    # no stop: the search must come back with a plan (it ends within its seconds)
    e = joint_optimum(run.xy, p.machine, clock=budget.clock("optimum_seconds").with_stop(None))
    timings = {**p.timings, "exact": time.perf_counter() - t0}
    check = OptimumCheck(
        used=False, optimal=bool(e.optimum.optimal), heuristic_steps=p.n_steps, heuristic_travel=p.travel
    )
    if (e.n_steps, e.travel) < (p.n_steps, p.travel - 1e-9):
        out = with_sequence(p, e.steps, e.positions, run.passes, run.params.weight)
        check.used = True
    else:
        out = replace(p, metrics=replace(p.metrics))
    out.timings = timings
    out.metrics.optimum = check
    return out


def single_head_order(run: Run, budget: Budget) -> np.ndarray | None:
    """One head's order of all points, pass after pass, in the time left of the run (None: stopped before)."""
    return SingleHeadBaseline.of(run, budget, 1).tour()[0]


def guard_needless(run: Run, p: Plan) -> bool:
    """On travel ``p`` beats or ties any one-head plan (which has a step per point): fewer steps, or as many
    with no travel (copies of one point)."""
    if run.params.objective != "travel":
        return False
    return p.n_steps < p.n_points or (p.n_steps == p.n_points and p.travel <= 0.0)


def guard_stage(run: Run, p: Plan, budget: Budget, one: Plan | None = None) -> Plan:
    """Never worse than one head: the one-head plan when it is better on the objective, else ``p``.

    ``one``: the one-head plan when it is made already (else it is made of
    the baseline's order, planned here when there is none).
    """
    weight = float(run.params.weight)
    p = replace(p, metrics=replace(p.metrics, chosen="K heads"))
    if p.machine.heads == 1 or p.interrupted:
        return p
    if guard_needless(run, p):
        return p
    if p.single_order is None:
        p.single_order = single_head_order(run, budget)
        if p.single_order is None:  # stopped before one head was planned: the plan as it is
            p.interrupted = True
            return p
    if one is None:
        one = one_head_plan(run.xy, p.single_order, p.machine)
    if p.step_pass is not None:
        one.step_pass = run.passes[one.steps[:, 0]]
    single = closed_travel(run.xy[p.single_order])
    one.metrics.gain = gain(p.n_points, one.n_steps, one.travel, single, weight)
    p = with_gain(p, weight)
    if objective_key(run, one) < objective_key(run, p):
        p = with_sequence(p, one.steps, one.positions, run.passes, weight)
        p.metrics.chosen = "one head"
        p.metrics.joint_search = None
    return p


def time_candidates(run: Run, budget: Budget, share: str) -> list:
    """``(seconds, i, plan)`` of the travel order (i = 0, with the baseline) and the axis-scaled one (i = 1).

    Each is planned by the pipeline and improved on true move times; with 2
    or more threads both run side by side (each on half the threads, with
    both shares of the time).  Stopped during the first, the second is not planned.
    """
    spec, threads = run.spec, run.threads
    weightings = (None, (1.0 / spec.x.vmax, 1.0 / spec.y.vmax))

    def candidate(i, part: Budget, inner_threads, prog):
        c = pipeline_plan(run, part, baseline=i == 0, threads=inner_threads, axis_weights=weightings[i], progress=prog)
        if not c.interrupted:
            c = time_local_search(run, c, stop=budget.stop)
        return (seconds(c, run.ps, spec), i, c)

    if threads >= 2:
        both = budget.part(share, weight=2.0)
        with ThreadPoolExecutor(max_workers=2, thread_name_prefix="coverplan-candidate") as pool:
            futs = [
                pool.submit(candidate, i, both.part(), max(1, threads // 2), run.progress if i == 0 else None)
                for i in range(2)
            ]
            return [f.result() for f in futs]
    cands = []
    for i in range(2):
        if cands and budget.stopped():
            break  # stopped during the first candidate: it is the best plan so far
        cands.append(candidate(i, budget.part(share), 1, run.progress))
    return cands


def with_baseline_of(p: Plan, first: Plan, weight: float) -> Plan:
    """``p`` with the baseline planned with the candidate ``first``: its order, travel, weight, gain and seconds."""
    metrics = replace(p.metrics)
    if first.metrics.single_robot_travel is not None:
        metrics.single_robot_travel = first.metrics.single_robot_travel
    if first.metrics.weight is not None:
        metrics.weight = first.metrics.weight
    out = replace(p, metrics=metrics, single_order=first.single_order)
    out = with_gain(out, weight)
    out.timings = {**out.timings, "baseline": first.timings.get("baseline", 0.0)}
    return out


def joint_on_time(run: Run, p: Plan, one: Plan | None, budget: Budget) -> Plan:
    """The joint search on time from ``p`` and from the one-head plan ``one``: the faster result."""
    first = budget.clock("time_search_end").share(budget.share("time_search_first"))
    p = joint_stage(run, p, first)
    if one is None or budget.stopped():
        return p
    start = Plan(machine=one.machine, n_points=one.n_points, steps=one.steps.copy(), positions=one.positions.copy())
    start = joint_stage(run, start, budget.clock("time_search_end"))
    if seconds(start, run.ps, run.spec) < seconds(p, run.ps, run.spec):
        p = with_sequence(p, start.steps, start.positions, run.passes, run.params.weight)
        p.metrics.joint_search = start.metrics.joint_search
        p.metrics.search_start = "one head"
    else:
        p = replace(p, metrics=replace(p.metrics, search_start="pipeline"))
    return p


def _run_passes(run: Run) -> np.ndarray | None:
    """The run's passes as the slot functions take them: None for one pass."""
    return run.passes if run.several_passes else None


def slot_free_run(run: Run) -> tuple[Run | None, np.ndarray]:
    """The run of the points of ``run`` in no drilled slot (None when there are none) and their indices.

    Same machine, choices and kinematics; the passes are those points' own,
    numbered 0.. (one pass when only one is left).
    """
    sub, sub_passes, keep = split_off_slots(run.ps, _run_passes(run))
    if sub is None:
        return None, keep
    xy = np.ascontiguousarray(run.xy[keep])
    several = sub_passes is not None
    passes = sub_passes if several else np.zeros(keep.size, dtype=np.int64)
    return replace(run, ps=replace(sub, xy=xy), xy=xy, passes=passes, several_passes=several), keep


def slot_stage(run: Run, others: Plan | None, keep: np.ndarray, clock) -> Plan:
    """A new plan of all of ``run``'s points: ``others`` (the plan of the points ``keep``, in no slot)
    with each slot's hits inserted as one head's run (see :mod:`coverplan.order.slots`).

    ``clock`` (:class:`~coverplan.clock.Clock`): the stage's deadline and
    the stop; past it, or once stopped, what is left goes in by the quick rule
    (the plan is complete either way; a stop marks it ``interrupted``).  Idle
    heads in a run's steps take lone points when the travel that adds is at
    most what a step is worth on the run's objective.  Its seconds are the
    plan's ``slots`` timing.  On an empty numba cache the stage's kernels are
    compiled first (:func:`coverplan.order.slots.compile_kernels`), outside its
    clock.
    """
    t0 = time.perf_counter()
    compile_kernels(run.machine)
    clock = clock.later(time.perf_counter() - t0)
    worth = math.inf
    if others is not None:
        m = others.metrics
        worth = run.objective.step_worth(
            run.n, others.n_steps, others.travel, m.single_robot_travel, float(run.params.weight)
        )
    p = with_slot_runs(
        run.ps,
        run.machine,
        _run_passes(run),
        others,
        keep,
        float(run.params.weight),
        clock=clock,
        worth=worth,
        baseline=run.params.wants_baseline,
        progress=None if run.progress is None else (lambda f: run.progress("slots", f)),
    )
    p.timings = {**p.timings, "slots": time.perf_counter() - t0}
    if clock.stopped():
        p.interrupted = True
    return p


def contract_stage(run: Run, p: Plan) -> Plan:
    """``p`` as it is, once checked against every rule of the contract, on its arrays (as ``to_dict()`` would
    write them), its ``slots`` block against the input's slots; RuntimeError when it breaks one (a bug, never
    bad input: the plan is not returned, nor written).  Nothing when ``params.check`` is off."""
    if not run.params.check:
        return p
    d = {
        "format": FORMAT,
        "machine": p.machine.to_dict(),
        "n_points": p.n_points,
        "steps": p.steps,
        "positions": p.positions,
        "metrics": {"steps": p.n_steps, "travel": p.travel},
    }
    if p.slots is not None:
        d["slots"] = p.slots
    problems = check_plan(run.xy, d, slots=run.ps.slots or None)
    if problems:
        raise RuntimeError("the planner produced an invalid plan: " + "; ".join(problems))
    return p


def bits_stage(run: Run, p: Plan) -> Plan:
    """``p`` with its ``tools`` record (file tool -> bit -> pass) and its ``bit_changes``.

    The bit changes follow :func:`coverplan.drill.bits.bit_changes` on the
    finished sequence, under the hit limits of the bits (none: ``[]``).  Without
    a tool map (no ``drills`` and no hit limit in the file) ``p`` as it is.
    Runs after the guarantee, on the sequence that is returned: the time
    objective's choices before it count the same changes, from the limits
    (:func:`coverplan.kinematics.bit_stop_seconds`).
    """
    if run.tool_mapping is None:
        return p
    tools = run.tool_mapping.with_passes(run.ps.tool, run.passes)
    return replace(p, tools=tools, bit_changes=limit_bit_changes(p.steps, run.ps.tool, run.ps.tools))
