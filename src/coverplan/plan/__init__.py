"""A plan: steps, head positions and metrics, in the ``coverplan-plan/1`` format.

The format is the contract of ``shared/contract/PLAN_FORMAT.md``: ``steps``
(T, K) point indices (-1 = idle head), ``positions`` (T, 2K) head positions
``[x_0, y_0, ..., x_{K-1}, y_{K-1}]`` and ``metrics.steps`` /
``metrics.travel``, the closed tour length in the 2K-dimensional Chebyshev
metric.

By job: :mod:`~coverplan.plan.records` (the typed :class:`Plan` and its
blocks, to and from the file's dict), :mod:`~coverplan.plan.file` (reading a
plan file, bounded) and :mod:`~coverplan.plan.check` (:func:`check_plan`,
every rule of the contract on its own).
"""

from coverplan.plan.check import FORMAT, TOL, check_plan
from coverplan.plan.file import MAX_PLAN_BYTES, read_plan, read_plan_json
from coverplan.plan.records import (
    JointSearchRecord,
    Metrics,
    OptimumCheck,
    OptimumStats,
    PassRecord,
    Plan,
    SplitRecord,
    TimeMetrics,
)
from coverplan.plan.result import Result

__all__ = [
    "FORMAT",
    "MAX_PLAN_BYTES",
    "TOL",
    "JointSearchRecord",
    "Metrics",
    "OptimumCheck",
    "OptimumStats",
    "PassRecord",
    "Plan",
    "Result",
    "SplitRecord",
    "TimeMetrics",
    "check_plan",
    "read_plan",
    "read_plan_json",
]
