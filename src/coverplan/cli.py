"""The ``coverplan`` command: plan, verify, demo, sweep, tsp.

A thin face over the public API: options become a
:class:`~coverplan.planner.SolveParams`, :func:`coverplan.solve` plans and
:func:`coverplan.write_outputs` writes; progress bars and printing live here
only.  Every error, option parsing included, is one line
``coverplan: error: ...`` on stderr with exit code 2; every output target is
checked before any work and all outputs of a run are committed together.

Signals: SIGINT and SIGTERM are caught from the first moment (before numpy
and numba are imported).  Until a plan exists they end the run with exit 130
and nothing written; while the planner optimises, the first one asks it to
stop and keep its best valid plan (written, marked ``interrupted``, exit
130) and a second one aborts at once, writing nothing.
"""

from __future__ import annotations

import functools
import sys
import time
from contextlib import contextmanager
from importlib import resources
from pathlib import Path

import click

from .exceptions import InputError

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
MAX_MESSAGE = 400  # characters of an error message shown (the rest is cut: never a screenful of input)
DEMO_WIDTH_MM = 450.0


def _err_console():
    from rich.console import Console

    return Console(stderr=True, highlight=False, markup=False)  # file names are plain text, brackets and all


@contextmanager
def _progress(quiet: bool):
    """Yield a ``progress(stage, fraction)`` callback that drives a rich display on stderr."""
    if quiet:
        yield None
        return
    from rich.progress import BarColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    prog = Progress(
        SpinnerColumn(),
        TextColumn("{task.description:<10}"),
        BarColumn(),
        TextColumn("{task.percentage:>3.0f}%"),
        TimeElapsedColumn(),
        console=_err_console(),
        transient=False,
    )
    tasks: dict[str, int] = {}

    def cb(stage: str, fraction: float) -> None:
        if stage not in tasks:
            tasks[stage] = prog.add_task(stage, total=1.0)
        prog.update(tasks[stage], completed=max(0.0, min(1.0, float(fraction))))

    with prog:
        yield cb


def _short(msg: str) -> str:
    """One line, at most MAX_MESSAGE characters."""
    msg = " ".join(str(msg).split())
    return msg if len(msg) <= MAX_MESSAGE else msg[: MAX_MESSAGE - 1] + "…"


def _fail(msg: str, code: int = EXIT_BAD_INPUT):
    click.echo(f"coverplan: error: {_short(msg)}", err=True)
    sys.exit(code)


_COMMITTING = {"now": False, "done": False}


def _interrupted(signum=None, frame=None):
    """Outside the planner's own handling: while outputs are committed, abort them (their temporaries are
    removed on the way out); once they are in place the run is over and the signal is let be; at any other
    moment nothing is being written, so end at once (a library that is being imported could otherwise turn
    the interruption into an error of its own)."""
    if _COMMITTING["done"]:
        return
    if _COMMITTING["now"]:
        raise KeyboardInterrupt
    _exit_interrupted()


def _committed() -> None:
    _COMMITTING["done"] = True


def _exit_interrupted() -> None:
    """Exit 130 with one line, at once: the outputs are committed together or not at all, so nothing is pending.

    (``os._exit``: an interpreter that saw a KeyboardInterrupt inside an import may otherwise end by SIGINT.)
    """
    import os

    click.echo("coverplan: interrupted", err=True)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(EXIT_INTERRUPTED)


def _early_signals() -> None:
    """SIGINT / SIGTERM end the run cleanly (exit 130, nothing written) until the planner takes them over."""
    import signal

    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            signal.signal(sig, _interrupted)
        except (ValueError, OSError):  # not the main thread: leave the handlers alone
            return


class _Group(click.Group):
    """One line for every error: InputError and usage errors exit 2, anything unexpected exits 1."""

    def main(self, args=None, prog_name=None, **kwargs):
        _COMMITTING.update(now=False, done=False)  # a new run (in-process callers run several)
        _early_signals()
        try:
            return super().main(args=args, prog_name=prog_name, standalone_mode=False, **kwargs)
        except click.exceptions.Exit as e:
            sys.exit(e.exit_code)
        except click.UsageError as e:
            _fail(e.format_message() if not e.ctx else f"{e.ctx.command_path}: {e.format_message()}")
        except click.ClickException as e:
            _fail(e.format_message())
        except (KeyboardInterrupt, click.exceptions.Abort):
            _exit_interrupted()
        except InputError as e:
            _fail(str(e))
        except SystemExit:
            raise
        except RecursionError:
            _fail("the input nests too deeply to be read")
        except MemoryError:
            click.echo("coverplan: error: out of memory (see --max-memory)", err=True)
            sys.exit(1)
        except Exception as e:  # noqa: BLE001 - never a traceback for the user
            click.echo(f"coverplan: internal error: {type(e).__name__}: {_short(e)}", err=True)
            sys.exit(1)


def _positive_seconds(ctx, param, value):
    """A click callback: None, or a finite number of seconds > 0."""
    import math

    if value is not None and not (value > 0 and math.isfinite(value)):
        raise click.BadParameter(f"must be a finite number of seconds > 0, got {value}")
    return value


def _threads_option(f):
    f = click.option(
        "--deterministic",
        is_flag=True,
        help="The same plan whatever the thread count (the TSP engine's segments depend on the input only).",
    )(f)
    return click.option(
        "--threads",
        type=click.IntRange(min=1),
        default=None,
        help="Threads (default: the cores this process may use). 2 or more run independent stages side by side "
        "and improve segments of the TSP tour at once (the same plan for every count only with --deterministic).",
    )(f)


def _seed(ctx, param, value):
    if value is not None and not 0 <= value < 2**63:
        raise click.BadParameter(f"must be a whole number in [0, 2**63), got {value}")
    return value


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="coverplan")
def main():
    """Plan multi-head drilling: split points among K heads, order them, verify."""


def _read_options(f):
    f = click.option(
        "--scale", type=float, default=None, help="Multiply input coordinates by this (e.g. TSPLIB units to mm)."
    )(f)
    f = click.option(
        "--fit",
        "fit",
        type=float,
        default=None,
        metavar="WIDTH_MM",
        help="Shift to the origin and scale so the larger side spans WIDTH_MM.",
    )(f)
    f = click.option(
        "--units", type=click.Choice(["mm", "inch"]), default=None, help="Excellon: units for files that don't say."
    )(f)
    f = click.option(
        "--number-format",
        default=None,
        metavar="I.D",
        help="Excellon: integer and decimal digits, e.g. 2.5, for files that don't say.",
    )(f)
    f = click.option(
        "--zeros",
        type=click.Choice(["leading", "trailing"]),
        default=None,
        help="Excellon: which zeros the file suppresses.",
    )(f)
    f = click.option(
        "--format",
        "fmt",
        type=click.Choice(["csv", "tsplib", "excellon"]),
        default=None,
        help="Input format (default: detected from the content).",
    )(f)
    return f


def _machine_options(f):
    f = click.option("--robots", "-k", type=int, default=2, show_default=True, help="Number of heads K (>= 1).")(f)
    f = click.option(
        "--delta", type=float, default=8.0, show_default=True, help="Half the footprint side Δ, mm (> 0)."
    )(f)
    f = click.option(
        "--s-min", "s_min", type=float, default=96.0, show_default=True, help="Least head spacing s_min, mm (>= 0)."
    )(f)
    f = click.option(
        "--y-rule",
        type=click.Choice(["range", "mean"]),
        default="range",
        show_default=True,
        help="Tuple y rule: the contract's range <= 2Δ, or the paper's Eq. 6 mean rule (stricter).",
    )(f)
    f = _spacing_option(f)
    return f


def _spacing_option(f, default="gantry"):
    return click.option(
        "--spacing",
        type=click.Choice(["gantry", "paper"]),
        default=default,
        show_default=default is not None,
        help="x rule: gantry (heads a < b keep (b-a)*s_min - 2Δ, what a gantry can carry) or "
        "paper (Eq. 6: every pair keeps s_min - 2Δ; K >= 3 plans a gantry may not execute)."
        + ("" if default else " Default: the plan's own."),
    )(f)


def _report_crowding(machine, xy, quiet: bool) -> None:
    """One stderr line when the board is too narrow for every head to work at once."""
    if machine.robots < 2 or xy.shape[0] == 0:
        return
    width = float(xy[:, 0].max() - xy[:, 0].min())
    fit = machine.max_busy(width)
    if fit < machine.robots:
        click.echo(
            f"coverplan: at most {fit} of the {machine.robots} heads can work at once on this "
            f"{width:.6g} mm wide input under the {machine.spacing} spacing rule; the others park "
            f"outside it",
            err=True,
        )


def _summary(plan, title: str) -> None:
    from rich.console import Console
    from rich.table import Table

    m = plan.metrics
    t = Table(title=title, show_header=False, title_justify="left")
    t.add_column("", style="bold")
    t.add_column("", justify="right")
    t.add_row("points", f"{plan.n_points}")
    t.add_row("heads K", f"{plan.machine.robots}  (Δ = {plan.machine.delta:g} mm, s_min = {plan.machine.s_min:g} mm)")
    t.add_row("steps", f"{plan.n_steps}")
    if plan.split:
        sp = plan.split
        full_name = "pairs" if plan.machine.robots == 2 else "full tuples"
        t.add_row(
            "split",
            f"{sp.method}: {sp.full} {full_name}, {sp.singletons} singletons"
            + (f", bound {sp.upper_bound}" if sp.upper_bound is not None else "")
            + (" (certified optimal)" if sp.certified else ""),
        )
    t.add_row("travel", f"{m.travel:.3f} mm")
    if m.single_robot_travel is not None:
        t.add_row("single-head travel", f"{m.single_robot_travel:.3f} mm")
        t.add_row("travel ratio K/1", f"{m.travel / m.single_robot_travel:.3f}" if m.single_robot_travel else "-")
        weight = m.weight if m.weight is not None else 0.5
        t.add_row(f"gain (Eq. 5, w = {weight:g})", "∞" if m.gain is None else f"{m.gain:.3f}")
    if m.time is not None:
        tm = m.time
        t.add_row(
            f"makespan on {tm.machine or 'machine'}",
            f"{tm.synchronous:.2f} s synchronous, {tm.overlapped:.2f} s overlapped",
        )
        if tm.single_head is not None:
            t.add_row("single-head makespan", f"{tm.single_head:.2f} s (time gain {tm.gain_overlapped:.3f})")
    t.add_row("seconds", ", ".join(f"{k} {v:.2f}" for k, v in plan.timings.items()))
    Console(markup=False).print(t)  # "bad[x].csv" stays bad[x].csv


def _report_input(ps, quiet: bool) -> None:
    """Say on stderr what the reader skipped or guessed (routed slots, assumed formats)."""
    meta = ps.meta or {}
    for key in ("guessed", "doubt", "implied"):  # said even with --quiet: the holes depend on it
        if meta.get(key):
            click.echo(f"coverplan: {ps.source}: {meta[key]}", err=True)
    if meta.get("slots"):
        click.echo(
            f"coverplan: {ps.source}: {meta['slots']} routed slots are not drill hits and are left out", err=True
        )
    if not quiet:
        for w in meta.get("warnings") or []:
            click.echo(f"coverplan: {ps.source}: {w}", err=True)


def _panelise(ps, panel: str, pitch: str | None, gap: str | None):
    """Step and repeat ``ps`` into the panel ``NXxNY`` of the options (or of a plan's ``input``)."""
    from .io.panel import panelise, parse_pair, parse_panel

    nx, ny = parse_panel(panel)
    return panelise(
        ps,
        nx,
        ny,
        pitch=parse_pair(pitch, name="pitch") if pitch else None,
        gap=parse_pair(gap, name="gap", allow_single=True) if gap else None,
    )


@contextmanager
def _graceful_stop():
    """SIGINT / SIGTERM ask the planner to stop and keep its best plan; a second one aborts."""
    import signal
    import threading

    event = threading.Event()

    def handler(signum, frame):
        if event.is_set():
            raise KeyboardInterrupt
        event.set()

    old = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield event.is_set
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


def _solve(ps, machine, params, *, quiet, input_meta, stop=None):
    from ._numba_cache import COMPILE_SECONDS, kernels_cached
    from .planner import solve

    if params.time_limit is not None and not kernels_cached():  # said even with --quiet: the limit cannot hold
        click.echo(
            f"coverplan: first run: compiling the planner's kernels takes about {COMPILE_SECONDS} s more;"
            " the time limit holds from the next run on",
            err=True,
        )

    with _progress(quiet) as cb:
        return solve(ps, machine, params, input_meta=input_meta, progress=cb, stop=stop)


@main.command("plan")
@click.argument("input_path", metavar="INPUT", type=click.Path(path_type=Path))
@click.option("-o", "--output", type=click.Path(path_type=Path), required=True, help="Plan JSON to write.")
@_machine_options
@_read_options
@click.option(
    "--split",
    "split",
    type=click.Choice(["best", "greedy", "exact"]),
    default="best",
    show_default=True,
    help="Splitting strategy (exact: K = 2 only).",
)
@click.option("--baseline/--no-baseline", default=False, help="Also plan a single head and report the gain (Eq. 5).")
@click.option("--weight", "-w", type=float, default=0.5, show_default=True, help="w of Eq. 5, in [0, 1].")
@click.option("--seed", type=int, default=0, show_default=True, callback=_seed)
@click.option(
    "--time-limit",
    type=float,
    default=None,
    callback=_positive_seconds,
    help="Seconds for the planning (default: no limit).",
)
@click.option("--plot", type=click.Path(path_type=Path), default=None, help="Also draw the plan (.png, .svg, .pdf).")
@click.option(
    "--html",
    "html_out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Also write a self-contained page that plays the plan step by step.",
)
@click.option(
    "--steps-csv",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Also write one CSV row a step: step, pass, tool, and x, y, point of each head.",
)
@click.option(
    "--excellon-out",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Also write one Excellon program per head (head0.drl, ...) into this folder.",
)
@click.option(
    "--gcode-out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Also write one synchronised G-code program for LinuxCNC (a block a step: one G0 for table and "
    "heads, M100+r P<dx> Q<dy> per firing head) and a sample LinuxCNC configuration beside it.",
)
@click.option(
    "--gcode-units",
    type=click.Choice(["mm", "inch"]),
    default="mm",
    show_default=True,
    help="Units of the G-code program.",
)
@click.option(
    "--gcode-axes",
    default=None,
    metavar="LETTERS",
    help="Axis letter of each head, left to right (default XUVWZABC; the table is Y).",
)
@click.option(
    "--tools",
    "tools_mode",
    type=click.Choice(["passes", "merge"]),
    default="passes",
    show_default=True,
    help="passes: each drill tool its own pass, smallest diameter first; merge: all holes as one set.",
)
@click.option("--panel", default=None, metavar="NXxNY", help="Step and repeat the board into an NX x NY panel.")
@click.option("--pitch", default=None, metavar="PX,PY", help="Panel: offset between board copies, mm.")
@click.option("--gap", default=None, metavar="G|GX,GY", help="Panel: gap between the copies' extents, mm.")
@click.option(
    "--machine",
    "machine_arg",
    default=None,
    metavar="M.toml|laser|mechanical",
    help="Kinematics (axis speeds, accelerations, dwell): report makespans; needed by --objective time.",
)
@click.option(
    "--objective",
    type=click.Choice(["travel", "gain", "time"]),
    default="travel",
    show_default=True,
    help="What the joint search of partners and order minimises: fewest steps then travel (mm), the "
    "gain of Eq. 5 (--weight), or the machine's time (needs --machine); never worse than one head.",
)
@click.option(
    "--max-memory",
    type=float,
    default=None,
    metavar="MB",
    help="Refuse inputs whose estimated peak memory exceeds this (default: the memory available).",
)
@click.option(
    "--timings/--no-timings",
    default=True,
    show_default=True,
    help="Record seconds per stage in the plan (without them, the same seed gives a byte-identical file).",
)
@_threads_option
@click.option("--force", is_flag=True, help="Overwrite existing output files.")
@click.option("--quiet", "-q", is_flag=True, help="No progress display and no summary.")
def plan_cmd(
    input_path,
    output,
    robots,
    delta,
    s_min,
    y_rule,
    spacing,
    scale,
    fit,
    fmt,
    units,
    number_format,
    zeros,
    split,
    baseline,
    weight,
    seed,
    time_limit,
    plot,
    html_out,
    steps_csv,
    excellon_out,
    gcode_out,
    gcode_units,
    gcode_axes,
    tools_mode,
    panel,
    pitch,
    gap,
    machine_arg,
    objective,
    max_memory,
    timings,
    threads,
    deterministic,
    force,
    quiet,
):
    """Plan INPUT (CSV x,y mm, TSPLIB .tsp, or Excellon) and write the plan JSON."""
    machine, params = _plan_choices(
        robots,
        delta,
        s_min,
        y_rule,
        spacing,
        max_memory=max_memory,
        machine_arg=machine_arg,
        split=split,
        objective=objective,
        tools_mode=tools_mode,
        baseline=baseline,
        weight=weight,
        seed=seed,
        time_limit=time_limit,
        threads=threads,
        deterministic=deterministic,
    )
    gcode = {"gcode": gcode_out, "gcode_units": gcode_units, "gcode_axes": gcode_axes}
    outputs = {"plot": plot, "html": html_out, "steps_csv": steps_csv, "excellon_dir": excellon_out, **gcode}
    _check_plan_targets(output, outputs, machine.robots, input_path, force)
    if (pitch or gap) and not panel:
        raise InputError("--pitch and --gap need --panel NXxNY")
    read = {"fmt": fmt, "scale": scale, "fit": fit, "units": units, "number_format": number_format, "zeros": zeros}
    panel_options = {"panel": panel, "pitch": pitch, "gap": gap}
    t0 = time.perf_counter()
    ps = _read_plan_input(input_path, read, panel_options, max_memory, machine.robots)
    meta = _input_meta(ps, input_path, read, panel_options, tools_mode)
    _report_input(ps, quiet)
    _report_crowding(machine, ps.xy, quiet)
    read_s = time.perf_counter() - t0
    with _graceful_stop() as stop:
        p = _solve(ps, machine, params, quiet=quiet, input_meta=meta, stop=stop)
        if stop():
            p.interrupted = True
    # from here a signal aborts at once: the outputs are committed together or not at all
    p.timings = {"read": read_s, **p.timings} if timings else {}
    _write_outputs(
        p,
        ps,
        output=output,
        plot=plot,
        html_out=html_out,
        steps_csv=steps_csv,
        excellon_out=excellon_out,
        force=force,
        quiet=quiet,
        title=f"coverplan plan {input_path}",
        inputs=[input_path],
        **gcode,
    )
    if p.interrupted:
        click.echo("coverplan: interrupted: wrote the best valid plan found so far", err=True)
        sys.exit(EXIT_INTERRUPTED)


def _plan_choices(robots, delta, s_min, y_rule, spacing, *, max_memory, machine_arg, tools_mode, **choices):
    """The machine (its geometry from the kinematics where they give one) and the :class:`SolveParams` of the options."""
    from .machine import Machine
    from .planner import SolveParams

    machine = Machine(robots, delta, s_min, y_rule, spacing)
    if max_memory is not None and not max_memory > 0:
        raise InputError(f"--max-memory must be > 0 MB, got {max_memory}")
    if choices["objective"] == "time" and machine_arg is None:
        raise InputError("--objective time needs --machine (a TOML file, or the preset laser or mechanical)")
    params = SolveParams(kinematics=machine_arg, tools=tools_mode, max_memory_mb=max_memory, **choices)
    spec = params.spec()
    if spec is not None:
        machine = spec.machine(robots=robots, base=machine)
    return machine, params


def _check_plan_targets(output, outputs: dict, robots: int, input_path, force: bool) -> None:
    """Every output of ``coverplan plan`` writable before any work (see :func:`coverplan.io.outputs.output_targets`)."""
    from .io.outputs import output_targets

    output_targets(
        plan_json=output,
        plot=outputs["plot"],
        html=outputs["html"],
        steps_csv=outputs["steps_csv"],
        excellon_dir=outputs["excellon_dir"],
        gcode=outputs["gcode"],
        gcode_units=outputs["gcode_units"],
        gcode_axes=outputs["gcode_axes"],
        robots=robots,
        inputs=[input_path],
        force=force,
    )


def _read_plan_input(input_path, read: dict, panel_options: dict, max_memory, robots: int):
    """The points to plan: the input read with the read options, stepped into a panel when asked for."""
    from .io import read_points
    from .io.points import read_limits

    limits = read_limits(max_memory, robots if max_memory is not None else 1)
    ps = read_points(input_path, limits=limits, **read)
    if panel_options["panel"]:
        ps = _panelise(ps, panel_options["panel"], panel_options["pitch"], panel_options["gap"])
    return ps


def _input_meta(ps, input_path, read: dict, panel_options: dict, tools_mode: str) -> dict:
    """The plan's ``input`` block: what the reader reported, and the options it was read with (as verify reads them)."""
    meta = {
        f"read_{k}" if k in ("scale", "fit", "offset") else k: v
        for k, v in (ps.meta or {}).items()
        if isinstance(v, (int, float, str, bool))
    }
    read_as = ps.meta or {}  # what the reader used (detected or given), so that verify reads it the same
    meta.update(
        {
            "path": str(input_path),
            "format": ps.fmt,
            "scale": read["scale"],
            "fit": read["fit"],
            "units": read_as.get("units", read["units"]),
            "number_format": read_as.get("number_format", read["number_format"]),
            "zeros": read_as.get("zeros", read["zeros"]),
            **panel_options,
            "tools": tools_mode,
        }
    )
    return meta


def _write_outputs(p, ps, *, output, plot, html_out, steps_csv, excellon_out, force, quiet, title, inputs=(), **gcode):
    """Write the plan and every asked-for output, all committed together."""
    from .io.outputs import write_outputs

    _COMMITTING["now"] = True
    try:
        written = write_outputs(
            p,
            ps,
            plan_json=output,
            plot=plot,
            html=html_out,
            steps_csv=steps_csv,
            excellon_dir=excellon_out,
            force=force,
            inputs=inputs,
            title=title,
            on_committed=_committed,
            **gcode,
        )
    finally:
        _COMMITTING["now"] = False
    if not quiet:
        _summary(p, title)
        click.echo("wrote " + ", ".join(map(str, written)), err=True)


@main.command("verify")
@click.argument("input_path", metavar="INPUT", type=click.Path(path_type=Path))
@click.argument("plan_path", metavar="PLAN.json", type=click.Path(path_type=Path))
@_read_options
@click.option(
    "--machine",
    "machine_arg",
    default=None,
    metavar="M.toml|laser|mechanical",
    help="Also simulate the motion in continuous time on this machine (both policies).",
)
@functools.partial(_spacing_option, default=None)
def verify_cmd(input_path, plan_path, scale, fit, fmt, units, number_format, zeros, machine_arg, spacing):
    """Re-check every rule of the plan contract; exit 0 when the plan holds, 1 when not.

    Exit 2 when PLAN.json is not a plan at all (unreadable, not JSON, not a
    JSON object) or INPUT cannot be read as points.  The input is read as the
    plan says it was read (its recorded --scale / --fit) unless given here.
    With --spacing the plan must hold as written and under that rule too.
    """
    from .io import FORMATS, read_points
    from .machine import Machine
    from .plan import Plan, check_plan, read_plan_json

    raw = read_plan_json(plan_path)  # checked as written, not as re-read into a Plan
    inp = raw.get("input") if isinstance(raw.get("input"), dict) else {}

    def rec(key, kinds):  # a recorded read option, ignored when it is not of its kind
        v = inp.get(key)
        return v if isinstance(v, kinds) and not isinstance(v, bool) else None

    if scale is None and fit is None:
        scale, fit = rec("scale", (int, float)), rec("fit", (int, float))
    rec_fmt = rec("format", str)
    ps = read_points(
        input_path,
        fmt=fmt or (rec_fmt if rec_fmt in FORMATS else None),
        scale=scale,
        fit=fit,
        units=units or rec("units", str),
        number_format=number_format or rec("number_format", str),
        zeros=zeros or rec("zeros", str),
    )
    if rec("panel", str):  # the plan was made for a stepped panel of this board
        ps = _panelise(ps, inp["panel"], rec("pitch", str), rec("gap", str))
    problems = check_plan(ps.xy, raw)
    m = raw.get("machine")
    if not problems and spacing is not None and m.get("spacing", "gantry") != spacing:
        problems = [
            f"--spacing {spacing}: {msg}" for msg in check_plan(ps.xy, dict(raw, machine=dict(m, spacing=spacing)))
        ]
    if problems:
        for msg in problems[:20]:
            click.echo(f"FAIL: {msg}")
        sys.exit(1)
    p = Plan.from_dict(raw)
    if spacing is not None:
        p.machine = Machine(p.machine.robots, p.machine.delta, p.machine.s_min, spacing=spacing)
    motion = ""
    if machine_arg is not None:
        from .kinematics import check_motion, resolve_machine_spec

        spec = resolve_machine_spec(machine_arg)
        for policy in ("synchronous", "overlapped"):
            problems += [
                f"{policy}: {m}"
                for m in check_motion(
                    p, spec, policy=policy, points=ps.xy, dwell=ps.dwell, tool=ps.tool, tools=ps.tools
                )
            ]
        motion = f" motion=ok({spec.name or machine_arg}, {p.machine.spacing})"
    if problems:
        for msg in problems[:20]:
            click.echo(f"FAIL: {msg}")
        sys.exit(1)
    click.echo(
        f"ok robots={p.machine.robots} points={p.n_points} steps={p.n_steps} travel={p.travel:.6f} "
        f"spacing={p.machine.spacing}{motion}"
    )


@main.command("demo")
@click.option(
    "--out",
    type=click.Path(path_type=Path),
    default=Path("coverplan-demo"),
    show_default=True,
    help="Folder for points.csv, plan.json and plan.png.",
)
@click.option("--robots", "-k", type=int, default=2, show_default=True)
@_spacing_option
@click.option("--seed", type=int, default=0, show_default=True, callback=_seed)
@click.option("--time-limit", type=float, default=None, callback=_positive_seconds, help="Seconds for the planning.")
@click.option("--quiet", "-q", is_flag=True)
def demo_cmd(out, robots, spacing, seed, time_limit, quiet):
    """Plan TSPLIB pcb3038 (a real drilled board, shipped in the package) on a 450 mm panel."""
    from .io import read_points
    from .io.outputs import output_targets, write_outputs
    from .machine import Machine
    from .planner import SolveParams

    machine = Machine(robots=robots, spacing=spacing)
    params = SolveParams(seed=seed, time_limit=time_limit, baseline=True)
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a folder")
    targets = {"points_csv": out / "points.csv", "plan_json": out / "plan.json", "plot": out / "plan.png"}
    output_targets(**targets, force=True, create_folders=True)  # the demo replaces its own files
    src = resources.files("coverplan") / "data" / "pcb3038.tsp"
    with resources.as_file(src) as path:
        t0 = time.perf_counter()
        ps = read_points(path, fit=DEMO_WIDTH_MM)
        read_s = time.perf_counter() - t0
    _report_crowding(machine, ps.xy, quiet)
    with _graceful_stop() as stop:
        p = _solve(
            ps,
            machine,
            params,
            quiet=quiet,
            stop=stop,
            input_meta={"path": "points.csv", "format": "csv", "source": "TSPLIB pcb3038", "fit": None, "scale": None},
        )
        if stop():
            p.interrupted = True
    p.timings = {"read": read_s, **p.timings}
    _COMMITTING["now"] = True
    try:
        write_outputs(p, ps, **targets, force=True, on_committed=_committed)
    finally:
        _COMMITTING["now"] = False
    if p.interrupted:
        click.echo("coverplan: interrupted: wrote the best valid plan found so far", err=True)
        sys.exit(EXIT_INTERRUPTED)
    if not quiet:
        _summary(p, f"coverplan demo: TSPLIB pcb3038 on a {DEMO_WIDTH_MM:g} mm panel")
    click.echo(f"wrote {out / 'points.csv'}, {out / 'plan.json'}, {out / 'plan.png'}")


@main.command("sweep")
@click.argument("inputs", metavar="INPUT...", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--robots", "-k", default="1,2,3,4", show_default=True, help="K values: 1,2,4 or 1:4.")
@click.option("--s-min", "s_min", default="96", show_default=True, help="s_min values, mm: 60,96 or 60:120:12.")
@click.option("--delta", default="8", show_default=True, help="Δ values, mm.")
@_spacing_option
@click.option("--objective", type=click.Choice(["travel", "time"]), default="travel", show_default=True)
@click.option(
    "--machine",
    "machine_spec",
    default=None,
    metavar="M.toml|laser|mechanical",
    help="Kinematics: adds makespans and time gains to the table.",
)
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    required=True,
    help="Folder for results.csv, tasks/ and plots/ (a rerun resumes).",
)
@click.option(
    "--scheduler", default=None, metavar="ADDRESS", help="A running dask scheduler (default: a local cluster)."
)
@click.option("--workers", type=int, default=None, help="Workers of the local cluster (default: one per core).")
@click.option("--serial", is_flag=True, default=None, help="Run in this process, without dask.")
@click.option("--split", type=click.Choice(["best", "greedy", "exact"]), default="best", show_default=True)
@click.option("--seed", type=int, default=0, show_default=True, callback=_seed)
@click.option("--time-limit", type=float, default=None, callback=_positive_seconds, help="Seconds per plan.")
@click.option("--fit", type=float, default=None, metavar="WIDTH_MM", help="Fit every input to this width (TSPLIB).")
@click.option("--weight", "-w", type=float, default=0.5, show_default=True)
@click.option("--tools", "tools_mode", type=click.Choice(["passes", "merge"]), default="passes", show_default=True)
@click.option("--retry-failed/--keep-failed", default=True, show_default=True)
@click.option("--force", is_flag=True, help="Replace tables and plots in --out that no sweep wrote.")
@click.option("--quiet", "-q", is_flag=True)
def sweep_cmd(
    inputs,
    robots,
    s_min,
    delta,
    spacing,
    objective,
    machine_spec,
    out,
    scheduler,
    workers,
    serial,
    split,
    seed,
    time_limit,
    fit,
    weight,
    tools_mode,
    retry_failed,
    force,
    quiet,
):
    """Plan every (input, K, s_min, Δ) combination, on dask.distributed when it is installed."""
    from .sweep import parse_values, run_sweep

    ks = parse_values(robots, kind=int, name="--robots")
    ss = parse_values(s_min, name="--s-min")
    ds = parse_values(delta, name="--delta")
    if time_limit is not None and not time_limit > 0:
        raise InputError(f"--time-limit must be > 0 s, got {time_limit}")
    _COMMITTING["now"] = True  # a signal stops the sweep with KeyboardInterrupt: its table is rebuilt on the way out
    with _sweep_progress(quiet) as cb:
        res = run_sweep(
            list(inputs),
            robots=ks,
            s_min=ss,
            delta=ds,
            out=out,
            scheduler=scheduler,
            workers=workers,
            split=split,
            seed=seed,
            time_limit=time_limit,
            fit=fit,
            objective=objective,
            machine_spec=machine_spec,
            serial=serial,
            progress=cb,
            weight=weight,
            tools=tools_mode,
            retry_failed=retry_failed,
            spacing=spacing,
            force=force,
        )
    _COMMITTING["now"] = False
    click.echo(
        f"wrote {out / 'results.csv'}: {len(res)} plans ({res.ran} run now, {res.skipped} stored before), "
        f"{res.failed} failed"
    )
    if res.failed:
        sys.exit(1)


@contextmanager
def _sweep_progress(quiet: bool):
    """A rich bar over the sweep's tasks; the sweep's messages (fallback, dashboard, failures) on stderr."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    prog = (
        None
        if quiet
        else Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            console=_err_console(),
        )
    )
    state = {"task": None}

    def cb(st) -> None:
        if st.message:
            (prog.console.print if prog else (lambda m: click.echo(m, err=True)))(f"coverplan: {st.message}")
        if prog is None:
            return
        eta = f", about {st.eta:.0f} s left" if st.eta is not None else ""
        desc = f"sweep ({st.mode}): {st.running} running, {st.failed} failed{eta}"
        if state["task"] is None:
            state["task"] = prog.add_task(desc, total=st.total)
        prog.update(state["task"], completed=st.done, total=st.total, description=desc)

    if prog is None:
        yield cb
        return
    with prog:
        yield cb


@main.command("tsp")
@click.argument("instance", type=click.Path(path_type=Path))
@click.option("-o", "--output", type=click.Path(path_type=Path), default=None, help="TSPLIB tour file to write.")
@click.option("--time-limit", type=float, default=None, callback=_positive_seconds, help="Seconds (wall).")
@click.option("--seed", type=int, default=0, show_default=True, callback=_seed)
@_threads_option
@click.option("--force", is_flag=True, help="Overwrite an existing tour file.")
@click.option("--quiet", "-q", is_flag=True)
def tsp_cmd(instance, output, time_limit, seed, threads, deterministic, force, quiet):
    """Solve a TSPLIB instance (MAX_2D, MAX_kD, EUC_2D, ...) in the Chebyshev metric."""
    from .io.tsplib import run_tsp_command

    r = run_tsp_command(
        instance,
        output=output,
        force=force,
        time_limit=time_limit,
        seed=seed,
        quiet=True,
        threads=threads,
        deterministic=deterministic,
    )
    click.echo(
        f"{r['name']}: nodes {r['nodes']}  length {r['length']:.6f}  time {r['seconds']:.2f} s"
        + (f"  tour {output}" if output else "")
    )


if __name__ == "__main__":  # pragma: no cover
    main()
