"""Machine design sweeps: plan a corpus of boards over a grid of machines.

``run_sweep(inputs, robots=[1, 2, 4], s_min=[60, 96], delta=[4, 8], out=DIR)``
plans every (input, K, s_min, Δ) combination -- a *task* -- and answers "what
would this machine gain on our boards?".

Execution
---------
With ``dask.distributed`` installed (``pip install coverplan[cluster]``)
every task is one future on a cluster: by default a :class:`LocalCluster`
sized to this machine (one single-threaded worker process per core), or the
running scheduler at ``scheduler="tcp://host:8786"``.  Only the task's small
parameter dict travels; each worker reads an input the first time it plans
it and keeps it (with its single-head baseline tour, which depends on the
points only) in a per-process cache, so an input is read once per worker, not
shipped per task.  Workers of a remote cluster must see the input paths (a
shared file system) and have coverplan installed.  Without ``distributed``
(or with ``serial=True``) the same tasks run one after another in this
process, with the same outputs, and the result says so
(:attr:`SweepResult.mode`, :attr:`SweepResult.message`).

Outputs in ``out``
------------------
``tasks/<id>.json``
    One file per finished task, written atomically the moment its result
    arrives.  ``<id>`` hashes everything that determines the plan (input,
    read options, machine, split, seed, time limit, objective, time model),
    so a rerun of an interrupted sweep skips the tasks already stored and a
    sweep with other settings does not mistake them for its own.  Tasks
    stored with an error are run again (``retry_failed``).
``results.csv`` (and ``results.parquet`` when pyarrow is installed)
    One row per task of this sweep, columns :data:`COLUMNS`; rebuilt from
    the task files at the end of every run, also an interrupted one.
``plots/<input>.png``, ``plots/corpus.png``
    Gain against K and s_min, one row of panels per Δ: per input, and the
    mean (with min--max band) over the inputs.

A task that fails (unreadable input, a plan that cannot be made, a worker
that died) is stored with its ``error`` and does not stop the sweep.

Gain
----
``gain`` is Eq. 5 of the paper (``weight`` w) against the single-head tour of
the same points; with a machine time model (``machine_spec``) the rows also
hold the makespans and ``time_gain`` = single-head makespan / K-head makespan
(synchronous policy; ``time_gain_overlapped`` for the overlapped one).  The
plots show ``gain`` for ``objective="travel"`` and ``time_gain`` for
``objective="time"``.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import hashlib
import importlib.util
import io
import json
import logging
import math
import os
import re
import socket
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from ..io.points import atomic_write
from ..machine import InputError, Machine

__all__ = [
    "COLUMNS",
    "TIMING_COLUMNS",
    "SweepResult",
    "SweepStatus",
    "distributed_available",
    "parse_values",
    "read_table",
    "run_sweep",
]

#: Columns of the results table, in order.
COLUMNS = (
    "task", "input", "name", "format", "fit", "robots", "s_min", "delta", "spacing", "split", "seed", "objective",
    "points", "steps", "full", "singletons", "travel", "single_robot_travel", "gain",
    "makespan", "makespan_overlapped", "single_makespan", "time_gain", "time_gain_overlapped", "time_geometry",
    "seconds", "t_read", "t_split", "t_order", "t_insert", "t_baseline", "t_time", "worker", "read_cached",
    "error",
)

#: Columns that vary from run to run (wall times, where a task ran); leave them out to compare tables.
TIMING_COLUMNS = ("seconds", "t_read", "t_split", "t_order", "t_insert", "t_baseline", "t_time", "worker",
                  "read_cached")

OBJECTIVES = ("travel", "time")
TOOL_MODES = ("passes", "merge")
_INT_COLUMNS = {"robots", "seed", "points", "steps", "full", "singletons"}
_FLOAT_COLUMNS = {"fit", "s_min", "delta", "travel", "single_robot_travel", "gain", "makespan",
                  "makespan_overlapped", "single_makespan", "time_gain", "time_gain_overlapped", "seconds",
                  "t_read", "t_split", "t_order", "t_insert", "t_baseline", "t_time"}

_log = logging.getLogger(__name__)

# ---------------------------------------------------------------------------
# parameter grids
# ---------------------------------------------------------------------------

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_RANGE = re.compile(rf"^\s*({_NUMBER})\s*:\s*({_NUMBER})\s*(?::\s*({_NUMBER})\s*)?$")


def parse_values(text: str | Sequence, *, kind: type = float, name: str = "value") -> list:
    """Parse a parameter grid: ``"1,2,3,4"`` or ``"start:stop[:step]"`` (both ends included).

    Parameters
    ----------
    text
        ``"60:120:12"`` gives ``[60, 72, 84, 96, 108, 120]``; ``"4,8"`` gives
        ``[4, 8]``; ``"8"`` gives ``[8]``.  The step of a range defaults to 1
        and must be > 0; ``stop`` is included when it lies on the grid (to
        within 1e-9 of a step).  A list or tuple of numbers is accepted as is.
    kind
        ``float`` (default) or ``int``; with ``int`` every value must be whole.
    name
        Name of the option, for the error message.

    Returns
    -------
    list
        The values in the order given, duplicates removed.

    Raises
    ------
    InputError
        Empty text, a field that is not a number, a range with a step <= 0 or
        ``stop < start``, a non-whole value for ``kind=int``, more than 10 000
        values.
    """
    if kind not in (int, float):
        raise TypeError("kind must be int or float")
    if isinstance(text, (list, tuple)):
        raw = [float(v) for v in text]
    else:
        s = str(text).strip()
        if not s:
            raise InputError(f"{name}: empty; give a list like 1,2,4 or a range like 60:120:12")
        m = _RANGE.match(s)
        if m:
            start, stop = float(m.group(1)), float(m.group(2))
            step = float(m.group(3)) if m.group(3) is not None else 1.0
            if not all(math.isfinite(v) for v in (start, stop, step)):
                raise InputError(f"{name}: {s!r}: the range must be finite")
            if step <= 0:
                raise InputError(f"{name}: {s!r}: the step of a range must be > 0")
            if stop < start:
                raise InputError(f"{name}: {s!r}: the range ends before it starts")
            count = int(math.floor((stop - start) / step + 1e-9)) + 1
            if count > 10_000:
                raise InputError(f"{name}: {s!r}: {count} values, more than 10000")
            raw = [start + i * step for i in range(count)]
            raw = [round(v, 9) for v in raw]
        else:
            raw = []
            for part in s.split(","):
                p = part.strip()
                if not p:
                    raise InputError(f"{name}: {s!r}: an empty field; give a list like 1,2,4 or a range like 60:120:12")
                if not re.fullmatch(_NUMBER, p):
                    raise InputError(f"{name}: {s!r}: {p!r} is not a number")
                raw.append(float(p))
    out: list = []
    for v in raw:
        if not math.isfinite(v):
            raise InputError(f"{name}: {v!r} is not a finite number")
        if kind is int:
            if v != int(v):
                raise InputError(f"{name}: {v:g} is not a whole number")
            v = int(v)
        if v not in out:
            out.append(v)
    if not out:
        raise InputError(f"{name}: no values")
    return out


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


def distributed_available() -> bool:
    """True when ``dask.distributed`` can be imported (the ``cluster`` extra)."""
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
# the task (runs on a worker)
# ---------------------------------------------------------------------------


@functools.lru_cache(maxsize=32)
def _load(path: str, fit: float | None, tools: str):
    """Read an input once per process: (xy, passes or None, format, PointSet, seconds)."""
    from ..io import read_points
    from ..solve import tool_passes

    t0 = time.perf_counter()
    ps = read_points(path, fit=fit)
    passes, _ = tool_passes(ps, tools)
    return ps.xy, passes, ps.fmt, ps, time.perf_counter() - t0


@functools.lru_cache(maxsize=32)
def _baseline(path: str, fit: float | None, tools: str, seed: int, time_limit: float | None):
    """The single-head tour of an input (pass by pass), once per process: (order, travel, seconds)."""
    from ..evaluate import single_robot_order
    from ..plan import closed_travel

    xy, passes, _, _, _ = _load(path, fit, tools)
    t0 = time.perf_counter()
    groups = [np.arange(xy.shape[0])] if passes is None else [np.flatnonzero(passes == p) for p in np.unique(passes)]
    parts = []
    for idx in groups:
        tl = None if time_limit is None else max(0.01, time_limit * idx.size / xy.shape[0])
        parts.append(idx[single_robot_order(xy[idx], seed=seed, time_limit=tl)])
    order = np.concatenate(parts)
    return order, float(closed_travel(xy[order])), time.perf_counter() - t0


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().name)
    except (ImportError, ValueError, AttributeError):
        return f"{socket.gethostname()}:{os.getpid()}"


def _time_columns(plan, xy, ps, order, spec, row: dict) -> None:
    """Makespans of the K-head plan (as :func:`coverplan.solve` timed it) and of the single-head tour."""
    from .. import kinematics as km
    from ..plan import Plan

    single = Plan(machine=Machine(1, plan.machine.delta, plan.machine.s_min), n_points=xy.shape[0],
                  steps=order.reshape(-1, 1), positions=xy[order])
    sync, over = plan.metrics["time"]["synchronous"], plan.metrics["time"]["overlapped"]
    one = km.time_plan(single, spec, policy="synchronous", points=ps).makespan
    row.update(makespan=sync, makespan_overlapped=over, single_makespan=one, time_geometry=plan.machine.spacing,
               time_gain=one / sync if sync > 0 else None,
               time_gain_overlapped=one / over if over > 0 else None)


def _run_task(task: dict) -> dict:
    """Plan one (input, machine) combination; never raises (errors go to the row's ``error``)."""
    from ..evaluate import gain
    from ..solve import SolveParams, solve

    t_start = time.perf_counter()
    row = {c: None for c in COLUMNS}
    row.update({k: task.get(k) for k in ("task", "input", "name", "fit", "robots", "s_min", "delta", "spacing", "split", "seed",
                                     "objective")})
    row["worker"] = _worker_name()
    try:
        hits = _load.cache_info().hits
        xy, passes, fmt, ps, read_s = _load(task["path"], task["fit"], task["tools"])
        row["read_cached"] = _load.cache_info().hits > hits
        row["t_read"] = 0.0 if row["read_cached"] else read_s
        row.update(format=fmt, points=int(xy.shape[0]))
        machine = Machine(task["robots"], task["delta"], task["s_min"], spacing=task.get("spacing", "gantry"))
        params = SolveParams(split=task["split"], objective=task["objective"], kinematics=task["spec"],
                             tools=task["tools"], seed=task["seed"], time_limit=task["time_limit"],
                             weight=task["weight"])
        p = solve(ps, machine, params, passes=passes)
        hits = _baseline.cache_info().hits
        order, single, base_s = _baseline(task["path"], task["fit"], task["tools"], task["seed"],
                                          task["time_limit"])
        row["t_baseline"] = 0.0 if _baseline.cache_info().hits > hits else base_s
        sp = p.split or {}
        row.update(steps=int(p.n_steps), full=sp.get("pairs", sp.get("full")), singletons=sp.get("singletons"),
                   travel=float(p.travel), single_robot_travel=single,
                   gain=gain(int(xy.shape[0]), int(p.n_steps), float(p.travel), single, task["weight"]))
        for k in ("split", "order", "insert"):
            row[f"t_{k}"] = float(p.timings.get(k, 0.0))
        if task["spec"] is not None:
            t0 = time.perf_counter()
            _time_columns(p, xy, ps, order, task["spec"], row)
            row["t_time"] = time.perf_counter() - t0
    except InputError as e:
        row["error"] = str(e)
    except Exception as e:  # noqa: BLE001 - a failing task is recorded, never fatal
        row["error"] = f"{type(e).__name__}: {e}"
    if row["split"] is None:
        row["split"] = task["split"]
    row["seconds"] = time.perf_counter() - t_start
    return row


# ---------------------------------------------------------------------------
# tasks, storage, table
# ---------------------------------------------------------------------------


def _labels(inputs: Sequence[Path]) -> list[str]:
    """Short unique names of the inputs (file stems, with the parent folder or an index on a clash)."""
    stems = [Path(p).stem for p in inputs]
    out = []
    for i, p in enumerate(inputs):
        s = stems[i]
        if stems.count(s) > 1:
            s = f"{Path(p).parent.name}_{s}" if Path(p).parent.name else s
            if [f"{Path(q).parent.name}_{stems[j]}" for j, q in enumerate(inputs)].count(s) > 1:
                s = f"{s}_{i}"
        out.append(re.sub(r"[^A-Za-z0-9._-]+", "_", s))
    return out


def _task_id(task: dict) -> str:
    keys = ("path", "fit", "tools", "robots", "s_min", "delta", "split", "seed", "time_limit", "objective",
            "weight", "spec_dict", "spacing")
    blob = json.dumps({k: task.get(k) for k in keys}, sort_keys=True, default=str)
    return hashlib.sha1(blob.encode()).hexdigest()[:16]


def _clean(v):
    """JSON-safe value (NaN and inf become None, numpy scalars plain)."""
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating, float)):
        v = float(v)
        return v if math.isfinite(v) else None
    if isinstance(v, np.bool_):
        return bool(v)
    return v


def _store(tasks_dir: Path, row: dict) -> None:
    atomic_write(tasks_dir / f"{row['task']}.json",
                 json.dumps({c: _clean(row.get(c)) for c in COLUMNS}, indent=1) + "\n")


def _stored(tasks_dir: Path, tid: str) -> dict | None:
    f = tasks_dir / f"{tid}.json"
    try:
        d = json.loads(f.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return d if isinstance(d, dict) and d.get("task") == tid else None


def _csv_text(rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow(["" if r.get(c) is None else (repr(r[c]) if isinstance(r[c], float) else r[c]) for c in COLUMNS])
    return buf.getvalue()


def read_table(path: str | os.PathLike) -> list[dict]:
    """Read a sweep's ``results.csv`` back as rows (numbers as numbers, empty fields as None).

    Parameters
    ----------
    path
        The ``results.csv`` (or the sweep's output folder).

    Returns
    -------
    list of dict
    """
    p = Path(path)
    if p.is_dir():
        p = p / "results.csv"
    rows = []
    with open(p, newline="", encoding="utf-8") as fh:
        for r in csv.DictReader(fh):
            d: dict = {}
            for k, v in r.items():
                if v == "":
                    d[k] = None
                elif k in _INT_COLUMNS:
                    d[k] = int(v)
                elif k in _FLOAT_COLUMNS:
                    d[k] = float(v)
                elif k == "read_cached":
                    d[k] = v == "True"
                else:
                    d[k] = v
            rows.append(d)
    return rows


def _write_table(out: Path, rows: list[dict]) -> list[Path]:
    files = [out / "results.csv"]
    atomic_write(files[0], _csv_text(rows))
    if importlib.util.find_spec("pyarrow") is not None:
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.Table.from_pylist([{c: _clean(r.get(c)) for c in COLUMNS} for r in rows])
            buf = pa.BufferOutputStream()
            pq.write_table(table, buf)
            atomic_write(out / "results.parquet", buf.getvalue().to_pybytes())
            files.append(out / "results.parquet")
        except Exception as e:  # noqa: BLE001 - Parquet is a bonus, CSV is the record
            _log.warning("results.parquet not written: %s", e)
    return files


# ---------------------------------------------------------------------------
# plots
# ---------------------------------------------------------------------------


def _gain_figure(rows: list[dict], metric: str, title: str, ks: list, smins: list, deltas: list):
    """Figure: per Δ, gain against K (a line per s_min) and against s_min (a line per K)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 3.2 * len(deltas) + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(deltas), 2, squeeze=False)
    by: dict = {}
    for r in rows:
        if r.get(metric) is not None and not r.get("error"):
            by.setdefault((r["robots"], r["s_min"], r["delta"]), []).append(float(r[metric]))

    def series(xs, key):
        mean, lo, hi = [], [], []
        for x in xs:
            v = by.get(key(x))
            mean.append(np.mean(v) if v else np.nan)
            lo.append(np.min(v) if v else np.nan)
            hi.append(np.max(v) if v else np.nan)
        return np.array(mean), np.array(lo), np.array(hi)

    many = len({r["input"] for r in rows}) > 1
    for i, d in enumerate(deltas):
        ax_k, ax_s = axes[i]
        for s in smins:
            m, lo, hi = series(ks, lambda k, s=s, d=d: (k, s, d))
            (line,) = ax_k.plot(ks, m, marker="o", label=f"s_min {s:g}")
            if many:
                ax_k.fill_between(ks, lo, hi, color=line.get_color(), alpha=0.12)
        for k in ks:
            m, lo, hi = series(smins, lambda s, k=k, d=d: (k, s, d))
            (line,) = ax_s.plot(smins, m, marker="o", label=f"K = {k}")
            if many:
                ax_s.fill_between(smins, lo, hi, color=line.get_color(), alpha=0.12)
        for ax, xl in ((ax_k, "heads K"), (ax_s, "s_min (mm)")):
            ax.set_xlabel(xl)
            ax.set_ylabel(f"{metric}{' (mean, min-max)' if many else ''}")
            ax.set_title(f"Δ = {d:g} mm")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize="small")
        ax_k.set_xticks(ks)
    fig.suptitle(title)
    return fig


def _write_plots(out: Path, rows: list[dict], metric: str, names: list[str], ks, smins, deltas) -> list[Path]:
    plots = out / "plots"
    plots.mkdir(exist_ok=True)
    files = []

    def save(fig, path: Path) -> None:
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110)
        atomic_write(path, buf.getvalue())
        files.append(path)

    for name in names:
        mine = [r for r in rows if r["name"] == name]
        save(_gain_figure(mine, metric, f"{name}: {metric}", ks, smins, deltas), plots / f"{name}.png")
    save(_gain_figure(rows, metric, f"corpus of {len(names)} inputs: {metric}", ks, smins, deltas),
         plots / "corpus.png")
    return files


# ---------------------------------------------------------------------------
# the sweep
# ---------------------------------------------------------------------------


def _make_tasks(inputs, robots, s_min, delta, *, split, seed, time_limit, fit, objective, spec, weight, tools,
                spacing="gantry"):
    names = _labels(inputs)
    spec_dict = spec.to_dict() if spec is not None else None
    tasks = []
    for path, name in zip(inputs, names, strict=True):
        for k in robots:
            for s in s_min:
                for d in delta:
                    t = {"path": str(Path(path).expanduser().resolve()), "input": str(path), "name": name,
                         "fit": fit, "tools": tools, "robots": int(k), "s_min": float(s), "delta": float(d),
                         "split": split, "seed": int(seed), "time_limit": time_limit, "objective": objective,
                         "weight": float(weight), "spec": spec, "spec_dict": spec_dict, "spacing": spacing}
                    t["task"] = _task_id(t)
                    tasks.append(t)
    return tasks, names


def _start_client(scheduler, workers):
    """A dask Client: to ``scheduler``, or to a new LocalCluster of ``workers`` single-threaded processes."""
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="20s"), None
        except (OSError, TimeoutError) as e:
            raise InputError(f"cannot reach the Dask scheduler at {scheduler}: {e}") from None
    n = workers
    if n is None:
        n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    cluster = LocalCluster(n_workers=max(1, int(n)), threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=":0" if _bokeh_available() else None,
                           silence_logs=logging.ERROR)
    return Client(cluster), cluster


def run_sweep(inputs: Sequence[str | os.PathLike], *, robots: Sequence[int], s_min: Sequence[float],
              delta: Sequence[float], out: str | os.PathLike, scheduler: str | None = None,
              workers: int | None = None, split: str = "best", seed: int = 0, time_limit: float | None = None,
              fit: float | None = None, objective: str = "travel", machine_spec=None, serial: bool | None = None,
              progress: Callable[[SweepStatus], None] | None = None, weight: float = 0.5,
              tools: str = "passes", retry_failed: bool = True, max_tasks: int | None = None,
              plots: bool = True, spacing: str = "gantry") -> SweepResult:
    """Plan every (input, K, s_min, Δ) combination and write the table and the plots to ``out``.

    Parameters
    ----------
    inputs
        Point files (CSV, TSPLIB, Excellon), read with :func:`coverplan.read_points`.
    robots, s_min, delta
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
        ``"travel"`` or ``"time"``.  ``"time"`` needs ``machine_spec``; the
        plots then show ``time_gain``.  (Passed on to the planner when it
        takes an ``objective``.)
    machine_spec
        A :class:`coverplan.kinematics.MachineSpec`, a preset name or a TOML
        path: adds the makespan columns.  Its geometry (robots, delta, s_min)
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
    from ..split import METHODS as SPLITS

    inputs = [Path(p) for p in inputs]
    if not inputs:
        raise InputError("no inputs to sweep")
    robots = parse_values(list(robots), kind=int, name="robots")
    s_min = parse_values(list(s_min), name="s-min")
    delta = parse_values(list(delta), name="delta")
    for k in robots:
        for s in s_min:
            for d in delta:
                Machine(k, d, s, spacing=spacing)  # raises InputError on a bad grid point
    if objective not in OBJECTIVES:
        raise InputError(f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    if split not in SPLITS:
        raise InputError(f"split must be one of {', '.join(SPLITS)}, got {split!r}")
    if split == "exact" and any(k != 2 for k in robots):
        raise InputError("split 'exact' is for K = 2 only")
    if tools not in TOOL_MODES:
        raise InputError(f"tools must be one of {', '.join(TOOL_MODES)}, got {tools!r}")
    if time_limit is not None and not time_limit > 0:
        raise InputError(f"time limit must be > 0 s, got {time_limit}")
    if not 0 <= weight <= 1:
        raise InputError(f"weight must be in [0, 1], got {weight}")
    if fit is not None and not fit > 0:
        raise InputError(f"fit must be > 0 mm, got {fit}")
    spec = None
    if machine_spec is not None:
        from ..kinematics import MachineSpec, resolve_machine_spec

        spec = machine_spec if isinstance(machine_spec, MachineSpec) else resolve_machine_spec(machine_spec)
        spec = dataclasses.replace(spec, robots=None, delta=None, s_min=None)
    if objective == "time" and spec is None:
        raise InputError("objective 'time' needs a machine time model (--machine PRESET or M.toml)")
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

    out = Path(out)
    tasks_dir = out / "tasks"
    try:
        tasks_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"{out}: cannot make the output folder: {e.strerror or e}") from None

    tasks, names = _make_tasks(inputs, robots, s_min, delta, split=split, seed=seed, time_limit=time_limit,
                               fit=fit, objective=objective, spec=spec, weight=weight, tools=tools,
                               spacing=spacing)
    stored: dict[str, dict] = {}
    todo = []
    for t in tasks:
        r = _stored(tasks_dir, t["task"])
        if r is not None and not (retry_failed and r.get("error")):
            stored[t["task"]] = r
        else:
            todo.append(t)
    skipped = len(stored)
    if max_tasks is not None:
        todo = todo[:max(0, int(max_tasks))]
    total = len(tasks)
    failed = sum(1 for r in stored.values() if r.get("error"))
    t0 = time.perf_counter()
    dashboard = None
    ran = 0

    def report(running: int, msg: str | None = None) -> None:
        if progress is None:
            return
        el = time.perf_counter() - t0
        left = len(todo) - ran
        eta = el / ran * left if ran else None
        progress(SweepStatus(total=total, done=len(stored), failed=failed, running=running, skipped=skipped,
                             elapsed=el, eta=0.0 if left == 0 else eta, mode=mode, message=msg,
                             dashboard=dashboard))

    def finish(row: dict) -> None:
        nonlocal ran, failed
        _store(tasks_dir, row)
        stored[row["task"]] = {c: _clean(row.get(c)) for c in COLUMNS}
        ran += 1
        if row.get("error"):
            failed += 1

    try:
        if message:
            report(0, message)
        if mode == "serial" or not todo:
            report(0)
            for t in todo:
                report(1)
                row = _run_task(t)
                finish(row)
                report(0, f"failed: {row['name']} K={row['robots']} s_min={row['s_min']:g} "
                          f"Δ={row['delta']:g}: {row['error']}" if row.get("error") else None)
        else:
            from distributed import as_completed

            client, cluster = _start_client(scheduler, workers)
            try:
                dashboard = getattr(client, "dashboard_link", None) if (scheduler or _bokeh_available()) else None
                slots = max(1, sum(client.nthreads().values()))
                report(0, f"Dask dashboard: {dashboard}" if dashboard else None)
                by_key = {}
                futures = []
                for t in todo:
                    f = client.submit(_run_task, t, key=f"coverplan-plan-{t['task']}", pure=False)
                    by_key[f.key] = t
                    futures.append(f)
                report(min(slots, len(todo)))
                for f in as_completed(futures):
                    t = by_key[f.key]
                    try:
                        row = f.result()
                    except Exception as e:  # noqa: BLE001 - a lost worker: record, go on
                        row = {c: None for c in COLUMNS}
                        row.update({k: t[k] for k in ("task", "input", "name", "fit", "robots", "s_min", "delta",
                                                      "split", "seed", "objective")})
                        row["error"] = f"{type(e).__name__}: {e}"
                    finish(row)
                    f.release()
                    report(min(slots, len(todo) - ran), f"failed: {row['name']} K={row['robots']} "
                           f"s_min={row['s_min']:g} Δ={row['delta']:g}: {row['error']}" if row.get("error") else None)
            finally:
                client.close()
                if cluster is not None:
                    cluster.close()
    finally:
        rows = [stored[t["task"]] for t in tasks if t["task"] in stored]
        files = _write_table(out, rows)
    if plots:
        metric = "time_gain" if objective == "time" else "gain"
        files += _write_plots(out, rows, metric, names, robots, s_min, delta)
    report(0)
    return SweepResult(rows, mode=mode, message=message, dashboard=dashboard, ran=ran, skipped=skipped,
                       complete=len(rows) == total, files=files)
