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
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from coverplan.choices import OUTPUTS
from coverplan.exceptions import InputError
from coverplan.io.read.pointset import PointSet
from coverplan.io.write.files import atomic_write, check_target, commit_files, distinct_targets, earlier_set, resolved
from coverplan.io.write.heads import (
    _check_match,
    _check_passes,
    excellon_head_text,
    tool_codes,
    write_excellon_heads,
)
from coverplan.plan import Plan, Result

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
    k = plan.machine.heads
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


PLOT_SUFFIXES = OUTPUTS["plot"].suffixes


@dataclass(frozen=True)
class OutputJob:
    """What every output's render function reads: the plan, its points and the write options."""

    plan: Plan
    points: object
    title: str | None = None
    gcode_units: str = "mm"
    gcode_axes: object = None
    machine_name: str = "coverplan"

    @property
    def step_pass(self):
        return self.plan.step_pass

    @property
    def pass_tools(self):
        return self.plan.pass_tools if self.plan.step_pass is not None else None

    @property
    def xy(self) -> np.ndarray:
        """The points' coordinates, (N, 2) float64."""
        pts = self.points
        return pts.xy if isinstance(pts, PointSet) else np.asarray(pts, dtype=np.float64)


def render_steps_csv(job: OutputJob, target) -> list[tuple]:
    """The steps CSV of :data:`coverplan.choices.OUTPUTS` (with start/end seconds when the plan is timed)."""
    schedule = job.plan.schedule
    times = None if schedule is None else (schedule.start, schedule.end)
    text = steps_csv_text(job.plan, job.points, passes=job.step_pass, tools=job.pass_tools, times=times)
    return [(target, text.encode())]


def output_targets(
    *,
    gcode_axes=None,
    gcode_units: str = "mm",
    heads: int = 1,
    inputs=(),
    force: bool = False,
    create_folders: bool = False,
    **targets,
) -> dict[str, object]:
    """Check every output target before any work is done; return the files each output will write.

    ``targets`` are the outputs of :data:`coverplan.choices.OUTPUTS` by name (None: not written).  Every
    target must be writable (its folder exists and is a folder, or with ``create_folders`` can be made),
    distinct from the others and from the ``inputs``, of a known kind (a plot ends in .png, .svg or .pdf),
    and an existing file is only replaced with ``force``.

    ``inputs`` are every file the call reads (drill files, machine TOML, tool map, fiducials): no output
    may be one of them, by path after symlinks or by inode (a hard link), and no file of an earlier set
    that an output would remove (:attr:`coverplan.choices.Output.sets`) either; such files are only
    removed with ``force``.

    Returns
    -------
    dict
        The files of each output asked for, by name: ``{"plan_json": Path, ..., "excellon": [head0.drl,
        ...], "gcode": Path, "linuxcnc": [...]}`` (the G-code program's LinuxCNC configuration is
        checked with it).

    Raises
    ------
    InputError
        One line naming the target and what is wrong with it.
    TypeError
        For a name that is no output.
    """
    return _checked(gcode_axes, gcode_units, heads, inputs, force, create_folders, targets)[0]


def _checked(gcode_axes, gcode_units, heads, inputs, force, create_folders, targets) -> tuple[dict, dict, list]:
    """:func:`output_targets`, what each output's render function is given (its first part) and the files of
    earlier sets the commit removes."""
    unknown = sorted(set(targets) - set(OUTPUTS))
    if unknown:
        raise TypeError(f"unknown outputs {', '.join(unknown)} (expected some of {', '.join(OUTPUTS)})")
    options = {"gcode_axes": gcode_axes, "gcode_units": gcode_units, "force": force}
    out: dict[str, object] = {}
    given: dict[str, object] = {}
    sets: dict[str, list[Path]] = {}
    for name, entry in OUTPUTS.items():
        path = targets.get(name)
        if path is None:
            continue
        p = Path(os.fspath(path))
        if entry.suffixes is not None and p.suffix.lower() not in entry.suffixes:
            noun = entry.what.removesuffix(" file")
            raise InputError(
                f"{p}: a {noun} is written as {', '.join(entry.suffixes)}; the name ends in {p.suffix or 'nothing'}"
            )
        if not entry.folder:
            check_target(p, entry.what, force=force, folder_may_be_missing=create_folders)
        parts = {name: p} if entry.files is None else entry.targets(p, heads, options)
        out.update(parts)
        given[name] = next(iter(parts.values()))
        for part, pattern in entry.sets:
            files = parts.get(part) or []
            for folder in dict.fromkeys(Path(f).parent for f in files):
                sets.setdefault(entry.what, []).extend(earlier_set(folder, pattern, keep=files))
    written = {resolved(f) for v in out.values() for f in (v if isinstance(v, list) else [v])}
    removed = {what: [f for f in fs if resolved(f) not in written] for what, fs in sets.items()}
    removed = {what: fs for what, fs in removed.items() if fs}
    for what, fs in removed.items():
        if not force:
            raise InputError(
                f"{fs[0]}: of an earlier {what} set that this run ({heads} head{'s' if heads != 1 else ''})"
                " does not write, and would remove: use --force to replace the whole set"
            )
    distinct_targets(out, inputs, removed=removed)
    return out, given, [f for fs in removed.values() for f in fs]


def write_outputs(
    result: Result,
    *,
    gcode_units: str = "mm",
    gcode_axes=None,
    force: bool = False,
    inputs=(),
    title: str | None = None,
    machine_name: str = "coverplan",
    on_committed=None,
    **targets,
) -> Written:
    """Write every asked-for output of ``plan``, all committed together.

    Each output is rendered in memory first (the plan JSON, the picture, the
    player page, the steps CSV, one Excellon program per head), then every
    file is written to a temporary beside its target, and only when all are
    complete are they renamed into place.  The plan JSON is rendered last: a
    plan with timings records in its ``timings.write`` the seconds the other
    outputs took to render (its own rendering and the commit come after).
    Writing is outside ``SolveParams.time_limit``.  On any failure before that, none of
    this call's files remain and existing files are intact.  (A SIGKILL during
    the renames may leave some new files, each complete.)  A folder of a set of
    files (the head programs, the LinuxCNC configuration) holds the new set
    only: files of an earlier set that it does not replace are removed in the
    same commit (with ``force``; see :func:`output_targets`).

    Parameters
    ----------
    result
        What :func:`coverplan.solve` returned: the plan (with ``schedule`` when timed, the steps CSV then
        gains start/end seconds and the picture a Gantt strip) and its points as planned, which every
        output takes as they are (machine coordinates, the bits as tools).  A plan read from a file goes
        with the points it was planned for: ``Result(plan, points)``.
    **targets
        The outputs of :data:`coverplan.choices.OUTPUTS` by name (``plan_json``, ``plot``, ``html``,
        ``steps_csv``, ``excellon_dir``, ``points_csv``, ``gcode``, ``report``; None: not written), each
        described there; see :func:`output_targets`.  ``gcode`` is written in ``gcode_units`` with the
        head axes ``gcode_axes``; ``report`` renders the plan's own ``report`` (planned with
        ``SolveParams(report=True)``; InputError without one).
    force
        Replace existing files.
    inputs
        Every file the call read (drill files, machine TOML, tool map, fiducials): no output may replace
        or remove one.
    on_committed
        Called once every file is in place (see :func:`coverplan.io.write.files.commit_files`).

    Returns
    -------
    Written
        The files written (a list of Path); its ``removed`` lists the files of earlier sets removed.
    """
    plan = result.plan
    _, given, earlier = _checked(gcode_axes, gcode_units, plan.machine.heads, inputs, force, True, targets)
    if "report" in given and plan.report is None:
        raise InputError("the job report is made while planning: solve with SolveParams(report=True), as --report does")
    job = OutputJob(plan, result.points, title, gcode_units, gcode_axes, machine_name)
    t0 = time.perf_counter()
    rendered: dict[str, list] = {}
    for name, target in given.items():  # in the registry's order: the G-code program first
        if name != "plan_json":
            rendered[name] = OUTPUTS[name].rendered(job, target)
    if "plan_json" in given:  # last: a plan with timings records the writing of the other outputs
        own = job
        if plan.timings:
            timed = replace(plan, timings={**plan.timings, "write": round(time.perf_counter() - t0, 4)})
            own = replace(job, plan=timed)
        rendered["plan_json"] = OUTPUTS["plan_json"].rendered(own, given["plan_json"])
    files: list[tuple] = [f for name in given for f in rendered[name]]
    made = {Path(os.fspath(f[0])) for f in files}  # a renderer may write more than was checked (M150+r)
    removed = commit_files(files, force=force, on_committed=on_committed, remove=[f for f in earlier if f not in made])
    return Written([f[0] for f in files], removed)


class Written(list):
    """The files :func:`write_outputs` wrote (a list of Path), with ``removed``: those of earlier sets it removed."""

    def __init__(self, files=(), removed=()) -> None:
        super().__init__(files)
        self.removed: list[Path] = list(removed)
