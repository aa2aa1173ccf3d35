"""Costs of a plan and its gain over a single head (paper Section V-D, Eq. 5).

    gain = w * Tp(1) / Tp(K) + (1 - w) * Tt(1) / Tt(K)

``Tp`` is the processing cost (number of steps; N for one head), ``Tt`` the
travel (closed tour length; for one head the tour over all points found by
the same TSP engine).  A ratio whose both sides are 0 counts as 1; a ratio
with only the K-head side 0 is infinite and the gain is reported as None.
"""

from __future__ import annotations

import math

import numpy as np

from .tsp import solve


def single_robot_order(
    points: np.ndarray,
    *,
    seed: int = 0,
    time_limit: float | None = None,
    progress=None,
    stop=None,
    threads: int = 1,
    deterministic: bool = False,
) -> np.ndarray:
    """The order of one head's tour over all points (the baseline), by the same TSP engine."""
    if points.shape[0] <= 1:
        return np.arange(points.shape[0], dtype=np.int64)
    return solve(
        np.asarray(points, dtype=np.float64),
        time_limit=time_limit,
        seed=seed,
        progress=progress,
        should_stop=stop,
        threads=threads,
        deterministic=deterministic,
    ).order.astype(np.int64)


def _ratio(a: float, b: float) -> float:
    if b == 0:
        return 1.0 if a == 0 else math.inf
    return a / b


def gain(n_points: int, steps: int, travel: float, single_travel: float, weight: float = 0.5) -> float | None:
    """Eq. 5 of the paper; None when it is infinite."""
    if not 0.0 <= weight <= 1.0:
        raise ValueError(f"weight must be in [0, 1], got {weight}")
    g = 0.0
    if weight > 0:
        g += weight * _ratio(n_points, steps)
    if weight < 1:
        g += (1.0 - weight) * _ratio(single_travel, travel)
    return g if math.isfinite(g) else None
