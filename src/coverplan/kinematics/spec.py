"""The machine: axis limits and process times, from TOML files and the presets.

A :class:`MachineSpec` holds the limits of the heads' axis (x, the gantry)
and the table's (y), the settle, dwell and tool-change seconds and,
optionally, the geometry (K, ``delta``, ``s_min``).  It is read from a TOML
file (:func:`load_machine_spec`) or taken from the presets under
``coverplan/data/machines/`` (:func:`preset`); :func:`point_dwell` resolves
the dwell of every point.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import tomllib

from coverplan.exceptions import InputError
from coverplan.io.read.text import read_option_text
from coverplan.machine import Machine

PRESETS = ("laser", "mechanical")
TOL = 1e-6  # mm, as the contract


#: Accepted range of an axis limit (mm/s, mm/s^2, mm/s^3): outside it a move time over- or underflows.
AXIS_RANGE = (1e-6, 1e15)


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
            if not AXIS_RANGE[0] <= v <= AXIS_RANGE[1]:  # move times stay finite numbers
                raise InputError(f"{name} must be between {AXIS_RANGE[0]:g} and {AXIS_RANGE[1]:g}, got {v!r}")
            object.__setattr__(self, name, v)


@dataclass(frozen=True)
class ControllerSpec:
    """What the controller adds to the motion: LinuxCNC running the synchronised program.

    Measured on LinuxCNC's trajectory planner (``benchmarks/bench_linuxcnc.py``); fitted to a
    machine's own fire log by ``coverplan calibrate``.

    Parameters
    ----------
    step_s
        Seconds every step adds (after the first): the handshake around the firing (the task
        cycles of the ``M66`` waits, the ``go`` output on and off).
    head_s
        Seconds each busy head of a step adds (its acknowledge waits).
    move_s
        Seconds each step with a traverse adds (the trajectory planner's start and stop).
    coordinated
        Time a move as one coordinated line, as LinuxCNC's planner does: all axes start and end
        together, the path's speed and acceleration limited by whichever axis is tightest for
        each (``t = trapezoid(1, min v_i/d_i, min a_i/d_i)``); False: the larger of the table's
        and the heads' own rest-to-rest times.
    servo_period, task_cycle
        The controller's periods (s): written into the sample configuration's INI.
    ack_timeout
        Seconds a head may take beyond its hole's drilling seconds before the program stops.
    """

    step_s: float = 0.0
    head_s: float = 0.0
    move_s: float = 0.0
    coordinated: bool = False
    servo_period: float = 0.001
    task_cycle: float = 0.001
    ack_timeout: float = 5.0

    def __post_init__(self) -> None:
        for name in ("step_s", "head_s", "move_s"):
            object.__setattr__(self, name, _nonneg(f"controller.{name}", getattr(self, name)))
        for name in ("servo_period", "task_cycle", "ack_timeout"):
            v = _nonneg(f"controller.{name}", getattr(self, name))
            if v <= 0:
                raise InputError(f"controller.{name} must be a number of seconds > 0, got {v!r}")
            object.__setattr__(self, name, v)
        if not isinstance(self.coordinated, (bool, np.bool_)):
            raise InputError(f"controller.coordinated must be true or false, got {self.coordinated!r}")
        object.__setattr__(self, "coordinated", bool(self.coordinated))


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
        to :func:`~coverplan.kinematics.time_plan` instead and wins over this.
    tool_change
        Seconds for a head to change its tool (>= 0).
    bit_change_s
        Seconds of the machine stop in which heads get a fresh bit of the
        same size (a worn bit replaced, see :mod:`coverplan.drill.bits`);
        heads changing at one step share one stop (>= 0).
    delta, s_min
        Footprint half-side and least centre spacing, mm; None = take them
        from the plan's machine.
    heads
        K, or None (take it from the plan / the command line).
    name, description
        Free text.
    controller
        :class:`ControllerSpec`: what the controller adds to every step, or None (nothing).
    """

    x: AxisLimits
    y: AxisLimits
    settle: float = 0.0
    dwell: float | dict = 0.0
    tool_change: float = 0.0
    bit_change_s: float = 0.0
    delta: float | None = None
    s_min: float | None = None
    heads: int | None = None
    name: str = ""
    description: str = ""
    controller: ControllerSpec | None = None

    def __post_init__(self) -> None:
        for name in ("settle", "tool_change", "bit_change_s"):
            object.__setattr__(self, name, _nonneg(name, getattr(self, name)))
        if isinstance(self.dwell, dict):
            object.__setattr__(self, "dwell", {str(k): _nonneg(f"dwell.{k}", v) for k, v in self.dwell.items()})
        else:
            object.__setattr__(self, "dwell", _nonneg("dwell", self.dwell))
        r = self.heads
        if r is not None and (isinstance(r, bool) or not isinstance(r, (int, np.integer)) or r < 1):
            raise InputError(f"robots must be a whole number >= 1, got {r!r}")
        if self.delta is not None or self.s_min is not None or self.heads is not None:
            m = Machine(
                self.heads or 1, 8.0 if self.delta is None else self.delta, 96.0 if self.s_min is None else self.s_min
            )
            if self.delta is not None:
                object.__setattr__(self, "delta", m.delta)
            if self.s_min is not None:
                object.__setattr__(self, "s_min", m.s_min)
            if self.heads is not None:
                object.__setattr__(self, "heads", m.heads)

    def machine(self, heads: int | None = None, base: Machine | None = None) -> Machine:
        """The :class:`Machine` geometry: this spec's values over ``base`` (or the defaults)."""
        base = base or Machine()
        k = heads if heads is not None else (self.heads if self.heads is not None else base.heads)
        return Machine(
            k,
            base.delta if self.delta is None else self.delta,
            base.s_min if self.s_min is None else self.s_min,
            base.y_rule,
        )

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
    "process": ("settle", "dwell", "tool_change", "bit_change_s"),
    "controller": ("step_s", "head_s", "move_s", "coordinated", "servo_period", "task_cycle", "ack_timeout"),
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
            raise InputError(
                f"{where}: missing section [{ax}] (the {'heads' if ax == 'x' else 'table'} axis: vmax, amax)"
            )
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
        raise InputError(
            f"{where}: process.dwell must be seconds or a table {{T01 = 0.1, default = 0.2}}, got {dwell!r}"
        )
    for k in ("name", "description"):
        if k in m and not isinstance(m[k], str):
            raise InputError(f"{where}: machine.{k} must be a string")
    controller = None
    if "controller" in d:
        try:
            controller = ControllerSpec(**d["controller"])
        except (InputError, TypeError) as e:
            raise InputError(f"{where}: [controller] {e}") from None
    try:
        return MachineSpec(
            x=axes["x"],
            y=axes["y"],
            settle=p.get("settle", 0.0),
            dwell=dwell,
            tool_change=p.get("tool_change", 0.0),
            bit_change_s=p.get("bit_change_s", 0.0),
            delta=m.get("delta"),
            s_min=m.get("s_min"),
            heads=m.get("robots"),
            name=m.get("name", ""),
            description=m.get("description", ""),
            controller=controller,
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
        bit_change_s = 6.0   # s per stop that gives heads a fresh bit of the same size
        [controller]         # optional: what the controller adds (ControllerSpec)
        step_s = 0.004       # s per step (the handshake around the firing)
        head_s = 0.002       # s per busy head of a step
        move_s = 0.001       # s per step with a traverse
        coordinated = true   # moves as LinuxCNC's coordinated lines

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
    text = read_option_text(path, "machine file")  # a regular file, bounded: a FIFO or /dev/zero is one line
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{path}: invalid TOML: {e}") from None
    return _spec_from_dict(d, str(path))


def preset(name: str) -> MachineSpec:
    """One of the documented presets, ``"laser"`` or ``"mechanical"``.

    Their numbers are *assumptions* for plausible machines, stated in the
    TOML files under ``coverplan/data/machines/``.

    Parameters
    ----------
    name
        ``"laser"`` or ``"mechanical"`` (:data:`PRESETS`).

    Returns
    -------
    MachineSpec

    Raises
    ------
    InputError
        An unknown name.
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
    """What ``--kinematics`` means: a preset name, else a TOML file path.

    Parameters
    ----------
    arg
        A preset name (unless a file of that name exists) or the path of a
        TOML file (see :func:`load_machine_spec`).

    Returns
    -------
    MachineSpec
    """
    if isinstance(arg, str) and arg in PRESETS and not Path(arg).exists():
        return preset(arg)
    return load_machine_spec(arg)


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

    Returns
    -------
    numpy.ndarray
        (N,) seconds.

    Raises
    ------
    InputError
        A negative or non-finite dwell, a tool without an entry in a dwell
        table that has no ``"default"``.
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
