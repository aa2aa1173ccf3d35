"""What a sweep keeps on disk: the task store (``tasks/<id>.json``) and the results table."""

from __future__ import annotations

import csv
import importlib.util
import io
import json
import logging
import math
import os
from pathlib import Path

import numpy as np

from coverplan.io.write.files import atomic_write, check_target, commit_files, distinct_targets, earlier_set
from coverplan.machine import InputError

#: Columns that vary from run to run (wall times, where a task ran); leave them out to compare tables.
TIMING_COLUMNS = (
    "seconds",
    "t_read",
    "t_split",
    "t_order",
    "t_insert",
    "t_baseline",
    "t_time",
    "worker",
    "read_cached",
)

#: Columns of the results table, in order.
COLUMNS = (
    (
        "task",
        "input",
        "name",
        "format",
        "fit",
        "robots",
        "s_min",
        "delta",
        "spacing",
        "split",
        "seed",
        "objective",
        "points",
        "steps",
        "full",
        "singletons",
        "travel",
        "single_robot_travel",
        "gain",
        "makespan",
        "makespan_overlapped",
        "single_makespan",
        "time_gain",
        "time_gain_overlapped",
        "time_geometry",
    )
    + TIMING_COLUMNS
    + ("error",)
)

_INT_COLUMNS = {"robots", "seed", "points", "steps", "full", "singletons"}
_FLOAT_COLUMNS = {
    "fit",
    "s_min",
    "delta",
    "travel",
    "single_robot_travel",
    "gain",
    "makespan",
    "makespan_overlapped",
    "single_makespan",
    "time_gain",
    "time_gain_overlapped",
    "seconds",
    "t_read",
    "t_split",
    "t_order",
    "t_insert",
    "t_baseline",
    "t_time",
}

_log = logging.getLogger(__package__)  # "coverplan.sweep", as before the package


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
    atomic_write(
        tasks_dir / f"{row['task']}.json", json.dumps({c: _clean(row.get(c)) for c in COLUMNS}, indent=1) + "\n"
    )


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


#: What a sweep writes into ``out``: its tables, and in ``plots/`` a picture an input (and the corpus's).
TABLE_NAMES = r"results\.csv|results\.parquet"
PLOT_NAMES = r".+\.png"


def sweep_targets(out: Path, inputs, names, *, plots: bool = True, force: bool = False) -> tuple[list[Path], list]:
    """Check the files a sweep into ``out`` writes, before any work (see :func:`coverplan.io.write.files.check_target`).

    The tables (``results.csv``, ``results.parquet``) and plots never replace
    an input (``inputs``: every file the sweep reads); an existing table or
    plot is replaced without ``force`` only when ``out`` is a sweep's folder
    already (it holds ``tasks/``: a resumed sweep rewrites its own tables).
    The folder must be writable: a file is made and removed in it.

    Returns the files it may write and the files of an earlier sweep's set in
    ``out`` (its plots, ``results.parquet``) that this sweep may not replace:
    those it does not write are removed when its set is committed (with
    ``force`` or in a sweep's own folder; never an input).
    """
    own = (out / "tasks").is_dir()
    files = [out / "results.csv", out / "results.parquet"]
    if plots:
        files += [out / "plots" / f"{n}.png" for n in [*names, "corpus"]]
    for f in files:
        check_target(
            f, "sweep table" if f.parent == out else "sweep plot", force=force or own, folder_may_be_missing=True
        )
    earlier = earlier_set(out, TABLE_NAMES, keep=files[:1])
    if plots:
        earlier += earlier_set(out / "plots", PLOT_NAMES, keep=files)
    if earlier and not (force or own):
        raise InputError(
            f"{earlier[0]}: of an earlier sweep's set in {out}, which this sweep would remove; use --force"
        )
    distinct_targets({str(f): f for f in files}, inputs, removed={"sweep": earlier})
    return files, earlier


def probe_folder(folder: Path) -> None:
    """Refuse, before any work, a folder in which no file can be made (read-only, full, not ours)."""
    probe = folder / f".coverplan-probe-{os.getpid()}.tmp"
    try:
        with open(probe, "wb") as f:
            f.write(b"0")
        os.unlink(probe)
    except OSError as e:
        raise InputError(f"{folder}: cannot write in the output folder: {e.strerror or e}") from None


def table_files(out: Path, rows: list[dict]) -> list[tuple[Path, bytes]]:
    """The results table as ``(path, bytes)``: ``results.csv``, and ``results.parquet`` when pyarrow is installed."""
    files = [(out / "results.csv", _csv_text(rows).encode("utf-8"))]
    if importlib.util.find_spec("pyarrow") is not None:
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.Table.from_pylist([{c: _clean(r.get(c)) for c in COLUMNS} for r in rows])
            buf = pa.BufferOutputStream()
            pq.write_table(table, buf)
            files.append((out / "results.parquet", buf.getvalue().to_pybytes()))
        except Exception as e:  # noqa: BLE001 - Parquet is a bonus, CSV is the record
            _log.warning("results.parquet not written: %s", e)
    return files


def commit_set(files: list[tuple[Path, bytes]], earlier) -> list[Path]:
    """Commit a sweep's files together (:func:`coverplan.io.write.files.commit_files`), removing the files of
    ``earlier`` (checked by :func:`sweep_targets`) that it does not write; returns those removed."""
    made = {f[0] for f in files}
    return commit_files(files, force=True, remove=[f for f in earlier if f not in made])
