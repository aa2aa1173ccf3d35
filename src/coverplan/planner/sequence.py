"""New plans of a plan: another sequence of steps, the gain again, the K-head plan that works like one head.

Stages never patch the plan they are given: they build a new one with these.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from coverplan.machine import Machine
from coverplan.metrics import closed_travel, gain
from coverplan.plan import Plan

__all__ = ["one_head_plan", "with_gain", "with_sequence"]


def _gain_of(metrics, n_points: int, n_steps: int, travel: float, weight: float):
    if metrics.single_robot_travel is None:
        return metrics.gain
    return gain(n_points, n_steps, travel, metrics.single_robot_travel, weight)


def with_gain(p: Plan, weight: float) -> Plan:
    """``p`` with the gain of Eq. 5 computed again (when it has a single-head travel)."""
    if p.metrics.single_robot_travel is None:
        return p
    return replace(p, metrics=replace(p.metrics, gain=_gain_of(p.metrics, p.n_points, p.n_steps, p.travel, weight)))


def with_sequence(p: Plan, steps, positions, passes: np.ndarray) -> Plan:
    """``p`` with new steps and positions: the travel, the steps, the step passes and the gain follow.

    ``passes`` is the (N,) pass of each point.
    """
    steps = np.ascontiguousarray(steps, dtype=np.int64)
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    travel = closed_travel(positions)
    step_pass, records = p.step_pass, p.passes
    if p.step_pass is not None:
        step_pass = np.asarray(passes, dtype=np.int64).reshape(-1)[steps.max(axis=1)]
        records = [replace(rec, steps=int((step_pass == rec.pass_id).sum())) for rec in p.passes]
    weight = p.metrics.weight if p.metrics.weight is not None else 0.5
    metrics = replace(p.metrics, steps=int(steps.shape[0]), travel=travel)
    metrics.gain = _gain_of(metrics, p.n_points, int(steps.shape[0]), travel, weight)
    return replace(p, steps=steps, positions=positions, metrics=metrics, step_pass=step_pass, passes=records)


def one_head_plan(points, order, machine: Machine) -> Plan:
    """The K-head plan that works like one head: head 0 takes the points in ``order``, the others parked beside it."""
    from coverplan.order.idle import tuple_positions

    k = machine.heads
    steps = np.full((len(order), k), -1, dtype=np.int64)
    steps[:, 0] = order
    pos = tuple_positions(np.ascontiguousarray(points, dtype=np.float64), steps, machine.sep, machine.window)
    return Plan(machine=machine, n_points=int(np.asarray(points).shape[0]), steps=steps, positions=pos)
