"""The machine's time constants fitted to a fire log: what ``coverplan calibrate`` does.

A fire log (:mod:`coverplan.io.read.firelog`) holds, on the controller's clock, when every head fired
and acknowledged, and where the joints were.  Grouped into steps (the firings of one servo
period), each step ``j`` gives two measured times:

* its drilling: from the firing to the last acknowledge (``done_j - t_j``): the hole's dwell;
* its gap: from the previous step's last acknowledge to its firing (``t_j - done_{j-1}``).

The gap is modelled as the synchronous time model of :func:`coverplan.kinematics.time_plan` has it
with a :class:`~coverplan.kinematics.spec.ControllerSpec`::

    gap_j = move(dx_j, dy_j; vx, ax, vy, ay) + [moved] (settle + move_s) + step_s + head_s * busy_j
            + [tool changed] tool_change + [bit stop] bit_change_s

with ``dx_j`` the largest head move and ``dy_j`` the table's, from the logged joints, and the move
a coordinated line (LinuxCNC's traverse) or the larger single-axis time, as the spec says.  The
dwell is the median drilling time (per tool when the tools differ).  The linear constants come
from least squares for the spec's speeds and accelerations; then the four limits are fitted too
(:func:`scipy.optimize.least_squares`, the linear constants re-solved at every trial): a limit the
log's moves do not determine (no move reaches the speed, say) keeps the spec's value, and the
result says which were checked.  ``settle`` keeps the spec's value (the program's own ``G4``): the
rest of what a moving step adds is ``move_s``.

:func:`predict` times steps with fitted constants; :func:`calibrate` fits on one part of the steps
and reports how well the fit predicts the held-out part (the sum of their durations).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from coverplan.exceptions import InputError
from coverplan.io.read.firelog import step_events
from coverplan.kinematics.spec import AxisLimits, ControllerSpec, MachineSpec

__all__ = ["Calibration", "calibrate", "predict", "log_steps", "spec_toml"]

_LIMITS = (("x", "vmax"), ("x", "amax"), ("y", "vmax"), ("y", "amax"))


@dataclass
class LogSteps:
    """The steps of one or more logs, as the fit uses them (arrays over steps; ``first``: a log's first step)."""

    t: np.ndarray
    done: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    busy: np.ndarray
    tool: np.ndarray
    tool_changed: np.ndarray
    bit_stop: np.ndarray
    first: np.ndarray

    def take(self, mask: np.ndarray) -> LogSteps:
        return LogSteps(*(getattr(self, f)[mask] for f in self.__dataclass_fields__))

    @property
    def drilling(self) -> np.ndarray:
        return self.done - self.t

    @property
    def gap(self) -> np.ndarray:
        """(S,) seconds from the previous step's last acknowledge to this firing (NaN at a log's first step)."""
        g = np.full(len(self.t), np.nan)
        g[1:] = self.t[1:] - self.done[:-1]
        g[self.first] = np.nan
        return g


def log_steps(logs, table_axis: str = "Y") -> LogSteps:
    """The steps of the fire logs ``logs`` (:class:`~coverplan.io.read.firelog.FireLog`), joined in order."""
    parts = []
    for log in logs:
        st = step_events(log)
        axes = st.joint_axes
        if table_axis not in axes:
            raise InputError(f"the fire log has no joint of the table axis {table_axis}")
        ti = axes.index(table_axis)
        hi = [i for i in range(len(axes)) if i != ti]
        d = np.abs(np.diff(st.joints, axis=0))
        dx = np.concatenate([[0.0], d[:, hi].max(axis=1) if hi else np.zeros(len(d))])
        dy = np.concatenate([[0.0], d[:, ti]])
        changed = np.concatenate([[False], st.tool[1:] != st.tool[:-1]])
        first = np.zeros(len(st.t), dtype=bool)
        first[0] = True
        parts.append((st.t, st.done, dx, dy, st.heads.sum(axis=1), st.tool, changed, st.bit_stop, first))
    return LogSteps(*(np.concatenate([p[i] for p in parts]) for i in range(9)))


def _moves(st: LogSteps, lim: np.ndarray, coordinated: bool) -> np.ndarray:
    """Move seconds of every step for the limits ``lim`` = (vx, ax, vy, ay) (trapezoids)."""
    vx, ax, vy, ay = lim
    dx, dy = st.dx, st.dy
    if coordinated:
        with np.errstate(divide="ignore"):
            v = np.minimum(np.where(dx > 0, vx / dx, np.inf), np.where(dy > 0, vy / dy, np.inf))
            a = np.minimum(np.where(dx > 0, ax / dx, np.inf), np.where(dy > 0, ay / dy, np.inf))
        moving = np.isfinite(v)
        v, a = np.where(moving, v, 1.0), np.where(moving, a, 1.0)
        t = np.where(a < v * v, 2.0 * np.sqrt(1.0 / a), 1.0 / v + v / a)
        return np.where(moving, t, 0.0)

    def tr(d, vm, am):
        return np.where(d <= 0, 0.0, np.where(d * am < vm * vm, 2.0 * np.sqrt(d / am), d / vm + vm / am))

    return np.maximum(tr(dx, vx, ax), tr(dy, vy, ay))


def _design(st: LogSteps) -> tuple[np.ndarray, list[str]]:
    """The linear part's columns (over steps with a gap) and their names; columns the log cannot fit are left out."""
    moved = (st.dx > 0) | (st.dy > 0)
    cols = {
        "step_s": np.ones(len(st.t)),
        "head_s": st.busy.astype(float),
        "moved_s": moved.astype(float),
        "tool_change": st.tool_changed.astype(float),
        "bit_change_s": st.bit_stop.astype(float),
    }
    ok = ~np.isnan(st.gap)
    names, mats = [], []
    for name, c in cols.items():
        v = c[ok]
        if name in ("tool_change", "bit_change_s") and not v.any():
            continue
        trial = np.column_stack([*mats, v]) if mats else v[:, None]
        if np.linalg.matrix_rank(trial) == trial.shape[1]:  # identifiable by this log
            names.append(name)
            mats.append(v)
    return np.column_stack(mats), names


def _solve_linear(st: LogSteps, lim, coordinated: bool):
    ok = ~np.isnan(st.gap)
    X, names = _design(st)
    y = st.gap[ok] - _moves(st, lim, coordinated)[ok]
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    return coef, names, y - X @ coef


@dataclass
class Calibration:
    """The fit: the fitted spec, its constants, and how well it predicts the held-out steps.

    Attributes
    ----------
    spec
        The fitted :class:`MachineSpec` (the given one with the fitted constants).
    constants
        ``{name: seconds}`` fitted (``step_s``, ``head_s``, ``move_s``, ``dwell``, ...).
    limits
        ``{"x.vmax": (given, fitted, checked), ...}``: checked is False where the log's moves do not
        determine the limit (the given value kept).
    fit_steps, held_steps
        Steps fitted on and held out.
    held_measured, held_predicted
        Seconds of the held-out steps (their gaps and drilling), measured and predicted.
    rms_gap
        Root mean square of the fit's gap residuals, s.
    """

    spec: MachineSpec
    constants: dict
    limits: dict
    fit_steps: int
    held_steps: int
    held_measured: float
    held_predicted: float
    rms_gap: float

    @property
    def held_error(self) -> float:
        """Relative error of the held-out prediction (predicted / measured - 1)."""
        return self.held_predicted / self.held_measured - 1.0 if self.held_measured > 0 else math.nan

    def summary(self) -> str:
        lines = [
            f"fitted on {self.fit_steps} steps: "
            + ", ".join(f"{k} {v * 1000:.3f} ms" for k, v in self.constants.items() if not isinstance(v, dict)),
        ]
        for k, (given, fitted, checked) in self.limits.items():
            if checked:
                lines.append(f"{k}: the log's moves give {fitted:.6g} (spec {given:.6g}, {fitted / given - 1:+.2%})")
            else:
                lines.append(f"{k}: not determined by the log's moves, kept {given:.6g}")
        if self.held_steps:
            lines.append(
                f"held out {self.held_steps} steps: measured {self.held_measured:.3f} s, predicted"
                f" {self.held_predicted:.3f} s ({self.held_error:+.2%}); gap rms {self.rms_gap * 1000:.2f} ms"
            )
        return "\n".join(lines)


def _dwell(st: LogSteps):
    """The median drilling seconds: one number, or per tool ``{T<n>: s}`` when the tools differ by over 1 %."""
    tools = np.unique(st.tool)
    med = {int(t): float(np.median(st.drilling[st.tool == t])) for t in tools}
    allm = float(np.median(st.drilling))
    if all(abs(v - allm) <= 0.01 * max(allm, 1e-9) for v in med.values()):
        return allm
    return {f"T{t:02d}": v for t, v in med.items()} | {"default": allm}


def _step_dwell(st: LogSteps, dwell) -> np.ndarray:
    if not isinstance(dwell, dict):
        return np.full(len(st.t), float(dwell))
    return np.array([dwell.get(f"T{int(t):02d}", dwell["default"]) for t in st.tool])


def predict(st: LogSteps, spec: MachineSpec) -> np.ndarray:
    """(S,) predicted seconds of every step (its gap, NaN-free: 0 at a log's first step, plus its drilling)."""
    ctl = spec.controller or ControllerSpec()
    lim = np.array([spec.x.vmax, spec.x.amax, spec.y.vmax, spec.y.amax])
    moved = (st.dx > 0) | (st.dy > 0)
    gap = (
        _moves(st, lim, ctl.coordinated)
        + moved * (spec.settle + ctl.move_s)
        + ctl.step_s
        + ctl.head_s * st.busy
        + st.tool_changed * spec.tool_change
        + st.bit_stop * spec.bit_change_s
    )
    gap = np.where(st.first, 0.0, gap)
    dwell = spec.dwell if not isinstance(spec.dwell, dict) else spec.dwell
    return gap + _step_dwell(st, dwell)


def _fit(st: LogSteps, spec: MachineSpec) -> tuple[MachineSpec, dict, dict, float]:
    # lazy: scipy loads only where its trees or solvers are needed
    from scipy.optimize import least_squares

    ctl = spec.controller or ControllerSpec(coordinated=True)
    given = np.array([spec.x.vmax, spec.x.amax, spec.y.vmax, spec.y.amax])

    def resid(logp):
        return _solve_linear(st, given * np.exp(logp), ctl.coordinated)[2]

    base = resid(np.zeros(4))
    fitted = given.copy()
    checked = np.zeros(4, dtype=bool)
    if len(base) > 8:
        res = least_squares(resid, np.zeros(4), method="trf", x_scale=0.1, bounds=(-3.0, 3.0))
        # a limit is determined where moving it changes the residuals: its column of the Jacobian
        J = res.jac
        live = np.linalg.norm(J, axis=0) > 1e-9 * max(1.0, float(np.linalg.norm(J)))
        noise = max(float(np.sqrt(np.mean(res.fun**2))), 1e-6)
        se = np.full(4, np.inf)
        if live.any():
            Jl = J[:, live]
            try:
                se[live] = np.sqrt(np.maximum(np.diag(np.linalg.inv(Jl.T @ Jl)), 0.0)) * noise
            except np.linalg.LinAlgError:
                pass
        checked = live & (se < 0.01)  # the log determines it to 1 % (one standard error)
        fitted = np.where(checked, given * np.exp(res.x), given)
    coef, names, r = _solve_linear(st, fitted, ctl.coordinated)
    c = dict(zip(names, (float(v) for v in coef), strict=True))
    moved_s = c.get("moved_s", spec.settle + ctl.move_s)
    settle = spec.settle if moved_s >= spec.settle else max(moved_s, 0.0)
    new_ctl = replace(
        ctl,
        step_s=max(c.get("step_s", 0.0), 0.0),
        head_s=max(c.get("head_s", 0.0), 0.0),
        move_s=max(moved_s - settle, 0.0),
    )
    dwell = _dwell(st)
    x = AxisLimits(fitted[0], fitted[1], spec.x.jerk)
    y = AxisLimits(fitted[2], fitted[3], spec.y.jerk)
    fitted_spec = replace(
        spec,
        x=x,
        y=y,
        settle=settle,
        dwell=dwell,
        tool_change=max(c.get("tool_change", spec.tool_change), 0.0),
        bit_change_s=max(c.get("bit_change_s", spec.bit_change_s), 0.0),
        controller=new_ctl,
    )
    constants = {
        "step_s": new_ctl.step_s,
        "head_s": new_ctl.head_s,
        "move_s": new_ctl.move_s,
        "settle": settle,
        "dwell": dwell,
    }
    if "tool_change" in c:
        constants["tool_change"] = fitted_spec.tool_change
    if "bit_change_s" in c:
        constants["bit_change_s"] = fitted_spec.bit_change_s
    limits = {
        f"{a}.{n}": (float(g), float(f), bool(ch))
        for (a, n), g, f, ch in zip(_LIMITS, given, fitted, checked, strict=True)
    }
    return fitted_spec, constants, limits, float(np.sqrt(np.mean(r**2))) if len(r) else 0.0


def calibrate(logs, spec: MachineSpec, *, hold_out: float = 0.3) -> Calibration:
    """Fit ``spec``'s time constants to fire logs and predict held-out steps.

    Parameters
    ----------
    logs
        :class:`~coverplan.io.read.firelog.FireLog` list.  With two or more, the last is held out
        (fitted on the others); with one, its last ``hold_out`` share of steps.
    spec
        The machine the logs were run on (its limits start the fit; settle, jerk and geometry kept).
    hold_out
        Share of a single log's steps held out (0 <= hold_out < 1; 0: none).

    Raises
    ------
    InputError
        Too few steps to fit, or a bad ``hold_out``.
    """
    if not (0.0 <= hold_out < 1.0):
        raise InputError(f"--hold-out must be at least 0 and below 1, got {hold_out!r}")
    st = log_steps(logs)
    n = len(st.t)
    held = np.zeros(n, dtype=bool)
    if len(logs) > 1:
        start = int(np.flatnonzero(st.first)[-1])
        held[start:] = True
    elif hold_out > 0:
        held[n - int(round(n * hold_out)) :] = True
    fit_part = st.take(~held)
    if int((~np.isnan(fit_part.gap)).sum()) < 8:
        raise InputError(f"the fire log has {int((~held).sum())} steps to fit; at least 9 are needed")
    fitted, constants, limits, rms = _fit(fit_part, spec)
    held_measured = held_predicted = 0.0
    if held.any():
        hp = st.take(held)
        hp.first[0] = True  # the held part is timed from its first firing, like a makespan
        pred = predict(hp, fitted)
        held_measured = float(hp.done[-1] - hp.t[0])
        held_predicted = float(pred.sum())
    return Calibration(
        fitted, constants, limits, int((~held).sum()), int(held.sum()), held_measured, held_predicted, rms
    )


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    return '"' + str(v).replace("\\", "\\\\").replace('"', '\\"') + '"'


def spec_toml(spec: MachineSpec, comment: str = "") -> str:
    """``spec`` as a machine TOML (:func:`coverplan.kinematics.load_machine_spec` reads it back equal)."""
    out = [f"# {ln}" for ln in comment.splitlines()] if comment else []
    m = {"name": spec.name, "description": spec.description}
    if spec.heads is not None:
        m["robots"] = spec.heads
    if spec.delta is not None:
        m["delta"] = spec.delta
    if spec.s_min is not None:
        m["s_min"] = spec.s_min
    out.append("[machine]")
    out += [f"{k} = {_toml_value(v)}" for k, v in m.items()]
    for name, ax in (("x", spec.x), ("y", spec.y)):
        out.append(f"\n[{name}]")
        out += [f"vmax = {_toml_value(ax.vmax)}", f"amax = {_toml_value(ax.amax)}"]
        if ax.jerk is not None:
            out.append(f"jerk = {_toml_value(ax.jerk)}")
    out.append("\n[process]")
    for k in ("settle", "dwell", "tool_change", "bit_change_s"):
        out.append(f"{k} = {_toml_value(getattr(spec, k))}")
    if spec.controller is not None:
        out.append("\n[controller]")
        c = spec.controller
        for k in ControllerSpec.__dataclass_fields__:
            out.append(f"{k} = {_toml_value(getattr(c, k))}")
    return "\n".join(out) + "\n"
