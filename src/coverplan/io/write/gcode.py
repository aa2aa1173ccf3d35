"""One synchronised machine program for all heads: RS-274/NGC G-code for LinuxCNC.

A plan's per-head Excellon files (:mod:`coverplan.io.write.outputs`) carry no
synchronisation; this program does.  It has one block a step:

* a comment naming the step, its pass and the point of every busy head;
* one ``G0`` that moves the table (``Y``) and every head's centre along x
  together, as one coordinated traverse;
* for every busy head ``r`` the user M-code ``M1rr P<dx> Q<dy>`` (``M100`` for
  head 0, ``M101`` for head 1, ...): fire head ``r`` at the offset
  ``(dx, dy)`` from its centre inside its footprint, ``|dx|, |dy| <= delta``;
  its point is ``(centre_r + dx, table_y + dy)``;
* a dwell ``G4 P<s>`` when one is asked for.

Between passes of different tools the program changes the tool of every
head with ``T<n> M6`` and a comment naming the tool.  Where the plan replaces
worn bits (its ``bit_changes``), the step's block starts with the user M-code
``M15r`` (``M150`` for head 0, ``M151`` for head 1, ...) of every head that gets a
fresh bit of the same size there: the machine stops once for all of them.  Head centres and the
table come from the machine model (:func:`coverplan.kinematics.head_placement`):
the centres keep ``s_min`` between all heads and each busy centre is within
``delta`` of its point.

Axes: the table is ``Y``; heads 0..4 are on the linear axes ``X, U, V, W, Z``
(:data:`DEFAULT_HEAD_AXES`), heads 5..7 on ``A, B, C``.  LinuxCNC treats A, B and
C as angular (it converts no units on them), so they are allowed in mm
programs only, where their numbers are mm.  Another assignment is given with
``axes``.

:func:`linuxcnc_config` writes a sample LinuxCNC configuration for the
machine beside the program: an INI with the axes, ``USER_M_PATH`` and the tool
table, a HAL file (simulated joints, one ``fire``/``dx``/``dy`` signal set per
head) and the executable user M-code scripts ``M100`` ... that drive those
signals.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from coverplan.exceptions import InputError
from coverplan.io.read.pointset import PointSet

__all__ = [
    "DEFAULT_HEAD_AXES",
    "TABLE_AXIS",
    "MCODE_BASE",
    "BIT_MCODE_BASE",
    "gcode_text",
    "write_gcode",
    "linuxcnc_config",
    "head_axes",
]

#: Axis letter of each head, left to right (heads 5..7 on the angular A, B, C: mm programs only).
DEFAULT_HEAD_AXES = ("X", "U", "V", "W", "Z", "A", "B", "C")
#: The table's axis.
TABLE_AXIS = "Y"
#: Head r fires with ``M(MCODE_BASE + r)``.
MCODE_BASE = 100
#: Head r gets a fresh bit (same size) with ``M(BIT_MCODE_BASE + r)``.
BIT_MCODE_BASE = 150
_ANGULAR = ("A", "B", "C")
_ALL = "XYZABCUVW"
INCH = 25.4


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


def _fmt(v: float, decimals: int) -> str:
    s = f"{v:.{decimals}f}"
    if "." in s:
        s = s.rstrip("0").rstrip(".")
    return "0" if s in ("-0", "", "-") else s


def _tool_numbers(points, plan) -> tuple[np.ndarray | None, list, list]:
    """Tool index per point, T-number and name/diameter per tool (or None without tools)."""
    if not isinstance(points, PointSet) or not points.tools or len(points.tools) <= 1:
        return None, [], []
    from coverplan.io.write.heads import tool_codes

    nums = tool_codes(points.tools)
    return np.asarray(points.tool, dtype=np.int64), nums, points.tools


def gcode_text(
    plan, points, *, units: str = "mm", axes=None, dwell: float = 0.0, passes=None, title: str | None = None
) -> str:
    """The program for ``plan`` as text.

    Parameters
    ----------
    plan : coverplan.plan.Plan
        The plan (steps, positions, machine).
    points : PointSet or array_like
        The planned points (their tools give the tool changes).
    units : {"mm", "inch"}
        Program units (``G21`` or ``G20``); every number, offsets included, is
        in these units.
    axes : str or sequence of str, optional
        Axis letter of each head (default :data:`DEFAULT_HEAD_AXES`).
    dwell : float
        Seconds to dwell after the firings of a step (``G4``), 0 for none.
    passes : array_like of int, optional
        (T,) pass per step; a tool change comes where the pass's tool changes.
    title : str, optional
        A comment line at the top.

    Returns
    -------
    str

    Raises
    ------
    InputError
        Bad units or axes, a plan whose points do not match, or a step the
        machine cannot take.
    """
    from coverplan.kinematics import head_placement

    if units not in ("mm", "inch"):
        raise InputError(f"units must be 'mm' or 'inch', got {units!r}")
    if not (np.isfinite(dwell) and dwell >= 0):
        raise InputError(f"dwell must be a finite number of seconds >= 0, got {dwell!r}")
    k = plan.machine.heads
    letters = head_axes(k, axes, units=units)
    xy = np.asarray(points.xy if isinstance(points, PointSet) else points, dtype=np.float64).reshape(-1, 2)
    if xy.shape[0] != plan.n_points:
        raise InputError(f"the plan is for {plan.n_points} points, the input has {xy.shape[0]}")
    steps = np.asarray(plan.steps, dtype=np.int64).reshape(-1, k)
    centres, table = head_placement(plan)
    delta = float(plan.machine.delta)
    scale = 1.0 if units == "mm" else 1.0 / INCH
    dec = 4 if units == "mm" else 5
    dec_off = 6 if units == "mm" else 7
    tool_of, nums, tools = _tool_numbers(points, plan)

    out = ["%"]
    out.append(f"({_comment_text(title or 'coverplan program')})")
    out.append(
        f"(heads {k}: {', '.join(f'head {r} on {a}' for r, a in enumerate(letters))}; table on {TABLE_AXIS};"
        f" delta {delta:g} mm, s_min {plan.machine.s_min:g} mm)"
    )
    out.append(f"(head r fires with M{MCODE_BASE}+r P<dx> Q<dy>: its point is centre + dx, table + dy)")
    out.append(f"({plan.n_points} points in {len(steps)} steps; units {units})")
    fresh: dict[int, list[int]] = {}
    for r, t in getattr(plan, "bit_changes", None) or []:
        fresh.setdefault(int(t), []).append(int(r))
    if fresh:
        out.append(f"(head r gets a fresh bit of its size with M{BIT_MCODE_BASE}+r: {len(fresh)} stops)")
    out.append(("G21" if units == "mm" else "G20") + " G90 G17 G94 G40 G49 G54")
    current_tool = None
    for t in range(len(steps)):
        row = steps[t]
        busy = np.flatnonzero(row >= 0)
        if tool_of is not None:
            tset = sorted({int(tool_of[row[r]]) for r in busy})
            if len(tset) > 1:
                raise InputError(f"step {t} drills with {len(tset)} tools at once; plan with one pass per tool")
            tid = tset[0]
            if tid != current_tool:
                tl = tools[tid]
                d = tl.get("diameter")
                desc = f"{tl.get('name', 'T')} {d:.3f} mm" if d is not None else str(tl.get("name", "T"))
                out.append(f"(tool change: {desc} in every head)")
                out.append(f"T{nums[tid]} M6")
                current_tool = tid
        names = ", ".join(f"head {r} point {int(row[r])}" for r in busy)
        pass_txt = f" pass {int(passes[t])}" if passes is not None else ""
        out.append(f"(step {t}{pass_txt}: {names})")
        if t in fresh:
            heads = sorted(fresh[t])
            out.append(f"(fresh bits: head{'s' if len(heads) > 1 else ''} {', '.join(map(str, heads))})")
            out.extend(f"M{BIT_MCODE_BASE + r}" for r in heads)
        words = [f"{letters[r]}{_fmt(centres[t, r] * scale, dec)}" for r in range(k)]
        words.insert(1, f"{TABLE_AXIS}{_fmt(table[t] * scale, dec)}")
        out.append("G0 " + " ".join(words))
        for r in busy:
            p = int(row[r])
            dx = xy[p, 0] - centres[t, r]
            dy = xy[p, 1] - table[t]
            if abs(dx) > delta + 1e-6 or abs(dy) > delta + 1e-6:
                raise InputError(
                    f"step {t}: head {r}'s point {p} is ({dx:.6g}, {dy:.6g}) mm from its centre,"
                    f" outside the footprint delta = {delta:g} mm"
                )
            out.append(f"M{MCODE_BASE + r} P{_fmt(dx * scale, dec_off)} Q{_fmt(dy * scale, dec_off)}")
        if dwell > 0:
            out.append(f"G4 P{_fmt(dwell, 4)}")
    out.append("M2")
    out.append("%")
    return "\n".join(out) + "\n"


def _ini(name: str, k: int, letters, units: str, program_dir: str) -> str:
    coords = [TABLE_AXIS] + list(letters)
    order = [a for a in _ALL if a in coords]
    lin = "mm" if units == "mm" else "inch"
    lines = [
        "# LinuxCNC configuration for a coverplan multi-head drilling machine (a simulated sample:",
        "# replace the HAL's joint loopback with the drives of the real machine)",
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
        "CYCLE_TIME = 0.010",
        "[RS274NGC]",
        "PARAMETER_FILE = linuxcnc.var",
        f"# user M-codes (scripts in this folder): M{MCODE_BASE}+r P<dx> Q<dy> fires head r at that offset;",
        f"# M{BIT_MCODE_BASE}+r gives head r a fresh bit of its size (written where the plan replaces worn bits)",
        "USER_M_PATH = .",
        "RS274NGC_STARTUP_CODE = " + ("G21" if units == "mm" else "G20") + " G90 G17 G94 G40 G49 G54",
        "[EMCMOT]",
        "EMCMOT = motmod",
        "SERVO_PERIOD = 1000000",
        "[EMCIO]",
        "EMCIO = io",  # named: without it LinuxCNC 2.9's task never leaves E-stop (found running it)
        "CYCLE_TIME = 0.100",
        "TOOL_TABLE = tool.tbl",
        "[HAL]",
        "HALUI = halui",
        "HALFILE = coverplan.hal",
        "[KINS]",
        f"JOINTS = {len(order)}",
        f"KINEMATICS = trivkins coordinates={''.join(order)}",
        "[TRAJ]",
        f"COORDINATES = {' '.join(order)}",
        f"LINEAR_UNITS = {lin}",
        "ANGULAR_UNITS = degree",
        "DEFAULT_LINEAR_VELOCITY = " + ("50" if units == "mm" else "2"),
        "MAX_LINEAR_VELOCITY = " + ("500" if units == "mm" else "20"),
    ]
    for j, a in enumerate(order):
        role = "table" if a == TABLE_AXIS else f"head {list(letters).index(a)}"
        lo, hi = (-2000.0, 2000.0) if units == "mm" else (-80.0, 80.0)
        vel, acc = (500.0, 3000.0) if units == "mm" else (20.0, 120.0)
        lines += [
            f"[AXIS_{a}]",
            f"# {role}",
            f"MIN_LIMIT = {lo:g}",
            f"MAX_LIMIT = {hi:g}",
            f"MAX_VELOCITY = {vel:g}",
            f"MAX_ACCELERATION = {acc:g}",
            f"[JOINT_{j}]",
            "TYPE = ANGULAR" if a in _ANGULAR else "TYPE = LINEAR",
            f"MIN_LIMIT = {lo:g}",
            f"MAX_LIMIT = {hi:g}",
            f"MAX_VELOCITY = {vel:g}",
            f"MAX_ACCELERATION = {acc:g}",
            "HOME_SEQUENCE = 0",
            "HOME = 0",
            "HOME_OFFSET = 0",
        ]
    return "\n".join(lines) + "\n"


def _hal(k: int, letters, n_joints: int) -> str:
    lines = [
        "# coverplan sample HAL: simulated joints (position loopback), estop and tool change loopback,",
        "# and per head the signals its user M-code sets: head<r>-dx, head<r>-dy (offset in the footprint)",
        "# and head<r>-fire (wire them to the head's x/y fine stage and its spindle/plunge drive);",
        "# head<r>-bit-change is raised by M15<r> while the head gets a fresh bit of the same size",
        "# (wire it to the bit changer; head<r>-bits counts the bits used)",
        "loadrt [KINS]KINEMATICS",
        "loadrt [EMCMOT]EMCMOT servo_period_nsec=[EMCMOT]SERVO_PERIOD num_joints=[KINS]JOINTS",
        "addf motion-command-handler servo-thread",
        "addf motion-controller servo-thread",
    ]
    for j in range(n_joints):
        lines.append(f"net j{j}-pos joint.{j}.motor-pos-cmd => joint.{j}.motor-pos-fb")
    lines += [
        "net estop-loop iocontrol.0.user-enable-out => iocontrol.0.emc-enable-in",
        "net tool-prep-loop iocontrol.0.tool-prepare => iocontrol.0.tool-prepared",
        "net tool-change-loop iocontrol.0.tool-change => iocontrol.0.tool-changed",
    ]
    for r in range(k):
        lines += [
            f"newsig head{r}-dx float",
            f"newsig head{r}-dy float",
            f"newsig head{r}-fire bit",
            f"newsig head{r}-fired u32",
            f"newsig head{r}-bit-change bit",
            f"newsig head{r}-bits u32",
        ]
    return "\n".join(lines) + "\n"


def _mcode_script(r: int, letter: str) -> str:
    return (
        "#!/bin/sh\n"
        f"# M{MCODE_BASE + r} P<dx> Q<dy>: head {r} (axis {letter}) drills its point at offset (dx, dy)\n"
        "# from its centre, in program units; LinuxCNC passes P and Q as $1 and $2 and waits for the exit.\n"
        f'halcmd sets head{r}-dx "$1" || exit 1\n'
        f'halcmd sets head{r}-dy "$2" || exit 1\n'
        f"halcmd sets head{r}-fire 1 || exit 1\n"
        "# the head's own HAL logic moves to the offset, plunges, retracts and clears head<r>-fire\n"
        f"n=$(halcmd -s gets head{r}-fired 2>/dev/null || echo 0)\n"
        f"halcmd sets head{r}-fired $((n + 1))\n"
        f"halcmd sets head{r}-fire 0\n"
        "exit 0\n"
    )


def _bit_mcode_script(r: int, letter: str) -> str:
    return (
        "#!/bin/sh\n"
        f"# M{BIT_MCODE_BASE + r}: head {r} (axis {letter}) gets a fresh bit of the size it carries (the last\n"
        "# one reached its hit limit); LinuxCNC waits for the exit, so the machine stands still meanwhile.\n"
        f"halcmd sets head{r}-bit-change 1 || exit 1\n"
        "# the head's bit changer swaps the bit and clears head<r>-bit-change\n"
        f"n=$(halcmd -s gets head{r}-bits 2>/dev/null || echo 0)\n"
        f"halcmd sets head{r}-bits $((n + 1))\n"
        f"halcmd sets head{r}-bit-change 0\n"
        "exit 0\n"
    )


def _tool_table(points) -> str:
    lines = []
    if isinstance(points, PointSet) and points.tools:
        from coverplan.io.write.heads import tool_codes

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
    return ["coverplan.ini", "coverplan.hal", "tool.tbl"] + [f"M{MCODE_BASE + r}" for r in range(heads)]


def linuxcnc_config(
    plan, points, program_name: str, *, units: str = "mm", axes=None, program_dir: str = "."
) -> dict[str, str]:
    """Files of a sample LinuxCNC configuration for the plan's machine, by name.

    ``coverplan.ini``, ``coverplan.hal``, ``tool.tbl`` and the user M-code
    scripts ``M100`` ... ``M1nn`` (one per head; to be made executable), and,
    when the plan replaces worn bits, ``M150`` ... (a fresh bit for head r).
    """
    k = plan.machine.heads
    letters = head_axes(k, axes, units=units)
    files = {
        "coverplan.ini": _ini(program_name, k, letters, units, program_dir),
        "coverplan.hal": _hal(k, letters, k + 1),
        "tool.tbl": _tool_table(points),
    }
    for r, a in enumerate(letters):
        files[f"M{MCODE_BASE + r}"] = _mcode_script(r, a)
        if getattr(plan, "bit_changes", None):
            files[f"M{BIT_MCODE_BASE + r}"] = _bit_mcode_script(r, a)
    return files


def _comment_text(text: str) -> str:
    """``text`` fit for one G-code comment: one line (control characters as ``?``), no parentheses, 200 chars."""
    text = "".join("?" if (ord(c) < 32 or ord(c) == 127) else c for c in str(text))
    return text[:200].replace("(", "[").replace(")", "]")


def gcode_files(
    path,
    plan,
    points,
    *,
    units: str = "mm",
    axes=None,
    dwell: float = 0.0,
    passes=None,
    title: str | None = None,
    config: bool = True,
) -> list[tuple[Path, bytes, int | None]]:
    """The program and, with ``config``, the LinuxCNC configuration beside it, as ``(path, data, mode)``.

    The configuration goes into the folder ``<path stem>-linuxcnc`` next to
    the program (INI, HAL, tool table, executable ``M1nn`` scripts: mode 0o755).
    """
    p = Path(os.fspath(path))
    out: list[tuple[Path, bytes, int | None]] = [
        (p, gcode_text(plan, points, units=units, axes=axes, dwell=dwell, passes=passes, title=title).encode(), None)
    ]
    if config:
        cfg_dir = p.parent / f"{p.stem}-linuxcnc"
        if cfg_dir.exists() and not cfg_dir.is_dir():
            raise InputError(f"{cfg_dir}: exists and is not a folder")
        files = linuxcnc_config(plan, points, p.name, units=units, axes=axes, program_dir=str(p.parent.resolve()))
        for name, body in files.items():
            out.append((cfg_dir / name, body.encode(), 0o755 if name.startswith("M") else None))
    return out


def write_gcode(
    path,
    plan,
    points,
    *,
    units: str = "mm",
    axes=None,
    dwell: float = 0.0,
    passes=None,
    title: str | None = None,
    config: bool = True,
    force: bool = True,
) -> list[Path]:
    """Write :func:`gcode_files`: every text is made first, then all files are committed together.

    Returns
    -------
    list of pathlib.Path
        The files written, the program first.
    """
    from coverplan.io.write.files import commit_files

    files = gcode_files(
        path, plan, points, units=units, axes=axes, dwell=dwell, passes=passes, title=title, config=config
    )
    commit_files(files, force=force)
    return [f for f, _, _ in files]


def gcode_targets(program: Path, heads: int, options: dict) -> dict:
    """The files of the G-code output (:data:`coverplan.choices.OUTPUTS`): the program and, checked
    here, its LinuxCNC configuration; bad head axes are bad input, before any planning."""
    from coverplan.io.write.files import check_target

    head_axes(heads, options["gcode_axes"], units=options["gcode_units"])
    cfg = linuxcnc_config_folder(program)
    if cfg.exists() and not cfg.is_dir():
        raise InputError(f"{cfg}: exists and is not a folder (for the LinuxCNC configuration)")
    if cfg.is_dir() and not os.access(cfg, os.W_OK | os.X_OK):
        raise InputError(f"{cfg}: the folder of the LinuxCNC configuration is not writable")
    config = [cfg / name for name in linuxcnc_config_names(heads)]
    for f in config:
        check_target(f, "LinuxCNC configuration file", force=options["force"], folder_may_be_missing=True)
    return {"gcode": program, "linuxcnc": config}


def render_gcode(job, target) -> list[tuple]:
    """The G-code output: the program and its LinuxCNC configuration, made first (a plan the machine
    cannot take writes nothing)."""
    return gcode_files(
        target, job.plan, job.points, units=job.gcode_units, axes=job.gcode_axes, passes=job.step_pass, title=job.title
    )
