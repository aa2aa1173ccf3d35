"""Machine-side outputs of a plan: a steps CSV and one Excellon program per head.

:func:`write_steps_csv` writes one row per step: the step number, its pass and
tool, and for each head ``r`` its position ``x{r}, y{r}`` and the point it
processes ``point{r}`` (empty when the head is idle).

:func:`write_excellon_heads` writes ``head0.drl``, ``head1.drl``, ... -- for
each head its holes in processing order, with the input's tools (``M48``
header with ``T``-codes and diameters, ``METRIC``, coordinates with a decimal
point so no number format is needed, a tool change whenever the tool
changes).  A comment block names the head, the machine and the plan.  With
K = 1 the single file is the input drill file reordered along the planned
tour, usable on any single-spindle machine.

All files are written atomically with :func:`coverplan.io.atomic_write`.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np

from coverplan.io.points import PointSet, atomic_write
from coverplan.machine import InputError
from coverplan.plan import Plan

__all__ = ["write_steps_csv", "write_excellon_heads", "excellon_head_text", "tool_codes"]

_TNUM = re.compile(r"^T(\d{1,3})$", re.IGNORECASE)


def _points_xy(points) -> np.ndarray:
    """Coordinates of a PointSet or an (N, 2) array."""
    xy = points.xy if isinstance(points, PointSet) else points
    return np.asarray(xy, dtype=np.float64).reshape(-1, 2)


def _check_passes(plan: Plan, passes) -> np.ndarray | None:
    """Validate the optional pass index per step."""
    if passes is None:
        return None
    a = np.asarray(passes)
    if a.shape != (plan.n_steps,):
        raise InputError(f"passes must hold one pass index per step ({plan.n_steps}), got shape {a.shape}")
    if a.size and (not np.issubdtype(a.dtype, np.integer) or a.min() < 0):
        raise InputError("passes must be whole numbers >= 0")
    return a.astype(np.int64)


def _check_match(plan: Plan, points) -> None:
    n = _points_xy(points).shape[0]
    if n != plan.n_points:
        raise InputError(f"the plan is for {plan.n_points} points, the input has {n}")


def _fmt(v: float) -> str:
    """A coordinate for CSV: up to 6 decimals, no trailing zeros."""
    s = f"{v:.6f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def write_steps_csv(path, plan: Plan, points, *, passes=None, tools=None, times=None) -> None:
    """Write :func:`steps_csv_text` to ``path`` atomically."""
    atomic_write(path, steps_csv_text(plan, points, passes=passes, tools=tools, times=times))


def steps_csv_text(plan: Plan, points, *, passes=None, tools=None, times=None) -> str:
    """The plan as a CSV with one row per step.

    Columns are ``step,pass,tool`` and then ``x{r},y{r},point{r}`` for every
    head ``r = 0 .. K-1``.  ``x{r}, y{r}`` is where head ``r`` is at that step
    (busy or idle), ``point{r}`` the 0-based input index of the point it
    processes, or empty when it is idle.

    Parameters
    ----------
    plan : Plan
        The plan.
    points : PointSet or array_like
        The planned points; with a PointSet and no ``tools`` the tool column
        holds the tool name(s) of the step's points (joined by ``+`` if they
        differ).
    passes : array_like of int, optional
        ``(T,)`` pass index per step; 0 for every step when omitted.
    tools : list of str, optional
        Tool name per pass (``tools[passes[t]]`` is the tool column).
    times : (start, end), optional
        Two (T,) arrays of seconds (a :class:`coverplan.kinematics.TimeReport`'s
        ``start`` and ``end``): adds the columns ``start,end`` after ``tool``.

    Raises
    ------
    InputError
        If ``passes`` or ``tools`` do not fit the plan, or the file cannot be
        written.
    """
    _check_match(plan, points)
    k = plan.machine.robots
    t_n = plan.n_steps
    pa = _check_passes(plan, passes)
    if tools is not None:
        tools = [str(t) for t in tools]
        need = int(pa.max()) + 1 if pa is not None and pa.size else 1
        if len(tools) < need:
            raise InputError(f"tools names {len(tools)} passes, the plan has {need}")
    tool_col: list[str]
    if tools is not None:
        tool_col = [tools[int(p)] for p in pa] if pa is not None else [tools[0]] * t_n
    elif isinstance(points, PointSet) and points.tools:
        names = [str(t.get("name", f"T{i + 1:02d}")) for i, t in enumerate(points.tools)]
        tool_of = np.asarray(points.tool, dtype=np.int64)
        tool_col = []
        for row in plan.steps:
            busy = row[row >= 0]
            ids = list(dict.fromkeys(tool_of[busy].tolist()))
            tool_col.append("+".join(names[i] for i in ids))
    else:
        tool_col = [""] * t_n
    header = ["step", "pass", "tool"]
    if times is not None:
        t_start, t_end = (np.asarray(a, dtype=np.float64).reshape(-1) for a in times)
        if t_start.shape[0] != t_n or t_end.shape[0] != t_n:
            raise InputError(f"times have {t_start.shape[0]} and {t_end.shape[0]} rows, the plan has {t_n} steps")
        header += ["start", "end"]
    for r in range(k):
        header += [f"x{r}", f"y{r}", f"point{r}"]
    lines = [",".join(header)]
    pos = plan.positions
    steps = plan.steps
    for t in range(t_n):
        cells = [str(t), str(int(pa[t]) if pa is not None else 0), _csv_cell(tool_col[t])]
        if times is not None:
            cells += [f"{t_start[t]:.6f}", f"{t_end[t]:.6f}"]
        prow = pos[t]
        srow = steps[t]
        for r in range(k):
            p = int(srow[r])
            cells += [_fmt(prow[2 * r]), _fmt(prow[2 * r + 1]), str(p) if p >= 0 else ""]
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


def _csv_cell(s: str) -> str:
    if any(c in s for c in ',"\n'):
        return '"' + s.replace('"', '""') + '"'
    return s


def tool_codes(tools: list) -> list[int]:
    """Excellon tool numbers for a PointSet's tools.

    The input's own numbers (``"T03"`` -> 3) are kept when every tool has one
    and they are distinct and between 1 and 999; otherwise tools are numbered
    ``1 .. n`` in their order.

    Parameters
    ----------
    tools : list of dict
        :attr:`PointSet.tools`.

    Returns
    -------
    list of int
        The T-number of each tool.
    """
    nums = []
    for t in tools:
        m = _TNUM.match(str(t.get("name", "")))
        nums.append(int(m[1]) if m else None)
    if all(n is not None and 1 <= n <= 999 for n in nums) and len(set(nums)) == len(nums):
        return nums
    return list(range(1, len(tools) + 1))


def _num(v: float, decimals: int = 4) -> str:
    """A number with an explicit decimal point (so no number format is needed)."""
    s = f"{v:.{decimals}f}"
    if s.startswith("-") and float(s) == 0.0:
        s = s[1:]
    return s


def excellon_head_text(plan: Plan, ps: PointSet, head: int, *, passes=None, machine_name: str = "coverplan") -> str:
    """The Excellon program of one head.

    Parameters
    ----------
    plan : Plan
        The plan.
    ps : PointSet
        The planned points with their tools.
    head : int
        Head index, 0 = leftmost.
    passes : array_like of int, optional
        ``(T,)`` pass index per step; a comment marks each new pass.
    machine_name : str
        Name of the machine for the header comment.

    Returns
    -------
    str
        The file's text (``M48`` header, body, ``M30``).
    """
    k = plan.machine.robots
    if not 0 <= head < k:
        raise InputError(f"head {head} does not exist (K = {k})")
    pa = _check_passes(plan, passes)
    col = plan.steps[:, head]
    sel = np.flatnonzero(col >= 0)
    pts = col[sel]
    xy = _points_xy(ps)
    tool_of = np.asarray(ps.tool, dtype=np.int64)
    codes = tool_codes(ps.tools)
    used = list(dict.fromkeys(tool_of[pts].tolist()))
    m = plan.machine
    met = plan.metrics
    head_xy = plan.positions[:, 2 * head : 2 * head + 2]
    own = float(np.abs(np.diff(head_xy[sel], axis=0)).max(axis=1).sum()) if sel.size > 1 else 0.0
    safe_name = re.sub(r"[\r\n]+", " ", str(machine_name))
    lines = [
        "M48",
        f"; coverplan drill program for head {head} of {k} (head 0 is the leftmost)",
        f"; machine {safe_name}: K={k} heads, delta={m.delta:g} mm, s_min={m.s_min:g} mm",
        f"; plan: {plan.n_points} points, {plan.n_steps} steps, travel {float(met.travel):.3f} mm"
        + (
            f", single-head travel {float(met.single_robot_travel):.3f} mm"
            if met.single_robot_travel is not None
            else ""
        )
        + (f", gain {float(met.gain):.4f}" if met.gain is not None else ""),
        f"; this head: {int(pts.size)} holes in processing order, {len(used)} tools, {own:.3f} mm between its holes",
    ]
    if ps.source:
        lines.append("; input: " + re.sub(r"[\r\n]+", " ", os.path.basename(str(ps.source))))
    lines += ["FMAT,2", "METRIC"]
    last_plated = None
    for i in sorted(used, key=lambda j: codes[j]):
        t = ps.tools[i]
        plated = t.get("plated")
        if plated is not None and plated != last_plated:  # gerbonara / Altium: the type holds until changed
            lines.append(";TYPE=PLATED" if plated else ";TYPE=NON_PLATED")
            last_plated = plated
        dia = t.get("diameter")
        if dia is None or not math.isfinite(float(dia)):
            lines.append(f"; T{codes[i]:02d} ({t.get('name')}): diameter unknown in the input")
            dia = 0.0
        lines.append(f"T{codes[i]:02d}C{_num(float(dia), 4)}")
    lines += ["%", "G90", "G05"]
    cur_tool = None
    cur_pass = None
    for s, p in zip(sel.tolist(), pts.tolist(), strict=True):
        if pa is not None and pa[s] != cur_pass:
            cur_pass = int(pa[s])
            lines.append(f"; pass {cur_pass}")
        ti = int(tool_of[p])
        if ti != cur_tool:
            lines.append(f"T{codes[ti]:02d}")
            cur_tool = ti
        lines.append(f"X{_num(xy[p, 0])}Y{_num(xy[p, 1])}")
    lines.append("M30")
    return "\n".join(lines) + "\n"


def write_excellon_heads(
    dirpath, plan: Plan, ps: PointSet, *, passes=None, machine_name: str = "coverplan"
) -> list[Path]:
    """Write one Excellon drill file per head, ``head0.drl`` ... ``head{K-1}.drl``.

    Each file holds the head's holes in processing order with the input's
    tools: an ``M48`` header defining the tools it uses (``TnnC<diameter>``,
    ``;TYPE=PLATED`` / ``;TYPE=NON_PLATED`` where known), ``METRIC``,
    coordinates in mm with a decimal point, and a tool change whenever the
    tool changes.  A comment block names the head, the machine (K, delta,
    s_min) and the plan (steps, travel).

    Parameters
    ----------
    dirpath : str or os.PathLike
        Directory; created (with parents) if missing.
    plan : Plan
        The plan.
    ps : PointSet
        The planned points with their tools (same order as planned).
    passes : array_like of int, optional
        ``(T,)`` pass index per step; each new pass is marked by a comment.
    machine_name : str
        Machine name for the header comment.

    Returns
    -------
    list of pathlib.Path
        The files written, head 0 first.

    Raises
    ------
    InputError
        If the plan does not fit the points, or the directory cannot be
        created or written.
    """
    _check_match(plan, ps)
    d = Path(os.fspath(dirpath))
    if d.exists() and not d.is_dir():
        raise InputError(f"cannot write Excellon files into {d}: it is not a directory")
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"cannot create directory {d}: {e.strerror or e}") from None
    texts = [
        excellon_head_text(plan, ps, r, passes=passes, machine_name=machine_name) for r in range(plan.machine.robots)
    ]
    out = []
    for r, text in enumerate(texts):
        p = d / f"head{r}.drl"
        atomic_write(p, text)
        out.append(p)
    return out


PLOT_SUFFIXES = (".png", ".svg", ".pdf")


def output_targets(
    *,
    plan_json=None,
    plot=None,
    html=None,
    steps_csv=None,
    excellon_dir=None,
    points_csv=None,
    gcode=None,
    gcode_axes=None,
    gcode_units: str = "mm",
    robots: int = 1,
    inputs=(),
    force: bool = False,
    create_folders: bool = False,
) -> dict[str, object]:
    """Check every output target before any work is done; return the files each output will write.

    Every target must be writable (its folder exists and is a folder, or with
    ``create_folders`` can be made), distinct
    from the others and from the ``inputs``, of a known kind (a plot ends in
    .png, .svg or .pdf), and an existing file is only replaced with ``force``.

    Returns
    -------
    dict
        ``{"plan_json": Path, "plot": Path, "html": Path, "steps_csv": Path,
        "points_csv": Path, "excellon": [head0.drl, ...], "gcode": Path}`` for
        the outputs asked for (the G-code program's LinuxCNC configuration
        folder is checked with it).

    Raises
    ------
    InputError
        One line naming the target and what is wrong with it.
    """
    from .files import check_target

    out: dict[str, object] = {}
    named = [
        ("plan_json", plan_json, "plan file"),
        ("plot", plot, "plot file"),
        ("html", html, "HTML page"),
        ("steps_csv", steps_csv, "steps CSV"),
        ("points_csv", points_csv, "points CSV"),
        ("gcode", gcode, "G-code program"),
    ]
    for key, path, what in named:
        if path is None:
            continue
        p = Path(os.fspath(path))
        if key == "plot" and p.suffix.lower() not in PLOT_SUFFIXES:
            raise InputError(
                f"{p}: a plot is written as {', '.join(PLOT_SUFFIXES)}; the name ends in {p.suffix or 'nothing'}"
            )
        check_target(p, what, force=force, folder_may_be_missing=create_folders)
        out[key] = p
    if gcode is not None:
        from .gcode import head_axes, linuxcnc_config_folder, linuxcnc_config_names

        head_axes(robots, gcode_axes, units=gcode_units)  # bad axes are bad input, before any planning
        cfg = linuxcnc_config_folder(out["gcode"])
        if cfg.exists() and not cfg.is_dir():
            raise InputError(f"{cfg}: exists and is not a folder (for the LinuxCNC configuration)")
        if cfg.is_dir() and not os.access(cfg, os.W_OK | os.X_OK):
            raise InputError(f"{cfg}: the folder of the LinuxCNC configuration is not writable")
        out["linuxcnc"] = [cfg / name for name in linuxcnc_config_names(robots)]
        for f in out["linuxcnc"]:
            check_target(f, "LinuxCNC configuration file", force=force, folder_may_be_missing=True)
    if excellon_dir is not None:
        d = Path(os.fspath(excellon_dir))
        if d.exists() and not d.is_dir():
            raise InputError(f"{d}: exists and is not a folder (for the heads' Excellon programs)")
        files = [d / f"head{r}.drl" for r in range(robots)]
        for f in files:
            check_target(f, "head program", force=force, folder_may_be_missing=True)
        out["excellon"] = files
    distinct_targets(out, inputs)
    return out


def distinct_targets(out: dict, inputs=()) -> None:
    """Refuse two outputs that are one file, or an output that is an input (after symlinks).

    ``out`` maps an output's name to its path or a list of paths.
    """
    from .files import resolved

    seen: dict[Path, str] = {}
    for key, val in out.items():
        for f in val if isinstance(val, list) else [val]:
            r = resolved(f)
            if r in seen:
                raise InputError(f"{f}: named for two outputs ({seen[r]} and {key}); give each its own file")
            seen[r] = key
    for src in inputs:
        r = resolved(src)
        if r in seen:
            raise InputError(f"{src}: is the input; the {seen[r]} output would replace it")


def write_outputs(
    plan: Plan,
    points,
    *,
    plan_json=None,
    plot=None,
    html=None,
    steps_csv=None,
    excellon_dir=None,
    points_csv=None,
    gcode=None,
    gcode_units: str = "mm",
    gcode_axes=None,
    force: bool = False,
    inputs=(),
    title: str | None = None,
    machine_name: str = "coverplan",
    on_committed=None,
) -> list[Path]:
    """Write every asked-for output of ``plan``, all committed together.

    Each output is rendered in memory first (the plan JSON, the picture, the
    player page, the steps CSV, one Excellon program per head), then every
    file is written to a temporary beside its target, and only when all are
    complete are they renamed into place.  On any failure before that, none of
    this call's files remain and existing files are intact.  (A SIGKILL during
    the renames may leave some new files, each complete.)

    Parameters
    ----------
    plan
        The plan (with ``schedule`` when timed: the steps CSV then gains
        start/end seconds and the picture a Gantt strip).
    points
        The planned :class:`~coverplan.io.PointSet` (or (N, 2) coordinates
        where no output needs the tools).
    plan_json, plot, html, steps_csv, excellon_dir, points_csv
        Targets (None: not written); see :func:`output_targets`.  ``points_csv``
        writes the planned points as ``x,y`` (the input the plan refers to);
        ``gcode`` one synchronised LinuxCNC program (:mod:`coverplan.io.gcode`,
        in ``gcode_units`` with the head axes ``gcode_axes``) and its sample
        configuration beside it.
    force
        Replace existing files.
    inputs
        Input paths no output may replace.
    on_committed
        Called once every file is in place (see :func:`coverplan.io.files.commit_files`).

    Returns
    -------
    list of Path
        The files written.
    """
    from .files import commit_files

    targets = output_targets(
        plan_json=plan_json,
        plot=plot,
        html=html,
        steps_csv=steps_csv,
        excellon_dir=excellon_dir,
        points_csv=points_csv,
        gcode=gcode,
        gcode_axes=gcode_axes,
        gcode_units=gcode_units,
        robots=plan.machine.robots,
        inputs=inputs,
        force=force,
        create_folders=True,
    )
    step_pass = plan.step_pass
    pass_tools = plan.pass_tools if step_pass is not None else None
    report = plan.schedule
    files: list[tuple] = []
    if "gcode" in targets:  # made first: a plan the machine cannot take writes nothing
        from .gcode import gcode_files

        files += gcode_files(
            targets["gcode"], plan, points, units=gcode_units, axes=gcode_axes, passes=step_pass, title=title
        )
    if "points_csv" in targets:
        from .points import points_csv_text

        xy = points.xy if isinstance(points, PointSet) else np.asarray(points, dtype=np.float64)
        files.append((targets["points_csv"], points_csv_text(xy).encode()))
    if "plan_json" in targets:
        files.append((targets["plan_json"], plan.to_json_text().encode()))
    if "plot" in targets:
        from ..plotting import figure_bytes, plot_plan

        xy = points.xy if isinstance(points, PointSet) else np.asarray(points, dtype=np.float64)
        files.append(
            (
                targets["plot"],
                figure_bytes(
                    plot_plan(xy, plan, report=report, title=title), targets["plot"].suffix.lstrip(".").lower()
                ),
            )
        )
    if "html" in targets:
        from ..html import html_text

        files.append(
            (targets["html"], html_text(plan, points, passes=step_pass, tools=pass_tools, report=report).encode())
        )
    if "steps_csv" in targets:
        times = None if report is None else (report.start, report.end)
        files.append(
            (
                targets["steps_csv"],
                steps_csv_text(plan, points, passes=step_pass, tools=pass_tools, times=times).encode(),
            )
        )
    if "excellon" in targets:
        if not isinstance(points, PointSet):
            raise InputError("the heads' Excellon programs need the points with their tools (a PointSet)")
        _check_match(plan, points)
        for r, f in enumerate(targets["excellon"]):
            files.append((f, excellon_head_text(plan, points, r, passes=step_pass, machine_name=machine_name).encode()))
    commit_files(files, force=force, on_committed=on_committed)
    return [f[0] for f in files]
