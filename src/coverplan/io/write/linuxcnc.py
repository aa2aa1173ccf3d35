"""The sample LinuxCNC configuration of the synchronised program, and the I/O words both share.

The program (:mod:`coverplan.io.write.gcode`) and this configuration agree on
one map of LinuxCNC's I/O words: per head ``r`` its arm bit, offsets and
drilling seconds (``motion.digital-out``/``analog-out``), its acknowledge
(``motion.digital-in``), the shared *go* output and the combined "all drilled" /
"any acknowledge still high" inputs (:func:`arm_output`, :func:`go_output`, ...).
:func:`linuxcnc_config` writes ``coverplan.ini`` (the axes' and joints' limits of
the machine spec the plan was timed on), ``coverplan.hal`` (the machine's nets),
``heads-sim.hal`` (the simulated joints and heads), ``logger.hal`` and
``fire-log.sh`` (the fire log) and ``tool.tbl``.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from coverplan.exceptions import InputError
from coverplan.io.read.firelog import HEADER, MAX_LOG_HEADS, flag_signals, log_columns
from coverplan.io.read.pointset import PointSet
from coverplan.io.write.heads import tool_codes
from coverplan.kinematics.spec import ControllerSpec

__all__ = [
    "ACK_TIMEOUT",
    "DEFAULT_HEAD_AXES",
    "FIRE_LOG",
    "TABLE_AXIS",
    "ack_input",
    "all_input",
    "any_input",
    "arm_output",
    "bit_ack_input",
    "bit_output",
    "drill_output",
    "dx_output",
    "dy_output",
    "go_output",
    "head_axes",
    "linuxcnc_config",
    "linuxcnc_config_folder",
    "linuxcnc_config_names",
]


#: Axis letter of each head, left to right (heads 5..7 on the angular A, B, C: mm programs only).
DEFAULT_HEAD_AXES = ("X", "U", "V", "W", "Z", "A", "B", "C")
#: The table's axis.
TABLE_AXIS = "Y"
#: The fire log the sample configuration's logger writes, in the configuration's folder.
FIRE_LOG = "fire.log"
_ANGULAR = ("A", "B", "C")
_ALL = "XYZABCUVW"
INCH = 25.4
#: Seconds a head may take beyond its hole's drilling seconds before the program stops (no spec given).
ACK_TIMEOUT = 5.0


def arm_output(r: int) -> int:
    """``motion.digital-out`` of head r's arm bit (set while head r has a hole in the step)."""
    return r


def go_output(k: int) -> int:
    """``motion.digital-out`` that fires every armed head at once (after the K arm bits)."""
    return k


def bit_output(r: int, k: int) -> int:
    """``motion.digital-out`` that asks head r for a fresh bit of its size."""
    return k + 1 + r


def ack_input(r: int) -> int:
    """``motion.digital-in`` of head r's acknowledge: high once it has drilled its hole."""
    return r


def bit_ack_input(r: int, k: int) -> int:
    """``motion.digital-in`` of head r's bit changer: high once the fresh bit is in."""
    return k + r


def all_input(k: int) -> int:
    """``motion.digital-in`` high while every armed head has acknowledged (HAL: AND of drilled or idle)."""
    return 2 * k


def any_input(k: int) -> int:
    """``motion.digital-in`` high while any head's acknowledge is high (HAL: OR of drilled)."""
    return 2 * k + 1


def dx_output(r: int) -> int:
    """``motion.analog-out`` of head r's x offset in its footprint (program units)."""
    return 3 * r


def dy_output(r: int) -> int:
    """``motion.analog-out`` of head r's y offset in its footprint (program units)."""
    return 3 * r + 1


def drill_output(r: int) -> int:
    """``motion.analog-out`` of the drilling seconds of head r's hole (the simulated head's delay)."""
    return 3 * r + 2


def head_axes(k: int, axes=None, *, units: str = "mm") -> tuple[str, ...]:
    """Axis letters of the K heads, checked.

    Parameters
    ----------
    k
        Number of heads.
    axes
        Letters (a string ``"XUVW"`` or a sequence); default
        :data:`DEFAULT_HEAD_AXES`.
    units
        ``"mm"`` or ``"inch"``: angular axes carry heads in mm programs only.

    Raises
    ------
    InputError
        Too few or repeated letters, the table's ``Y`` among them, a letter
        LinuxCNC does not have, or an angular axis in an inch program.
    """
    letters = tuple(DEFAULT_HEAD_AXES if axes is None else (list(axes) if isinstance(axes, str) else axes))
    letters = tuple(str(a).strip().upper() for a in letters if str(a).strip() not in ("", ","))
    if k > len(letters):
        raise InputError(
            f"{k} heads need {k} axis letters, got {len(letters)} ({''.join(letters)});"
            f" LinuxCNC has nine axes, the table takes Y"
        )
    letters = letters[:k]
    bad = [a for a in letters if a not in _ALL or a == TABLE_AXIS]
    if bad:
        raise InputError(f"head axis {bad[0]!r} is not one of X, Z, A, B, C, U, V, W (Y is the table)")
    if len(set(letters)) != len(letters):
        raise InputError(f"head axes must differ, got {''.join(letters)}")
    if units == "inch":
        ang = [a for a in letters if a in _ANGULAR]
        if ang:
            raise InputError(
                f"heads on the angular axes {', '.join(ang)} need a mm program (LinuxCNC converts"
                " no units on A, B, C); write it in mm or give linear axes"
            )
    return letters


def _axis_limits(spec, units: str) -> tuple[tuple[float, float], tuple[float, float], list[str]]:
    """(vmax, amax) of the heads' axes and of the table in program units, and what LinuxCNC cannot hold."""
    scale = 1.0 if units == "mm" else 1.0 / INCH
    if spec is None:
        v, a = (500.0, 3000.0) if units == "mm" else (20.0, 120.0)
        return (v, a), (v, a), ["no machine kinematics were given: these limits are placeholders, not the machine's"]
    notes = []
    for name, ax in (("x (heads)", spec.x), ("y (table)", spec.y)):
        if ax.jerk is not None:
            notes.append(
                f"the {name} jerk limit {ax.jerk:g} mm/s^3 is not expressed: LinuxCNC's trajectory planner"
                " moves with trapezoidal profiles (infinite jerk), so its moves are shorter than the spec's"
            )
    return (
        (spec.x.vmax * scale, spec.x.amax * scale),
        (spec.y.vmax * scale, spec.y.amax * scale),
        notes,
    )


def _num(v: float) -> str:
    """An INI number: 12 significant digits, read back equal to the spec's within 1e-11."""
    return f"{v:.12g}"


def _ini(name: str, k: int, letters, units: str, program_dir: str, spec=None) -> str:

    coords = [TABLE_AXIS] + list(letters)
    order = [a for a in _ALL if a in coords]
    lin = "mm" if units == "mm" else "inch"
    (hv, ha), (tv, ta), notes = _axis_limits(spec, units)
    ctl = getattr(spec, "controller", None) or ControllerSpec()
    # a coordinated G0's path speed is at most the root sum square of the XYZ axes' speeds: never the cap
    xyz = [a for a in order if a in "XYZ"]
    cap = math.sqrt(sum((tv if a == TABLE_AXIS else hv) ** 2 for a in xyz)) * 1.01 if xyz else max(hv, tv)
    src = "none" if spec is None else (spec.name or "a machine TOML")
    lines = [
        "# LinuxCNC configuration for a coverplan multi-head drilling machine (a simulated sample:",
        "# coverplan.hal is the machine (motion, the heads' I/O, tool changes); heads-sim.hal simulates",
        "# the heads and the joints: a real machine replaces it with the nets to its drives and heads;",
        f"# logger.hal writes every firing and acknowledge to {FIRE_LOG} (coverplan calibrate reads it))",
        f"# axis and joint limits: the machine kinematics {src!r} the plan was timed with",
        "# (x: every head's axis, y: the table), in program units",
    ]
    lines += [f"# NOT EXPRESSED: {n}" for n in notes]
    if spec is not None:
        lines.append("# the heads are one spec for all (per-head differences cannot be given to the planner)")
    lines += [
        "[EMC]",
        f"MACHINE = coverplan-{k}-heads",
        "VERSION = 1.1",
        "DEBUG = 0",
        "[DISPLAY]",
        "DISPLAY = axis",
        f"PROGRAM_PREFIX = {program_dir}",
        f"OPEN_FILE = {program_dir}/{name}",
        "POSITION_OFFSET = RELATIVE",
        "POSITION_FEEDBACK = ACTUAL",
        "[TASK]",
        "TASK = milltask",
        "# the task cycle: every wait of the handshake (M66) is polled at this period",
        f"CYCLE_TIME = {_num(ctl.task_cycle)}",
        "[RS274NGC]",
        "PARAMETER_FILE = linuxcnc.var",
        "RS274NGC_STARTUP_CODE = " + ("G21" if units == "mm" else "G20") + " G90 G17 G94 G40 G49 G54 G61",
        "[EMCMOT]",
        "EMCMOT = motmod",
        f"SERVO_PERIOD = {int(round(ctl.servo_period * 1e9))}",
        "[EMCIO]",
        "EMCIO = io",  # named: without it LinuxCNC 2.9's task never leaves E-stop (found running it)
        "# the tool changer's handshake (M6) is polled at this period",
        f"CYCLE_TIME = {_num(ctl.task_cycle)}",
        "TOOL_TABLE = tool.tbl",
        "[HAL]",
        "HALUI = halui",
        "HALFILE = coverplan.hal",
        "HALFILE = heads-sim.hal",
        "HALFILE = logger.hal",
        "[KINS]",
        f"JOINTS = {len(order)}",
        f"KINEMATICS = trivkins coordinates={''.join(order)}",
        "[TRAJ]",
        f"COORDINATES = {' '.join(order)}",
        f"LINEAR_UNITS = {lin}",
        "ANGULAR_UNITS = degree",
        f"DEFAULT_LINEAR_VELOCITY = {_num(min(hv, tv))}",
        "# above any coordinated traverse's path speed: the axes' own limits set every move",
        f"MAX_LINEAR_VELOCITY = {_num(math.ceil(cap))}",
    ]
    for j, a in enumerate(order):
        role = "table" if a == TABLE_AXIS else f"head {list(letters).index(a)}"
        lo, hi = (-2000.0, 2000.0) if units == "mm" else (-80.0, 80.0)
        vel, acc = (tv, ta) if a == TABLE_AXIS else (hv, ha)
        lines += [
            f"[AXIS_{a}]",
            f"# {role}",
            f"MIN_LIMIT = {lo:g}",
            f"MAX_LIMIT = {hi:g}",
            f"MAX_VELOCITY = {_num(vel)}",
            f"MAX_ACCELERATION = {_num(acc)}",
            f"[JOINT_{j}]",
            "TYPE = ANGULAR" if a in _ANGULAR else "TYPE = LINEAR",
            f"MIN_LIMIT = {lo:g}",
            f"MAX_LIMIT = {hi:g}",
            f"MAX_VELOCITY = {_num(vel)}",
            f"MAX_ACCELERATION = {_num(acc)}",
            "HOME_SEQUENCE = 0",
            "HOME = 0",
            "HOME_OFFSET = 0",
        ]
    return "\n".join(lines) + "\n"


def _log_groups(k: int) -> list[int]:
    """Inputs of each of the logger's OR gates (``logic`` takes at most 16): 4 signals a head."""
    n = 4 * k if k <= MAX_LOG_HEADS else 0
    return [min(16, n - i) for i in range(0, n, 16)]


def _hal(k: int, letters, n_joints: int) -> str:
    go = go_output(k)
    ng = len(_log_groups(k))
    lines = [
        "# coverplan machine HAL: motion with the heads' I/O, the firing gates, tool changes.",
        "# Per head r (the nets a real machine wires to its heads):",
        "#   head<r>-dx, head<r>-dy   motion.analog-out  3r, 3r+1: the hole's offset in the footprint",
        "#                            (program units; to the head's x/y fine stage)",
        "#   head<r>-drill-s          motion.analog-out  3r+2: the hole's drilling seconds (the simulated",
        "#                            head's delay; a real head may ignore it)",
        f"#   head<r>-fire             arm (motion.digital-out r) AND go (motion.digital-out {go}): to the",
        "#                            head's plunge drive: all armed heads of a step fire in one servo period",
        "#   head<r>-drilled          motion.digital-in  r: the head's acknowledge (high once its hole is",
        "#                            drilled, low again after fire drops); the program waits for it",
        f"#   head<r>-bit-change       motion.digital-out {k + 1}+r: to the head's bit changer",
        f"#   head<r>-bit-changed      motion.digital-in  {k}+r: the changer's acknowledge",
        f"# and, made here from them: all-drilled (motion.digital-in {all_input(k)}: every armed head has",
        f"# acknowledged) and any-drilled (motion.digital-in {any_input(k)}: some acknowledge is still high),",
        "# the two inputs the program waits on at every step",
        "#   tool-change / tool-changed: iocontrol's M6 handshake, to the tool changer of every head",
        "loadrt [KINS]KINEMATICS",
        "loadrt [EMCMOT]EMCMOT servo_period_nsec=[EMCMOT]SERVO_PERIOD num_joints=[KINS]JOINTS"
        f" num_dio={2 * k + 2} num_aio={3 * k}",
        f"loadrt and2 names={','.join(f'head{r}-gate' for r in range(k))}",
        f"loadrt not names={','.join(f'head{r}-idle' for r in range(k))}",
        # one loadrt a component: the logger's (logger.hal) instances are loaded here too
        f"loadrt or2 names={','.join([f'head{r}-done' for r in range(k)] + ['log-or'])}",
        f"loadrt logic names={','.join(['all-drilled', 'any-drilled'] + [f'log-any{g}' for g in range(ng)])}"
        f" personality={','.join(hex(p) for p in [0x100 + k, 0x200 + k] + [0x200 + n for n in _log_groups(k)])}",
        "addf motion-command-handler servo-thread",
        "addf motion-controller servo-thread",
    ]
    for r in range(k):
        lines += [
            f"addf head{r}-gate servo-thread",
            f"addf head{r}-idle servo-thread",
            f"addf head{r}-done servo-thread",
        ]
    lines += ["addf all-drilled servo-thread", "addf any-drilled servo-thread"]
    lines.append(f"net go motion.digital-out-{go:02d}")
    for r in range(k):
        lines += [
            f"net head{r}-dx motion.analog-out-{dx_output(r):02d}",
            f"net head{r}-dy motion.analog-out-{dy_output(r):02d}",
            f"net head{r}-drill-s motion.analog-out-{drill_output(r):02d}",
            f"net head{r}-arm motion.digital-out-{arm_output(r):02d} => head{r}-gate.in0",
            f"net go => head{r}-gate.in1",
            f"net head{r}-fire head{r}-gate.out",
            f"net head{r}-drilled => motion.digital-in-{ack_input(r):02d} head{r}-done.in1 any-drilled.in-{r:02d}",
            f"net head{r}-arm => head{r}-idle.in",
            f"net head{r}-idle head{r}-idle.out => head{r}-done.in0",
            f"net head{r}-done head{r}-done.out => all-drilled.in-{r:02d}",
            f"net head{r}-bit-change motion.digital-out-{bit_output(r, k):02d}",
            f"net head{r}-bit-changed => motion.digital-in-{bit_ack_input(r, k):02d}",
        ]
    lines += [
        f"net all-drilled all-drilled.and => motion.digital-in-{all_input(k):02d}",
        f"net any-drilled any-drilled.or => motion.digital-in-{any_input(k):02d}",
        "net estop-loop iocontrol.0.user-enable-out => iocontrol.0.emc-enable-in",
        "net tool-prep-loop iocontrol.0.tool-prepare => iocontrol.0.tool-prepared",
        "net tool-change iocontrol.0.tool-change",
        "net tool-changed => iocontrol.0.tool-changed",
    ]
    return "\n".join(lines) + "\n"


def _heads_sim_hal(k: int, n_joints: int, spec) -> str:
    """Simulated joints (position loopback) and heads: the acknowledge follows fire after the drilling seconds."""
    tool_s = float(spec.tool_change) if spec is not None else 0.0
    bit_s = float(spec.bit_change_s) if spec is not None else 0.0
    names = [f"head{r}-sim" for r in range(k)] + [f"head{r}-bit-sim" for r in range(k)] + ["tool-sim"]
    lines = [
        "# coverplan simulated machine: a real machine replaces this file with its drives and heads",
        "# (the nets of coverplan.hal). Joints: position loopback. Head r: a timedelay whose output",
        "# (head<r>-drilled) follows head<r>-fire after head<r>-drill-s seconds and drops with it; its",
        f"# bit changer after {bit_s:g} s (the spec's bit_change_s), the tool changer after {tool_s:g} s.",
    ]
    lines += [f"net j{j}-pos joint.{j}.motor-pos-cmd => joint.{j}.motor-pos-fb" for j in range(n_joints)]
    lines.append(f"loadrt timedelay names={','.join(names)}")
    lines += [f"addf {n} servo-thread" for n in names]
    for r in range(k):
        lines += [
            f"net head{r}-fire => head{r}-sim.in",
            f"net head{r}-drill-s => head{r}-sim.on-delay",
            f"setp head{r}-sim.off-delay 0",
            f"net head{r}-drilled head{r}-sim.out",
            f"net head{r}-bit-change => head{r}-bit-sim.in",
            f"setp head{r}-bit-sim.on-delay {_num(bit_s)}",
            f"setp head{r}-bit-sim.off-delay 0",
            f"net head{r}-bit-changed head{r}-bit-sim.out",
        ]
    lines += [
        "net tool-change => tool-sim.in",
        f"setp tool-sim.on-delay {_num(tool_s)}",
        "setp tool-sim.off-delay 0",
        "net tool-changed tool-sim.out",
    ]
    return "\n".join(lines) + "\n"


def _logger_hal(k: int, letters, n_joints: int) -> str:
    """The fire log: a sampler row (controller clock, I/O, joints) at every edge of a fire or acknowledge."""
    if k > MAX_LOG_HEADS:
        return (
            f"# coverplan fire log: the logger takes at most {MAX_LOG_HEADS} heads (the sampler's 20 columns);\n"
            f"# this machine has {k}: no fire log\n"
        )
    cols = log_columns(k, letters)
    watched = [sig for _, sig in flag_signals(k)]
    edges = [f"log-edge{i}" for i in range(len(watched))]
    groups = [edges[i : i + 16] for i in range(0, len(edges), 16)]  # logic takes at most 16 inputs
    cfg = "".join("f" if c.kind == "float" else ("s" if c.kind == "s32" else "b") for c in cols)
    lines = [
        f"# coverplan fire log: one row to {FIRE_LOG} whenever a head's fire, acknowledge, bit change or",
        "# bit-changed signal changes, with the controller's clock (servo periods, in seconds) and the",
        "# joints' positions; the format is documented in coverplan.io.read.firelog (coverplan calibrate reads it)",
        "loadrt integ names=log-clock",
        f"loadrt edge names={','.join(edges)}",
        f"loadrt weighted_sum wsum_sizes={','.join(str(len(g)) for g in groups)}",
        "# log-any<g> (logic) and log-or (or2) are loaded by coverplan.hal (one loadrt a component)",
        f"loadrt sampler depth=16000 cfg={cfg}",
        "addf log-clock servo-thread",
        "addf process_wsums servo-thread",
    ]
    lines += [f"addf {e} servo-thread" for e in edges]
    lines += [f"addf log-any{g} servo-thread" for g in range(len(groups))]
    if len(groups) > 1:
        lines += ["addf log-or servo-thread"]
    lines.append("addf sampler.0 servo-thread")
    lines.append("setp log-clock.in 1")
    for i, (sig, e) in enumerate(zip(watched, edges, strict=True)):
        g, j = divmod(i, 16)
        lines += [
            f"setp {e}.both 1",
            f"net {sig} => {e}.in wsum.{g}.bit.{j}.in",
            f"net log-e{i} {e}.out => log-any{g}.in-{j:02d}",
        ]
    if len(groups) > 1:
        lines += [
            "net log-g0 log-any0.or => log-or.in0",
            "net log-g1 log-any1.or => log-or.in1",
            "net log-sample log-or.out => sampler.0.enable",
        ]
    else:
        lines.append("net log-sample log-any0.or => sampler.0.enable")
    for i, c in enumerate(cols):
        lines.append(f"net {c.signal} {c.pin or ''} => sampler.0.pin.{i}".replace("  ", " "))
    lines.append("loadusr sh fire-log.sh")
    return "\n".join(lines) + "\n"


def _logger_script(k: int, letters) -> str:
    """``fire-log.sh``: the log's header line, then halsampler's rows."""
    header = " ".join(["sample"] + [c.name for c in log_columns(k, letters)])
    return (
        "#!/bin/sh\n"
        "# started by logger.hal: the fire log's header, then every row of the sampler (coverplan.io.read.firelog)\n"
        f'echo "{HEADER} {header}" > {FIRE_LOG}\n'
        f"exec halsampler -t >> {FIRE_LOG}\n"
    )


def _tool_table(points) -> str:
    lines = []
    if isinstance(points, PointSet) and points.tools:
        for n, t in zip(tool_codes(points.tools), points.tools, strict=True):
            d = t.get("diameter")
            dd = f" D{d:.4f}" if d is not None else ""
            lines.append(f"T{n} P{n}{dd} ;{t.get('name', '')}")
    if not lines:
        lines.append("T1 P1 ;drill")
    return "\n".join(lines) + "\n"


def linuxcnc_config_folder(program) -> Path:
    """The folder of the sample LinuxCNC configuration beside the G-code ``program``."""
    p = Path(os.fspath(program))
    return p.parent / f"{p.stem}-linuxcnc"


def linuxcnc_config_names(heads: int) -> list[str]:
    """The names of the files :func:`linuxcnc_config` makes for ``heads`` heads."""
    return ["coverplan.ini", "coverplan.hal", "heads-sim.hal", "logger.hal", "fire-log.sh", "tool.tbl"]


def linuxcnc_config(
    plan, points, program_name: str, *, units: str = "mm", axes=None, program_dir: str = ".", spec=None
) -> dict[str, str]:
    """Files of a sample LinuxCNC configuration for the plan's machine, by name.

    ``coverplan.ini`` (axis and joint limits from ``spec``, the machine's
    kinematics, when given), ``coverplan.hal`` (motion with the heads' I/O),
    ``heads-sim.hal`` (simulated joints and heads), ``logger.hal`` (the fire
    log) and ``tool.tbl``.
    """
    k = plan.machine.heads
    letters = head_axes(k, axes, units=units)
    return {
        "coverplan.ini": _ini(program_name, k, letters, units, program_dir, spec),
        "coverplan.hal": _hal(k, letters, k + 1),
        "heads-sim.hal": _heads_sim_hal(k, k + 1, spec),
        "logger.hal": _logger_hal(k, letters, k + 1),
        "fire-log.sh": _logger_script(k, letters),
        "tool.tbl": _tool_table(points),
    }
