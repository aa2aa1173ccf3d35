"""The machine: K heads on one gantry, their footprint and their spacing.

A head processes one point at a time inside its square footprint of side
``2 * delta``.  Heads are numbered left to right.  At every step the heads'
positions (busy or idle) must satisfy

* ``x[b] - x[a] >= sep[b - a]`` for every pair of heads ``a < b``, and
* ``max(y) - min(y) <= 2*delta``          (all heads in one band, ``window``).

The spacing table ``sep`` is the machine's spacing rule:

* ``spacing="gantry"`` (the default): ``sep[d] = d*s_min - 2*delta``.  A head
  works a point within ``delta`` of its centre and neighbouring centres stay
  ``s_min`` apart; centres exist for a step exactly when every pair keeps
  this (a system of difference constraints: the direct constraint between
  two heads dominates every chain through the heads between them).
* ``spacing="paper"``: the paper's Eq. 6, ``x[b] - x[a] >= s_min - 2*delta``
  for every pair.  On full position vectors that is ``sep[d] = d*g`` for
  ``g = s_min - 2*delta >= 0`` (consecutive heads each ``g`` apart) and
  ``sep[d] = g`` for ``g < 0``.

For K = 2 both rules are ``s_min - 2*delta`` (``gap``).

One predicate, every stage
--------------------------
Both tables are superadditive (``sep[i] + sep[j] <= sep[i + j]``), so a step
whose idle heads are free is feasible exactly when its *busy* heads keep
``sep`` pairwise, and idle heads can then be placed by clamping each one,
left to right, between ``x_a + sep[r - a]`` and ``x_b - sep[b - r]`` of the
heads already fixed (:func:`place_idle_x`).  :func:`row_feasible_q` is that
predicate on quantised coordinates, compiled once and called by every
numba kernel (the K-tuple split, merging, partner exchange, the joint
optimum) and by :meth:`Machine.feasible_tuple`.

Exact comparisons
-----------------
Constraints are decided on integer coordinates: every coordinate and both
limits are quantised once, by :func:`quantise`, to integer multiples of
``1 / SCALE`` mm (0.1 nm).  Integer arithmetic is exact, so a pair at
``|dx| == s_min - 2*delta`` or ``|dy| == 2*delta`` is compatible everywhere in
the planner alike (split, matching, certificate, insertion).  The real-valued
constraint can then be missed by at most one quantum (1e-7 mm), far inside the
1e-6 mm tolerance of the contract checker.  Coordinates are limited to
``|c| <= MAX_COORD`` mm so that quantised values fit int64 with room to spare.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from coverplan.checks import number, whole
from coverplan.exceptions import InputError
from coverplan.jit.compile import njit
from coverplan.resources import MAX_COORD

SCALE = 10_000_000  # quanta per mm (1 quantum = 1e-7 mm)

Y_RULES = ("range", "mean")
#: Most heads one gantry may carry (the spacing table and every (T, K) array grow with K).
MAX_HEADS = 1024
SPACINGS = ("gantry", "paper")


@dataclass(frozen=True)
class Machine:
    """A gantry of K = ``heads`` heads.

    Parameters
    ----------
    heads
        K, the number of heads (>= 1).
    delta
        Half the side of a head's square footprint, mm (> 0).
    s_min
        Smallest allowed distance between neighbouring heads, mm (>= 0).
    y_rule
        ``"range"`` (the contract: all heads' y within ``2*delta``) or
        ``"mean"`` (the paper's Eq. 6: each y within ``delta`` of the tuple's
        mean; stricter, only used when forming tuples).
    spacing
        ``"gantry"`` (default: heads ``a < b`` keep ``(b - a)*s_min - 2*delta``,
        what a gantry can carry) or ``"paper"`` (the paper's Eq. 6: every
        pair keeps ``s_min - 2*delta``; for K >= 3 a gantry cannot always
        execute such a plan).  The same for K <= 2.
    """

    heads: int = 2
    delta: float = 8.0
    s_min: float = 96.0
    y_rule: str = "range"
    spacing: str = "gantry"

    def __post_init__(self) -> None:

        object.__setattr__(self, "heads", whole("heads", self.heads, lo=1, hi=MAX_HEADS, integral_float=True))
        object.__setattr__(self, "delta", number("delta", self.delta, lo=0.0, lo_open=True, hi=MAX_COORD))
        object.__setattr__(self, "s_min", number("s_min", self.s_min, lo=0.0, hi=MAX_COORD))
        if not isinstance(self.y_rule, str) or self.y_rule not in Y_RULES:
            raise InputError(f"y_rule must be one of {Y_RULES}, got {self.y_rule!r}")
        if not isinstance(self.spacing, str) or self.spacing not in SPACINGS:
            raise InputError(f"spacing must be one of {', '.join(SPACINGS)}, got {self.spacing!r}")

    # -- derived limits -------------------------------------------------
    @property
    def gap(self) -> float:
        """Least x distance between neighbouring heads' points, ``s_min - 2*delta`` (``sep[1]``)."""
        return self.s_min - 2.0 * self.delta

    def separation(self, d: int) -> float:
        """Least ``x[b] - x[a]`` of two heads ``d = b - a >= 1`` apart under the spacing rule."""
        g = self.gap
        if self.spacing == "gantry":
            return d * self.s_min - 2.0 * self.delta
        return d * g if g >= 0 else g

    @cached_property
    def sep(self) -> np.ndarray:
        """(K,) float64: ``sep[d]`` the least x distance of heads ``d`` apart (``sep[0] = 0``)."""
        out = np.zeros(self.heads, dtype=np.float64)
        for d in range(1, self.heads):
            out[d] = self.separation(d)
        out.flags.writeable = False
        return out

    @cached_property
    def sep_q(self) -> np.ndarray:
        """(K,) int64: :attr:`sep` quantised (``sep_q[1] == gap_q``)."""
        out = np.zeros(self.heads, dtype=np.int64)
        for d in range(1, self.heads):
            out[d] = int(round(self.separation(d) * SCALE))
        out.flags.writeable = False
        return out

    @property
    def window(self) -> float:
        """Largest y range of the heads at one step, ``2*delta``."""
        return 2.0 * self.delta

    @property
    def gap_q(self) -> int:
        return int(round(self.gap * SCALE))

    @property
    def window_q(self) -> int:
        return int(round(self.window * SCALE))

    def max_busy(self, width: float) -> int:
        """The most heads that can work at once on points spanning ``width`` mm in x (1..K)."""
        n = 1
        while n < self.heads and self.separation(n) <= width + 1.0 / SCALE:
            n += 1
        return n

    def to_dict(self) -> dict:
        """The plan file's machine block (``y_rule`` is a planning choice, not written)."""
        return {"robots": self.heads, "delta": self.delta, "s_min": self.s_min, "spacing": self.spacing}

    # -- predicates (real coordinates, decided on quantised ones) --------
    def compatible(self, p, q) -> bool:
        """True when point ``p`` (left head) and ``q`` (right head) can be a pair."""
        a, b = quantise(np.asarray([p, q], dtype=float))
        return bool(b[0] - a[0] >= self.gap_q and abs(int(b[1]) - int(a[1])) <= self.window_q)

    def feasible_tuple(self, pts) -> bool:
        """True when the rows of ``pts`` (K rows, NaN for an idle head) can form one step."""
        pts = np.asarray(pts, dtype=float)
        if pts.shape != (self.heads, 2):
            raise InputError(f"a step of this machine has {self.heads} rows of x, y, got shape {pts.shape}")
        busy = ~np.isnan(pts[:, 0])
        q = np.zeros(pts.shape, dtype=np.int64)
        q[busy] = quantise(pts[busy])
        row = np.where(busy, np.arange(self.heads), -1).astype(np.int64)
        return bool(row_feasible_q(row, q, self.sep_q, self.window_q, self.y_rule == "mean"))


def as_points(points) -> np.ndarray:
    """Validate loose input once: (N, 2) finite float64 within ``MAX_COORD`` (C-contiguous).

    The one door every public function taking points goes through; raises
    :class:`InputError` with a message for the user.
    """
    try:
        raw = np.asarray(points)
        if raw.dtype.kind == "c":
            raise InputError("points must be real numbers, got complex ones")
        if raw.dtype.kind not in "iufO":
            raise InputError(f"points must be numbers, got an array of {raw.dtype}")
        pts = np.asarray(raw, dtype=np.float64)
    except InputError:
        raise
    except (TypeError, ValueError, OverflowError) as e:
        raise InputError(f"points must be real numbers: {str(e)[:200]}") from None
    if pts.size == 0:
        pts = pts.reshape(0, 2)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise InputError(f"points must be an (N, 2) array of x, y, got shape {pts.shape}")
    if not np.isfinite(pts).all():
        bad = int(np.argmax(~np.isfinite(pts).all(axis=1)))
        raise InputError(f"point {bad} has a NaN or infinite coordinate")
    if pts.size and np.abs(pts).max() > MAX_COORD:
        raise InputError(f"coordinates beyond ±{MAX_COORD:g} mm are not supported")
    return np.ascontiguousarray(pts)


def quantise(points: np.ndarray) -> np.ndarray:
    """Coordinates in mm to int64 multiples of ``1/SCALE`` mm (round half to even)."""
    return np.rint(np.asarray(points, dtype=np.float64) * SCALE).astype(np.int64)


@njit(cache=True, nogil=True)
def row_feasible_q(row, q, sep_q, window_q, mean_rule):  # pragma: no cover - numba
    """The feasibility predicate of one step, on quantised coordinates.

    Parameters
    ----------
    row
        (K,) int64: the point of each head (slot), ``-1`` for an idle head.
    q
        (N, 2) int64 quantised coordinates of the points.
    sep_q
        (K,) int64 :attr:`Machine.sep_q`.
    window_q
        :attr:`Machine.window_q`.
    mean_rule
        Also hold the paper's mean-based y rule (Eq. 6) instead of the range rule.

    Returns
    -------
    bool
        True when the busy heads keep ``x_b - x_a >= sep_q[b - a]`` for every
        pair and the y rule; idle heads can then always be placed.  A row
        with no busy head is not a step (False).  O(L^2) for L busy heads.
    """
    k = row.shape[0]
    n = 0
    ymin = 0
    ymax = 0
    ysum = 0
    for b in range(k):
        pb = row[b]
        if pb < 0:
            continue
        xb = q[pb, 0]
        yb = q[pb, 1]
        for a in range(b):
            pa = row[a]
            if pa >= 0 and xb - q[pa, 0] < sep_q[b - a]:
                return False
        if n == 0 or yb < ymin:
            ymin = yb
        if n == 0 or yb > ymax:
            ymax = yb
        ysum += yb
        n += 1
    if n == 0:
        return False
    if mean_rule:
        # Eq. 6 in integers: |L*y_k - sum(y)| <= L*delta, delta = window/2
        for b in range(k):
            pb = row[b]
            if pb >= 0 and abs(n * 2 * q[pb, 1] - 2 * ysum) > n * window_q:
                return False
        return True
    return ymax - ymin <= window_q


@njit(cache=True, nogil=True)
def x_threshold_q(slot_x, slot_busy, sep_q, slot):  # pragma: no cover - numba
    """Least quantised x a point may have at ``slot`` given the busy slots left of it.

    ``slot_x[a]`` is the quantised x of slot ``a`` where ``slot_busy[a]``:
    the threshold is ``max_a slot_x[a] + sep_q[slot - a]`` (``-2**62`` with no busy slot).
    """
    thr = -(1 << 62)
    for a in range(slot):
        if slot_busy[a]:
            v = slot_x[a] + sep_q[slot - a]
            if v > thr:
                thr = v
    return thr


@njit(cache=True, nogil=True)
def place_idle_x(out, busy, desired, sep):  # pragma: no cover - numba
    """Idle heads' x near ``desired`` keeping ``sep`` with every head (in place on ``out`` (2K,)).

    Each idle head ``r``, left to right, is clamped into
    ``[max_a x_a + sep[r - a], min_b x_b - sep[b - r]]`` over the heads ``a``
    already fixed on its left (busy, or idle and placed) and the busy heads
    ``b`` on its right.  Superadditivity of ``sep`` makes the interval non-empty
    whenever the busy heads are feasible, and keeps later heads placeable.
    Busy entries are not changed.
    """
    k = busy.shape[0]
    for r in range(k):
        if busy[r]:
            continue
        lo = -np.inf
        hi = np.inf
        for a in range(r):
            v = out[2 * a] + sep[r - a]
            if v > lo:
                lo = v
        for b in range(r + 1, k):
            if busy[b]:
                v = out[2 * b] - sep[b - r]
                if v < hi:
                    hi = v
        x = desired[2 * r]
        if x > hi:
            x = hi
        if x < lo:
            x = lo
        out[2 * r] = x


@njit(cache=True, nogil=True)
def closed_chebyshev_travel(positions):
    """Closed tour length over the rows of (T, D) float64 ``positions`` in the Chebyshev metric.

    One pass over the rows (the numpy expression allocates two copies of the
    array: seconds at 10^6 steps of 8 heads).
    """
    t, d = positions.shape
    total = 0.0
    if t <= 1:
        return total
    for i in range(t):
        j = i + 1 if i + 1 < t else 0
        m = 0.0
        for c in range(d):
            v = abs(positions[i, c] - positions[j, c])
            if v > m or v != v:
                m = v
        total += m
    return total
