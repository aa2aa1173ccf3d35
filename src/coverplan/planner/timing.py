"""The plan on a machine's kinematics: its makespan (one model), the time metrics, the time local search.

:func:`seconds` is the synchronous makespan every choice on time is made
with: the compiled model (:func:`coverplan.kinematics.compiled.plan_seconds`,
held equal to :func:`coverplan.kinematics.time_plan` by the tests) where it
applies, the kinematic model itself for S-curves and the paper's geometry.
"""

from __future__ import annotations

import math

import numpy as np

from coverplan.kinematics import bit_stop_seconds, point_dwell, time_plan
from coverplan.kinematics.compiled import plan_seconds
from coverplan.machine import Machine
from coverplan.order.repair import partner_exchange
from coverplan.order.timed import time_two_opt
from coverplan.plan import Plan, TimeMetrics
from coverplan.plan.sequence import with_sequence
from coverplan.planner.run import Run

__all__ = ["makespan", "seconds", "time_local_search", "time_metrics"]


def dwell_tool(ps, spec, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The dwell of each point on ``spec`` and its tool."""
    return point_dwell(spec, n, dwell=ps.dwell, tool=ps.tool, tools=ps.tools), np.asarray(ps.tool, dtype=np.int64)


def seconds(plan: Plan, ps, spec) -> float:
    """The synchronous makespan of ``plan`` (seconds), by the compiled model where it is the same as :func:`makespan`.

    With the stops of the bit changes (the plan's own, else those of the
    tools' hit limits): the compiled model has none, they are added here.
    """
    if spec.x.jerk is not None or spec.y.jerk is not None or plan.machine.spacing != "gantry":
        return makespan(plan, ps, spec)  # S-curves and the paper's geometry: the kinematic model itself
    dw, tl = dwell_tool(ps, spec, plan.n_points)
    return plan_seconds(ps.xy, plan.steps, plan.positions, plan.machine, spec, dw, tl) + bit_stop_seconds(
        plan, ps, spec
    )


def makespan(plan: Plan, ps, spec) -> float:
    """The synchronous makespan of ``plan`` on ``spec`` (seconds), by the kinematic model."""
    return time_plan(plan, spec, policy="synchronous", points=ps).makespan


def time_local_search(run: Run, plan: Plan, stop=None) -> Plan:
    """Partner exchange on time (with uneven dwell), then 2-opt on true move times, within each pass.

    Returns a new plan when its synchronous makespan drops, else ``plan``.
    """
    ps, spec = run.ps, run.spec
    steps, pos = plan.steps.copy(), plan.positions.copy()
    sp = plan.step_pass if plan.step_pass is not None else np.zeros(plan.n_steps, np.int64)
    dwell = point_dwell(spec, plan.n_points, dwell=ps.dwell, tool=ps.tool, tools=ps.tools)
    uneven = dwell.size > 0 and float(np.ptp(dwell)) > 0
    moves = 0
    for pid in np.unique(sp):
        if stop is not None and stop():
            break
        idx = np.flatnonzero(sp == pid)
        if uneven and plan.machine.heads > 1:  # partners of similar dwell: a step lasts its longest dwell
            s2, p2, info = partner_exchange(
                ps.xy,
                steps[idx],
                pos[idx],
                plan.machine,
                axis_scale=(1.0 / spec.x.vmax, 1.0 / spec.y.vmax),
                dwell=dwell,
            )
            steps[idx], pos[idx] = s2, p2
            moves += info["moves"]
        s2, p2, info = time_two_opt(steps[idx], pos[idx], spec)
        steps[idx], pos[idx] = s2, p2
        moves += info["moves"]
    if moves == 0:
        return plan
    trial = with_sequence(plan, steps, pos, run.passes, run.params.weight)
    if seconds(trial, ps, spec) >= seconds(plan, ps, spec):
        return plan
    trial.metrics.time_search_moves = int(moves)
    return trial


def time_metrics(plan: Plan, ps, spec):
    """Makespans (synchronous, overlapped), the single-head makespan and the time gain on ``spec``.

    Returns ``(metrics, schedule)``: the :class:`~coverplan.plan.TimeMetrics`
    for ``metrics.time`` and the overlapped :class:`~coverplan.kinematics.TimeReport` (for the steps CSV
    and the Gantt strip).
    """
    over = time_plan(plan, spec, policy="overlapped", points=ps)
    sync = seconds(plan, ps, spec)
    d = TimeMetrics(  # the figures of kinematics.time_summary
        machine=spec.name,
        synchronous=sync,
        overlapped=over.makespan,
        overlap_saving=1.0 - over.makespan / sync if sync > 0 else 0.0,
        utilisation=over.utilisation.tolist(),
    )
    if plan.single_order is not None:
        order = plan.single_order
        single = Plan(
            machine=Machine(1, plan.machine.delta, plan.machine.s_min),
            n_points=plan.n_points,
            steps=order[:, None],
            positions=ps.xy[order],
        )
        one = seconds(single, ps, spec)
        d.single_head = one
        d.gain_synchronous = one / sync if sync > 0 else math.inf
        d.gain_overlapped = one / over.makespan if over.makespan > 0 else math.inf
    d.geometry = plan.machine.spacing
    return d, over
