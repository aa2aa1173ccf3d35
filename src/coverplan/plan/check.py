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

__all__ = ["FORMAT", "TOL", "check_plan", "slot_block_problems", "slot_problems"]

FORMAT = "coverplan-plan/1"
TOL = 1e-6


def check_plan(points: np.ndarray, plan: dict, *, slots=None) -> list[str]:
    """Check a plan (as a dict) against every rule of the contract.

    ``slots``: the input's drilled slots (each its hits in drilling order),
    when the input knows them: the plan's ``slots`` block must then list every
    one of them, as read or reversed, and no other (None: points without that
    knowledge, such as a CSV of the planned points).

    Returns the list of problems found; empty when the plan is valid.  Never
    raises for a malformed plan: every defect (wrong types, NaN, huge or
    fractional indices, ragged or nested arrays, an unknown spacing) is a
    problem.  This is coverplan's own checker; ``shared/contract/verify_plan.py``
    is the independent one, and the two give the same verdict on every plan.
    """
    try:
        problems = _check_plan(np.asarray(points, dtype=np.float64).reshape(-1, 2), plan)
        if slots is not None and isinstance(plan, dict):
            problems += slot_block_problems(slots, plan.get("slots"))
        return problems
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
    if not isinstance(slots, list) or not all(isinstance(s, list) for s in slots):
        return ["slots must be a list of lists of at least 2 point indices 0..N-1"]
    listed = slot_problems(slots, n, every=True)
    if any(not p.startswith(_SHARED) for p in listed):
        return ["slots must be a list of lists of at least 2 point indices 0..N-1"]
    out = []
    if listed:
        out.append(f"{len(listed)} slots share a point with another slot or repeat one")
    if slots:
        flat, sid, starts = _flat(slots)
        t_of = np.full(n, -1, dtype=np.int64)
        h_of = np.full(n, -1, dtype=np.int64)
        tt, hh = np.nonzero(steps >= 0)
        t_of[steps[tt, hh]] = tt
        h_of[steps[tt, hh]] = hh
        ts, hs = t_of[flat], h_of[flat]
        m = len(slots)
        bad = np.bincount(sid[ts < 0], minlength=m) > 0
        bad |= np.bincount(sid[hs != hs[starts][sid]], minlength=m) > 0
        d, within = np.diff(ts), sid[1:] == sid[:-1]
        not_forwards = np.bincount(sid[1:][within & (d != 1)], minlength=m) > 0
        not_backwards = np.bincount(sid[1:][within & (d != -1)], minlength=m) > 0
        bad |= not_forwards & not_backwards
        if bad.any():
            out.append(
                f"{int(bad.sum())} slots are not drilled by one head in consecutive steps, e.g. slot {int(np.argmax(bad))}"
            )
    return out


_SHARED = "shared: "


def slot_problems(slots, n: int, *, every: bool = False) -> list[str]:
    """What is wrong with ``slots`` as the drilled slots of ``n`` points (empty: nothing).

    The contract's rules of a slots list: each slot lists at least 2 point
    indices, whole numbers in ``0..n-1``, none twice, and no point belongs to
    two slots.  One line, naming the slot and the point, for the problem of the
    first slot that has one; with ``every``, one line for each slot that shares
    or repeats a point instead (each prefixed ``"shared: "``), when no slot has
    a problem of another kind.  O(H log H) for H hits in all.
    """
    if not isinstance(slots, (list, tuple)):
        return [f"slots must be a list of lists of point indices, got {type(slots).__name__}"]
    first = {}  # the first slot with a problem of each kind, and its line
    arrays = []
    for i, s in enumerate(slots):
        idx = _indices(s)
        if idx is None:
            first.setdefault(i, f"slot {i} must be a list of point indices (whole numbers), got {_short(s)}")
            break
        arrays.append(idx)
        if idx.size < 2 and not first:
            first[i] = (
                f"slot {i} has {idx.size} hit{'' if idx.size == 1 else 's'}: a slot has at least 2 "
                "(give a single hit as a hole)"
            )
    if not arrays:
        return list(first.values())[:1]
    flat, sid, _ = _flat(arrays)
    outside = (flat < 0) | (flat >= n)
    if outside.any():
        at = int(np.argmax(outside))
        first.setdefault(int(sid[at]), f"slot {int(sid[at])} lists point {int(flat[at])}, outside 0..{int(n) - 1}")
    if first:
        return [first[min(first)]]
    order = np.argsort(flat, kind="stable")
    again = np.zeros(flat.size, dtype=bool)  # a hit whose point an earlier hit (this slot's or another's) has
    again[order[1:]] = flat[order[1:]] == flat[order[:-1]]
    if not again.any():
        return []
    earlier = np.empty(flat.size, dtype=np.int64)  # the first hit of each hit's point
    head = np.ones(flat.size, dtype=bool)
    head[1:] = flat[order[1:]] != flat[order[:-1]]
    earlier[order] = order[np.flatnonzero(head)[np.cumsum(head) - 1]]

    def line(at: int) -> str:
        i, j, p = int(sid[at]), int(sid[earlier[at]]), int(flat[at])
        return f"slot {i} lists point {p} more than once" if i == j else f"slots {j} and {i} share point {p}"

    if not every:
        return [line(int(np.argmax(again)))]
    slots_again = np.unique(sid[again])
    first_of = {int(i): int(at) for at, i in reversed(list(zip(np.flatnonzero(again), sid[again], strict=True)))}
    return [_SHARED + line(first_of[int(i)]) for i in slots_again]


def _flat(slots) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All hits of ``slots`` in one array, the slot of each, and where each slot starts."""
    lengths = np.array([len(s) for s in slots], dtype=np.int64)
    flat = np.concatenate([np.asarray(s, dtype=np.int64).reshape(-1) for s in slots]) if len(slots) else lengths
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
    return flat, np.repeat(np.arange(len(slots), dtype=np.int64), lengths), starts


def _indices(s) -> np.ndarray | None:
    """The slot ``s`` as int64 indices, or None when it is not a list of whole numbers (never bools or floats)."""
    if isinstance(s, np.ndarray):
        return s.astype(np.int64) if s.ndim == 1 and s.dtype.kind in "iu" and s.dtype != np.uint64 else None
    if not isinstance(s, (list, tuple)):
        return None
    if not s:
        return np.zeros(0, dtype=np.int64)
    types = set(map(type, s))
    if bool in types or np.bool_ in types:  # numpy reads [True, 2] as integers
        return None
    try:
        a = np.asarray(s)
    except (TypeError, ValueError, OverflowError):
        return None
    if a.ndim != 1 or a.dtype.kind not in "iu" or a.dtype == np.uint64:
        return None
    return a.astype(np.int64, copy=False)


def slot_block_problems(input_slots, plan_slots) -> list[str]:
    """What is wrong with a plan's ``slots`` block for an input with ``input_slots`` (empty: it is right).

    Every slot of the input must be in the block, as read or reversed, and
    the block may list no other slot.
    """
    lists = isinstance(plan_slots, list) and isinstance(input_slots, list)
    if lists and all(type(x) is list for x in input_slots) and plan_slots == input_slots:
        return []  # the block as the input reads them (a planner's own plan): nothing to match
    want = [_oriented(s) for s in input_slots or []]
    if not want and plan_slots is None:
        return []
    if not isinstance(plan_slots, list):
        return [f"the input has {len(want)} slots but the plan has no slots block"]
    have = {_oriented(s) for s in plan_slots}
    if None in have:
        return ["slots must be a list of lists of point indices"]
    missing = sum(1 for s in want if s not in have)
    extra = len(plan_slots) - (len(want) - missing)
    out = []
    if missing:
        out.append(f"{missing} of the input's {len(want)} slots are not in the plan's slots block")
    if extra > 0:
        out.append(f"the plan's slots block lists {extra} slots the input does not have")
    return out


def _oriented(s) -> tuple | None:
    """A slot as a tuple of its hits, read from the lower end (a slot and its reverse are one), or None."""
    a = _indices(s)
    if a is None:
        return None
    return tuple((a[::-1] if a.size and a[-1] < a[0] else a).tolist())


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
