"""A plan of another sequence of steps: the one way a plan is rebuilt from new steps and positions.

Every stage that changes a plan's steps (the joint search, the polish, the
exact plan of tiny sets, the guarantee, the time ordering, the drilled
slots) builds the new plan with :func:`with_sequence`: the travel, the
number of steps, the pass of each step, the passes' step counts and the gain
of Eq. 5 follow from the new steps and positions, and the gain's weight is
always the caller's (the run's parameter).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from coverplan.metrics import closed_travel, gain
from coverplan.plan.records import Plan

__all__ = ["with_sequence"]


def with_sequence(p: Plan, steps, positions, point_pass, weight: float, **changes) -> Plan:
    """``p`` with new ``steps`` and ``positions``: travel, steps, step passes, pass step counts and gain follow.

    Parameters
    ----------
    p
        The plan; it is not changed.
    steps, positions
        ``(T, K)`` and ``(T, 2K)`` of the new sequence.
    point_pass
        ``(N,)`` pass of each point of the new plan, or None for one pass.
        The plan has a pass for each step (``step_pass``) when ``p`` had one
        or when ``point_pass`` holds more than one pass.
    weight
        ``w`` of Eq. 5, the run's parameter (the gain is computed again when
        the plan has a single-head travel).
    **changes
        Other fields of the new plan, applied first: e.g. ``n_points`` and
        ``slots`` of a plan with more points, ``passes`` (the
        :class:`~coverplan.plan.PassRecord` list, whose step counts follow
        here), ``metrics`` with a new ``single_robot_travel``.

    Returns
    -------
    Plan
        A new plan; ``p``'s metrics are copied, not shared.
    """
    base = replace(p, **changes) if changes else p
    steps = np.ascontiguousarray(steps, dtype=np.int64)
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    travel = closed_travel(positions)
    n_steps = int(steps.shape[0])
    step_pass, records = base.step_pass, base.passes
    if point_pass is not None:
        point_pass = np.asarray(point_pass, dtype=np.int64).reshape(-1)
        several = step_pass is not None or (point_pass.size > 0 and point_pass.min() != point_pass.max())
        if several and n_steps:
            step_pass = point_pass[steps.max(axis=1)]
            records = [replace(rec, steps=int((step_pass == rec.pass_id).sum())) for rec in records]
    metrics = replace(base.metrics, steps=n_steps, travel=travel)
    if metrics.single_robot_travel is not None:
        metrics.gain = gain(base.n_points, n_steps, travel, metrics.single_robot_travel, float(weight))
    return replace(base, steps=steps, positions=positions, metrics=metrics, step_pass=step_pass, passes=records)
