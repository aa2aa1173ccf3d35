"""The ``coverplan`` command: plan, verify, demo, sweep, tsp.

A thin face over the public API: the options become a
:class:`~coverplan.SolveParams` (which validates every planning choice), the
read options of :func:`coverplan.read_points` and the targets of
:func:`coverplan.write_outputs`; the choices offered are the registries of
:mod:`coverplan.choices`.  The terminal display is :mod:`coverplan.cli.console`,
the signals and the committing of outputs :mod:`coverplan.cli.signals`.  Every
error, option parsing included, is one line ``coverplan: error: ...`` on
stderr with exit code 2; every output target is checked before any work and
all outputs of a run are committed together.

A new option is one entry here whose value goes to its ``SolveParams``
field, read option or output, and whose help is taken from where that is
described (:func:`~coverplan.planner.params.option_help`,
:data:`~coverplan.choices.READ_OPTIONS`, :data:`~coverplan.choices.OUTPUTS`).
"""

from __future__ import annotations

import functools
import os
import sys
import time
from importlib import resources
from pathlib import Path

import click

from coverplan import choices
from coverplan.cli.console import fail, progress, report_crowding, report_input, short, summary, sweep_progress
from coverplan.cli.drills import DRILL_KEYS, drill_options, tool_map_of
from coverplan.cli.inputs import job_options, transform_from_options
from coverplan.cli.signals import (
    EXIT_INTERRUPTED,
    committing,
    early_signals,
    exit_interrupted,
    graceful_stop,
    new_run,
)
from coverplan.exceptions import InputError
from coverplan.planner.params import option_help

DEMO_WIDTH_MM = 450.0
_KINEMATICS = "M.toml|laser|mechanical"


class _Group(click.Group):
    """One line for every error: InputError and usage errors exit 2, anything unexpected exits 1."""

    def main(self, args=None, prog_name=None, **kwargs):
        new_run()
        early_signals()
        try:
            return super().main(args=args, prog_name=prog_name, standalone_mode=False, **kwargs)
        except click.exceptions.Exit as e:
            sys.exit(e.exit_code)
        except click.UsageError as e:
            fail(e.format_message() if not e.ctx else f"{e.ctx.command_path}: {e.format_message()}")
        except click.ClickException as e:
            fail(e.format_message())
        except (KeyboardInterrupt, click.exceptions.Abort):
            exit_interrupted()
        except InputError as e:
            fail(str(e))
        except SystemExit:
            raise
        except RecursionError:
            fail("the input nests too deeply to be read")
        except MemoryError:
            click.echo("coverplan: error: out of memory (see --max-memory)", err=True)
            sys.exit(1)
        except Exception as e:  # noqa: BLE001 - never a traceback for the user
            if _caused_by_interrupt(e):  # a signal's KeyboardInterrupt raised inside a compiled kernel's call
                exit_interrupted()
            click.echo(f"coverplan: internal error: {type(e).__name__}: {short(e)}", err=True)
            sys.exit(1)


def _caused_by_interrupt(e: BaseException) -> bool:
    """``e`` was raised because of a KeyboardInterrupt (its cause or context, e.g. numba's SystemError "returned a
    result with an exception set" when a signal handler raised during a kernel's call)."""
    seen = set()
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return True
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return False


def _positive_seconds(ctx, param, value):
    """A click callback of the ``tsp`` command (no SolveParams there): None, or a finite number of seconds > 0."""
    import math

    if value is not None and not (value > 0 and math.isfinite(value)):
        raise click.BadParameter(f"must be a finite number of seconds > 0, got {value}")
    return value


def _choice(registry, default=None, **kw):
    return dict(type=click.Choice(list(registry)), default=default, show_default=default is not None, **kw)


def _options(*specs):
    """Apply click options given as ``(args, kwargs)`` pairs, the first shown first in --help."""

    def deco(f):
        for args, kw in reversed(specs):
            f = click.option(*args, **kw)(f)
        return f

    return deco


def _planning(name, *flags, dest=None, **kw):
    """The option of the :class:`~coverplan.SolveParams` field ``name``, described there (:func:`option_help`)."""
    return (flags + (dest or name,), dict(help=option_help(name), **kw))


def _reading(name, *flags, **kw):
    """The option of the read option ``name`` of :func:`coverplan.read_points` (:data:`choices.READ_OPTIONS`)."""
    return (flags + (name,), dict(help=choices.READ_OPTIONS[name], **kw))


def _output(name, *flags, **kw):
    """The option of the output ``name`` of :func:`coverplan.write_outputs` (:data:`choices.OUTPUTS`)."""
    return (flags + (name,), dict(default=None, help=f"Also write {choices.OUTPUTS[name].help}.", **kw))


def _objective_option(offered):
    """``--objective`` with the objectives ``offered``, each described by its registry entry."""
    args, kw = _planning("objective", "--objective", **_choice(offered, "travel"))
    described = "; ".join(f"{k}: {choices.OBJECTIVES[k].help}" for k in offered)
    return args, dict(kw, help=f"{kw['help']} {described}.")


_KINEMATICS_FLAGS = dict(default=None, metavar=_KINEMATICS)
_threads_options = _options(
    _planning("threads", "--threads", type=click.IntRange(min=1), default=None),
    _planning("deterministic", "--deterministic", is_flag=True),
)

_read_options = _options(
    _reading("fmt", "--format", **_choice(choices.INPUT_FORMATS)),
    _reading("zeros", "--zeros", type=click.Choice(["leading", "trailing"]), default=None),
    _reading("number_format", "--number-format", default=None, metavar="I.D"),
    _reading("units", "--units", type=click.Choice(["mm", "inch"]), default=None),
    _reading("fit", "--fit", type=float, default=None, metavar="WIDTH_MM"),
    _reading("scale", "--scale", type=float, default=None),
    _reading("slot_cusp", "--slot-cusp", type=float, default=None, metavar="MM"),
    _reading("skip_routes", "--skip-routes", is_flag=True, default=False),
)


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


_HEADS_HELP = "Number of heads K (>= 1)."


def _machine_options(f):
    f = _spacing_option(f)
    return _options(
        (("--heads", "-k", "heads"), dict(type=int, default=2, show_default=True, help=_HEADS_HELP)),
        (("--delta",), dict(type=float, default=8.0, show_default=True, help="Half the footprint side Δ, mm (> 0).")),
        (("--s-min", "s_min"), dict(type=float, default=96.0, show_default=True, help="Least head spacing s_min, mm (>= 0).")),
        (("--y-rule",), dict(**_choice(["range", "mean"], "range"), help="Tuple y rule: the contract's range <= 2Δ, or the paper's Eq. 6 mean rule (stricter).")),
    )(f)  # fmt: skip


_PATH = click.Path(dir_okay=False, path_type=Path)
_OUTPUT_OPTIONS = (
    _output("plot", "--plot", type=click.Path(path_type=Path)),
    _output("html", "--html", type=_PATH),
    _output("steps_csv", "--steps-csv", type=_PATH),
    _output("points_csv", "--points-out", type=_PATH),
    _output("excellon_dir", "--excellon-out", type=click.Path(file_okay=False, path_type=Path)),
    _output("gcode", "--gcode-out", type=_PATH),
    (("--gcode-units",), dict(**_choice(["mm", "inch"], "mm"), help="Units of the G-code program.")),
    (("--gcode-axes",), dict(default=None, metavar="LETTERS", help="Axis letter of each head, left to right (default XUVWZABC; the table is Y).")),
    _output("report", "--report", type=_PATH),
)  # fmt: skip
_OUTPUTS = ("plot", "html", "steps_csv", "points_csv", "excellon_dir", "gcode", "gcode_units", "gcode_axes", "report")

_PLANNING_OPTIONS = (
    _planning("split", "--split", **_choice(choices.SPLIT_METHODS, "best")),
    _planning("baseline", "--baseline/--no-baseline", default=False),
    _planning("weight", "--weight", "-w", type=float, default=0.5, show_default=True),
    _planning("seed", "--seed", type=int, default=0, show_default=True),
    _planning("time_limit", "--time-limit", type=float, default=None),
    _planning("tools", "--tools", **_choice(choices.TOOL_MODES, "passes")),
    _planning("kinematics", "--kinematics", **_KINEMATICS_FLAGS),
    _objective_option(choices.OBJECTIVES),
    _planning("max_memory_mb", "--max-memory", type=float, default=None, metavar="MB"),
)
_PLANNING = ("split", "baseline", "weight", "seed", "time_limit", "tools", "kinematics", "objective", "max_memory_mb")


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="coverplan")
def main():
    """Plan multi-head drilling: split points among K heads, order them, verify."""


def _solve(ps, machine, params, *, quiet, input_meta):
    """Plan ``ps``; a first signal keeps the best valid plan so far (marked ``interrupted``)."""
    # lazy: the command line starts without numba and the planner
    from coverplan.jit.cache import COMPILE_SECONDS, kernels_cached
    from coverplan.planner import solve

    if params.time_limit is not None and not kernels_cached():  # said even with --quiet: the limit cannot hold
        click.echo(
            f"coverplan: first run: compiling the planner's kernels takes about {COMPILE_SECONDS} s more;"
            " the time limit holds from the next run on",
            err=True,
        )
    with graceful_stop() as stop, progress(quiet) as cb:
        result = solve(ps, machine, params, input_meta=input_meta, progress=cb, stop=stop)
        if stop():
            result.plan.interrupted = True
    return result  # from here a signal aborts at once: the outputs are committed together or not at all


def _files_read(paths, *options) -> list[Path]:
    """Every file a call reads: its input ``paths`` and the option files among ``options`` (a machine TOML,
    a tool map, fiducials; None and a preset name that names no file are none), none of which an output may
    replace."""
    return [*map(Path, paths), *(Path(v) for v in options if v is not None and os.path.exists(v))]


def _write(result, *, quiet: bool, **targets):
    """Write the plan and every asked-for output, all committed together; the summary unless quiet."""
    # lazy: the command line starts without numba and the planner
    from coverplan.io.write.outputs import write_outputs

    p = result.plan
    t0 = time.perf_counter()
    with committing() as on_committed:
        written = write_outputs(result, on_committed=on_committed, **targets)
    write_s = time.perf_counter() - t0
    if written.removed:  # said even with --quiet: files are gone
        click.echo(
            f"coverplan: removed {len(written.removed)} file{'s' if len(written.removed) != 1 else ''} of an earlier"
            f" set that this run does not write: {', '.join(map(str, written.removed))}",
            err=True,
        )
    if not quiet:
        summary(p, targets["title"])
        click.echo(
            "wrote " + ", ".join(map(str, written)) + f" in {write_s:.2f} s (writing is outside --time-limit)",
            err=True,
        )
    if p.interrupted:
        click.echo("coverplan: interrupted: wrote the best valid plan found so far", err=True)
        sys.exit(EXIT_INTERRUPTED)


@main.command("plan")
@click.argument("input_paths", metavar="INPUT...", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("-o", "--output", type=click.Path(path_type=Path), required=True, help="Plan JSON to write.")
@_machine_options
@_read_options
@job_options
@_options(*_PLANNING_OPTIONS[:5])
@_options(*_OUTPUT_OPTIONS)
@_options(*_PLANNING_OPTIONS[5:6])
@click.option("--panel", default=None, metavar="NXxNY", help="Step and repeat the board into an NX x NY panel.")
@click.option("--pitch", default=None, metavar="PX,PY", help="Panel: offset between board copies, mm.")
@click.option("--gap", default=None, metavar="G|GX,GY", help="Panel: gap between the copies' extents, mm.")
@_options(*_PLANNING_OPTIONS[6:])
@click.option(
    "--timings/--no-timings",
    default=True,
    show_default=True,
    help="Record seconds per stage in the plan (without them, the same seed gives a byte-identical file).",
)
@_threads_options
@drill_options
@click.option("--force", is_flag=True, help="Overwrite existing output files.")
@click.option("--quiet", "-q", is_flag=True, help="No progress display and no summary.")
def plan_cmd(input_paths, output, force, quiet, timings, **o):
    """Plan INPUT (CSV x,y mm, TSPLIB .tsp, or Excellon; several files: one plan) and write the plan JSON."""
    # lazy: the command line starts without numba and the planner
    from coverplan.io.read.recorded import READ_OPTIONS, input_block, read_input
    from coverplan.io.read.text import read_limits
    from coverplan.io.write.outputs import output_targets
    from coverplan.machine import Machine
    from coverplan.planner import SolveParams

    drills = tool_map_of(**{k: o[k] for k in DRILL_KEYS})  # the shop's bits: checked before any work
    params = SolveParams(
        **{k: o[k] for k in _PLANNING},
        threads=o["threads"],
        deterministic=o["deterministic"],
        drills=drills,
        report=o["report"] is not None,
    )
    machine = params.machine_of(Machine(o["heads"], o["delta"], o["s_min"], o["y_rule"], o["spacing"]))
    outputs = {k: o[k] for k in _OUTPUTS}
    inputs = list(input_paths)
    read_files = _files_read(inputs, o["kinematics"], o["tool_map"], o["fiducials"])
    output_targets(plan_json=output, **outputs, heads=machine.heads, inputs=read_files, force=force)
    transform = transform_from_options(**o)  # a fiducial set that does not fit: refused before any work
    if (o["pitch"] or o["gap"]) and not o["panel"]:
        raise InputError("--pitch and --gap need --panel NXxNY")
    read = {k: o[k] for k in READ_OPTIONS}
    panel = {k: o[k] for k in ("panel", "pitch", "gap")}
    t0 = time.perf_counter()
    mem = params.max_memory_mb
    limits = read_limits(mem, machine.heads if mem is not None else 1)
    input_path = inputs[0] if len(inputs) == 1 else inputs
    ps = read_input(input_path, read, panel, limits=limits, merge_files=o["merge_files"], transform=transform)
    meta = input_block(ps, input_path, read, panel, params.tools)
    report_input(ps, quiet)
    report_crowding(machine, ps.xy)
    read_s = time.perf_counter() - t0
    result = _solve(ps, machine, params, quiet=quiet, input_meta=meta)
    result.plan.timings = {"read": read_s, **result.plan.timings} if timings else {}
    title = f"coverplan plan {' '.join(map(str, inputs))}"
    _write(result, quiet=quiet, title=title, plan_json=output, force=force, inputs=read_files, **outputs)


@main.command("verify")
@click.argument("input_paths", metavar="INPUT...", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.argument("plan_path", metavar="PLAN.json", type=click.Path(path_type=Path))
@_read_options
@_options(
    (
        ("--kinematics", "kinematics"),
        dict(
            **_KINEMATICS_FLAGS, help="Also simulate the motion in continuous time on these kinematics (both policies)."
        ),
    )
)
@functools.partial(_spacing_option, default=None)
def verify_cmd(input_paths, plan_path, kinematics, spacing, **read):
    """Re-check every rule of the plan contract; exit 0 when the plan holds, 1 when not.

    Exit 2 when PLAN.json is not a plan at all (unreadable, not JSON, not a
    JSON object) or INPUT cannot be read as points.  The input is read as the
    plan says it was read (its recorded --scale / --fit) unless given here;
    a plan of several files takes them all, in the plan's order, and a
    recorded registration transform is applied again.
    With --spacing the plan must hold as written and under that rule too.
    """
    # lazy: the command line starts without numba and the planner
    from coverplan.verify import verify_plan

    input_path = input_paths[0] if len(input_paths) == 1 else list(input_paths)
    v = verify_plan(input_path, plan_path, read=read, kinematics=kinematics, spacing=spacing)
    if v.problems:
        for msg in v.problems[:20]:
            click.echo(f"FAIL: {msg}")
        sys.exit(1)
    p = v.plan
    motion = "" if v.motion is None else f" motion=ok({v.motion}, {p.machine.spacing})"
    click.echo(
        f"ok robots={p.machine.heads} points={p.n_points} steps={p.n_steps} travel={p.travel:.6f} "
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
@_options(
    (
        ("--heads", "-k", "heads"),
        dict(type=int, default=2, show_default=True, help=_HEADS_HELP),
    )
)
@_spacing_option
@_options(
    _planning("seed", "--seed", type=int, default=0, show_default=True),
    _planning("time_limit", "--time-limit", type=float, default=None),
)
@click.option("--quiet", "-q", is_flag=True)
def demo_cmd(out, heads, spacing, seed, time_limit, quiet):
    """Plan TSPLIB pcb3038 (a real drilled board, shipped in the package) on a 450 mm panel."""
    # lazy: the command line starts without numba and the planner
    from coverplan.io import read_points
    from coverplan.io.write.outputs import output_targets
    from coverplan.machine import Machine
    from coverplan.planner import SolveParams

    params = SolveParams(seed=seed, time_limit=time_limit, baseline=True)
    machine = Machine(heads=heads, spacing=spacing)
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a folder")
    targets = {"points_csv": out / "points.csv", "plan_json": out / "plan.json", "plot": out / "plan.png"}
    with resources.as_file(resources.files("coverplan") / "data" / "pcb3038.tsp") as path:
        inputs = [Path(path)]
        output_targets(**targets, force=True, create_folders=True, inputs=inputs)  # the demo replaces its own files
        t0 = time.perf_counter()
        ps = read_points(path, fit=DEMO_WIDTH_MM)
        read_s = time.perf_counter() - t0
    report_crowding(machine, ps.xy)
    meta = {"path": "points.csv", "format": "csv", "source": "TSPLIB pcb3038", "fit": None, "scale": None}
    result = _solve(ps, machine, params, quiet=quiet, input_meta=meta)
    result.plan.timings = {"read": read_s, **result.plan.timings}
    _write(result, quiet=True, **targets, force=True, inputs=inputs)
    if not quiet:
        summary(result.plan, f"coverplan demo: TSPLIB pcb3038 on a {DEMO_WIDTH_MM:g} mm panel")
    click.echo(f"wrote {out / 'points.csv'}, {out / 'plan.json'}, {out / 'plan.png'}")


@main.command("sweep")
@click.argument("inputs", metavar="INPUT...", nargs=-1, required=True, type=click.Path(path_type=Path))
@_options(
    (
        ("--heads", "-k", "heads"),
        dict(default="1,2,3,4", show_default=True, help="K values: 1,2,4 or 1:4."),
    )
)
@click.option("--s-min", "s_min", default="96", show_default=True, help="s_min values, mm: 60,96 or 60:120:12.")
@click.option("--delta", default="8", show_default=True, help="Δ values, mm.")
@_spacing_option
@_options(
    _objective_option([k for k, o in choices.OBJECTIVES.items() if o.in_sweep]),
    _planning("kinematics", "--kinematics", **_KINEMATICS_FLAGS),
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
@_options(
    _planning("split", "--split", **_choice(choices.SPLIT_METHODS, "best")),
    _planning("seed", "--seed", type=int, default=0, show_default=True),
    _planning("time_limit", "--time-limit", type=float, default=None),
    _reading("fit", "--fit", type=float, default=None, metavar="WIDTH_MM"),
    _planning("weight", "--weight", "-w", type=float, default=0.5, show_default=True),
    _planning("tools", "--tools", **_choice(choices.TOOL_MODES, "passes")),
)
@click.option("--retry-failed/--keep-failed", default=True, show_default=True)
@click.option("--force", is_flag=True, help="Replace tables and plots in --out that no sweep wrote.")
@click.option("--quiet", "-q", is_flag=True)
def sweep_cmd(inputs, heads, s_min, delta, out, quiet, **options):
    """Plan every (input, K, s_min, Δ) combination, on dask.distributed when it is installed."""
    # lazy: the command line starts without numba and the planner
    from coverplan.sweep import parse_values, run_sweep

    ks = parse_values(heads, kind=int, name="--heads")
    ss = parse_values(s_min, name="--s-min")
    ds = parse_values(delta, name="--delta")
    with committing(), sweep_progress(quiet) as cb:  # a signal stops the sweep: its table is rebuilt on the way out
        res = run_sweep(list(inputs), heads=ks, s_min=ss, delta=ds, out=out, progress=cb, **options)
    if res.removed:  # said even with --quiet: files are gone
        click.echo(
            f"coverplan: removed {len(res.removed)} file{'s' if len(res.removed) != 1 else ''} of an earlier sweep"
            f" that this one does not write: {', '.join(map(str, res.removed))}",
            err=True,
        )
    click.echo(
        f"wrote {out / 'results.csv'}: {len(res)} plans ({res.ran} run now, {res.skipped} stored before), "
        f"{res.failed} failed"
    )
    if res.failed:
        sys.exit(1)


@main.command("calibrate")
@click.argument("logs", metavar="LOG...", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--kinematics", required=True, help="The machine the logs were run on: a preset name or a TOML file.")
@click.option("-o", "--output", type=click.Path(path_type=Path), required=True, help="Fitted machine TOML to write.")
@click.option("--hold-out", type=float, default=0.3, show_default=True, help="Share of one log's steps to predict.")
@click.option("--force", is_flag=True, help="Overwrite an existing output file.")
def calibrate_cmd(logs, kinematics, output, hold_out, force):
    """Fit the machine's time constants to controller fire logs; write them as a machine TOML.

    Each LOG is a fire log of the sample LinuxCNC configuration's logger (coverplan.io.read.firelog). With
    several logs the last is held out, with one its last --hold-out share of steps; the fit's
    prediction of the held-out part is printed.
    """
    # lazy: the command line starts without numba and the planner
    from coverplan.calibration import calibrate_logs

    click.echo(calibrate_logs(logs, kinematics, output, hold_out=hold_out, force=force).summary())


@main.command("tsp")
@click.argument("instance", type=click.Path(path_type=Path))
@click.option("-o", "--output", type=click.Path(path_type=Path), default=None, help="TSPLIB tour file to write.")
@click.option("--time-limit", type=float, default=None, callback=_positive_seconds, help="Seconds (wall).")
@click.option("--seed", type=click.IntRange(0, 2**63 - 1), default=0, show_default=True)
@_threads_options
@click.option("--force", is_flag=True, help="Overwrite an existing tour file.")
@click.option("--quiet", "-q", is_flag=True)
def tsp_cmd(instance, output, time_limit, seed, threads, deterministic, force, quiet):
    """Solve a TSPLIB instance (MAX_2D, MAX_kD, EUC_2D, ...) in the Chebyshev metric."""
    # lazy: the command line starts without numba and the planner
    from coverplan.io.write.tour import run_tsp_command

    r = run_tsp_command(
        instance,
        output=output,
        force=force,
        time_limit=time_limit,
        seed=seed,
        threads=threads,
        deterministic=deterministic,
    )
    click.echo(
        f"{r['name']}: nodes {r['nodes']}  length {r['length']:.6f}  time {r['seconds']:.2f} s"
        + (f"  tour {output}" if output else "")
    )


if __name__ == "__main__":  # pragma: no cover
    main()
