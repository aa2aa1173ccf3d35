"""The machine: K heads on one gantry, their footprint and their spacing.

A head processes one point at a time inside its square footprint of side
``2 * delta``.  Heads are numbered left to right.  At every step the heads'
positions (busy or idle) must satisfy

* ``x[r+1] - x[r] >= s_min - 2*delta``  for neighbouring heads (``gap``), and
* ``max(y) - min(y) <= 2*delta``          (all heads in one band, ``window``).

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

from dataclasses import asdict, dataclass

import numpy as np

SCALE = 10_000_000  # quanta per mm (1 quantum = 1e-7 mm)
MAX_COORD = 1.0e9  # mm; |coordinate| above this is refused at the door

Y_RULES = ("range", "mean")


class InputError(ValueError):
    """Bad input or parameters: the message is meant for the user as it is."""


@dataclass(frozen=True)
class Machine:
    """A gantry of ``robots`` heads.

    Parameters
    ----------
    robots
        K, the number of heads (>= 1).
    delta
        Half the side of a head's square footprint, mm (> 0).
    s_min
        Smallest allowed distance between neighbouring heads, mm (>= 0).
    y_rule
        ``"range"`` (the contract: all heads' y within ``2*delta``) or
        ``"mean"`` (the paper's Eq. 6: each y within ``delta`` of the tuple's
        mean; stricter, only used when forming tuples).
    """

    robots: int = 2
    delta: float = 8.0
    s_min: float = 96.0
    y_rule: str = "range"

    def __post_init__(self) -> None:
        if isinstance(self.robots, bool) or int(self.robots) != self.robots or self.robots < 1:
            raise InputError(f"robots must be a whole number >= 1, got {self.robots!r}")
        object.__setattr__(self, "robots", int(self.robots))
        for name in ("delta", "s_min"):
            v = float(getattr(self, name))
            if not np.isfinite(v):
                raise InputError(f"{name} must be finite, got {v!r}")
            object.__setattr__(self, name, v)
        if self.delta <= 0:
            raise InputError(f"delta must be > 0 mm, got {self.delta}")
        if self.s_min < 0:
            raise InputError(f"s_min must be >= 0 mm, got {self.s_min}")
        if self.delta > MAX_COORD or self.s_min > MAX_COORD:
            raise InputError(f"delta and s_min must be <= {MAX_COORD:g} mm")
        if self.y_rule not in Y_RULES:
            raise InputError(f"y_rule must be one of {Y_RULES}, got {self.y_rule!r}")

    # -- derived limits -------------------------------------------------
    @property
    def gap(self) -> float:
        """Least x distance between neighbouring heads' points, ``s_min - 2*delta``."""
        return self.s_min - 2.0 * self.delta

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

    def to_dict(self) -> dict:
        d = asdict(self)
        d.pop("y_rule")
        return d

    # -- predicates (real coordinates, decided on quantised ones) --------
    def compatible(self, p, q) -> bool:
        """True when point ``p`` (left head) and ``q`` (right head) can be a pair."""
        a, b = quantise(np.asarray([p, q], dtype=float))
        return bool(b[0] - a[0] >= self.gap_q and abs(int(b[1]) - int(a[1])) <= self.window_q)

    def feasible_tuple(self, pts) -> bool:
        """True when the rows of ``pts`` (K rows, NaN for an idle head) can form one step."""
        pts = np.asarray(pts, dtype=float)
        busy = ~np.isnan(pts[:, 0])
        q = np.zeros(pts.shape, dtype=np.int64)
        q[busy] = quantise(pts[busy])
        return bool(_feasible_q(q, busy, self.gap_q, self.window_q, self.y_rule == "mean"))


def as_points(points) -> np.ndarray:
    """Validate loose input once: (N, 2) finite float64 within ``MAX_COORD`` (C-contiguous).

    The one door every public function taking points goes through; raises
    :class:`InputError` with a message for the user.
    """
    try:
        pts = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InputError(f"points must be numbers: {e}") from None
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


def _feasible_q(q: np.ndarray, busy: np.ndarray, gap_q: int, window_q: int, mean_rule: bool) -> bool:
    """Feasibility of one tuple on quantised coordinates, idle heads included.

    Busy heads at slots ``a < b`` need ``x_b - x_a >= (b - a) * gap`` so that
    the idle heads between them fit; the y range of the busy heads must be
    at most ``window`` (idle heads can then always be placed).
    """
    slots = np.flatnonzero(busy)
    if slots.size == 0:
        return False
    xs, ys = q[slots, 0], q[slots, 1]
    if slots.size > 1 and np.any(np.diff(xs) < np.diff(slots) * gap_q):
        return False
    if mean_rule:
        # Eq. 6 in integers: |L*y_k - sum(y)| <= L*delta, delta = window/2
        n = slots.size
        return bool(np.all(np.abs(n * 2 * ys - 2 * ys.sum()) <= n * window_q))
    return bool(ys.max() - ys.min() <= window_q)
