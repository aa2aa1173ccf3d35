"""TSPLIB files: the one reader of node coordinates, the tour writer, and the ``coverplan tsp`` command's body.

* :func:`parse_tsplib` reads ``NODE_COORD_SECTION`` instances.  For the
  planner (``two_d=True``, :func:`coverplan.read_points`) the edge weight
  types with 2-D coordinates (``EUC_2D``, ``CEIL_2D``, ``ATT``, ``GEO``,
  ``MAX_2D``, ``MAN_2D``); for the TSP engine also ``MAX_3D``, ``MAX_kD``
  (``k`` coordinates a node, any ``k >= 1``), ``EUC_3D``, ``MAN_3D`` (only the
  coordinates are read; the engine always uses the Chebyshev metric).  Every
  node line is exactly an id and the coordinates; ids are ``1..DIMENSION``,
  each once (in any order).
* :func:`read_tsplib` reads a file for the engine (counting as it reads,
  like every reader of :mod:`coverplan.io`).

Errors are one :class:`~coverplan.exceptions.InputError` ``"<file>:<line>:
<problem>"`` with at most a short excerpt of the offending text.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np

from coverplan.exceptions import InputError
from coverplan.io.read.pointset import PointSet, _default_tools
from coverplan.io.read.text import _check_value, _decode, _excerpt, _read_bytes, read_limits
from coverplan.resources import MAX_COORD

__all__ = ["parse_tsplib", "read_tsplib", "read_tsplib_points"]

#: EDGE_WEIGHT_TYPEs of TSPLIB whose instances carry 2-D node coordinates.
TSPLIB_2D_TYPES = ("EUC_2D", "CEIL_2D", "ATT", "GEO", "MAX_2D", "MAN_2D")

_FIXED_DIM = {"EUC_3D": 3, "MAX_3D": 3, "MAN_3D": 3} | {t: 2 for t in TSPLIB_2D_TYPES}
_MAXK = re.compile(r"^MAX_(\d+)D$")
_HEADER_KEYS = {
    "NAME",
    "TYPE",
    "COMMENT",
    "DIMENSION",
    "CAPACITY",
    "EDGE_WEIGHT_TYPE",
    "EDGE_WEIGHT_FORMAT",
    "EDGE_DATA_FORMAT",
    "NODE_COORD_TYPE",
    "DISPLAY_DATA_TYPE",
}
_NODE_COORD_TYPES = {2: "TWOD_COORDS", 3: "THREED_COORDS"}


def _dim_of(ewt: str) -> int | None:
    if ewt in _FIXED_DIM:
        return _FIXED_DIM[ewt]
    m = _MAXK.match(ewt)
    return int(m.group(1)) if m and int(m.group(1)) >= 1 else None


def _header(path, lines: list[str], text: str) -> tuple[dict[str, tuple[str, int]], int | None]:
    """The header keywords (value, line) and the line index of NODE_COORD_SECTION (None if absent)."""
    header: dict[str, tuple[str, int]] = {}
    for i, ln in enumerate(lines):
        s = ln.strip()
        if not s:
            continue
        key = re.split(r"[\s:]", s, maxsplit=1)[0].upper()
        if key == "NODE_COORD_SECTION":
            return header, i
        if key == "EOF":
            break
        if key.endswith("_SECTION"):
            if key in ("EDGE_WEIGHT_SECTION",) and "NODE_COORD_SECTION" not in text:
                break
            continue
        if ":" in s:
            k, _, v = s.partition(":")
            k = k.strip().upper()
        else:
            parts = s.split(None, 1)
            k, v = parts[0].upper(), (parts[1] if len(parts) > 1 else "")
        if k in _HEADER_KEYS:
            if k != "COMMENT":
                header[k] = (v.strip(), i + 1)
        elif re.match(r"^[-+]?[\d.]", s):
            raise InputError(f"{path}:{i + 1}: wrong TSPLIB header: coordinates before NODE_COORD_SECTION")
        else:
            raise InputError(f"{path}:{i + 1}: wrong TSPLIB header: unknown keyword {_excerpt(k)!r}")
    return header, None


def _dimensions(path, header, two_d: bool) -> tuple[int, int, str]:
    """(DIMENSION, coordinates a node, EDGE_WEIGHT_TYPE), checked."""
    typ = header.get("TYPE")
    if typ is not None and typ[0].upper() != "TSP":
        raise InputError(f"{path}:{typ[1]}: wrong TSPLIB header: TYPE is {_excerpt(typ[0])!r}, expected TSP")
    ewt = header.get("EDGE_WEIGHT_TYPE")
    if ewt is None:
        raise InputError(f"{path}: wrong TSPLIB header: no EDGE_WEIGHT_TYPE")
    kind = ewt[0].upper()
    d = 2 if kind in TSPLIB_2D_TYPES else (None if two_d else _dim_of(kind))
    if d is None:
        want = ", ".join(TSPLIB_2D_TYPES) if two_d else "MAX_2D, MAX_3D, MAX_kD, EUC_2D, EUC_3D, CEIL_2D, ATT"
        raise InputError(
            f"{path}:{ewt[1]}: wrong TSPLIB header: EDGE_WEIGHT_TYPE {_excerpt(ewt[0])!r} has no "
            f"{'2-D ' if two_d else ''}coordinates (expected one of {want})"
        )
    nct = header.get("NODE_COORD_TYPE")
    if nct is not None and d in _NODE_COORD_TYPES and nct[0].upper() != _NODE_COORD_TYPES[d]:
        raise InputError(
            f"{path}:{nct[1]}: wrong TSPLIB header: NODE_COORD_TYPE {_excerpt(nct[0])!r}, "
            f"expected {_NODE_COORD_TYPES[d]}"
        )
    dim = header.get("DIMENSION")
    if dim is None:
        raise InputError(f"{path}: wrong TSPLIB header: no DIMENSION")
    try:
        n = int(dim[0])
        if n < 1:
            raise ValueError
    except ValueError:
        raise InputError(
            f"{path}:{dim[1]}: wrong TSPLIB header: DIMENSION {_excerpt(dim[0])!r} is not a positive integer"
        ) from None
    return n, d, kind


def _bad_line(path, lines: list[str], start: int, end: int, d: int) -> None:
    """Raise the error of the first node line that is not ``id`` and ``d`` finite coordinates."""
    want = "id x y" if d == 2 else f"a node id and {d} coordinates"
    for i in range(start, end):
        f = lines[i].split()
        if not f:
            continue
        if len(f) != d + 1:
            raise InputError(f"{path}:{i + 1}: expected '{want}' in NODE_COORD_SECTION, found {len(f)} field(s)")
        for tok in f:
            _check_value(path, i + 1, tok)
        for tok in f[1:]:
            if abs(float(tok)) > MAX_COORD:
                raise InputError(f"{path}:{i + 1}: coordinate {_excerpt(tok)} is beyond +-{MAX_COORD:g}")


def parse_tsplib(path, text: str, *, limits=None, two_d: bool = False) -> tuple[str, np.ndarray, dict]:
    """The node coordinates of a TSPLIB instance.

    Parameters
    ----------
    path
        Where the text came from (for messages).
    text
        The file's text.
    limits
        Optional :class:`coverplan.io.ReadLimits`: a DIMENSION above its
        ``max_points`` is refused before the nodes are read.
    two_d
        The planner's points: only edge weight types with 2-D coordinates,
        in the order of the node lines (point ``i`` is the ``i``-th line).
        Otherwise (the engine's nodes) row ``i`` is the node of id ``i + 1``,
        ids ``1..DIMENSION`` each once.

    Returns
    -------
    (name, coords, meta)
        ``NAME`` (or ""), (n, d) float64, and ``{"edge_weight_type", "dimension"}``.
    """
    lines = text.splitlines()
    header, section_at = _header(path, lines, text)
    n, d, kind = _dimensions(path, header, two_d)
    dim_line = header["DIMENSION"][1]
    if section_at is None:
        raise InputError(f"{path}: wrong TSPLIB file: no NODE_COORD_SECTION")
    max_points = getattr(limits, "max_points", None)
    if max_points is not None and n > max_points:
        why = getattr(limits, "why", "")
        raise InputError(
            f"{path}:{dim_line}: DIMENSION {n} is more than {max_points} points" + (f"; {why}" if why else "")
        )
    start, end = section_at + 1, len(lines)
    for i in range(start, len(lines)):  # node lines end at EOF, the next keyword or the end
        s = lines[i].strip()
        if s and (s[0].isalpha() and s[:3].lower() not in ("nan", "inf")):
            end = i
            break
    body = lines[start:end]
    if not any(ln.strip() for ln in body):
        raise InputError(f"{path}:{section_at + 1}: NODE_COORD_SECTION is empty")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            arr = np.loadtxt(body, ndmin=2, dtype=np.float64)
        if arr.shape[1] != d + 1:
            arr = None
    except (ValueError, IndexError, TypeError):
        arr = None
    if arr is None or not np.isfinite(arr).all() or (np.abs(arr[:, 1:]) > MAX_COORD).any():
        _bad_line(path, lines, start, end, d)
        raise InputError(f"{path}: cannot parse NODE_COORD_SECTION")
    if arr.shape[0] != n:
        raise InputError(
            f"{path}:{dim_line}: wrong TSPLIB header: DIMENSION is {n} but NODE_COORD_SECTION has {arr.shape[0]} nodes"
        )
    ids = arr[:, 0]
    if not np.array_equal(ids, np.arange(1, n + 1)):  # ids in any order, each of 1..n once (plan and tsp alike)
        line_of = [i + 1 for i in range(start, end) if lines[i].strip()]  # the file line of each node row
        bad = np.flatnonzero((np.floor(ids) != ids) | (ids < 1) | (ids > n))
        if bad.size:
            raise InputError(
                f"{path}:{line_of[bad[0]]}: node id {ids[bad[0]]:g} is outside 1..{n} "
                f"(ids are whole numbers 1..DIMENSION)"
            )
        _, first, counts = np.unique(ids, return_index=True, return_counts=True)
        if (counts > 1).any():
            twice = np.flatnonzero(ids == ids[first[np.argmax(counts > 1)]])[1]
            raise InputError(f"{path}:{line_of[twice]}: duplicate node id {ids[twice]:g}")
        if not two_d:  # the tour's node ids; a plan keeps the file's order of points
            arr = arr[np.argsort(ids, kind="stable")]
    return header.get("NAME", ("", 0))[0], np.ascontiguousarray(arr[:, 1:]), {"edge_weight_type": kind, "dimension": n}


def read_tsplib(path, *, limits=None) -> tuple[str, np.ndarray]:
    """Read a TSPLIB instance for the TSP engine: ``(name, coords (n, d))`` (name: ``NAME`` or the file stem)."""
    p = Path(path)
    text = _decode(p, _read_bytes(p, read_limits() if limits is None else limits))
    name, coords, _ = parse_tsplib(p, text, limits=limits)
    return name or p.stem, coords


def read_tsplib_points(path, text: str, limits=None):
    """A TSPLIB instance with 2-D node coordinates as a PointSet (the reader of :func:`coverplan.read_points`)."""
    name, arr, meta = parse_tsplib(path, text, limits=limits, two_d=True)
    n = arr.shape[0]
    return PointSet(
        xy=np.ascontiguousarray(arr),
        tool=np.zeros(n, dtype=np.int64),
        tools=_default_tools(),
        dwell=None,
        source=str(path),
        fmt="tsplib",
        meta=dict(meta, name=name),
    )
