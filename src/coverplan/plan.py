"""A plan: steps, head positions and metrics, in the ``coverplan-plan/1`` format.

The format is the contract of ``shared/contract/PLAN_FORMAT.md``: ``steps``
(T, K) point indices (-1 = idle head), ``positions`` (T, 2K) head positions
``[x_0, y_0, ..., x_{K-1}, y_{K-1}]`` and ``metrics.steps`` /
``metrics.travel``, the closed tour length in the 2K-dimensional Chebyshev
metric.  :func:`check_plan` re-checks every rule of the contract on its own.
"""

from __future__ import annotations

import json
import os
import stat
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .machine import SPACINGS, InputError, Machine

FORMAT = "coverplan-plan/1"
TOL = 1e-6


def closed_travel(positions: np.ndarray) -> float:
    """Closed tour length over the rows of ``positions`` in the Chebyshev metric."""
    positions = np.asarray(positions, dtype=np.float64)
    if positions.shape[0] <= 1:
        return 0.0
    return float(np.abs(positions - np.roll(positions, -1, axis=0)).max(axis=1).sum())


@dataclass
class Plan:
    """A verified-by-construction multi-head plan.

    Attributes
    ----------
    machine
        The machine planned for.
    n_points
        N, the number of input points.
    steps
        (T, K) int64, point of head r at step t or -1.
    positions
        (T, 2K) float64, where every head is at every step.
    metrics
        ``steps`` and ``travel`` always; ``single_robot_travel`` and ``gain``
        with a baseline; ``weight`` the w of Eq. 5.
    split, timings, input
        What the split found, seconds per stage, and what was read.
    extra
        Other plan-file keys (``step_pass``, ``pass_tools``, ``interrupted``).
    single_order
        The single-head baseline's order of the points, or None (not written
        to the plan file).
    schedule
        The overlapped :class:`~coverplan.kinematics.TimeReport` when the plan
        was timed, or None (not written to the plan file).
    """

    machine: Machine
    n_points: int
    steps: np.ndarray
    positions: np.ndarray
    metrics: dict = field(default_factory=dict)
    split: dict | None = None
    timings: dict = field(default_factory=dict)
    input: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    single_order: np.ndarray | None = field(default=None, repr=False, compare=False)
    schedule: object = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.steps = np.asarray(self.steps, dtype=np.int64).reshape(-1, self.machine.robots)
        self.positions = np.asarray(self.positions, dtype=np.float64).reshape(-1, 2 * self.machine.robots)
        self.metrics.setdefault("steps", int(self.steps.shape[0]))
        self.metrics.setdefault("travel", closed_travel(self.positions))

    @property
    def travel(self) -> float:
        return float(self.metrics["travel"])

    @property
    def n_steps(self) -> int:
        return int(self.steps.shape[0])

    def head_tours(self) -> list[np.ndarray]:
        """For each head, the indices of its points in processing order."""
        return [self.steps[self.steps[:, r] >= 0, r] for r in range(self.machine.robots)]

    def to_dict(self) -> dict:
        d = {
            "format": FORMAT,
            "machine": self.machine.to_dict(),
            "n_points": int(self.n_points),
            "steps": self.steps.tolist(),
            "positions": self.positions.tolist(),
            "metrics": {k: _plain(v) for k, v in self.metrics.items()},
        }
        if self.split is not None:
            d["split"] = {k: _plain(v) for k, v in self.split.items()}
        if self.timings:
            d["timings"] = {k: round(float(v), 4) for k, v in self.timings.items()}
        if self.input:
            d["input"] = {k: _plain(v) for k, v in self.input.items()}
        for k, v in self.extra.items():
            d[k] = _plain(v)
        return d

    def to_json_text(self) -> str:
        return json.dumps(self.to_dict(), separators=(",", ":"), allow_nan=False) + "\n"

    def to_json(self, path, *, force: bool = True) -> None:
        """Write the plan atomically (temp file in the same directory + rename)."""
        from .io import atomic_write

        atomic_write(path, self.to_json_text(), force=force)

    @classmethod
    def from_dict(cls, d: dict) -> Plan:
        """The plan of a plan-file dict; :class:`InputError` (one line) for anything malformed.

        Only the structure is checked here (types, shapes, whole-number
        indices); :func:`check_plan` checks the rules against the points.
        """
        try:
            if not isinstance(d, dict):
                raise InputError(f"a plan is a JSON object, got {type(d).__name__}")
            if d.get("format") != FORMAT:
                raise InputError(f"not a {FORMAT} plan (format is {_short(d.get('format'))})")
            m = d.get("machine")
            if not isinstance(m, dict):
                raise InputError("malformed plan: the machine block is not an object")
            if not _whole(m.get("robots")):
                raise InputError(
                    f"malformed plan: machine.robots must be a whole number, got {_short(m.get('robots'))}"
                )
            spacing = m.get("spacing", "gantry")
            if spacing not in SPACINGS:
                raise InputError(
                    f"malformed plan: machine.spacing is {_short(spacing)}, expected one of {', '.join(SPACINGS)}"
                )
            # delta and s_min read as the contract's checker reads them (float() of the value)
            machine = Machine(int(m["robots"]), float(m.get("delta", -1)), float(m.get("s_min", -1)), spacing=spacing)
            if not _whole(d.get("n_points")):
                raise InputError(f"malformed plan: n_points must be a whole number, got {_short(d.get('n_points'))}")
            if not _rows_of_whole(d.get("steps")):
                raise InputError("malformed plan: steps must be rows of whole numbers (point indices or -1)")
            steps = np.asarray(d["steps"], dtype=np.int64)
            positions = np.asarray(d.get("positions"), dtype=np.float64)
            k = machine.robots
            if steps.ndim != 2 or steps.shape[1] != k or positions.shape != (steps.shape[0], 2 * k):
                raise InputError(
                    f"malformed plan: steps {steps.shape} and positions {positions.shape} "
                    f"are not T x {k} and T x {2 * k}"
                )
            known = {"format", "machine", "n_points", "steps", "positions", "metrics", "split", "timings", "input"}
            blocks = {key: d.get(key) or {} for key in ("metrics", "timings", "input")}
            for key, v in blocks.items():
                if not isinstance(v, dict):
                    raise InputError(f"malformed plan: {key} must be an object, got {type(v).__name__}")
            return cls(
                machine=machine,
                n_points=int(d["n_points"]),
                steps=steps,
                positions=positions,
                metrics=dict(blocks["metrics"]),
                split=d.get("split"),
                timings=dict(blocks["timings"]),
                input=dict(blocks["input"]),
                extra={k: v for k, v in d.items() if k not in known},
            )
        except InputError:
            raise
        except (KeyError, TypeError, ValueError, OverflowError, RecursionError, MemoryError) as e:
            raise InputError(f"malformed plan: {type(e).__name__}: {str(e)[:200]}") from None

    @classmethod
    def from_json(cls, path) -> Plan:
        return cls.from_dict(read_plan_json(path))

    def verify(self, points: np.ndarray) -> list[str]:
        """The problems of this plan against ``points`` (empty list = valid)."""
        return check_plan(points, self.to_dict())


def read_plan(path) -> Plan:
    """A plan file read into a :class:`Plan` (raises :class:`InputError` when it is not one)."""
    return Plan.from_dict(read_plan_json(path))


#: The largest plan file read (bytes); a plan of 10^7 points with K = 8 is about 600 MB.
MAX_PLAN_BYTES = 2 * 2**30


def read_plan_json(path, *, max_bytes: int | None = None) -> dict:
    """The plan file as a dict, exactly as written.

    Raises :class:`InputError` (the file is not a plan at all) when it cannot
    be read, is larger than ``max_bytes`` (default :data:`MAX_PLAN_BYTES`, or
    a tenth of the memory available, whichever is smaller), holds binary
    data, is not JSON (nesting too deep for the parser included) or is not a
    JSON object.  The size is checked before reading, and the read stops at
    the cap, so an endless stream (``/dev/zero``, a FIFO) ends too.
    """
    path = Path(path)
    cap = _plan_cap() if max_bytes is None else int(max_bytes)
    try:
        if path.is_dir():
            raise InputError(f"{path}: is a directory, not a plan file")
        with open(path, "rb") as fh:
            try:
                size = os.fstat(fh.fileno()).st_size if stat.S_ISREG(os.fstat(fh.fileno()).st_mode) else None
            except OSError:
                size = None
            if size is not None and size > cap:
                raise InputError(f"{path}: {_mb(size)} is larger than the {_mb(cap)} a plan file may have")
            chunks, total = [], 0
            while True:
                chunk = fh.read(1 << 20)
                if not chunk:
                    break
                if b"\x00" in chunk:
                    raise InputError(f"{path}: binary data (NUL byte), not a JSON plan")
                total += len(chunk)
                if total > cap:
                    raise InputError(f"{path}: more than the {_mb(cap)} a plan file may have, not a plan")
                chunks.append(chunk)
    except InputError:
        raise
    except OSError as e:
        raise InputError(f"{path}: cannot read: {e.strerror or e}") from None
    try:
        d = json.loads(b"".join(chunks))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InputError(f"{path}: not a JSON plan: {str(e)[:200]}") from None
    except RecursionError:
        raise InputError(f"{path}: not a JSON plan: nested too deeply") from None
    except (MemoryError, ValueError) as e:  # ValueError: e.g. an integer of too many digits
        raise InputError(f"{path}: not a JSON plan: {type(e).__name__}: {str(e)[:200]}") from None
    if not isinstance(d, dict):
        raise InputError(f"{path}: not a JSON plan object (the document is a {type(d).__name__})")
    return d


def _plan_cap() -> int:
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return min(MAX_PLAN_BYTES, int(line.split()[1]) * 1024 // 10)
    except (OSError, ValueError, IndexError):
        pass
    return MAX_PLAN_BYTES


def _mb(n: int) -> str:
    return f"{n / 2**20:.1f} MB" if n >= 2**20 else f"{n} bytes"


def _plain(v):
    """JSON-ready value: numpy scalars and arrays to Python, non-finite floats to None."""
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, np.ndarray):
        return _plain(v.tolist())
    if isinstance(v, (np.bool_, bool)):
        return bool(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return v if np.isfinite(v) else None
    return v


def _whole(v) -> bool:
    """A whole number: a Python or numpy integer, never a bool or a float."""
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))


def _number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def _rows_of_whole(raw) -> bool:
    """``steps`` as written: an integer array, or a list of rows (lists) of whole numbers."""
    if isinstance(raw, np.ndarray):
        return raw.dtype.kind in "iu"
    return isinstance(raw, list) and all(
        isinstance(row, (list, np.ndarray)) and all(_whole(v) for v in row) for row in raw
    )


def _short(v, n: int = 60) -> str:
    """``repr(v)`` cut to ``n`` characters (a problem line never echoes a huge value)."""
    s = repr(v)
    return s if len(s) <= n else s[:n] + "…"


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
    if not isinstance(plan, dict):
        return [f"a plan is a JSON object, got {type(plan).__name__}"]
    problems: list[str] = []
    m = plan.get("machine", {})
    if not isinstance(m, dict):
        return [f"machine must be an object, got {type(m).__name__}"]
    r = m.get("robots", 0)
    if not _whole(r):
        return [f"machine.robots must be a whole number, got {_short(r)}"]
    try:
        k, delta, s_min = int(r), float(m.get("delta", -1)), float(m.get("s_min", -1))
    except (TypeError, ValueError, OverflowError):
        return [
            f"bad machine block: delta and s_min must be numbers, got {_short(m.get('delta'))}, "
            f"{_short(m.get('s_min'))}"
        ]
    if plan.get("format") != FORMAT:
        problems.append(f"format is {_short(plan.get('format'))}, expected {FORMAT!r}")
    if k < 1 or not (np.isfinite(delta) and delta > 0) or not (np.isfinite(s_min) and s_min >= 0):
        return problems + [f"bad machine block: robots {k} (>= 1), delta {delta:g} (> 0), s_min {s_min:g} (>= 0)"]
    n = points.shape[0]
    n_pts = plan.get("n_points")
    if not _whole(n_pts) or n_pts != n:
        problems.append(f"n_points is {_short(n_pts)}, the input has {n} points")
    raw_steps = plan.get("steps", [])
    if not _rows_of_whole(raw_steps):
        return problems + ["steps must be rows of whole numbers (point indices or -1)"]
    try:
        steps = np.asarray(raw_steps, dtype=np.int64)
        pos = np.asarray(plan.get("positions", []), dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as e:
        return problems + [f"steps/positions are not rectangular numeric arrays: {str(e)[:200]}"]
    if steps.ndim != 2 or steps.shape[1] != k or steps.shape[0] == 0:
        return problems + [f"steps must be a non-empty T x {k} array, got shape {steps.shape}"]
    t = steps.shape[0]
    if pos.shape != (t, 2 * k):
        return problems + [f"positions must be {t} x {2 * k}, got shape {pos.shape}"]
    if not np.isfinite(pos).all():
        problems.append("positions hold NaN or infinity")
    busy = steps >= 0
    if (steps < -1).any() or (steps[busy] >= n).any():
        return problems + ["steps hold a point index outside -1..N-1"]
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
    xs, ys = pos[:, 0::2], pos[:, 1::2]
    if n:
        idx = np.where(busy, steps, 0)
        px, py = np.where(busy, points[idx, 0], xs), np.where(busy, points[idx, 1], ys)
        off = np.maximum(np.abs(px - xs), np.abs(py - ys))
        if (off > TOL).any():
            problems.append(
                f"{int((off > TOL).sum())} busy heads are not at their point (worst {np.nanmax(off):.3g} mm)"
            )
    spacing = m.get("spacing", "gantry")
    if spacing not in SPACINGS:
        problems.append(f"machine.spacing is {_short(spacing)}, expected one of {', '.join(SPACINGS)} (default gantry)")
    if k > 1:
        short_steps = np.zeros(t, dtype=bool)
        worst = None
        for d in range(1, k):  # pairs (a, a + d), the rule as the contract words it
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
        if worst is not None:
            s, a, b, by, need = worst
            rule = "paper" if spacing == "paper" else "gantry"
            problems.append(
                f"{int(short_steps.sum())} steps break the x spacing ({rule} rule), e.g. step {s}, "
                f"heads {a},{b} need x_{b} - x_{a} >= {need:g} mm, short by {by:.4g} mm"
            )
        over = ys.max(axis=1) - ys.min(axis=1) - 2.0 * delta
        if (over > TOL).any():
            problems.append(
                f"{int((over > TOL).sum())} steps break the y window, e.g. step {int(np.argmax(over > TOL))} by {np.nanmax(over):.4g} mm"
            )
    met = plan.get("metrics", {})
    if not isinstance(met, dict):
        return problems + [f"metrics must be an object, got {type(met).__name__}"]
    if not _whole(met.get("steps")) or met.get("steps") != t:
        problems.append(f"metrics.steps is {_short(met.get('steps'))}, the plan has {t} steps")
    travel = closed_travel(pos)
    rep = met.get("travel")
    rep_f = float(rep) if _number(rep) else float("nan")
    if not np.isfinite(rep_f) or not abs(rep_f - travel) <= TOL * max(1.0, travel):
        problems.append(f"metrics.travel is {_short(rep)}, the positions give {travel:.6f}")
    return problems
