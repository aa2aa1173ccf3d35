"""What the ``coverplan`` command shows on the terminal: progress bars, the summary table, one-line reports."""

from __future__ import annotations

import sys
from contextlib import contextmanager

import click

__all__ = ["fail", "progress", "report_crowding", "report_input", "short", "summary", "sweep_progress"]

EXIT_BAD_INPUT = 2
MAX_MESSAGE = 400  # characters of an error message shown (the rest is cut: never a screenful of input)


def err_console():
    # lazy: rich loads only for a display
    from rich.console import Console

    return Console(stderr=True, highlight=False, markup=False)  # file names are plain text, brackets and all


def short(msg: str) -> str:
    """One line, at most MAX_MESSAGE characters."""
    msg = " ".join(str(msg).split())
    return msg if len(msg) <= MAX_MESSAGE else msg[: MAX_MESSAGE - 1] + "…"


def fail(msg: str, code: int = EXIT_BAD_INPUT):
    click.echo(f"coverplan: error: {short(msg)}", err=True)
    sys.exit(code)


@contextmanager
def progress(quiet: bool):
    """Yield a ``progress(stage, fraction)`` callback that drives a rich display on stderr."""
    if quiet:
        yield None
        return
    # lazy: rich loads only for a display
    from rich.progress import BarColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    prog = Progress(
        SpinnerColumn(),
        TextColumn("{task.description:<10}"),
        BarColumn(),
        TextColumn("{task.percentage:>3.0f}%"),
        TimeElapsedColumn(),
        console=err_console(),
        transient=False,
    )
    tasks: dict[str, int] = {}

    def cb(stage: str, fraction: float) -> None:
        if stage not in tasks:
            tasks[stage] = prog.add_task(stage, total=1.0)
        prog.update(tasks[stage], completed=max(0.0, min(1.0, float(fraction))))

    with prog:
        yield cb


def report_crowding(machine, xy) -> None:
    """One stderr line when the board is too narrow for every head to work at once."""
    if machine.heads < 2 or xy.shape[0] == 0:
        return
    width = float(xy[:, 0].max() - xy[:, 0].min())
    fit = machine.max_busy(width)
    if fit < machine.heads:
        click.echo(
            f"coverplan: at most {fit} of the {machine.heads} heads can work at once on this "
            f"{width:.6g} mm wide input under the {machine.spacing} spacing rule; the others park "
            f"outside it",
            err=True,
        )


def report_input(ps, quiet: bool) -> None:
    """Say on stderr what the reader left out, noted or guessed (routs, zero-length slots, assumed formats), file by file."""
    # lazy: the command line starts without numba and the planner
    from coverplan.io.read.combine import file_reports

    for source, meta in file_reports(ps):  # each file read
        for key in ("guessed", "doubt", "implied", "copy"):  # said even with --quiet: the holes depend on it
            if meta.get(key):
                click.echo(f"coverplan: {source}: {meta[key]}", err=True)
        for line in list(meta.get("slot_notes") or []) + list(meta.get("left_out") or []):
            click.echo(f"coverplan: {line}", err=True)
        if not quiet:
            for w in meta.get("warnings") or []:
                click.echo(f"coverplan: {source}: {w}", err=True)


def summary(plan, title: str) -> None:
    """The plan's figures as a table on stdout."""
    # lazy: rich loads only for a display
    from rich.console import Console
    from rich.table import Table

    m = plan.metrics
    t = Table(title=title, show_header=False, title_justify="left")
    t.add_column("", style="bold")
    t.add_column("", justify="right")
    t.add_row("points", f"{plan.n_points}")
    t.add_row("heads K", f"{plan.machine.heads}  (Δ = {plan.machine.delta:g} mm, s_min = {plan.machine.s_min:g} mm)")
    t.add_row("steps", f"{plan.n_steps}")
    if plan.split:
        sp = plan.split
        full_name = "pairs" if plan.machine.heads == 2 else "full tuples"
        t.add_row(
            "split",
            f"{sp.method}: {sp.full} {full_name}, {sp.singletons} singletons"
            + (f", bound {sp.upper_bound}" if sp.upper_bound is not None else "")
            + (" (certified optimal)" if sp.certified else ""),
        )
    # lazy: the command line starts without numba and the planner
    from coverplan.order.slots import slot_summary_rows

    for name, text in slot_summary_rows(plan):
        t.add_row(name, text)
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
    for name, text in _drill_rows(plan):
        t.add_row(name, text)
    # lazy: the command line starts without numba and the planner
    from coverplan.io.read.combine import files_summary

    for name, text in files_summary(plan.input, plan.pass_tools):  # several files, the transform
        t.add_row(name, text)
    t.add_row("seconds", ", ".join(f"{k} {v:.2f}" for k, v in plan.timings.items()))
    Console(markup=False).print(t)  # "bad[x].csv" stays bad[x].csv


def _drill_rows(plan) -> list[tuple[str, str]]:
    """Summary rows of the bit changes and of what a LinuxCNC configuration cannot hold of the kinematics."""
    rows = []
    changes = getattr(plan, "bit_changes", None)
    if changes is not None:
        stops = {int(t) for _, t in changes}
        rows.append(("bit changes", f"{len(changes)} fresh bits in {len(stops)} stops of the machine"))
    spec = getattr(plan.schedule, "spec", None)
    if spec is not None:
        jerks = [f"{n} {a.jerk:g} mm/s^3" for n, a in (("x", spec.x), ("y", spec.y)) if a.jerk is not None]
        if jerks:
            rows.append(("LinuxCNC", f"jerk limits ({', '.join(jerks)}) not expressed: its moves are trapezoids"))
    return rows


@contextmanager
def sweep_progress(quiet: bool):
    """A rich bar over the sweep's tasks; the sweep's messages (fallback, dashboard, failures) on stderr."""
    # lazy: rich loads only for a display
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    prog = (
        None
        if quiet
        else Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            console=err_console(),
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
