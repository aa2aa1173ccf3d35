"""The ``coverplan tsp`` command's job: a TSPLIB instance read, toured by the Chebyshev TSP engine, the tour written.

* :func:`run_tsp_command` is the body of ``coverplan tsp INSTANCE.tsp [-o TOUR]``;
* :func:`write_tour` writes a TSPLIB ``TOUR`` file atomically, :func:`tour_target` checks it before any work.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from coverplan.io.read.tsplib import read_tsplib
from coverplan.io.write.files import check_target, commit_files, distinct_targets
from coverplan.tsp import solve

__all__ = ["run_tsp_command", "tour_target", "write_tour"]


def write_tour(path, order, name: str, length: float, *, force: bool = True) -> None:
    """Write ``order`` (0-based node ids) as a TSPLIB TOUR file (1-based ids), atomically."""
    order = np.asarray(order, dtype=np.int64)
    head = [
        f"NAME : {name}.tour",
        f"COMMENT : Length = {length:.6f} (Chebyshev), coverplan.tsp",
        "TYPE : TOUR",
        f"DIMENSION : {order.size}",
        "TOUR_SECTION",
    ]
    body = "\n".join(head) + "\n" + "".join(f"{int(v) + 1}\n" for v in order) + "-1\nEOF\n"
    commit_files([(Path(path), body.encode())], force=force)


def tour_target(output, instance, *, force: bool = False) -> None:
    """Check the tour file of ``coverplan tsp`` before any work: writable, never the instance itself."""
    check_target(output, "tour file", force=force)
    distinct_targets({"tour file": Path(output)}, [instance])


def run_tsp_command(instance, output=None, time_limit=None, seed=0, threads=1, deterministic=False, force=True) -> dict:
    """Body of ``coverplan tsp``: read, solve, optionally write, report.

    Returns
    -------
    dict
        ``name``, ``nodes``, ``length``, ``seconds`` (the solver's wall time).
    """
    if output is not None:
        tour_target(output, instance, force=force)
    name, coords = read_tsplib(instance)
    t0 = time.perf_counter()
    tour = solve(coords, time_limit=time_limit, seed=seed, threads=threads, deterministic=deterministic)
    seconds = time.perf_counter() - t0
    if output is not None:
        write_tour(output, tour.order, name, tour.length)
    res = {"name": name, "nodes": int(coords.shape[0]), "length": float(tour.length), "seconds": float(seconds)}
    return res
