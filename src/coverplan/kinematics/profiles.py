"""Point-to-point motion profiles and the piecewise-cubic trajectories they make.

Motion profiles
---------------
Every axis moves point to point from rest to rest.  Without jerk the profile
is the trapezoid (accelerate at ``amax``, cruise at ``vmax``, decelerate);
with a ``jerk`` limit it is the 7-phase S-curve.  :func:`move_time` gives the
analytic durations.  Trapezoid::

    d <  vmax**2 / amax :  t = 2 * sqrt(d / amax)     (top speed never reached)
    d >= vmax**2 / amax :  t = d / vmax + vmax / amax
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from coverplan.kinematics.spec import AxisLimits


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
        spec = [(tj, 0.0, j), (ta, ap, 0.0), (tj, ap, -j), (tc, 0.0, 0.0), (tj, 0.0, -j), (ta, -ap, 0.0), (tj, -ap, j)]
    phases = []
    p = vel = 0.0
    for dt, a0, jj in spec:
        if dt <= 0:
            continue
        phases.append((dt, p, vel, a0, jj))
        p += vel * dt + a0 * dt * dt / 2 + jj * dt**3 / 6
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
        self.p = origin + scale * (p0 + v0 * dt + a0 * dt * dt / 2 + jj * dt**3 / 6)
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
        return np.stack(
            [c0 + s * (c1 + s * (c2 + s * c3)), c1 + s * (2 * c2 + 3 * c3 * s), c2 + 3 * c3 * s, c3], axis=-1
        )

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
