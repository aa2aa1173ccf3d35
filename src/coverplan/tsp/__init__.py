"""Chebyshev (max-coordinate metric) TSP engine in any dimension.

>>> import numpy as np
>>> from coverplan.tsp import solve, tour_length
>>> pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5]])
>>> t = solve(pts)
>>> sorted(t.order.tolist()), round(t.length, 6)
([0, 1, 2, 3, 4], 4.0)

Algorithm: kNN + quadrant candidate lists (cKDTree, p = inf), greedy-edge or
Hilbert construction, Lin-Kernighan (sequential 2-opt flips, breadth 5/3/1,
depth <= 10, searched on a virtual tour) and Or-opt local search with a
don't-look queue on an array tour with shorter-side reversal, then chained
local search with local double-bridge kicks (segment-local or between
nodes close in space), local re-optimisation and undo, until the time limit.
With ``threads > 1`` the candidate lists are built on several threads and
tours of a few thousand nodes or more are improved by rounds of disjoint tour
segments, each a path with fixed ends kicked on its own thread, with seam
passes on the whole tour between rounds (``deterministic=True``: the same
tour for any thread count).
Construction is O(n k log n); memory is O(n (d + k)).  TSPLIB I/O and the
``coverplan tsp`` command body are in :mod:`coverplan.io.read.tsplib` (the engine itself reads no files).
See :mod:`coverplan.tsp.solver`, :mod:`coverplan.tsp._segments` and
:mod:`coverplan.tsp._kernels`.
"""

from coverplan.resources import available_threads
from coverplan.tsp.solver import Tour, default_kicks, segmented, solve, tour_length

__all__ = ["Tour", "available_threads", "default_kicks", "segmented", "solve", "tour_length"]
