"""The continuous-time check of a plan's motion.

:func:`check_motion` builds every axis trajectory as piecewise cubic
polynomials (quadratic without jerk) and proves, on every interval between
the union of both neighbours' breakpoints, that the gap stays ``>= s_min``:
the gap is one cubic there, so its minimum is at an end or at a root of its
derivative (analytic); dense sampling is run as well as a cross-check.  For
every dwell it proves the head centre and the table stay inside the
footprint of the point processed.
"""

from __future__ import annotations

import numpy as np

from coverplan.exceptions import InputError
from coverplan.kinematics.profiles import Trajectory, _cubic_min
from coverplan.kinematics.simulate import TimeReport, _plan_arrays, time_plan
from coverplan.kinematics.spec import TOL, MachineSpec


def check_motion(
    plan,
    spec: MachineSpec,
    *,
    policy: str = "synchronous",
    report: TimeReport | None = None,
    points=None,
    samples: int = 8,
    geometry: str | None = None,
    **kwargs,
) -> list[str]:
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
        A :class:`~coverplan.kinematics.TimeReport` whose ``motion`` is checked instead of a new one.
    points
        (N, 2) input coordinates; default: the busy heads' plan positions.
    samples
        Dense samples per interval between breakpoints, besides the exact
        analysis (0 = exact only).
    geometry
        As in :func:`~coverplan.kinematics.time_plan`; ``"paper"`` checks ``s_min - 2*delta`` between centres.
    **kwargs
        Passed to :func:`~coverplan.kinematics.time_plan` (dwell, tool, ...).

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
            problems.append(
                f"heads {r},{r + 1}: centres {gap:.6g} mm apart < s_min = {s_min:g} mm at t = {when:.6f} s (around step {st})"
            )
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
                problems.append(
                    f"head {r}: {int(bad.sum())} dwells leave the footprint in {what}, e.g. step {rows[i]} by {off[i]:.6g} mm"
                )
    return problems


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
        cuts = np.concatenate([[lo[i]], tr.t0[ia[i] + 1 : ib[i] + 1], [hi[i]]])
        c = tr.taylor(cuts[:-1])
        mn[i] = _cubic_min(c, np.diff(cuts))[0].min()
        mx[i] = (-_cubic_min(-c, np.diff(cuts))[0]).max()
    return mn, mx
