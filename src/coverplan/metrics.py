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

from coverplan.machine import closed_chebyshev_travel
from coverplan.tsp import solve

__all__ = ["closed_travel", "gain", "single_robot_order"]


def closed_travel(positions: np.ndarray) -> float:
    """Closed tour length over the rows of ``positions`` in the Chebyshev metric."""
    positions = np.asarray(positions, dtype=np.float64)
    if positions.shape[0] <= 1:
        return 0.0
    return float(closed_chebyshev_travel(np.ascontiguousarray(positions.reshape(positions.shape[0], -1))))


def single_robot_order(
    points: np.ndarray,
    *,
    seed: int = 0,
    time_limit: float | None = None,
    progress=None,
    stop=None,
    threads: int = 1,
    deterministic: bool = False,
    anytime: bool = True,
    clock=None,
) -> np.ndarray:
    """The order of one head's tour over all points (the baseline), by the same TSP engine.

    Parameters
    ----------
    points
        (N, 2) coordinates in mm.
    seed
        Seed of the TSP engine's kicks.
    time_limit
        Seconds for the tour, or None: local search to a local optimum and
        the engine's default kicks (see :func:`coverplan.tsp.solve`).
    progress
        Optional ``progress(stage, fraction)`` of the TSP engine.
    stop
        Optional ``stop() -> bool``; when true the best tour so far is used.
    threads
        Worker threads of the TSP engine.
    deterministic
        Same tour for every thread count (see :func:`coverplan.tsp.solve`).
    anytime
        With a time limit, kick until it (True) or stop at the engine's
        budget without one (False; see :func:`coverplan.tsp.solve`).
    clock
        A :class:`~coverplan.clock.Clock` in place of ``time_limit`` and ``stop``.

    Returns
    -------
    numpy.ndarray
        (N,) int64, a permutation of the points: the closed tour of one head.

    Notes
    -----
    The cost of :func:`coverplan.tsp.solve` on N points in 2-D (candidate
    lists and construction O(N k log N), then local search and kicks until a
    local optimum, the kick budget or ``time_limit``); N <= 1 is returned
    at once.
    """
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
        anytime=anytime,
        clock=clock,
    ).order.astype(np.int64)


def _ratio(a: float, b: float) -> float:
    if b == 0:
        return 1.0 if a == 0 else math.inf
    return a / b


def gain(n_points: int, steps: int, travel: float, single_travel: float, weight: float = 0.5) -> float | None:
    """Eq. 5 of the paper: the gain of K heads over one; None when it is infinite.

    Parameters
    ----------
    n_points
        N, the steps of one head (``Tp(1)``).
    steps
        The plan's number of steps (``Tp(K)``).
    travel
        The plan's closed travel (``Tt(K)``).
    single_travel
        The single head's closed tour over all points (``Tt(1)``).
    weight
        ``w`` in [0, 1], the weight of the processing ratio.

    Returns
    -------
    float or None
        ``w * Tp(1) / Tp(K) + (1 - w) * Tt(1) / Tt(K)``, a ratio of two zeros
        counting as 1 and a term of weight 0 left out; None when a weighted
        ratio has only its K-head side 0.

    Raises
    ------
    ValueError
        ``weight`` outside [0, 1].

    Notes
    -----
    O(1).
    """
    if not 0.0 <= weight <= 1.0:
        raise ValueError(f"weight must be in [0, 1], got {weight}")
    g = 0.0
    if weight > 0:
        g += weight * _ratio(n_points, steps)
    if weight < 1:
        g += (1.0 - weight) * _ratio(single_travel, travel)
    return g if math.isfinite(g) else None
