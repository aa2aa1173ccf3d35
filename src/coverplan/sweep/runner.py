"""Running a sweep: serially or on a Dask cluster, with progress, resume and the outputs."""

from __future__ import annotations

import dataclasses
import importlib.util
import logging
import os
import re
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from coverplan.exceptions import InputError
from coverplan.machine import Machine
from coverplan.planner import SolveParams
from coverplan.resources import available_threads
from coverplan.sweep.grid import OBJECTIVES, _labels, _make_tasks, parse_values
from coverplan.sweep.plots import plot_files
from coverplan.sweep.store import COLUMNS, _clean, _store, _stored, commit_set, probe_folder, sweep_targets, table_files
from coverplan.sweep.task import _run_task

# ---------------------------------------------------------------------------
# progress and result
# ---------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class SweepStatus:
    """The state of a sweep, passed to the ``progress`` callback.

    Attributes
    ----------
    total
        Tasks of the sweep (stored before + to run now).
    done
        Tasks finished (stored before included), failed ones included.
    failed
        Finished tasks with an error.
    running
        Tasks in flight on the workers (at most one per worker thread).
    skipped
        Tasks found stored at the start and not run again.
    elapsed
        Seconds since the tasks were submitted.
    eta
        Estimated seconds left (None until a task of this run has finished).
    mode
        ``"distributed"`` or ``"serial"``.
    message
        A one-off note (serial fallback, dashboard link, a failed task), or None.
    dashboard
        The Dask dashboard URL, or None.
    """

    total: int
    done: int
    failed: int
    running: int
    skipped: int
    elapsed: float
    eta: float | None
    mode: str
    message: str | None = None
    dashboard: str | None = None


class SweepResult(list):
    """The rows of a sweep (a list of dicts, one per task, keys :data:`COLUMNS`), with notes.

    Attributes
    ----------
    mode : str
        ``"distributed"`` or ``"serial"``.
    message : str or None
        Why the sweep ran serially when it did, else None.
    dashboard : str or None
        The Dask dashboard URL the sweep ran under, if any.
    ran, skipped, failed : int
        Tasks run by this call, found stored and skipped, and rows with an error.
    complete : bool
        False when the run stopped early (``max_tasks``) and tasks are missing.
    files : list of pathlib.Path
        Table and plot files written.
    removed : list of pathlib.Path
        Files of an earlier sweep's set in ``out`` (plots of other inputs, a ``results.parquet`` not
        written now) that were removed when this sweep's set was committed.
    """

    def __init__(self, rows=(), **notes) -> None:
        super().__init__(rows)
        self.mode: str = notes.get("mode", "serial")
        self.message: str | None = notes.get("message")
        self.dashboard: str | None = notes.get("dashboard")
        self.ran: int = notes.get("ran", 0)
        self.skipped: int = notes.get("skipped", 0)
        self.failed: int = sum(1 for r in self if r.get("error"))
        self.complete: bool = notes.get("complete", True)
        self.files: list[Path] = list(notes.get("files", []))
        self.removed: list[Path] = list(notes.get("removed", []))


def distributed_available() -> bool:
    """Whether ``dask.distributed`` can be imported (the ``cluster`` extra).

    Returns
    -------
    bool
    """
    try:
        return importlib.util.find_spec("distributed") is not None
    except (ImportError, ValueError):  # pragma: no cover - broken installs
        return False


def _bokeh_available() -> bool:
    try:
        return importlib.util.find_spec("bokeh") is not None
    except (ImportError, ValueError):  # pragma: no cover
        return False


# ---------------------------------------------------------------------------
# the sweep
# ---------------------------------------------------------------------------


def run_sweep(
    inputs: Sequence[str | os.PathLike],
    *,
    heads: Sequence[int],
    s_min: Sequence[float],
    delta: Sequence[float],
    out: str | os.PathLike,
    scheduler: str | None = None,
    workers: int | None = None,
    split: str = "best",
    seed: int = 0,
    time_limit: float | None = None,
    fit: float | None = None,
    objective: str = "travel",
    kinematics=None,
    serial: bool | None = None,
    progress: Callable[[SweepStatus], None] | None = None,
    weight: float = 0.5,
    tools: str = "passes",
    retry_failed: bool = True,
    max_tasks: int | None = None,
    plots: bool = True,
    spacing: str = "gantry",
    force: bool = False,
) -> SweepResult:
    """Plan every (input, K, s_min, Δ) combination and write the table and the plots to ``out``.

    Parameters
    ----------
    inputs
        Point files (CSV, TSPLIB, Excellon), read with :func:`coverplan.read_points`.
    heads, s_min, delta
        The grid: heads K, least spacings (mm), footprint half-sides Δ (mm);
        see :func:`parse_values` for the command-line text.
    out
        Output folder (created).  Holds ``tasks/``, ``results.csv`` (and
        ``results.parquet``), ``plots/``.
    scheduler
        Address of a running Dask scheduler (``tcp://host:8786``); None starts
        a LocalCluster on this machine.
    workers
        Worker processes of the LocalCluster (default: the usable cores).
    split, seed, time_limit
        As for :func:`coverplan.plan`, per task.  ``time_limit`` bounds the
        K-head plan; the single-head baseline (planned once per input and
        worker) gets the same limit.
    fit
        Read every input fitted to this width (mm), like ``--fit``.
    objective
        ``"travel"`` or ``"time"``.  ``"time"`` needs ``kinematics``; the
        plots then show ``time_gain``.
    kinematics
        A :class:`coverplan.kinematics.MachineSpec`, a preset name or a TOML
        path: adds the makespan columns.  Its geometry (heads, delta, s_min)
        is ignored; the grid sets it.
    serial
        True: run in this process.  None (default): distributed when
        ``dask.distributed`` is installed, else serial with a message.
        False: require distributed.
    progress
        ``progress(SweepStatus)``, called at the start, after every task and
        at the end.
    weight
        w of Eq. 5 for ``gain``.
    tools
        ``"passes"`` (default, as ``coverplan plan``): every drill tool its
        own pass, smallest first; ``"merge"``: all holes as one set.
    retry_failed
        Run tasks stored with an error again (default).
    max_tasks
        Run at most this many new tasks, then stop (a rerun resumes); for
        chunked runs and tests.
    plots
        Also draw the PNG plots (default).
    force
        Replace tables and plots in ``out`` that a sweep did not write
        (without it only a sweep's own folder, one holding ``tasks/``, is
        written over); an input is never replaced.

    Returns
    -------
    SweepResult
        The rows of this sweep's tasks that are stored (all of them unless
        the run stopped early), in grid order.

    Raises
    ------
    InputError
        Empty grid, invalid machine parameters, an unknown objective, split
        or tools mode, ``objective="time"`` without a machine, a scheduler
        that cannot be reached, ``serial=False`` without distributed, an
        output folder that cannot be made.  Bad *inputs* do not raise: their
        tasks are stored with the error.
    """
    inputs = [Path(p) for p in inputs]
    if not inputs:
        raise InputError("no inputs to sweep")
    heads = parse_values(list(heads), kind=int, name="heads")
    s_min = parse_values(list(s_min), name="s-min")
    delta = parse_values(list(delta), name="delta")
    check_grid_size(len(inputs), heads, s_min, delta)
    check_cluster_options(scheduler, workers)
    params = _check_options(
        heads,
        s_min,
        delta,
        spacing=spacing,
        fit=fit,
        choices=dict(objective=objective, split=split, tools=tools, time_limit=time_limit, weight=weight, seed=seed),
        kinematics=kinematics,
    )
    spec = params.timing_only()
    mode, message = _choose_mode(serial, scheduler)
    out = Path(out)
    tasks_dir = out / "tasks"
    read = [
        *inputs,
        *([Path(kinematics)] if isinstance(kinematics, (str, os.PathLike)) and os.path.exists(kinematics) else []),
    ]
    _, earlier = sweep_targets(out, read, _labels(inputs), plots=plots, force=force)
    try:
        tasks_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"{out}: cannot make the output folder: {e.strerror or e}") from None
    probe_folder(tasks_dir)

    tasks, names = _make_tasks(
        inputs,
        heads,
        s_min,
        delta,
        split=split,
        seed=seed,
        time_limit=time_limit,
        fit=fit,
        objective=objective,
        spec=spec,
        weight=weight,
        tools=tools,
        spacing=spacing,
    )
    per_task = _threads_per_task(mode, scheduler, workers)
    for t in tasks:
        t["threads"] = per_task
    run = _Run(tasks, tasks_dir, retry_failed=retry_failed, max_tasks=max_tasks, mode=mode, progress=progress)
    try:
        if message:
            run.report(0, message)
        if mode == "serial" or not run.todo:
            _run_serially(run)
        else:
            _run_distributed(run, scheduler, workers)
    except BaseException:  # stopped: the table of what is stored is written on the way out, the plots are not
        commit_set(table_files(out, run.rows()), [])
        raise
    rows = run.rows()
    made = table_files(out, rows)
    if plots:
        metric = "time_gain" if objective == "time" else "gain"
        try:
            made += plot_files(out, rows, metric, names, heads, s_min, delta)
        except BaseException:
            commit_set(made, [])  # the table still: it is the record
            raise
    removed = commit_set(made, earlier)  # the tables and plots together, and an earlier set's leftovers out
    files = [f[0] for f in made]
    run.report(0)
    return SweepResult(
        rows,
        mode=mode,
        message=message,
        dashboard=run.dashboard,
        ran=run.ran,
        skipped=run.skipped,
        complete=len(rows) == run.total,
        files=files,
        removed=removed,
    )


# ---------------------------------------------------------------------------
# checking the call
# ---------------------------------------------------------------------------


def _check_options(heads, s_min, delta, *, spacing, fit, choices: dict, kinematics):
    """The :class:`SolveParams` of the sweep's planning choices (which checks them); InputError on a bad grid
    point or option, before any work."""
    for k in heads:
        for s in s_min:
            for d in delta:
                Machine(k, d, s, spacing=spacing)  # raises InputError on a bad grid point
    if choices["objective"] not in OBJECTIVES:
        raise InputError(f"objective must be one of {', '.join(OBJECTIVES)}, got {choices['objective']!r}")
    params = SolveParams(kinematics=kinematics, **choices)
    if params.split == "exact" and any(k != 2 for k in heads):
        raise InputError("split 'exact' is for K = 2 only")
    if fit is not None and not fit > 0:
        raise InputError(f"fit must be > 0 mm, got {fit}")
    return params


#: Most tasks of one sweep (inputs x K x s_min x delta); a larger grid is refused before it is built.
MAX_TASKS = 100_000
_ADDRESS = re.compile(r"^(?:[a-z][a-z0-9+.-]*://)?(?:\[[0-9A-Fa-f:.]+\]|[^\s:/\[\]]+):\d{1,5}/?$")


def check_grid_size(n_inputs: int, heads, s_min, delta) -> None:
    """Refuse at once a grid of more than :data:`MAX_TASKS` tasks (one line with its factors)."""
    n = n_inputs * len(heads) * len(s_min) * len(delta)
    if n > MAX_TASKS:
        raise InputError(
            f"the grid has {n} tasks ({n_inputs} inputs x {len(heads)} K x {len(s_min)} s_min x"
            f" {len(delta)} delta), more than {MAX_TASKS}; sweep a smaller grid"
        )


def check_cluster_options(scheduler, workers) -> None:
    """A scheduler address ``[tcp://]host:port`` and a worker count >= 1, checked before any work."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError(f"workers must be a whole number >= 1, got {workers!r}")
    if scheduler is not None and not _ADDRESS.match(str(scheduler)):
        raise InputError(f"scheduler address {scheduler!r} is not HOST:PORT or tcp://HOST:PORT")


def _choose_mode(serial: bool | None, scheduler: str | None) -> tuple[str, str | None]:
    """``("serial" | "distributed", note)``: the note says why a sweep runs serially unasked."""
    have = distributed_available()
    if serial and scheduler:
        raise InputError("a scheduler address and a serial run exclude each other")
    if serial is False and not have:
        raise InputError("dask.distributed is not installed: pip install 'coverplan[cluster]'")
    if scheduler and not have:
        raise InputError(f"--scheduler {scheduler} needs dask.distributed: pip install 'coverplan[cluster]'")
    mode = "serial" if serial or not have else "distributed"
    message = None
    if mode == "serial" and serial is None:
        message = "dask.distributed is not installed: running serially (pip install 'coverplan[cluster]')"
    return mode, message


# ---------------------------------------------------------------------------
# running the tasks
# ---------------------------------------------------------------------------


class _Run:
    """One call's tasks: those found stored, those to run, the counts and the progress reports."""

    def __init__(
        self,
        tasks: list[dict],
        tasks_dir: Path,
        *,
        retry_failed: bool,
        max_tasks: int | None,
        mode: str,
        progress: Callable[[SweepStatus], None] | None,
    ) -> None:
        self.tasks, self.tasks_dir, self.mode, self.progress = tasks, tasks_dir, mode, progress
        self.stored: dict[str, dict] = {}
        todo = []
        for t in tasks:
            r = _stored(tasks_dir, t["task"])
            if r is not None and not (retry_failed and r.get("error")):
                self.stored[t["task"]] = r
            else:
                todo.append(t)
        self.skipped = len(self.stored)
        if max_tasks is not None:
            todo = todo[: max(0, int(max_tasks))]
        self.todo: list[dict] = todo
        self.total = len(tasks)
        self.failed = sum(1 for r in self.stored.values() if r.get("error"))
        self.t0 = time.perf_counter()
        self.dashboard: str | None = None
        self.ran = 0

    def report(self, running: int, msg: str | None = None) -> None:
        """Call ``progress`` with the state now (``running`` tasks in flight)."""
        if self.progress is None:
            return
        el = time.perf_counter() - self.t0
        left = len(self.todo) - self.ran
        eta = el / self.ran * left if self.ran else None
        self.progress(
            SweepStatus(
                total=self.total,
                done=len(self.stored),
                failed=self.failed,
                running=running,
                skipped=self.skipped,
                elapsed=el,
                eta=0.0 if left == 0 else eta,
                mode=self.mode,
                message=msg,
                dashboard=self.dashboard,
            )
        )

    def finish(self, row: dict) -> None:
        """Store a finished task's row (atomically, at once) and count it."""
        _store(self.tasks_dir, row)
        self.stored[row["task"]] = {c: _clean(row.get(c)) for c in COLUMNS}
        self.ran += 1
        if row.get("error"):
            self.failed += 1

    def rows(self) -> list[dict]:
        """The stored rows of this sweep's tasks, in grid order."""
        return [self.stored[t["task"]] for t in self.tasks if t["task"] in self.stored]


def _failure_note(row: dict) -> str | None:
    """The progress message of a finished task: what failed, or None."""
    if not row.get("error"):
        return None
    return f"failed: {row['name']} K={row['robots']} s_min={row['s_min']:g} Δ={row['delta']:g}: {row['error']}"


def _run_serially(run: _Run) -> None:
    """Run the tasks one after another in this process."""
    run.report(0)
    for t in run.todo:
        run.report(1)
        row = _run_task(t)
        run.finish(row)
        run.report(0, _failure_note(row))


def _run_distributed(run: _Run, scheduler: str | None, workers: int | None) -> None:
    """Run the tasks as futures on a Dask cluster, storing each row as it arrives."""
    # lazy: an optional extra (coverplan[cluster])
    from distributed import as_completed

    client, cluster = _start_client(scheduler, workers)
    try:
        run.dashboard = getattr(client, "dashboard_link", None) if (scheduler or _bokeh_available()) else None
        slots = max(1, sum(client.nthreads().values()))
        run.report(0, f"Dask dashboard: {run.dashboard}" if run.dashboard else None)
        by_key = {}
        futures = []
        for t in run.todo:
            f = client.submit(_run_task, t, key=f"coverplan-plan-{t['task']}", pure=False)
            by_key[f.key] = t
            futures.append(f)
        run.report(min(slots, len(run.todo)))
        for f in as_completed(futures):
            t = by_key[f.key]
            try:
                row = f.result()
            except Exception as e:  # noqa: BLE001 - a lost worker: record, go on
                row = _lost_task_row(t, e)
            run.finish(row)
            f.release()
            run.report(min(slots, len(run.todo) - run.ran), _failure_note(row))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _threads_per_task(mode: str, scheduler: str | None, workers: int | None) -> int:
    """Threads each plan may use: the cores shared by the tasks that run at once, so nothing is oversubscribed.

    The plans are made ``deterministic``: the same plan on any number of threads, so the table does not
    depend on how the sweep was run.
    """
    if mode == "serial":
        n = available_threads()
    elif scheduler:  # a remote cluster: its workers' cores are not known here
        n = 1
    else:
        n = available_threads() // max(1, int(workers or available_threads()))
    return max(1, n)


def _start_client(scheduler, workers):
    """A dask Client: to ``scheduler``, or to a new LocalCluster of ``workers`` single-threaded processes."""
    # lazy: an optional extra (coverplan[cluster])
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="20s"), None
        except (OSError, TimeoutError, ValueError) as e:
            raise InputError(f"cannot reach the Dask scheduler at {scheduler}: {e}") from None
    n = workers
    if n is None:
        n = available_threads()
    cluster = LocalCluster(
        n_workers=max(1, int(n)),
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=":0" if _bokeh_available() else None,
        silence_logs=logging.ERROR,
    )
    return Client(cluster), cluster


def _lost_task_row(task: dict, e: Exception) -> dict:
    """The row of a task whose worker died: its parameters and the error."""
    row = {c: None for c in COLUMNS}
    row.update(
        {k: task[k] for k in ("task", "input", "name", "fit", "robots", "s_min", "delta", "split", "seed", "objective")}
    )
    row["error"] = f"{type(e).__name__}: {e}"
    return row
