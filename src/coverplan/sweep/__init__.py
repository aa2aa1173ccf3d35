"""Machine design sweeps: plan a corpus of boards over a grid of machines.

``run_sweep(inputs, heads=[1, 2, 4], s_min=[60, 96], delta=[4, 8], out=DIR)``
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
the same points; with a machine time model (``kinematics``) the rows also
hold the makespans and ``time_gain`` = single-head makespan / K-head makespan
(synchronous policy; ``time_gain_overlapped`` for the overlapped one).  The
plots show ``gain`` for ``objective="travel"`` and ``time_gain`` for
``objective="time"``.

The parts
---------
:mod:`.grid`
    :func:`parse_values`, the tasks of a grid, input labels and task ids.
:mod:`.task`
    One task on a worker: the per-process input and baseline caches, the
    plan by :func:`coverplan.solve`, the row.
:mod:`.store`
    :data:`COLUMNS`, :data:`TIMING_COLUMNS`, the task store, the CSV and
    Parquet table, :func:`read_table`.
:mod:`.plots`
    The gain plots.
:mod:`.runner`
    :func:`run_sweep`, :class:`SweepStatus`, :class:`SweepResult`,
    :func:`distributed_available`, the Dask client.
"""

from coverplan.choices import TOOL_MODES  # noqa: F401 - the registry, as before
from coverplan.sweep.grid import OBJECTIVES, parse_values  # noqa: F401 - OBJECTIVES as before
from coverplan.sweep.runner import SweepResult, SweepStatus, distributed_available, run_sweep
from coverplan.sweep.store import COLUMNS, TIMING_COLUMNS, read_table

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
