"""TSPLIB input/output for the TSP engine and the ``coverplan tsp`` command.

* :func:`read_tsplib` reads ``NODE_COORD_SECTION`` instances with
  ``EDGE_WEIGHT_TYPE`` ``MAX_2D``, ``MAX_3D``, ``MAX_kD`` (``k`` coordinates a
  node, any ``k >= 1``), ``EUC_2D``, ``EUC_3D``, ``CEIL_2D``, ``ATT`` (only the
  coordinates are read; the engine always uses the Chebyshev metric).
* :func:`write_tour` writes a TSPLIB ``TOUR`` file atomically.
* :func:`run_tsp_command` is the body of the command line
  ``coverplan tsp INSTANCE.tsp [-o TOUR] [--time-limit S] [--seed N]``.
"""

from __future__ import annotations

import os
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ..machine import InputError
from .solver import solve

_FIXED_DIM = {"EUC_2D": 2, "CEIL_2D": 2, "ATT": 2, "MAX_2D": 2, "MAN_2D": 2,
              "EUC_3D": 3, "MAX_3D": 3, "MAN_3D": 3}
_MAXK = re.compile(r"^MAX_(\d+)D$")


def _dim_of(ewt: str):
    if ewt in _FIXED_DIM:
        return _FIXED_DIM[ewt]
    m = _MAXK.match(ewt)
    if m and int(m.group(1)) >= 1:
        return int(m.group(1))
    return None


def read_tsplib(path):
    """Read a TSPLIB instance with node coordinates.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    name : str
        The ``NAME`` field (file stem if absent).
    coords : (n, d) float64 ndarray
        Row ``i`` holds the coordinates of node id ``i + 1``.

    Raises
    ------
    coverplan.machine.InputError
        With a message ``"<file>:<line>: <problem>"`` on any malformed input.
    """
    p = Path(path)
    where = str(p)
    try:
        text = p.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise InputError(f"{where}: cannot read TSPLIB file: {exc.strerror or exc}") from None
    lines = text.splitlines()
    name = p.stem
    dim_n = None
    ewt = None
    d = None
    rows = None
    ids_seen = None
    count = 0
    in_coords = False
    end_line = len(lines)
    for ln, raw in enumerate(lines, start=1):
        s = raw.strip()
        if not s:
            continue
        if s == "EOF":
            end_line = ln
            break
        if in_coords:
            parts = s.split()
            if not re.match(r"^[+-]?\d+$", parts[0]):
                # another section starts
                if parts[0].rstrip(":").isupper():
                    in_coords = False
                    if parts[0].rstrip(":") in ("DISPLAY_DATA_SECTION", "FIXED_EDGES_SECTION",
                                                "TOUR_SECTION", "EDGE_WEIGHT_SECTION"):
                        break
                    raise InputError(f"{where}:{ln}: unexpected line after NODE_COORD_SECTION: {s[:60]!r}")
                raise InputError(f"{where}:{ln}: node id must be an integer, got {parts[0]!r}")
            if len(parts) != d + 1:
                raise InputError(
                    f"{where}:{ln}: expected a node id and {d} coordinates ({ewt}), got {len(parts) - 1} values"
                )
            nid = int(parts[0])
            if not 1 <= nid <= dim_n:
                raise InputError(f"{where}:{ln}: node id {nid} outside 1..{dim_n}")
            if ids_seen[nid - 1]:
                raise InputError(f"{where}:{ln}: duplicate node id {nid}")
            try:
                vals = [float(x) for x in parts[1:]]
            except ValueError:
                raise InputError(f"{where}:{ln}: coordinates must be numbers: {s[:60]!r}") from None
            if not all(np.isfinite(vals)):
                raise InputError(f"{where}:{ln}: coordinates must be finite")
            rows[nid - 1] = vals
            ids_seen[nid - 1] = True
            count += 1
            continue
        if s.startswith("NODE_COORD_SECTION"):
            if dim_n is None:
                raise InputError(f"{where}:{ln}: NODE_COORD_SECTION before DIMENSION")
            if ewt is None:
                raise InputError(f"{where}:{ln}: NODE_COORD_SECTION before EDGE_WEIGHT_TYPE")
            rows = np.zeros((dim_n, d), np.float64)
            ids_seen = np.zeros(dim_n, bool)
            in_coords = True
            continue
        if s.endswith("_SECTION"):
            raise InputError(f"{where}:{ln}: section {s} not supported (need NODE_COORD_SECTION)")
        if ":" in s:
            key, _, val = s.partition(":")
        else:
            key, _, val = s.partition(" ")
        key = key.strip().upper()
        val = val.strip()
        if key == "NAME":
            name = val or name
        elif key == "TYPE":
            if val.upper() not in ("TSP", "ATSP") and not val.upper().startswith("TSP"):
                raise InputError(f"{where}:{ln}: TYPE {val!r} is not a TSP instance")
        elif key == "DIMENSION":
            try:
                dim_n = int(val)
            except ValueError:
                raise InputError(f"{where}:{ln}: DIMENSION must be an integer, got {val!r}") from None
            if dim_n < 0:
                raise InputError(f"{where}:{ln}: DIMENSION must be >= 0, got {dim_n}")
        elif key == "EDGE_WEIGHT_TYPE":
            ewt = val.upper()
            d = _dim_of(ewt)
            if d is None:
                raise InputError(f"{where}:{ln}: EDGE_WEIGHT_TYPE {val!r} not supported "
                                 "(MAX_2D, MAX_3D, MAX_kD, EUC_2D, EUC_3D, CEIL_2D, ATT)")
        elif key in ("COMMENT", "CAPACITY", "NODE_COORD_TYPE", "DISPLAY_DATA_TYPE",
                     "EDGE_WEIGHT_FORMAT", "EDGE_DATA_FORMAT"):
            pass
        else:
            raise InputError(f"{where}:{ln}: unknown TSPLIB keyword {key!r}")
    if rows is None:
        raise InputError(f"{where}:{end_line}: no NODE_COORD_SECTION found")
    if count != dim_n:
        missing = int(np.argmin(ids_seen)) + 1
        raise InputError(f"{where}:{end_line}: DIMENSION is {dim_n} but {count} nodes were given "
                         f"(node {missing} missing)")
    return name, rows


def write_tour(path, order, name, length):
    """Write ``order`` as a TSPLIB TOUR file (1-based ids), atomically.

    Parameters
    ----------
    path : str or os.PathLike
    order : (n,) array_like of int
        0-based node ids.
    name : str
        Instance name (``NAME`` is ``<name>.tour``).
    length : float
        Tour length, written in the COMMENT line.
    """
    p = Path(path)
    order = np.asarray(order, dtype=np.int64)
    lines = [
        f"NAME : {name}.tour",
        f"COMMENT : Length = {length:.6f} (Chebyshev), coverplan.tsp",
        "TYPE : TOUR",
        f"DIMENSION : {order.size}",
        "TOUR_SECTION",
    ]
    body = "\n".join(lines) + "\n" + "".join(f"{int(v) + 1}\n" for v in order) + "-1\nEOF\n"
    directory = p.parent if str(p.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=directory)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(body)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, p)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def run_tsp_command(instance, output=None, time_limit=None, seed=0, quiet=False, threads=1,
                    deterministic=False) -> dict:
    """Body of ``coverplan tsp``: read, solve, optionally write, report.

    Parameters
    ----------
    instance : path of a TSPLIB ``.tsp`` file
    output : path of the TOUR file to write, optional
    time_limit : float, optional
        Wall seconds for the solver (reading excluded).
    seed : int
    quiet : bool
        If False, print ``name nodes length seconds`` to stdout.

    Returns
    -------
    dict with keys ``name``, ``nodes``, ``length``, ``seconds`` (solver wall time).
    """
    name, coords = read_tsplib(instance)
    if time_limit is not None and not time_limit >= 0:
        raise InputError(f"--time-limit must be >= 0, got {time_limit}")
    t0 = time.perf_counter()
    tour = solve(coords, time_limit=time_limit, seed=seed, threads=threads, deterministic=deterministic)
    seconds = time.perf_counter() - t0
    if output is not None:
        try:
            write_tour(output, tour.order, name, tour.length)
        except OSError as exc:
            raise InputError(f"{output}: cannot write tour: {exc.strerror or exc}") from None
    res = {"name": name, "nodes": int(coords.shape[0]), "length": float(tour.length),
           "seconds": float(seconds)}
    if not quiet:
        print(f"{name}: nodes {res['nodes']}  length {res['length']:.6f}  time {seconds:.2f} s",
              file=sys.stdout)
    return res


main_tsp = run_tsp_command
