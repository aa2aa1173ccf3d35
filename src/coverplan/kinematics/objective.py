"""Helpers for a time objective: scaled coordinates, pair move times, dwell weights."""

from __future__ import annotations

import numpy as np

from coverplan.exceptions import InputError
from coverplan.kinematics.profiles import move_time
from coverplan.kinematics.spec import MachineSpec


def axis_scaled_coords(positions, spec: MachineSpec) -> np.ndarray:
    """Positions (T, 2K) with x columns / ``x.vmax`` and y columns / ``y.vmax``, in seconds.

    The Chebyshev (Eq. 4) distance between two rows is then the cruise time
    of the slowest axis -- the move time of long moves less ``vmax/amax`` --
    so the existing TSP machinery orders for time when fed these.

    Parameters
    ----------
    positions
        (..., 2K) plan positions, mm (x, y per head).
    spec
        The machine (its axes' ``vmax``).

    Returns
    -------
    numpy.ndarray
        A scaled copy, seconds.

    Raises
    ------
    InputError
        An odd number of columns.
    """
    p = np.array(positions, dtype=np.float64, copy=True)
    if p.ndim < 1 or p.shape[-1] % 2:
        raise InputError(f"positions must have 2K columns, got shape {p.shape}")
    p[..., 0::2] /= spec.x.vmax
    p[..., 1::2] /= spec.y.vmax
    return p


def pair_move_time(pos_a, pos_b, spec: MachineSpec, *, settle: bool = False):
    """Synchronous move time between two steps' positions (vectorised over leading axes).

    ``max(max_r move_time_x(|dx_r|), max_r move_time_y(|dy_r|))`` with every
    head moving exactly between its plan positions and the table following
    the heads' y: the time counterpart of Eq. 4.  ``t = f(|d|)`` with ``f``
    increasing, concave and ``f(0) = 0`` is a metric on each coordinate, and
    a max of metrics is a metric, so this obeys the triangle inequality
    (also with the constant ``settle`` added when asked).

    Parameters
    ----------
    pos_a, pos_b
        (..., 2K) positions of two steps, mm, broadcastable.
    spec
        The machine.
    settle
        Add ``spec.settle`` to every move that is not zero.

    Returns
    -------
    float or numpy.ndarray
        Seconds, over the leading axes.
    """
    a = np.asarray(pos_a, dtype=np.float64)
    b = np.asarray(pos_b, dtype=np.float64)
    d = np.abs(a - b)
    tx = move_time(d[..., 0::2], spec.x.vmax, spec.x.amax, spec.x.jerk)
    ty = move_time(d[..., 1::2], spec.y.vmax, spec.y.amax, spec.y.jerk)
    t = np.maximum(np.max(tx, axis=-1), np.max(ty, axis=-1))
    if settle:
        t = t + np.where(np.max(d, axis=-1) > 0, spec.settle, 0.0)
    return float(t) if np.ndim(t) == 0 else t


def dwell_compatibility_weight(dwell_i, dwell_j, *, relative: bool = False):
    """Seconds saved by processing points i and j in one step (vectorised).

    A step lasts as long as its longest dwell, so processing i and j together
    instead of one after the other saves ``min(d_i, d_j)``; the processing
    time of a split is ``sum(d) - sum over its pairs of min(d_i, d_j)``.  A
    maximum-*weight* matching of the compatible pairs with these weights
    therefore minimises processing time, and with equal dwells it is the
    paper's maximum-cardinality split (every weight equal).  This extends the
    processing part of Eq. 1 (``w (t_i + t_j) / 2``): a pair costs ``max(t_i,
    t_j) = (t_i + t_j)/2 + |t_i - t_j|/2``, the last term being the wait of
    the faster head.  For a K-tuple the saving is ``sum - max``.

    Parameters
    ----------
    dwell_i, dwell_j
        Seconds, broadcastable.
    relative
        Return the similarity ``min/max`` in [0, 1] instead (1 = equal dwell;
        1 when both are 0), e.g. as a tie-breaker for a greedy split.

    Returns
    -------
    float or numpy.ndarray
        Seconds saved (or the similarity), broadcast over the inputs.
    """
    di = np.asarray(dwell_i, dtype=np.float64)
    dj = np.asarray(dwell_j, dtype=np.float64)
    lo, hi = np.minimum(di, dj), np.maximum(di, dj)
    if relative:
        with np.errstate(invalid="ignore", divide="ignore"):
            w = np.where(hi > 0, lo / np.where(hi > 0, hi, 1.0), 1.0)
    else:
        w = lo
    return float(w) if np.ndim(w) == 0 else w
