"""Seconds, not millimetres: a kinematic time model for plans.

The machine
-----------
K heads ride one gantry along x; the table (the plate) moves along y under
it, so the table offset ``y_t`` is shared by every head.  Head ``r`` has its
*centre* ``c_r`` on the gantry and processes one point ``p`` at a time inside
its square footprint::

    |p.x - c_r| <= delta      and      |p.y - y_t| <= delta

(addressing the point inside the footprint -- galvo mirrors, a short
spindle offset -- is taken to be part of the dwell).  Neighbouring centres
keep ``c_{r+1} - c_r >= s_min`` at *all* times.  The ``positions`` of a plan
(contract ``coverplan-plan/1``) are the points' coordinates; the centres and
the table offsets are chosen here.

Motion profiles
---------------
Every axis moves point to point from rest to rest.  Without jerk the profile
is the trapezoid (accelerate at ``amax``, cruise at ``vmax``, decelerate);
with a ``jerk`` limit it is the 7-phase S-curve.  :func:`move_time` gives the
analytic durations.  Trapezoid::

    d <  vmax**2 / amax :  t = 2 * sqrt(d / amax)     (top speed never reached)
    d >= vmax**2 / amax :  t = d / vmax + vmax / amax

Choosing the table offsets (optimal for table travel)
-----------------------------------------------------
At step ``t`` the busy heads' points need ``y_t`` in
``I_t = [max_busy y - delta, min_busy y + delta]``.  Minimising the total
table travel ``sum |y_t - y_{t-1}|`` over a sequence of intervals is solved
exactly in 1-D: the least cost of the prefix ending anywhere, ``H_t(y)``, is
always ``a_t + dist(y, J_t)`` for an interval ``J_t`` (forward pass:
``J_t = J_{t-1} & I_t`` when they meet, else the end of ``I_t`` nearest to
``J_{t-1}``, paying the gap), and an optimal sequence is recovered backwards
by ``y_t = clamp(y_{t+1}, J_t)``.  (With a fixed start, the familiar lazy
greedy ``y_t = clamp(y_{t-1}, I_t)`` is also optimal by the same argument;
the free start lets the first step sit where later steps need it.)  This is
optimal for table *distance*; the time of a step is a max over axes, so it is
a very good proxy for time, not a proof of least time.

Choosing the head centres (heuristic)
-------------------------------------
Step by step, every busy head's centre must lie in ``[x - delta, x + delta]``
of its point, idle heads anywhere, with the chain ``c_{r+1} - c_r >= s_min``.
From the previous centres (at step 0: the plan positions) we pick the
centres that minimise the *largest* displacement ``lam`` -- hence the
synchronous x-move time -- exactly: ``lam`` is the largest of the O(K^2)
lower bounds that the chain imposes between heads ``a <= b``.  Among those,
every head stays as close to its previous centre as the chain allows (clamp
into the leftmost/rightmost feasible chains, then one forward push).  This
is greedy per step, not optimal over the whole sequence.

Execution policies
------------------
``synchronous`` (the paper's): all axes start each move together; the heads
move *proportionally* (one normalised profile scaled per head, the longest
move setting the duration), so every neighbour gap is a convex combination of
two feasible gaps and never drops below ``s_min``.  A step lasts
``move + tool change (if any head changes tool) + settle (if anything moved)
+ max dwell of the busy heads``, with ``move = max(table, x moves)``.

``overlapped``: when the table moves (and at step 0) the step starts at the
barrier ``max_r free_r`` exactly as above, except that each head only waits
for its own tool change and dwell (and no head starts a later dwell before
the table has arrived and settled).  When the table does not move, a head
that has finished may start its x move at once, subject to two rules that
keep the gantry safe: (1) neighbours whose swept x intervals for this move
are closer than ``s_min`` are *coupled* and move together (one group, one
start at the latest member's free time, proportional profiles); (2) a group
never starts before its outer neighbours have arrived at their previous
step's centres.  Any two neighbours are then either in one proportional
group, or separated by ``s_min`` whatever their timing.  Every head's finish
time is at most the synchronous step end (induction over steps), so
``overlapped`` is never slower than ``synchronous``.

``eager`` is overlapped *without* the two rules: every head leaves as soon
as it is free.  It is unsafe and exists so that :func:`check_motion` can be
shown to catch mid-move collisions.

Makespan
--------
From the start of step 0's dwell (heads and table already in place) to the
end of the last dwell; ``closed=True`` adds the return move to step 0's
position (the approach to the next plate).

Continuous-time check
---------------------
:func:`check_motion` builds every axis trajectory as piecewise cubic
polynomials (quadratic without jerk) and proves, on every interval between
the union of both neighbours' breakpoints, that the gap stays ``>= s_min``:
the gap is one cubic there, so its minimum is at an end or at a root of its
derivative (analytic); dense sampling is run as well as a cross-check.  For
every dwell it proves the head centre and the table stay inside the
footprint of the point processed.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import tomllib

from ..machine import InputError, Machine

__all__ = [
    "AxisLimits",
    "MachineSpec",
    "PRESETS",
    "Motion",
    "head_placement",
    "TimeReport",
    "load_machine_spec",
    "preset",
    "resolve_machine_spec",
    "move_time",
    "point_dwell",
    "time_plan",
    "time_summary",
    "check_motion",
    "axis_scaled_coords",
    "pair_move_time",
    "dwell_compatibility_weight",
]

PRESETS = ("laser", "mechanical")
POLICIES = ("synchronous", "overlapped", "eager")
TOL = 1e-6  # mm, as the contract
_TIME_EPS = 1e-12


# ---------------------------------------------------------------------------
# machine description
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class AxisLimits:
    """Limits of one axis.

    Parameters
    ----------
    vmax
        Largest speed, mm/s (> 0).
    amax
        Largest acceleration, mm/s^2 (> 0).
    jerk
        Largest jerk, mm/s^3 (> 0), or None for trapezoidal profiles.
    """

    vmax: float
    amax: float
    jerk: float | None = None

    def __post_init__(self) -> None:
        for name in ("vmax", "amax", "jerk"):
            v = getattr(self, name)
            if v is None and name == "jerk":
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise InputError(f"{name} must be a number, got {v!r}")
            v = float(v)
            if not math.isfinite(v) or v <= 0:
                raise InputError(f"{name} must be a finite number > 0, got {v!r}")
            object.__setattr__(self, name, v)


@dataclass(frozen=True)
class MachineSpec:
    """The kinematics and process times of a machine.

    Parameters
    ----------
    x
        Limits of the heads' axis (gantry, x).  All heads share them.
    y
        Limits of the table's axis (y).
    settle
        Seconds to wait after a move before processing (>= 0).
    dwell
        Seconds per hole: one number, or a dict ``{tool name: seconds}`` with
        an optional ``"default"`` (tool names as in ``PointSet.tools``, e.g.
        ``"T01"``).  A per-point array (the CSV ``dwell`` column) is passed
        to :func:`time_plan` instead and wins over this.
    tool_change
        Seconds for a head to change its tool (>= 0).
    delta, s_min
        Footprint half-side and least centre spacing, mm; None = take them
        from the plan's machine.
    robots
        K, or None (take it from the plan / the command line).
    name, description
        Free text.
    """

    x: AxisLimits
    y: AxisLimits
    settle: float = 0.0
    dwell: float | dict = 0.0
    tool_change: float = 0.0
    delta: float | None = None
    s_min: float | None = None
    robots: int | None = None
    name: str = ""
    description: str = ""

    def __post_init__(self) -> None:
        for name in ("settle", "tool_change"):
            object.__setattr__(self, name, _nonneg(name, getattr(self, name)))
        if isinstance(self.dwell, dict):
            object.__setattr__(self, "dwell", {str(k): _nonneg(f"dwell.{k}", v) for k, v in self.dwell.items()})
        else:
            object.__setattr__(self, "dwell", _nonneg("dwell", self.dwell))
        if self.delta is not None or self.s_min is not None or self.robots is not None:
            m = Machine(self.robots or 1, 8.0 if self.delta is None else self.delta,
                        96.0 if self.s_min is None else self.s_min)
            if self.delta is not None:
                object.__setattr__(self, "delta", m.delta)
            if self.s_min is not None:
                object.__setattr__(self, "s_min", m.s_min)
            if self.robots is not None:
                object.__setattr__(self, "robots", m.robots)

    def machine(self, robots: int | None = None, base: Machine | None = None) -> Machine:
        """The :class:`Machine` geometry: this spec's values over ``base`` (or the defaults)."""
        base = base or Machine()
        k = robots if robots is not None else (self.robots if self.robots is not None else base.robots)
        return Machine(k, base.delta if self.delta is None else self.delta,
                       base.s_min if self.s_min is None else self.s_min, base.y_rule)

    def to_dict(self) -> dict:
        """Plain dict (the TOML layout, flattened one level)."""
        d = asdict(self)
        return {k: v for k, v in d.items() if v is not None}


def _nonneg(name: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise InputError(f"{name} must be a number of seconds, got {v!r}")
    v = float(v)
    if not math.isfinite(v) or v < 0:
        raise InputError(f"{name} must be a finite number >= 0 s, got {v!r}")
    return v


_SECTIONS: dict[str, tuple[str, ...]] = {
    "machine": ("name", "description", "robots", "delta", "s_min"),
    "x": ("vmax", "amax", "jerk"),
    "y": ("vmax", "amax", "jerk"),
    "process": ("settle", "dwell", "tool_change"),
}


def _spec_from_dict(d: dict, where: str) -> MachineSpec:
    """Build a spec from the parsed TOML, naming every bad key."""
    unknown = [k for k in d if k not in _SECTIONS]
    if unknown:
        raise InputError(f"{where}: unknown section or key {unknown[0]!r} (expected sections {', '.join(_SECTIONS)})")
    for sec, keys in _SECTIONS.items():
        body = d.get(sec, {})
        if not isinstance(body, dict):
            raise InputError(f"{where}: {sec!r} must be a table [{sec}], got {type(body).__name__}")
        bad = [k for k in body if k not in keys]
        if bad:
            raise InputError(f"{where}: unknown key {sec}.{bad[0]} (allowed: {', '.join(keys)})")
    axes = {}
    for ax in ("x", "y"):
        if ax not in d:
            raise InputError(f"{where}: missing section [{ax}] (the {'heads' if ax == 'x' else 'table'} axis: vmax, amax)")
        for key in ("vmax", "amax"):
            if key not in d[ax]:
                raise InputError(f"{where}: missing key {ax}.{key} ({'mm/s' if key == 'vmax' else 'mm/s^2'})")
        try:
            axes[ax] = AxisLimits(d[ax]["vmax"], d[ax]["amax"], d[ax].get("jerk"))
        except InputError as e:
            raise InputError(f"{where}: [{ax}] {e}") from None
    m, p = d.get("machine", {}), d.get("process", {})
    dwell = p.get("dwell", 0.0)
    if not isinstance(dwell, (dict, int, float)) or isinstance(dwell, bool):
        raise InputError(f"{where}: process.dwell must be seconds or a table {{T01 = 0.1, default = 0.2}}, got {dwell!r}")
    for k in ("name", "description"):
        if k in m and not isinstance(m[k], str):
            raise InputError(f"{where}: machine.{k} must be a string")
    try:
        return MachineSpec(
            x=axes["x"], y=axes["y"], settle=p.get("settle", 0.0), dwell=dwell,
            tool_change=p.get("tool_change", 0.0), delta=m.get("delta"), s_min=m.get("s_min"),
            robots=m.get("robots"), name=m.get("name", ""), description=m.get("description", ""),
        )
    except InputError as e:
        raise InputError(f"{where}: {e}") from None


def load_machine_spec(path) -> MachineSpec:
    """Read a machine description from a TOML file.

    Layout (units: mm, s)::

        [machine]            # optional: name, description, robots, delta, s_min
        name = "my drill"
        [x]                  # heads (gantry) axis
        vmax = 500.0         # mm/s
        amax = 5000.0        # mm/s^2
        # jerk = 1.0e5       # mm/s^3, optional (S-curve profiles)
        [y]                  # table axis
        vmax = 300.0
        amax = 3000.0
        [process]            # optional
        settle = 0.02        # s after every move
        dwell = 0.15         # s per hole, or a table: dwell = {default = 0.15, T02 = 0.3}
        tool_change = 8.0    # s per tool change of a head

    Parameters
    ----------
    path
        The TOML file.

    Returns
    -------
    MachineSpec

    Raises
    ------
    InputError
        Unreadable file, invalid TOML, a missing or unknown key, a value
        that is not a positive number -- one line naming the file and key.
    """
    path = Path(path)
    try:
        text = path.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{path}: no such machine file") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, not a machine file") from None
    except OSError as e:
        raise InputError(f"{path}: cannot read: {e.strerror or e}") from None
    try:
        d = tomllib.loads(text.decode("utf-8"))
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a UTF-8 text file") from None
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{path}: invalid TOML: {e}") from None
    return _spec_from_dict(d, str(path))


def preset(name: str) -> MachineSpec:
    """One of the documented presets, ``"laser"`` or ``"mechanical"``.

    Their numbers are *assumptions* for plausible machines, stated in the
    TOML files under ``coverplan/data/machines/``.
    """
    if name not in PRESETS:
        raise InputError(f"unknown machine preset {name!r}; choose one of {', '.join(PRESETS)} or give a .toml file")
    res = resources.files("coverplan") / "data" / "machines" / f"{name}.toml"
    try:
        d = tomllib.loads(res.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as e:  # pragma: no cover - packaging fault
        raise InputError(f"preset {name!r} is not installed properly: {e}") from None
    return _spec_from_dict(d, f"preset {name}")


def resolve_machine_spec(arg: str | Path) -> MachineSpec:
    """What ``--machine`` means: a preset name, else a TOML file path."""
    if isinstance(arg, str) and arg in PRESETS and not Path(arg).exists():
        return preset(arg)
    return load_machine_spec(arg)


# ---------------------------------------------------------------------------
# point-to-point profiles
# ---------------------------------------------------------------------------


def move_time(distance, vmax: float, amax: float, jerk: float | None = None):
    """Time of a rest-to-rest move over ``distance`` (vectorised).

    Parameters
    ----------
    distance
        mm; the sign is ignored.  Scalar or array.
    vmax, amax
        Axis speed (mm/s) and acceleration (mm/s^2) limits, > 0.
    jerk
        Jerk limit (mm/s^3) for an S-curve, or None for a trapezoid.

    Returns
    -------
    float or numpy.ndarray
        Seconds, shaped like ``distance``.

    Notes
    -----
    Trapezoid: ``2*sqrt(d/a)`` when ``d < v^2/a`` (triangle), else
    ``d/v + v/a``.  S-curve with peak acceleration ``ap = min(a, sqrt(v*j))``:
    cruise reached when ``d >= v*(v/ap + ap/j)``, then ``t = d/v + v/ap +
    ap/j``; otherwise the peak speed ``vp`` solves ``d = vp*(vp/a + a/j)``
    (``t = 2*(vp/a + a/j)``) when ``vp >= a^2/j``, else ``t = 4*(d/(2j))^(1/3)``.
    """
    AxisLimits(vmax, amax, jerk)  # validates
    d = np.abs(np.asarray(distance, dtype=np.float64))
    if jerk is None:
        tri = d * amax < vmax * vmax
        t = np.where(tri, 2.0 * np.sqrt(d / amax), d / vmax + vmax / amax)
    else:
        j = float(jerk)
        ap = min(amax, math.sqrt(vmax * j))
        d_cruise = vmax * (vmax / ap + ap / j)
        t_cruise = d / vmax + vmax / ap + ap / j
        # peak speed with a constant-acceleration phase at amax
        b = amax / j
        vp = 0.5 * amax * (-b + np.sqrt(b * b + 4.0 * d / amax))
        t_acc = 2.0 * (vp / amax + amax / j)
        t_jerk = 4.0 * np.cbrt(d / (2.0 * j))
        t = np.where(d >= d_cruise, t_cruise, np.where(vp >= amax * amax / j, t_acc, t_jerk))
    t = np.where(d > 0, t, 0.0)
    return float(t) if np.ndim(t) == 0 else t


def _profile_phases(d: float, lim: AxisLimits) -> list[tuple[float, float, float, float, float]]:
    """Phases of a rest-to-rest move over ``d >= 0``: (dt, p0, v0, a0, jerk) each."""
    v, a, j = lim.vmax, lim.amax, lim.jerk
    if d <= 0:
        return []
    if j is None:
        if d * a < v * v:
            ta = math.sqrt(d / a)
            spec = [(ta, a, 0.0), (ta, -a, 0.0)]
        else:
            ta = v / a
            spec = [(ta, a, 0.0), (d / v - v / a, 0.0, 0.0), (ta, -a, 0.0)]
    else:
        ap = min(a, math.sqrt(v * j))
        if d >= v * (v / ap + ap / j):
            vp, tc = v, d / v - (v / ap + ap / j)
        else:
            tc = 0.0
            b = a / j
            vp = 0.5 * a * (-b + math.sqrt(b * b + 4.0 * d / a))
            if vp >= a * a / j:
                ap = a
            else:
                vp = (d * math.sqrt(j) / 2.0) ** (2.0 / 3.0)
                ap = math.sqrt(vp * j)
        tj = ap / j
        ta = max(vp / ap - tj, 0.0)
        spec = [(tj, 0.0, j), (ta, ap, 0.0), (tj, ap, -j), (tc, 0.0, 0.0),
                (tj, 0.0, -j), (ta, -ap, 0.0), (tj, -ap, j)]
    phases = []
    p = vel = 0.0
    for dt, a0, jj in spec:
        if dt <= 0:
            continue
        phases.append((dt, p, vel, a0, jj))
        p += vel * dt + a0 * dt * dt / 2 + jj * dt ** 3 / 6
        vel += a0 * dt + jj * dt * dt / 2
    scale = d / p if p > 0 else 1.0  # remove rounding drift: end exactly at d
    return [(dt, p0 * scale, v0 * scale, a0 * scale, jj * scale) for dt, p0, v0, a0, jj in phases]


# ---------------------------------------------------------------------------
# trajectories: piecewise cubics
# ---------------------------------------------------------------------------


class _Track:
    """Builder of one axis trajectory as pieces ``p(t0 + s) = c0 + c1 s + c2 s^2 + c3 s^3``."""

    def __init__(self, t: float, p: float) -> None:
        self.t0: list[float] = [t]
        self.c: list[tuple[float, float, float, float]] = [(p, 0.0, 0.0, 0.0)]
        self.t = t
        self.p = p

    def move(self, start: float, phases, origin: float, scale: float) -> float:
        """Hold until ``start``, then follow ``origin + scale * phases``; returns the arrival time."""
        if start < self.t - 1e-9:
            raise AssertionError(f"move starts at {start} before the axis is free at {self.t}")
        t = max(start, self.t)
        if not phases or scale == 0.0:
            return t
        for dt, p0, v0, a0, jj in phases:
            self.t0.append(t)
            self.c.append((origin + scale * p0, scale * v0, scale * a0 / 2, scale * jj / 6))
            t += dt
        dt, p0, v0, a0, jj = phases[-1]
        self.p = origin + scale * (p0 + v0 * dt + a0 * dt * dt / 2 + jj * dt ** 3 / 6)
        self.t0.append(t)
        self.c.append((self.p, 0.0, 0.0, 0.0))
        self.t = t
        return t

    def done(self) -> Trajectory:
        return Trajectory(np.asarray(self.t0), np.asarray(self.c, dtype=np.float64))


@dataclass
class Trajectory:
    """One axis over time: pieces starting at ``t0`` (P,) with cubic coefficients ``c`` (P, 4).

    Before ``t0[0]`` and after the last start the last known piece applies
    (the last piece is constant).
    """

    t0: np.ndarray
    c: np.ndarray

    def _piece(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        i = np.clip(np.searchsorted(self.t0, t, side="right") - 1, 0, len(self.t0) - 1)
        return i, np.maximum(t - self.t0[i], 0.0)

    def taylor(self, t) -> np.ndarray:
        """(..., 4): value, first derivative, second/2, third/6 at times ``t`` (piece starting at t)."""
        t = np.asarray(t, dtype=np.float64)
        i, s = self._piece(t)
        c0, c1, c2, c3 = (self.c[i, k] for k in range(4))
        return np.stack([c0 + s * (c1 + s * (c2 + s * c3)), c1 + s * (2 * c2 + 3 * c3 * s),
                         c2 + 3 * c3 * s, c3], axis=-1)

    def __call__(self, t) -> np.ndarray:
        return self.taylor(t)[..., 0]

    @property
    def breakpoints(self) -> np.ndarray:
        return self.t0


def _cubic_min(coef: np.ndarray, length: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Min over ``s in [0, length]`` of ``c0 + c1 s + c2 s^2 + c3 s^3`` per row; (value, argmin s)."""
    c0, c1, c2, c3 = coef.T
    cands = [np.zeros_like(length), length]
    # roots of 3 c3 s^2 + 2 c2 s + c1
    qa, qb, qc = 3 * c3, 2 * c2, c1
    disc = qb * qb - 4 * qa * qc
    with np.errstate(divide="ignore", invalid="ignore"):
        sq = np.sqrt(np.maximum(disc, 0.0))
        lin = np.where(qb != 0, -qc / np.where(qb != 0, qb, 1.0), np.nan)
        r1 = np.where(np.abs(qa) > 1e-300, (-qb - sq) / (2 * qa), lin)
        r2 = np.where(np.abs(qa) > 1e-300, (-qb + sq) / (2 * qa), lin)
    for r in (r1, r2):
        ok = np.isfinite(r) & (disc >= 0) & (r > 0) & (r < length)
        cands.append(np.where(ok, r, 0.0))
    s = np.stack(cands, axis=1)
    v = c0[:, None] + s * (c1[:, None] + s * (c2[:, None] + s * c3[:, None]))
    k = np.argmin(v, axis=1)
    rows = np.arange(len(k))
    return v[rows, k], s[rows, k]


def _min_difference(right: Trajectory, left: Trajectory, t_end: float, samples: int = 0):
    """Exact minimum over ``[0, t_end]`` of ``right(t) - left(t)``: (value, time).

    With ``samples > 0`` the difference is also evaluated at that many
    uniform points per interval between breakpoints; the smaller is returned.
    """
    bps = np.union1d(np.union1d(right.t0, left.t0), [0.0, t_end])
    bps = bps[(bps >= 0) & (bps <= t_end)]
    if bps.size < 2:
        bps = np.array([0.0, max(t_end, 0.0)])
    u, w = bps[:-1], bps[1:]
    coef = right.taylor(u) - left.taylor(u)
    val, s = _cubic_min(coef, w - u)
    k = int(np.argmin(val))
    best, when = float(val[k]), float(u[k] + s[k])
    if samples > 0:
        f = (np.arange(1, samples + 1) / (samples + 1))[None, :]
        ts = (u[:, None] + f * (w - u)[:, None]).ravel()
        g = right(ts) - left(ts)
        j = int(np.argmin(g))
        if g[j] < best:
            best, when = float(g[j]), float(ts[j])
    return best, when


def _range_over(tr: Trajectory, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact (min, max) of ``tr`` over each interval ``[lo_i, hi_i]``."""
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.maximum(np.asarray(hi, dtype=np.float64), lo)
    mn = np.empty(lo.shape)
    mx = np.empty(lo.shape)
    ia = np.clip(np.searchsorted(tr.t0, lo, side="right") - 1, 0, len(tr.t0) - 1)
    ib = np.clip(np.searchsorted(tr.t0, hi, side="left") - 1, 0, len(tr.t0) - 1)
    ib = np.maximum(ib, ia)
    one = ia == ib
    if one.any():
        c = tr.taylor(lo[one])
        mn[one] = _cubic_min(c, hi[one] - lo[one])[0]
        mx[one] = -_cubic_min(-c, hi[one] - lo[one])[0]
    for i in np.flatnonzero(~one):
        cuts = np.concatenate([[lo[i]], tr.t0[ia[i] + 1: ib[i] + 1], [hi[i]]])
        c = tr.taylor(cuts[:-1])
        mn[i] = _cubic_min(c, np.diff(cuts))[0].min()
        mx[i] = (-_cubic_min(-c, np.diff(cuts))[0]).max()
    return mn, mx


@dataclass
class Motion:
    """What every axis does: head centre trajectories and the table's.

    Attributes
    ----------
    heads
        K trajectories of the head centres (x, mm).
    table
        The table offset y (mm).
    """

    heads: list[Trajectory]
    table: Trajectory


# ---------------------------------------------------------------------------
# dwell, table offsets, head centres
# ---------------------------------------------------------------------------


def point_dwell(spec: MachineSpec, n: int, *, dwell=None, tool=None, tools=None) -> np.ndarray:
    """Dwell in seconds of every point (N,).

    Parameters
    ----------
    spec
        Supplies ``spec.dwell`` (a number, or ``{tool name: s, "default": s}``).
    n
        Number of points.
    dwell
        Per-point seconds (N,) or one number; wins over ``spec.dwell``.
    tool, tools
        Tool index per point (N,) and the tool list (``PointSet.tools``), to
        resolve a per-tool dwell.
    """
    if dwell is not None:
        arr = np.broadcast_to(np.asarray(dwell, dtype=np.float64), (n,)).copy()
        if not np.isfinite(arr).all() or (arr < 0).any():
            bad = int(np.argmax(~np.isfinite(arr) | (arr < 0)))
            raise InputError(f"dwell of point {bad} is {arr[bad]!r}; dwell must be finite and >= 0 s")
        return arr
    if not isinstance(spec.dwell, dict):
        return np.full(n, float(spec.dwell))
    table = dict(spec.dwell)
    default = table.pop("default", None)
    tool = np.zeros(n, dtype=np.int64) if tool is None else np.asarray(tool, dtype=np.int64)
    names = [str(t.get("name", f"T{i + 1:02d}")) for i, t in enumerate(tools)] if tools else []
    out = np.empty(n)
    for ti in np.unique(tool):
        name = names[ti] if 0 <= ti < len(names) else f"T{ti + 1:02d}"
        if name in table:
            v = table[name]
        elif default is not None:
            v = default
        else:
            raise InputError(f"machine dwell has no entry for tool {name} and no 'default'")
        out[tool == ti] = v
    return out


def _table_offsets(ys: np.ndarray, busy: np.ndarray, delta: float) -> np.ndarray:
    """Table offsets least in total travel (exact, free start; see module notes)."""
    big = np.where(busy, ys, -np.inf).max(axis=1)
    small = np.where(busy, ys, np.inf).min(axis=1)
    lo, hi = big - delta, small + delta
    bad = lo > hi + TOL
    if bad.any():
        t = int(np.argmax(bad))
        raise InputError(f"step {t}: the busy heads' y span {big[t] - small[t]:.6g} mm, more than the footprint 2*delta = {2 * delta:g} mm")
    hi = np.maximum(hi, lo)
    n = len(lo)
    jl, jh = np.empty(n), np.empty(n)
    a, b = lo[0], hi[0]
    for t in range(n):
        if lo[t] <= b and a <= hi[t]:
            a, b = max(a, lo[t]), min(b, hi[t])
        elif hi[t] < a:
            a = b = hi[t]
        else:
            a = b = lo[t]
        jl[t], jh[t] = a, b
    y = np.empty(n)
    y[-1] = 0.5 * (jl[-1] + jh[-1])
    for t in range(n - 2, -1, -1):
        y[t] = min(max(y[t + 1], jl[t]), jh[t])
    return y


def _centres(xs: np.ndarray, busy: np.ndarray, delta: float, s_min: float) -> np.ndarray:
    """Head centres per step: least largest displacement, then stay put (see module notes)."""
    n, k = xs.shape
    c = np.empty((n, k))
    L = np.where(busy, xs - delta, -np.inf)
    U = np.where(busy, xs + delta, np.inf)
    gaps = (np.arange(k)[None, :] - np.arange(k)[:, None]) * s_min  # (a, b): (b - a) s
    upper = np.triu(np.ones((k, k), dtype=bool))
    prev = xs[0].astype(np.float64).copy()
    for t in range(n):
        lt, ut = L[t], U[t]
        if k == 1:
            c[t, 0] = min(max(prev[0], lt[0]), ut[0])
            prev = c[t]
            continue
        with np.errstate(invalid="ignore"):
            need = np.maximum.reduce([
                (prev[:, None] - prev[None, :] + gaps) / 2.0,
                lt[:, None] + gaps - prev[None, :],
                prev[:, None] + gaps - ut[None, :],
            ])
            lam = max(0.0, float(np.nanmax(np.where(upper, need, -np.inf))))
            infeasible = np.where(upper & ~np.eye(k, dtype=bool), lt[:, None] + gaps - ut[None, :], -np.inf)
        if infeasible.max() > TOL:
            a, b = np.unravel_index(int(np.argmax(infeasible)), infeasible.shape)
            raise InputError(
                f"step {t}: heads {a} and {b} cannot keep s_min = {s_min:g} mm between all centres "
                f"(short by {infeasible.max():.6g} mm): with {b - a - 1} head(s) between them their points "
                f"need x_b - x_a >= {b - a}*s_min - 2*delta = {(b - a) * s_min - 2 * delta:g} mm "
                f"(the gantry spacing rule; a plan made under spacing='paper' is timed with geometry='paper')")
        lo = np.maximum(prev - lam, lt)
        hi = np.minimum(prev + lam, ut)
        left = lo.copy()
        for r in range(1, k):
            left[r] = max(left[r], left[r - 1] + s_min)
        right = hi.copy()
        for r in range(k - 2, -1, -1):
            right[r] = min(right[r], right[r + 1] - s_min)
        right = np.maximum(right, left)
        ct = np.minimum(np.maximum(prev, left), right)
        for r in range(1, k):
            ct[r] = max(ct[r], ct[r - 1] + s_min)
        c[t] = ct
        prev = ct
    return c


def head_placement(plan) -> tuple[np.ndarray, np.ndarray]:
    """Where the machine puts its heads and table at every step of ``plan``.

    Returns
    -------
    centres : numpy.ndarray
        (T, K) head centres along x, mm: at least ``s_min`` apart, each busy
        centre within ``delta`` of its point (:func:`_centres`).
    table_y : numpy.ndarray
        (T,) table offsets, mm: every busy point's y within ``delta`` of it
        (:func:`_table_offsets`).

    Raises
    ------
    InputError
        If a step cannot be placed on the machine (see :func:`time_plan`).
    """
    k = plan.machine.robots
    steps = np.asarray(plan.steps, dtype=np.int64).reshape(-1, k)
    pos = np.asarray(plan.positions, dtype=np.float64).reshape(-1, 2 * k)
    if steps.shape[0] == 0:
        raise InputError("the plan has no steps")
    busy = steps >= 0
    delta, s_min = float(plan.machine.delta), float(plan.machine.s_min)
    return _centres(pos[:, 0::2], busy, delta, s_min), _table_offsets(pos[:, 1::2], busy, delta)


# ---------------------------------------------------------------------------
# the schedule
# ---------------------------------------------------------------------------


@dataclass
class TimeReport:
    """The timing of a plan on a machine under one policy.

    Attributes
    ----------
    policy
        ``"synchronous"``, ``"overlapped"`` or ``"eager"``.
    start, end
        (T,) seconds: when step t's first move begins and its last dwell ends.
    move_start, arrive, dwell_start, dwell_end
        (T, K) per head: its move towards step t begins, it arrives, it
        starts and ends processing (``dwell_start == dwell_end`` when idle).
    centres
        (T, K) head centres (x, mm).
    table_y
        (T,) table offsets (mm).
    makespan
        Seconds from the start to the end of the last dwell (plus the return
        move with ``closed``).
    totals
        ``move``, ``settle``, ``tool_change``, ``dwell`` seconds summed over
        steps on the critical path (synchronous) or per head (overlapped);
        ``table_travel`` and ``head_travel`` in mm.
    utilisation
        (K,) fraction of the makespan each head spends processing.
    motion
        The trajectories, for :func:`check_motion`.
    """

    policy: str
    start: np.ndarray
    end: np.ndarray
    move_start: np.ndarray
    arrive: np.ndarray
    dwell_start: np.ndarray
    dwell_end: np.ndarray
    centres: np.ndarray
    table_y: np.ndarray
    makespan: float
    totals: dict = field(default_factory=dict)
    utilisation: np.ndarray | None = None
    motion: Motion | None = field(default=None, repr=False)

    def to_dict(self) -> dict:
        """Summary numbers, JSON-ready (no per-step arrays)."""
        return {"policy": self.policy, "makespan": float(self.makespan),
                "totals": {k: float(v) for k, v in self.totals.items()},
                "utilisation": [float(u) for u in (self.utilisation if self.utilisation is not None else [])]}


GEOMETRIES = ("gantry", "paper")


def _plan_arrays(plan, spec: MachineSpec, geometry: str | None = None):
    """The plan's arrays and the geometry to time it in (default: the plan machine's spacing rule)."""
    if geometry is None:
        geometry = getattr(plan.machine, "spacing", "gantry")
    if geometry not in GEOMETRIES:
        raise InputError(f"geometry must be one of {', '.join(GEOMETRIES)}, got {geometry!r}")
    k = plan.machine.robots
    delta = plan.machine.delta if spec.delta is None else spec.delta
    s_min = plan.machine.s_min if spec.s_min is None else spec.s_min
    steps = np.asarray(plan.steps, dtype=np.int64).reshape(-1, k)
    pos = np.asarray(plan.positions, dtype=np.float64).reshape(-1, 2 * k)
    if steps.shape[0] == 0:
        raise InputError("the plan has no steps")
    if spec.robots is not None and spec.robots != k:
        raise InputError(f"the machine has {spec.robots} heads, the plan {k}")
    if geometry == "paper":
        s_min = s_min - 2.0 * delta
    return steps, pos, k, delta, s_min, geometry


def time_plan(plan, spec: MachineSpec, *, policy: str = "synchronous", dwell=None, points=None,
              tool=None, tools=None, closed: bool = False, geometry: str | None = None) -> TimeReport:
    """Time every step of ``plan`` on the machine ``spec``.

    Parameters
    ----------
    plan
        A :class:`coverplan.plan.Plan` (steps, positions, machine).
    spec
        The machine's kinematics.
    policy
        ``"synchronous"`` (all axes start and stop each move together),
        ``"overlapped"`` (a free head moves on while others work when the
        table stays; never slower) or ``"eager"`` (unsafe, for tests).
    dwell
        Per-point seconds (N,) or one number; default from ``points.dwell``
        and then ``spec.dwell``.
    points
        Optional :class:`coverplan.io.PointSet`: its ``dwell``, ``tool`` and
        ``tools`` are used when not given explicitly.
    tool, tools
        Tool index per point and the tool list (tool changes, per-tool dwell).
    closed
        Add the return move from the last step to the first.
    geometry
        Default: the plan machine's spacing rule.  ``"gantry"``: centres
        within ``delta`` of their points and ``s_min`` apart (every plan of
        the gantry rule can be placed so, for any K).  ``"paper"``: every
        head's centre *at* its plan position and ``s_min - 2*delta`` between
        centres -- the paper's Eq. 6 taken literally, for plans made under
        ``spacing="paper"`` (for K >= 3 a real gantry cannot always carry
        those).

    Returns
    -------
    TimeReport

    Raises
    ------
    InputError
        Unknown policy, a step whose heads cannot be placed on this machine
        (y span above ``2*delta`` or centres closer than ``s_min``).
    """
    if policy not in POLICIES:
        raise InputError(f"policy must be one of {', '.join(POLICIES[:2])}, got {policy!r}")
    steps, pos, k, delta, s_min, geometry = _plan_arrays(plan, spec, geometry)
    n_pts = int(plan.n_points)
    if points is not None:
        dwell = points.dwell if dwell is None else dwell
        tool = points.tool if tool is None else tool
        tools = points.tools if tools is None else tools
    dw = point_dwell(spec, n_pts, dwell=dwell, tool=tool, tools=tools)
    tl = np.zeros(n_pts, dtype=np.int64) if tool is None else np.asarray(tool, dtype=np.int64)
    T = steps.shape[0]
    busy = steps >= 0
    xs, ys = pos[:, 0::2], pos[:, 1::2]
    ty = _table_offsets(ys, busy, delta)
    cx = xs.copy() if geometry == "paper" else _centres(xs, busy, delta, s_min)
    d_step = np.where(busy, dw[np.where(busy, steps, 0)], 0.0)
    # tool changes: a head's tool differs from the last one it used
    change = np.zeros((T, k), dtype=bool)
    for r in range(k):
        rows = np.flatnonzero(busy[:, r])
        if rows.size > 1:
            tt = tl[steps[rows, r]]
            change[rows[1:], r] = tt[1:] != tt[:-1]
    tc = np.where(change, spec.tool_change, 0.0)

    heads = [_Track(0.0, float(cx[0, r])) for r in range(k)]
    table = _Track(0.0, float(ty[0]))
    phase_cache: dict[tuple[str, float], list] = {}

    def phases(axis: str, d: float):
        key = (axis, d)
        if key not in phase_cache:
            phase_cache[key] = _profile_phases(d, spec.x if axis == "x" else spec.y)
        return phase_cache[key]

    ms, arr, ds, de = (np.zeros((T, k)) for _ in range(4))
    start, end = np.zeros(T), np.zeros(T)
    free = np.zeros(k)  # when each head has finished its last activity
    arrived = np.zeros(k)  # when each head reached its latest centre
    table_ready = 0.0  # when the table has arrived and settled (no dwell before)
    tot = {"move": 0.0, "settle": 0.0, "tool_change": 0.0, "dwell": 0.0}

    def group_move(members, t0):
        """Move ``members`` proportionally from t0; returns the group's duration."""
        dxs = cx[t][members] - cx[t - 1][members]
        big = int(np.argmax(np.abs(dxs)))
        dmax = float(abs(dxs[big]))
        if dmax <= 0:
            return 0.0
        ph = phases("x", dmax)
        dur = sum(p[0] for p in ph)
        for r, dx in zip(members, dxs, strict=True):
            if dx != 0:
                heads[r].move(t0, ph, float(cx[t - 1][r]), float(dx) / dmax)
        return dur

    def barrier_step(t0, t):
        """A step whose moves all start at t0 (the synchronous pattern)."""
        dy = float(ty[t] - ty[t - 1]) if t > 0 else 0.0
        t_y = 0.0
        if dy != 0:
            ph = phases("y", abs(dy))
            t_y = sum(p[0] for p in ph)
            table.move(t0, ph, float(ty[t - 1]), math.copysign(1.0, dy))
        t_x = group_move(list(range(k)), t0) if t > 0 else 0.0
        m = max(t_x, t_y)
        settle = spec.settle if m > 0 else 0.0
        return t_x, m, settle

    for t in range(T):
        if policy == "synchronous":
            t0 = float(free.max())
            t_x, m, settle = barrier_step(t0, t)
            tchange = float(tc[t].max())
            go = t0 + m + tchange + settle
            ms[t], arr[t] = t0, t0 + t_x
            ds[t] = go
            de[t] = go + d_step[t]
            free[:] = go + d_step[t].max()
            arrived[:] = t0 + t_x
            tot["move"] += m
            tot["settle"] += settle
            tot["tool_change"] += tchange
            tot["dwell"] += float(d_step[t].max())
        else:
            table_moves = t == 0 or ty[t] != ty[t - 1]
            if table_moves:
                t0 = float(free.max())
                t_x, m, settle = barrier_step(t0, t)
                ms[t], arr[t] = t0, t0 + t_x
                ds[t] = t0 + m + tc[t] + settle
                arrived[:] = t0 + t_x
                table_ready = t0 + m + settle
            else:
                moved = cx[t] != cx[t - 1]
                lo = np.minimum(cx[t], cx[t - 1])
                hi = np.maximum(cx[t], cx[t - 1])
                groups: list[list[int]] = [[0]]
                for r in range(1, k):
                    coupled = (policy == "overlapped" and (moved[r] or moved[r - 1])
                               and lo[r] - hi[r - 1] < s_min - 1e-9)
                    if coupled:
                        groups[-1].append(r)
                    else:
                        groups.append([r])
                new_arrived = arrived.copy()
                for g in groups:
                    t0 = float(free[g].max())
                    if policy == "overlapped":
                        outer = [r for r in (g[0] - 1, g[-1] + 1) if 0 <= r < k]
                        if outer:
                            t0 = max(t0, float(arrived[outer].max()))
                    dur = group_move(g, t0)
                    for r in g:
                        ms[t, r] = t0
                        arr[t, r] = t0 + dur
                        new_arrived[r] = t0 + dur
                        ds[t, r] = max(t0 + dur + tc[t, r] + (spec.settle if moved[r] else 0.0), table_ready)
                arrived = new_arrived
            de[t] = ds[t] + d_step[t]
            free = np.where(busy[t], de[t], arr[t])
            de[t] = np.where(busy[t], de[t], ds[t])
        start[t] = ms[t].min()
        end[t] = de[t][busy[t]].max()

    makespan = float(free.max()) if policy != "synchronous" else float(free[0])
    if closed and T > 1:
        t0 = makespan
        dy = float(ty[0] - ty[-1])
        t_y = 0.0
        if dy != 0:
            ph = phases("y", abs(dy))
            t_y = sum(p[0] for p in ph)
            table.move(t0, ph, float(ty[-1]), math.copysign(1.0, dy))
        dxs = cx[0] - cx[-1]
        dmax = float(np.abs(dxs).max())
        t_x = 0.0
        if dmax > 0:
            ph = phases("x", dmax)
            t_x = sum(p[0] for p in ph)
            for r in range(k):
                if dxs[r] != 0:
                    heads[r].move(t0, ph, float(cx[-1][r]), float(dxs[r]) / dmax)
        makespan = t0 + max(t_x, t_y)
    if policy != "synchronous":
        tot = {"move": float((arr - ms).sum()), "settle": 0.0, "tool_change": float(tc.sum()),
               "dwell": float(d_step.sum())}
        tot["settle"] = float((ds - arr).sum() - tot["tool_change"])
    tot["table_travel"] = float(np.abs(np.diff(ty)).sum())
    tot["head_travel"] = float(np.abs(np.diff(cx, axis=0)).sum())
    util = d_step.sum(axis=0) / makespan if makespan > 0 else np.zeros(k)
    motion = Motion([h.done() for h in heads], table.done())
    return TimeReport(policy, start, end, ms, arr, ds, de, cx, ty, makespan, tot, util, motion)


def time_summary(plan, spec: MachineSpec, *, single_plan=None, **kwargs) -> dict:
    """Makespans of both policies, the single-head makespan and the gains.

    Parameters
    ----------
    plan
        The K-head plan.
    spec
        The machine.
    single_plan
        A K = 1 plan over the same points (e.g. the pipeline's baseline), or None.
    **kwargs
        Passed to :func:`time_plan` (``dwell``, ``points``, ``tool``, ``tools``, ``closed``).

    Returns
    -------
    dict
        ``synchronous``, ``overlapped`` (seconds), ``overlap_saving`` (1 -
        overlapped / synchronous), ``utilisation`` (overlapped, per head)
        and, with ``single_plan``, ``single_head`` and ``gain_synchronous`` /
        ``gain_overlapped`` (single-head makespan / K-head makespan).
    """
    sync = time_plan(plan, spec, policy="synchronous", **kwargs)
    over = time_plan(plan, spec, policy="overlapped", **kwargs)
    out = {"machine": spec.name, "synchronous": sync.makespan, "overlapped": over.makespan,
           "overlap_saving": 1.0 - over.makespan / sync.makespan if sync.makespan > 0 else 0.0,
           "utilisation": over.utilisation.tolist()}
    if single_plan is not None:
        one = time_plan(single_plan, spec, policy="synchronous", **kwargs).makespan
        out["single_head"] = one
        out["gain_synchronous"] = one / sync.makespan if sync.makespan > 0 else math.inf
        out["gain_overlapped"] = one / over.makespan if over.makespan > 0 else math.inf
    return out


# ---------------------------------------------------------------------------
# continuous-time check
# ---------------------------------------------------------------------------


def check_motion(plan, spec: MachineSpec, *, policy: str = "synchronous", report: TimeReport | None = None,
                 points=None, samples: int = 8, geometry: str | None = None, **kwargs) -> list[str]:
    """Prove in continuous time that a plan's motion is safe on ``spec``.

    Parameters
    ----------
    plan
        The plan.
    spec
        The machine (its ``delta`` / ``s_min`` win over the plan's).
    policy
        Policy to simulate (ignored when ``report`` is given).
    report
        A :class:`TimeReport` whose ``motion`` is checked instead of a new one.
    points
        (N, 2) input coordinates; default: the busy heads' plan positions.
    samples
        Dense samples per interval between breakpoints, besides the exact
        analysis (0 = exact only).
    geometry
        As in :func:`time_plan`; ``"paper"`` checks ``s_min - 2*delta`` between centres.
    **kwargs
        Passed to :func:`time_plan` (dwell, tool, ...).

    Returns
    -------
    list of str
        The problems; empty when neighbouring centres stay ``>= s_min``
        apart at every moment and every processing head has its point inside
        its footprint for its whole dwell.
    """
    steps, pos, k, delta, s_min, geometry = _plan_arrays(plan, spec, geometry)
    if report is None:
        try:
            report = time_plan(plan, spec, policy=policy, geometry=geometry, **kwargs)
        except InputError as e:
            return [str(e)]
    mo = report.motion
    problems: list[str] = []
    t_end = float(max(report.makespan, report.dwell_end.max()))
    for r in range(k - 1):
        gap, when = _min_difference(mo.heads[r + 1], mo.heads[r], t_end, samples)
        if gap < s_min - TOL:
            st = int(np.clip(np.searchsorted(report.start, when, side="right") - 1, 0, len(report.start) - 1))
            problems.append(f"heads {r},{r + 1}: centres {gap:.6g} mm apart < s_min = {s_min:g} mm at t = {when:.6f} s (around step {st})")
    busy = steps >= 0
    if points is not None:
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        px = np.where(busy, pts[np.where(busy, steps, 0), 0], np.nan)
        py = np.where(busy, pts[np.where(busy, steps, 0), 1], np.nan)
    else:
        px, py = pos[:, 0::2], pos[:, 1::2]
    for r in range(k):
        rows = np.flatnonzero(busy[:, r])
        if rows.size == 0:
            continue
        lo, hi = report.dwell_start[rows, r], report.dwell_end[rows, r]
        for what, tr, target in (("x", mo.heads[r], px[rows, r]), ("y", mo.table, py[rows, r])):
            mn, mx = _range_over(tr, lo, hi)
            off = np.maximum(mx - (target + delta), (target - delta) - mn)
            bad = off > TOL
            if bad.any():
                i = int(np.argmax(off))
                problems.append(f"head {r}: {int(bad.sum())} dwells leave the footprint in {what}, e.g. step {rows[i]} by {off[i]:.6g} mm")
    return problems


# ---------------------------------------------------------------------------
# helpers for a time objective
# ---------------------------------------------------------------------------


def axis_scaled_coords(positions, spec: MachineSpec) -> np.ndarray:
    """Positions (T, 2K) with x columns / ``x.vmax`` and y columns / ``y.vmax``, in seconds.

    The Chebyshev (Eq. 4) distance between two rows is then the cruise time
    of the slowest axis -- the move time of long moves less ``vmax/amax`` --
    so the existing TSP machinery orders for time when fed these.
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
