"""New plans of a plan: the gain again, the K-head plan that works like one head.

Stages never patch the plan they are given: they build a new one with these
and with :func:`coverplan.plan.sequence.with_sequence` (another sequence of
steps, the one way a plan is rebuilt).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from coverplan.machine import Machine
from coverplan.metrics import gain
from coverplan.order.idle import tuple_positions
from coverplan.plan import Plan

__all__ = ["one_head_plan", "with_gain"]


def with_gain(p: Plan, weight: float) -> Plan:
    """``p`` with the gain of Eq. 5 computed again (when it has a single-head travel)."""
    if p.metrics.single_robot_travel is None:
        return p
    g = gain(p.n_points, p.n_steps, p.travel, p.metrics.single_robot_travel, weight)
    return replace(p, metrics=replace(p.metrics, gain=g))


def one_head_plan(points, order, machine: Machine) -> Plan:
    """The K-head plan that works like one head: head 0 takes the points in ``order``, the others parked beside it."""
    k = machine.heads
    steps = np.full((len(order), k), -1, dtype=np.int64)
    steps[:, 0] = order
    pos = tuple_positions(np.ascontiguousarray(points, dtype=np.float64), steps, machine.sep, machine.window)
    return Plan(machine=machine, n_points=int(np.asarray(points).shape[0]), steps=steps, positions=pos)
