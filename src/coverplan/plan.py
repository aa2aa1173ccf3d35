"""A plan: steps, head positions and metrics, in the ``coverplan-plan/1`` format.

The format is the contract of ``shared/contract/PLAN_FORMAT.md``: ``steps``
(T, K) point indices (-1 = idle head), ``positions`` (T, 2K) head positions
``[x_0, y_0, ..., x_{K-1}, y_{K-1}]`` and ``metrics.steps`` /
``metrics.travel``, the closed tour length in the 2K-dimensional Chebyshev
metric.  :func:`check_plan` re-checks every rule of the contract on its own.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .machine import InputError, Machine, positions_short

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
        try:
            if d.get("format") != FORMAT:
                raise InputError(f"not a {FORMAT} plan (format is {d.get('format')!r})")
            machine = Machine.from_dict(d["machine"])
            known = {"format", "machine", "n_points", "steps", "positions", "metrics", "split", "timings", "input"}
            return cls(
                machine=machine,
                n_points=int(d["n_points"]),
                steps=np.asarray(d["steps"], dtype=np.int64).reshape(-1, machine.robots),
                positions=np.asarray(d["positions"], dtype=np.float64).reshape(-1, 2 * machine.robots),
                metrics=dict(d.get("metrics", {})),
                split=d.get("split"),
                timings=dict(d.get("timings", {})),
                input=dict(d.get("input", {})),
                extra={k: v for k, v in d.items() if k not in known},
            )
        except InputError:
            raise
        except (KeyError, TypeError, ValueError) as e:
            raise InputError(f"malformed plan: {e}") from None

    @classmethod
    def from_json(cls, path) -> Plan:
        return cls.from_dict(read_plan_json(path))

    def verify(self, points: np.ndarray) -> list[str]:
        """The problems of this plan against ``points`` (empty list = valid)."""
        return check_plan(points, self.to_dict())


def read_plan(path) -> Plan:
    """A plan file read into a :class:`Plan` (raises :class:`InputError` when it is not one)."""
    return Plan.from_dict(read_plan_json(path))


def read_plan_json(path) -> dict:
    """The plan file as a dict, exactly as written (a clear InputError when it is not JSON)."""
    path = Path(path)
    try:
        d = json.loads(path.read_text())
    except OSError as e:
        raise InputError(f"{path}: cannot read: {e.strerror or e}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InputError(f"{path}: not a JSON plan: {e}") from None
    if not isinstance(d, dict):
        raise InputError(f"{path}: not a JSON plan object")
    return d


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


def check_plan(points: np.ndarray, plan: dict) -> list[str]:
    """Check a plan (as a dict) against every rule of the contract.

    Returns the list of problems found; empty when the plan is valid.  This is
    coverplan's own checker; ``shared/contract/verify_plan.py`` is the
    independent one.
    """
    problems: list[str] = []
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if plan.get("format") != FORMAT:
        problems.append(f"format is {plan.get('format')!r}, expected {FORMAT!r}")
    try:
        machine = Machine.from_dict(plan["machine"])
    except Exception as e:  # noqa: BLE001 - any malformed machine block is one problem
        return problems + [f"bad machine block: {e}"]
    k, n = machine.robots, points.shape[0]
    if plan.get("n_points") != n:
        problems.append(f"n_points is {plan.get('n_points')}, the input has {n} points")
    try:
        steps = np.asarray(plan.get("steps"), dtype=np.int64)
        pos = np.asarray(plan.get("positions"), dtype=np.float64)
    except (TypeError, ValueError) as e:
        return problems + [f"steps/positions are not numeric arrays: {e}"]
    if steps.ndim != 2 or steps.shape[1] != k or steps.shape[0] == 0:
        return problems + [f"steps must be a non-empty T x {k} array, got shape {steps.shape}"]
    t = steps.shape[0]
    if pos.shape != (t, 2 * k):
        return problems + [f"positions must be {t} x {2 * k}, got shape {pos.shape}"]
    if not np.isfinite(pos).all():
        problems.append("positions hold NaN or infinity")
    if (steps < -1).any() or (steps >= n).any():
        return problems + ["steps hold a point index outside -1..N-1"]
    busy = steps >= 0
    counts = np.bincount(steps[busy], minlength=n)
    if (counts == 0).any():
        problems.append(f"{int((counts == 0).sum())} points are never processed, e.g. {np.flatnonzero(counts == 0)[:5].tolist()}")
    if (counts > 1).any():
        problems.append(f"{int((counts > 1).sum())} points are processed more than once, e.g. {np.flatnonzero(counts > 1)[:5].tolist()}")
    empty = ~busy.any(axis=1)
    if empty.any():
        problems.append(f"{int(empty.sum())} steps process no point, e.g. step {int(np.argmax(empty))}")
    xs, ys = pos[:, 0::2], pos[:, 1::2]
    idx = np.where(busy, steps, 0)
    off = np.where(busy, np.maximum(np.abs(points[idx, 0] - xs), np.abs(points[idx, 1] - ys)), 0.0) if n else np.zeros_like(xs)
    if (off > TOL).any():
        problems.append(f"{int((off > TOL).sum())} busy heads are not at their point (worst {off.max():.3g} mm)")
    if k > 1:
        short, pair, over = positions_short(pos, machine.sep, machine.window)
        if (short > TOL).any():
            s = int(np.argmax(short > TOL))
            a, b = pair[s]
            rule = (f"{b - a}*s_min - 2*delta = {machine.sep[b - a]:g} mm" if machine.spacing == "gantry"
                    else f"s_min - 2*delta (paper spacing) = {machine.gap:g} mm per neighbour")
            problems.append(f"{int((short > TOL).sum())} steps break the x spacing ({machine.spacing} rule), e.g. step {s}, "
                            f"heads {a},{b} need x_{b} - x_{a} >= {rule}, short by {short[s]:.4g} mm")
        if (over > TOL).any():
            problems.append(f"{int((over > TOL).sum())} steps break the y window, e.g. step {int(np.argmax(over > TOL))} by {over.max():.4g} mm")
    met = plan.get("metrics") or {}
    if met.get("steps") != t:
        problems.append(f"metrics.steps is {met.get('steps')}, the plan has {t} steps")
    travel = closed_travel(pos)
    rep = met.get("travel")
    if not isinstance(rep, (int, float)) or abs(rep - travel) > TOL * max(1.0, travel):
        problems.append(f"metrics.travel is {rep}, the positions give {travel:.6f}")
    return problems
