"""What :func:`coverplan.solve` returns: the plan and the points it was made for, as planned.

The points as planned are the caller's points after everything the planner
did to them before splitting: several files combined, the panel stepped, the
registration applied (machine coordinates) and the drill file's tools mapped
onto the shop's bits.  They are made once, by the planner; every writer and
the report take them from here and apply nothing again, so a plan and its
points can never disagree on coordinates or tools.

    >>> import numpy as np, coverplan
    >>> r = coverplan.solve(np.array([[0.0, 0.0], [100.0, 1.0]]), coverplan.Machine(heads=2))
    >>> r.plan.n_steps, r.points.xy.shape
    (1, (2, 2))
"""

from __future__ import annotations

from dataclasses import dataclass

from coverplan.io.read.pointset import PointSet
from coverplan.plan.records import Plan

__all__ = ["Result"]


@dataclass(frozen=True)
class Result:
    """A plan and its points as planned.

    Attributes
    ----------
    plan
        The :class:`~coverplan.plan.records.Plan` (steps, positions, metrics and the job's blocks).
    points
        The :class:`~coverplan.io.read.pointset.PointSet` the plan's indices refer to, in the plan's
        (machine) coordinates and with the bits that drill them as its tools.
    """

    plan: Plan
    points: PointSet

    @property
    def xy(self):
        """The (N, 2) coordinates of the points as planned, mm."""
        return self.points.xy
