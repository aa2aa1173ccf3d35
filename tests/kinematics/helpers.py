"""Helpers of the time-model tests: a machine and hand-made plans."""

from __future__ import annotations

import numpy as np

from coverplan import kinematics as km
from coverplan.machine import Machine
from coverplan.plan import Plan

V, A = 1000.0, 10000.0


def spec(**kw) -> km.MachineSpec:
    """A laser-like machine (x: V, A; y: 500 mm/s, 5000 mm/s^2), ``kw`` overriding."""
    base = dict(x=km.AxisLimits(V, A), y=km.AxisLimits(500.0, 5000.0), settle=0.005, dwell=0.002)
    base.update(kw)
    return km.MachineSpec(**base)


def make_plan(k: int, steps, positions, n=None, delta=8.0, s_min=96.0, spacing="gantry") -> Plan:
    """A K-head plan from its steps and positions (N = the largest index + 1 unless given)."""
    steps = np.asarray(steps, dtype=np.int64).reshape(-1, k)
    n = int(steps.max()) + 1 if n is None else n
    return Plan(Machine(k, delta, s_min, spacing=spacing), n, steps, positions)


def crossing_plan():
    """K = 2, table still: head 0 is quick at step 0, head 1 dwells long; both then move right 72 mm."""
    return make_plan(2, [[0, 1], [2, 3]], [[0, 0, 100, 0], [80, 0, 180, 0]]), np.array([0.001, 0.5, 0.001, 0.001])
