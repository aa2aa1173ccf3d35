"""The contract check: every rule of ``coverplan-plan/1`` re-checked on a plan dict, never raising.

This is coverplan's own checker; ``shared/contract/verify_plan.py`` is the
independent one, and the two give the same verdict on every plan.  A new rule
of the contract is one ``_check_*`` function here, called from ``_check_rules``.
"""

from __future__ import annotations

import numpy as np

from coverplan.machine import SPACINGS
from coverplan.metrics import closed_travel
from coverplan.plan._values import _number, _rows_of_whole, _short, _whole

__all__ = ["FORMAT", "TOL", "check_plan"]

FORMAT = "coverplan-plan/1"
TOL = 1e-6


def check_plan(points: np.ndarray, plan: dict) -> list[str]:
    """Check a plan (as a dict) against every rule of the contract.

    Returns the list of problems found; empty when the plan is valid.  Never
    raises for a malformed plan: every defect (wrong types, NaN, huge or
    fractional indices, ragged or nested arrays, an unknown spacing) is a
    problem.  This is coverplan's own checker; ``shared/contract/verify_plan.py``
    is the independent one, and the two give the same verdict on every plan.
    """
    try:
        return _check_plan(np.asarray(points, dtype=np.float64).reshape(-1, 2), plan)
    except (TypeError, ValueError, OverflowError, RecursionError, MemoryError, IndexError, KeyError) as e:
        return [f"malformed plan: {type(e).__name__}: {str(e)[:200]}"]


def _check_plan(points: np.ndarray, plan) -> list[str]:
    with np.errstate(invalid="ignore", over="ignore"):
        return _check_rules(points, plan)


def _check_rules(points: np.ndarray, plan) -> list[str]:
    """Every rule of the contract, in the order a reader meets them; a defect that hides the rest ends the check."""
    if not isinstance(plan, dict):
        return [f"a plan is a JSON object, got {type(plan).__name__}"]
    machine, problems = _check_machine(plan)
    if machine is None:
        return problems
    k, delta, s_min = machine
    problems += _check_n_points(plan, points.shape[0])
    arrays, shape_problems = _check_arrays(plan, k)
    if arrays is None:
        return problems + shape_problems
    steps, pos = arrays
    if not np.isfinite(pos).all():
        problems.append("positions hold NaN or infinity")
    coverage = _check_coverage(steps, points.shape[0])
    if coverage is None:
        return problems + ["steps hold a point index outside -1..N-1"]
    problems += coverage
    problems += _check_heads_at_points(points, steps, pos)
    spacing = plan["machine"].get("spacing", "gantry")
    if spacing not in SPACINGS:
        problems.append(f"machine.spacing is {_short(spacing)}, expected one of {', '.join(SPACINGS)} (default gantry)")
    if k > 1:
        problems += _check_x_spacing(pos[:, 0::2], k, delta, s_min, spacing)
        problems += _check_y_window(pos[:, 1::2], delta)
    problems += _check_slots(plan.get("slots"), steps, points.shape[0])
    return problems + _check_metrics(plan, steps.shape[0], pos)


def _check_slots(slots, steps: np.ndarray, n: int) -> list[str]:
    """The optional ``slots`` block: each slot's hits drilled by one head in consecutive steps, in order or reversed."""
    if slots is None:
        return []
    if not isinstance(slots, list) or not all(
        isinstance(s, list) and len(s) >= 2 and all(_whole(v) and 0 <= v < n for v in s) for s in slots
    ):
        return ["slots must be a list of lists of at least 2 point indices 0..N-1"]
    t_of = np.full(n, -1, dtype=np.int64)
    h_of = np.full(n, -1, dtype=np.int64)
    tt, hh = np.nonzero(steps >= 0)
    t_of[steps[tt, hh]] = tt
    h_of[steps[tt, hh]] = hh
    seen = np.zeros(n, dtype=bool)
    bad, shared = [], 0
    for i, s in enumerate(slots):
        idx = np.asarray(s, dtype=np.int64)
        shared += int(seen[idx].any() or len(set(idx.tolist())) < len(s))
        seen[idx] = True
        ts, hs = t_of[idx], h_of[idx]
        d = np.diff(ts)
        if (ts < 0).any() or (hs != hs[0]).any() or not ((d == 1).all() or (d == -1).all()):
            bad.append(i)
    out = []
    if shared:
        out.append(f"{shared} slots share a point with another slot or repeat one")
    if bad:
        out.append(f"{len(bad)} slots are not drilled by one head in consecutive steps, e.g. slot {bad[0]}")
    return out


def _check_machine(plan: dict) -> tuple[tuple[int, float, float] | None, list[str]]:
    """``(K, delta, s_min)`` of the machine block (None when it is unusable) and the problems so far (the format's too)."""
    m = plan.get("machine", {})
    if not isinstance(m, dict):
        return None, [f"machine must be an object, got {type(m).__name__}"]
    r = m.get("robots", 0)
    if not _whole(r):
        return None, [f"machine.robots must be a whole number, got {_short(r)}"]
    try:
        k, delta, s_min = int(r), float(m.get("delta", -1)), float(m.get("s_min", -1))
    except (TypeError, ValueError, OverflowError):
        return None, [
            f"bad machine block: delta and s_min must be numbers, got {_short(m.get('delta'))}, "
            f"{_short(m.get('s_min'))}"
        ]
    problems = []
    if plan.get("format") != FORMAT:
        problems.append(f"format is {_short(plan.get('format'))}, expected {FORMAT!r}")
    if k < 1 or not (np.isfinite(delta) and delta > 0) or not (np.isfinite(s_min) and s_min >= 0):
        problems.append(f"bad machine block: robots {k} (>= 1), delta {delta:g} (> 0), s_min {s_min:g} (>= 0)")
        return None, problems
    return (k, delta, s_min), problems


def _check_n_points(plan: dict, n: int) -> list[str]:
    n_pts = plan.get("n_points")
    if not _whole(n_pts) or n_pts != n:
        return [f"n_points is {_short(n_pts)}, the input has {n} points"]
    return []


def _check_arrays(plan: dict, k: int) -> tuple[tuple[np.ndarray, np.ndarray] | None, list[str]]:
    """``(steps, positions)`` as arrays when their structure holds (non-empty T x K and T x 2K), else the problem."""
    raw_steps = plan.get("steps", [])
    if not _rows_of_whole(raw_steps):
        return None, ["steps must be rows of whole numbers (point indices or -1)"]
    try:
        steps = np.asarray(raw_steps, dtype=np.int64)
        pos = np.asarray(plan.get("positions", []), dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as e:
        return None, [f"steps/positions are not rectangular numeric arrays: {str(e)[:200]}"]
    if steps.ndim != 2 or steps.shape[1] != k or steps.shape[0] == 0:
        return None, [f"steps must be a non-empty T x {k} array, got shape {steps.shape}"]
    t = steps.shape[0]
    if pos.shape != (t, 2 * k):
        return None, [f"positions must be {t} x {2 * k}, got shape {pos.shape}"]
    return (steps, pos), []


def _check_coverage(steps: np.ndarray, n: int) -> list[str] | None:
    """Every point processed exactly once and no empty step; None when an index is outside -1..N-1."""
    busy = steps >= 0
    if (steps < -1).any() or (steps[busy] >= n).any():
        return None
    problems = []
    counts = np.bincount(steps[busy], minlength=n)
    if (counts == 0).any():
        problems.append(
            f"{int((counts == 0).sum())} points are never processed, e.g. {np.flatnonzero(counts == 0)[:5].tolist()}"
        )
    if (counts > 1).any():
        problems.append(
            f"{int((counts > 1).sum())} points are processed more than once, e.g. {np.flatnonzero(counts > 1)[:5].tolist()}"
        )
    empty = ~busy.any(axis=1)
    if empty.any():
        problems.append(f"{int(empty.sum())} steps process no point, e.g. step {int(np.argmax(empty))}")
    return problems


def _check_heads_at_points(points: np.ndarray, steps: np.ndarray, pos: np.ndarray) -> list[str]:
    """Every busy head at the coordinates of its point (to :data:`TOL`)."""
    if not points.shape[0]:
        return []
    xs, ys = pos[:, 0::2], pos[:, 1::2]
    busy = steps >= 0
    idx = np.where(busy, steps, 0)
    px, py = np.where(busy, points[idx, 0], xs), np.where(busy, points[idx, 1], ys)
    off = np.maximum(np.abs(px - xs), np.abs(py - ys))
    if (off > TOL).any():
        return [f"{int((off > TOL).sum())} busy heads are not at their point (worst {np.nanmax(off):.3g} mm)"]
    return []


def _check_x_spacing(xs: np.ndarray, k: int, delta: float, s_min: float, spacing) -> list[str]:
    """The x rule for every pair of heads (a, a + d), as the contract words it; one problem naming the worst pair."""
    short_steps = np.zeros(xs.shape[0], dtype=bool)
    worst = None
    for d in range(1, k):
        need = (s_min if spacing == "paper" else d * s_min) - 2.0 * delta
        gap = xs[:, d:] - xs[:, :-d] - need
        bad = gap < -TOL
        if bad.any():
            rows = bad.any(axis=1)
            short_steps |= rows
            s = int(np.argmax(rows))
            a = int(np.argmax(bad[s]))
            if worst is None or -gap[s, a] > worst[3]:
                worst = (s, a, a + d, float(-gap[s, a]), need)
    if worst is None:
        return []
    s, a, b, by, need = worst
    rule = "paper" if spacing == "paper" else "gantry"
    return [
        f"{int(short_steps.sum())} steps break the x spacing ({rule} rule), e.g. step {s}, "
        f"heads {a},{b} need x_{b} - x_{a} >= {need:g} mm, short by {by:.4g} mm"
    ]


def _check_y_window(ys: np.ndarray, delta: float) -> list[str]:
    """All heads of a step within one footprint band: ``max y - min y <= 2 delta``."""
    over = ys.max(axis=1) - ys.min(axis=1) - 2.0 * delta
    if (over > TOL).any():
        return [
            f"{int((over > TOL).sum())} steps break the y window, e.g. step {int(np.argmax(over > TOL))} by {np.nanmax(over):.4g} mm"
        ]
    return []


def _check_metrics(plan: dict, t: int, pos: np.ndarray) -> list[str]:
    """``metrics.steps`` and ``metrics.travel`` agree with the steps and positions."""
    met = plan.get("metrics", {})
    if not isinstance(met, dict):
        return [f"metrics must be an object, got {type(met).__name__}"]
    problems = []
    if not _whole(met.get("steps")) or met.get("steps") != t:
        problems.append(f"metrics.steps is {_short(met.get('steps'))}, the plan has {t} steps")
    travel = closed_travel(pos)
    rep = met.get("travel")
    rep_f = float(rep) if _number(rep) else float("nan")
    if not np.isfinite(rep_f) or not abs(rep_f - travel) <= TOL * max(1.0, travel):
        problems.append(f"metrics.travel is {_short(rep)}, the positions give {travel:.6f}")
    return problems
