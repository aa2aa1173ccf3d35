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

import os
from pathlib import Path

import numpy as np

from ..exceptions import InputError
from ..plan import Plan
from .heads import (
    _check_match,
    _check_passes,
    excellon_head_text,
    tool_codes,
    write_excellon_heads,
)
from .points import atomic_write
from .pointset import PointSet

__all__ = ["write_steps_csv", "write_excellon_heads", "excellon_head_text", "tool_codes"]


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
    report=None,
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
        "points_csv": Path, "excellon": [head0.drl, ...], "gcode": Path,
        "report": Path}`` for
        the outputs asked for (the G-code program's LinuxCNC configuration
        folder is checked with it).

    Raises
    ------
    InputError
        One line naming the target and what is wrong with it.
    """
    from .files import check_target, distinct_targets

    out: dict[str, object] = {}
    named = [
        ("plan_json", plan_json, "plan file"),
        ("plot", plot, "plot file"),
        ("html", html, "HTML page"),
        ("steps_csv", steps_csv, "steps CSV"),
        ("points_csv", points_csv, "points CSV"),
        ("gcode", gcode, "G-code program"),
        ("report", report, "job report"),
    ]
    for key, path, what in named:
        if path is None:
            continue
        p = Path(os.fspath(path))
        if key == "plot" and p.suffix.lower() not in PLOT_SUFFIXES:
            raise InputError(
                f"{p}: a plot is written as {', '.join(PLOT_SUFFIXES)}; the name ends in {p.suffix or 'nothing'}"
            )
        if key == "report":
            from .report import REPORT_SUFFIXES

            if p.suffix.lower() not in REPORT_SUFFIXES:
                raise InputError(
                    f"{p}: a job report is written as {', '.join(REPORT_SUFFIXES)};"
                    f" the name ends in {p.suffix or 'nothing'}"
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
    report=None,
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
        where no output needs the tools, or the list of point sets given to
        ``solve``).  When the plan records a transform (``SolveParams.transform``)
        and the point set carries none, it is applied here: every output is in
        the plan's machine coordinates.
    plan_json, plot, html, steps_csv, excellon_dir, points_csv
        Targets (None: not written); see :func:`output_targets`.  ``points_csv``
        writes the planned points as ``x,y`` (the input the plan refers to);
        ``gcode`` one synchronised LinuxCNC program (:mod:`coverplan.io.gcode`,
        in ``gcode_units`` with the head axes ``gcode_axes``) and its sample
        configuration beside it; ``report`` the job report
        (:mod:`coverplan.io.report`: ``.md``, ``.csv`` or ``.json``; the plan's
        own ``report`` when it has one, else one made here without seconds).
        With a ``tools`` record in the plan the points' tools become the bits
        that drill them (:func:`coverplan.io.toolmap.apply_mapping`) in every output.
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

    if plan.tools is not None and isinstance(points, PointSet):
        from .toolmap import apply_mapping

        points = apply_mapping(points, plan.tools)  # the holes with the bits that drill them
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
        report=report,
        inputs=inputs,
        force=force,
        create_folders=True,
    )
    from .combine import planned_points

    points = planned_points(plan, points)  # a list of point sets combined; the plan's transform applied
    step_pass = plan.step_pass
    pass_tools = plan.pass_tools if step_pass is not None else None
    schedule = plan.schedule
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
        from ..pictures.plotting import figure_bytes, plot_plan

        xy = points.xy if isinstance(points, PointSet) else np.asarray(points, dtype=np.float64)
        files.append(
            (
                targets["plot"],
                figure_bytes(
                    plot_plan(xy, plan, report=schedule, title=title), targets["plot"].suffix.lstrip(".").lower()
                ),
            )
        )
    if "html" in targets:
        from ..pictures.html import html_text

        page = html_text(plan, points, passes=step_pass, tools=pass_tools, report=schedule, job=plan.report)
        files.append((targets["html"], page.encode()))
    if "steps_csv" in targets:
        times = None if schedule is None else (schedule.start, schedule.end)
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
    if "report" in targets:
        from .report import job_report, report_text

        job = plan.report if plan.report is not None else job_report(plan, points)
        files.append((targets["report"], report_text(job, targets["report"].suffix.lower().lstrip(".")).encode()))
    commit_files(files, force=force, on_committed=on_committed)
    return [f[0] for f in files]
