"""One synchronised machine program for all heads: RS-274/NGC G-code for LinuxCNC.

A plan's per-head Excellon files (:mod:`coverplan.io.write.outputs`) carry no
synchronisation; this program does.  All heads of a step fire together,
through LinuxCNC's own I/O words (``motion.digital-out-NN``,
``motion.analog-out-NN``, ``motion.digital-in-NN``), and the controller waits
for every head to acknowledge its hole.  One block a step:

* a comment naming the step, its pass and the point of every busy head;
* for every head ``r``, queued with the move (``M67``/``M62``/``M63``, applied
  when the move starts): its offset ``(dx, dy)`` from its centre inside its
  footprint (analog outputs :func:`dx_output`, :func:`dy_output`), the hole's
  drilling seconds (:func:`drill_output`) and its *arm* bit
  (:func:`arm_output`: set for a busy head, cleared for an idle one); the
  point of head r is ``(centre_r + dx, table_y + dy)``;
* one ``G0`` that moves the table (``Y``) and every head's centre along x
  together, as one coordinated traverse (``G61``: exact stop), then the
  machine's settle time ``G4 P<s>`` when it has one;
* ``M64 P<go>`` (:func:`go_output`, after the heads' arm bits): every armed
  head fires in the same servo period (``fire_r = arm_r AND go``); then
  ``M66 P<all> L3 Q<timeout>`` waits until every armed head's acknowledge input
  (:func:`ack_input`) is high (:func:`all_input`, their AND in HAL, so that one
  wait serves all heads); when it times out (``#5399 < 0``) each busy head's
  own acknowledge is read at once (``M66 P<r> L0``) and the program stops with
  ``(abort, head r did not acknowledge its hole at step t ...)``;
  ``M65 P<go>`` clears the firing and ``M66 P<any> L4`` waits for every
  acknowledge to drop (:func:`any_input`; again an abort naming head and step);
* a dwell ``G4 P<s>`` when one is asked for.

A step whose heads and table stay where they are has no traverse; its outputs
are then set at once (``M68``/``M64``/``M65``).  Between passes of different
tools the program changes the tool of every head with ``T<n> M6`` and a
comment naming the tool.  Where the plan replaces worn bits (its
``bit_changes``), the step's block starts with the same handshake on the
bit-change output of every head that gets a fresh bit of the same size there
(:func:`bit_output`, :func:`bit_ack_input`): the machine stops once for all of
them.  Head centres and the table come from the machine model
(:func:`coverplan.kinematics.head_placement`): the centres keep ``s_min``
between all heads and each busy centre is within ``delta`` of its point.

Axes: the table is ``Y``; heads 0..4 are on the linear axes ``X, U, V, W, Z``
(:data:`DEFAULT_HEAD_AXES`), heads 5..7 on ``A, B, C``.  LinuxCNC treats A, B and
C as angular (it converts no units on them), so they are allowed in mm
programs only, where their numbers are mm.  Another assignment is given with
``axes``.

:func:`linuxcnc_config` writes a sample LinuxCNC configuration for the
machine beside the program: an INI whose axis and joint limits are the
machine spec's (the kinematics the plan was timed with), the HAL of the
machine (``motmod`` with the I/O above, the firing gates, tool changes), the
HAL of simulated heads (real-time ``timedelay`` components: a head
acknowledges its hole after its drilling seconds) and the HAL of the fire log
(:mod:`coverplan.io.read.firelog`: every firing and acknowledge with the
controller's clock and the joints' positions).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from coverplan.exceptions import InputError
from coverplan.io.read.pointset import PointSet
from coverplan.io.write.files import check_target, commit_files
from coverplan.io.write.heads import tool_codes
from coverplan.io.write.linuxcnc import (
    ACK_TIMEOUT,
    DEFAULT_HEAD_AXES,
    FIRE_LOG,
    INCH,
    TABLE_AXIS,
    ack_input,
    all_input,
    any_input,
    arm_output,
    bit_ack_input,
    bit_output,
    drill_output,
    dx_output,
    dy_output,
    go_output,
    head_axes,
    linuxcnc_config,
    linuxcnc_config_folder,
    linuxcnc_config_names,
)
from coverplan.kinematics import head_placement
from coverplan.kinematics.spec import point_dwell

__all__ = [
    "DEFAULT_HEAD_AXES",
    "TABLE_AXIS",
    "gcode_text",
    "write_gcode",
    "linuxcnc_config",
    "head_axes",
    "arm_output",
    "go_output",
    "bit_output",
    "ack_input",
    "bit_ack_input",
    "all_input",
    "any_input",
    "dx_output",
    "dy_output",
    "drill_output",
    "FIRE_LOG",
]


def _fmt(v: float, decimals: int) -> str:
    s = f"{v:.{decimals}f}"
    if "." in s:
        s = s.rstrip("0").rstrip(".")
    return "0" if s in ("-0", "", "-") else s


def _tool_numbers(points, plan) -> tuple[np.ndarray | None, list, list]:
    """Tool index per point, T-number and name/diameter per tool (or None without tools)."""
    if not isinstance(points, PointSet) or not points.tools or len(points.tools) <= 1:
        return None, [], []

    nums = tool_codes(points.tools)
    return np.asarray(points.tool, dtype=np.int64), nums, points.tools


def _drill_seconds(points, spec, n: int) -> np.ndarray:
    """Drilling seconds of every point: the spec's dwell (per tool, or the points' own), else the points' dwell."""
    dwell = getattr(points, "dwell", None) if isinstance(points, PointSet) else None
    if spec is None:
        return np.zeros(n) if dwell is None else np.broadcast_to(np.asarray(dwell, dtype=np.float64), (n,)).copy()

    tool = getattr(points, "tool", None) if isinstance(points, PointSet) else None
    tools = getattr(points, "tools", None) if isinstance(points, PointSet) else None
    return point_dwell(spec, n, dwell=dwell, tool=tool, tools=tools)


def _abort(what: str) -> str:
    return f"(abort, {_comment_text(what)[:190].replace(',', ';')})"


def _wait(lines: list, din: int, high: bool, timeout: float, what: str, label: int) -> None:
    """``M66`` on input ``din`` (high: ``L3``, low: ``L4``) and an abort naming ``what`` when it times out.

    ``label`` numbers the ``o`` block (LinuxCNC wants every label once in a program)."""
    lines.append(f"M66 P{din} L{3 if high else 4} Q{_fmt(timeout, 3)}")
    lines.append(f"o{label} if [#5399 LT 0]")
    lines.append(_abort(what))
    lines.append(f"o{label} endif")


def _wait_heads(lines: list, din: int, high: bool, timeout: float, heads, what, label: int) -> None:
    """``M66`` on the combined input ``din``; when it times out, each head's own input read at once
    (``M66 L0``) finds the head that failed and the abort names it (``what(r)``)."""
    lines.append(f"M66 P{din} L{3 if high else 4} Q{_fmt(timeout, 3)}")
    lines.append(f"o{label} if [#5399 LT 0]")
    for i, r in enumerate(heads):
        lines.append(f"M66 P{ack_input(r)} L0")
        lines.append(f"o{label + 1 + i} if [#5399 {'LT 1' if high else 'GT 0'}]")
        lines.append(_abort(what(r)))
        lines.append(f"o{label + 1 + i} endif")
    lines.append(_abort(what(None)))
    lines.append(f"o{label} endif")


def gcode_text(
    plan,
    points,
    *,
    units: str = "mm",
    axes=None,
    dwell: float = 0.0,
    passes=None,
    title: str | None = None,
    spec=None,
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
    spec : coverplan.kinematics.MachineSpec, optional
        The machine's kinematics: the settle after a move (``G4``), every
        hole's drilling seconds (the drill output, and the acknowledge
        timeouts: drilling seconds plus ``controller.ack_timeout``).  Without
        it no settle, the points' own dwell (else 0) and a timeout of
        :data:`ACK_TIMEOUT` s.

    Returns
    -------
    str

    Raises
    ------
    InputError
        Bad units or axes, a plan whose points do not match, or a step the
        machine cannot take.
    """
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
    drill_s = _drill_seconds(points, spec, xy.shape[0])
    settle = float(spec.settle) if spec is not None else 0.0
    ctl = getattr(spec, "controller", None)
    timeout = float(ctl.ack_timeout) if ctl is not None else ACK_TIMEOUT
    bit_s = float(spec.bit_change_s) if spec is not None else 0.0
    go = go_output(k)

    out = ["%"]
    out.append(f"({_comment_text(title or 'coverplan program')})")
    out.append(
        f"(heads {k}: {', '.join(f'head {r} on {a}' for r, a in enumerate(letters))}; table on {TABLE_AXIS};"
        f" delta {delta:g} mm, s_min {plan.machine.s_min:g} mm)"
    )
    out.append(
        f"(head r: offset dx, dy and drilling seconds on analog outputs 3r, 3r+1, 3r+2; arm bit on digital"
        f" output r; M64 P{go} fires every armed head at once)"
    )
    out.append(
        f"(head r acknowledges on digital input r; the program waits on input {all_input(k)} [every armed head"
        f" drilled] and {any_input(k)} [some acknowledge high])"
    )
    out.append(f"({plan.n_points} points in {len(steps)} steps; units {units})")
    fresh: dict[int, list[int]] = {}
    for r, t in getattr(plan, "bit_changes", None) or []:
        fresh.setdefault(int(t), []).append(int(r))
    if fresh:
        out.append(
            f"(head r gets a fresh bit of its size on digital output {k + 1}+r, acknowledged on digital input"
            f" {k}+r: {len(fresh)} stops)"
        )
    out.append(("G21" if units == "mm" else "G20") + " G90 G17 G94 G40 G49 G54 G61")
    out.append(f"M65 P{go}")
    current_tool = None
    analog: dict[int, str] = {}
    armed: dict[int, bool] = {}
    prev_words: list[str] | None = None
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
            out.extend(f"M64 P{bit_output(r, k)}" for r in heads)
            for r in heads:
                what = f"head {r} did not get its fresh bit at step {t}"
                _wait(out, bit_ack_input(r, k), True, bit_s + timeout, what, len(out))
            out.extend(f"M65 P{bit_output(r, k)}" for r in heads)
            for r in heads:
                what = f"head {r}'s bit changer did not clear at step {t}"
                _wait(out, bit_ack_input(r, k), False, timeout, what, len(out))
        words = [f"{letters[r]}{_fmt(centres[t, r] * scale, dec)}" for r in range(k)]
        words.insert(1, f"{TABLE_AXIS}{_fmt(table[t] * scale, dec)}")
        moves = words != prev_words
        prev_words = words
        io: list[str] = []
        for r in range(k):
            if row[r] < 0:
                continue
            p = int(row[r])
            dx = xy[p, 0] - centres[t, r]
            dy = xy[p, 1] - table[t]
            if abs(dx) > delta + 1e-6 or abs(dy) > delta + 1e-6:
                raise InputError(
                    f"step {t}: head {r}'s point {p} is ({dx:.6g}, {dy:.6g}) mm from its centre,"
                    f" outside the footprint delta = {delta:g} mm"
                )
            for e, v in (
                (dx_output(r), _fmt(dx * scale, dec_off)),
                (dy_output(r), _fmt(dy * scale, dec_off)),
                (drill_output(r), _fmt(float(drill_s[p]), 4)),
            ):
                if analog.get(e) != v:
                    io.append(f"M{67 if moves else 68} E{e} Q{v}")
                    analog[e] = v
        for r in range(k):
            on = bool(row[r] >= 0)
            if armed.get(r) != on:
                io.append(f"M{(62 if on else 63) if moves else (64 if on else 65)} P{arm_output(r)}")
                armed[r] = on
        out.extend(io)
        if moves:
            out.append("G0 " + " ".join(words))
            if settle > 0 and t > 0:
                out.append(f"G4 P{_fmt(settle, 4)}")
        out.append(f"M64 P{go}")
        wait = float(max(drill_s[int(row[r])] for r in busy)) + timeout

        def missing(r, t=t, wait=wait):
            who = f"head {r}" if r is not None else "a head"
            return f"{who} did not acknowledge its hole at step {t} within {wait:g} s"

        def stuck(r, t=t):
            who = f"head {r}" if r is not None else "a head"
            return f"{who} did not drop its acknowledge at step {t}"

        _wait_heads(out, all_input(k), True, wait, busy, missing, len(out))
        out.append(f"M65 P{go}")
        _wait_heads(out, any_input(k), False, timeout, busy, stuck, len(out))
        if dwell > 0:
            out.append(f"G4 P{_fmt(dwell, 4)}")
    out.extend(f"M65 P{arm_output(r)}" for r in range(k) if armed.get(r))
    out.append("M2")
    out.append("%")
    return "\n".join(out) + "\n"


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
    spec=None,
) -> list[tuple[Path, bytes, int | None]]:
    """The program and, with ``config``, the LinuxCNC configuration beside it, as ``(path, data, mode)``.

    The configuration goes into the folder ``<path stem>-linuxcnc`` next to
    the program (INI, the HAL files, tool table); ``spec`` is the machine's kinematics
    (:func:`gcode_text`, :func:`linuxcnc_config`).
    """
    p = Path(os.fspath(path))
    out: list[tuple[Path, bytes, int | None]] = [
        (
            p,
            gcode_text(
                plan, points, units=units, axes=axes, dwell=dwell, passes=passes, title=title, spec=spec
            ).encode(),
            None,
        )
    ]
    if config:
        cfg_dir = p.parent / f"{p.stem}-linuxcnc"
        if cfg_dir.exists() and not cfg_dir.is_dir():
            raise InputError(f"{cfg_dir}: exists and is not a folder")
        files = linuxcnc_config(
            plan, points, p.name, units=units, axes=axes, program_dir=str(p.parent.resolve()), spec=spec
        )
        for name, body in files.items():
            out.append((cfg_dir / name, body.encode(), 0o755 if name.endswith(".sh") else None))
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
    spec=None,
) -> list[Path]:
    """Write :func:`gcode_files`: every text is made first, then all files are committed together.

    Returns
    -------
    list of pathlib.Path
        The files written, the program first.
    """
    files = gcode_files(
        path, plan, points, units=units, axes=axes, dwell=dwell, passes=passes, title=title, config=config, spec=spec
    )
    commit_files(files, force=force)
    return [f for f, _, _ in files]


def gcode_targets(program: Path, heads: int, options: dict) -> dict:
    """The files of the G-code output (:data:`coverplan.choices.OUTPUTS`): the program and, checked
    here, its LinuxCNC configuration; bad head axes are bad input, before any planning."""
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
    cannot take writes nothing); a timed plan's kinematics give the settle, drilling seconds and limits."""
    spec = getattr(job.plan.schedule, "spec", None)
    return gcode_files(
        target,
        job.plan,
        job.points,
        units=job.gcode_units,
        axes=job.gcode_axes,
        passes=job.step_pass,
        title=job.title,
        spec=spec,
    )
