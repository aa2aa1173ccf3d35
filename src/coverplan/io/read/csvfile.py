"""The CSV reader of :func:`coverplan.read_points`: x,y in mm, an optional header, an optional dwell column.

The happy path is parsed by :func:`numpy.loadtxt` (fast for millions of
rows); only when that fails is the text scanned line by line to find and name
the offending line.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from coverplan.exceptions import InputError
from coverplan.io.read.pointset import PointSet, _default_tools
from coverplan.io.read.text import _check_value, _excerpt, _is_number
from coverplan.resources import MAX_COORD

__all__ = ["read_csv_points"]


_X_NAME = re.compile(r"^x(?:[_ \-\[(].*)?$")
_Y_NAME = re.compile(r"^y(?:[_ \-\[(].*)?$")


def _split(line: str, delim: str | None) -> list[str]:
    if delim is None:
        return line.split()
    return [f.strip() for f in line.split(delim)]


def _csv_scan(path, lines, start, delim, cols, names):
    """Slow path: find the first bad line and raise an InputError naming it."""
    need = max(cols) + 1
    for i in range(start, len(lines)):
        raw = lines[i].strip()
        if not raw or raw.startswith("#"):
            continue
        fields = _split(raw, delim)
        if len(fields) < need:
            if len(fields) == 1 and need == 2:
                raise InputError(f"{path}:{i + 1}: only one column, expected x,y (delimiter {_delim_name(delim)})")
            raise InputError(
                f"{path}:{i + 1}: {len(fields)} column(s), expected at least {need} (for {', '.join(names)})"
            )
        for c, nm in zip(cols, names, strict=True):
            v = _check_value(path, i + 1, fields[c])
            if nm in ("x", "y") and abs(v) > MAX_COORD:
                raise InputError(f"{path}:{i + 1}: coordinate {_excerpt(fields[c])} is beyond +-{MAX_COORD:g} mm")
    return None


def _delim_name(delim):
    return {",": "comma", ";": "semicolon", "\t": "tab", None: "whitespace"}[delim]


def read_csv_points(path: Path, text: str) -> PointSet:
    """The points of a CSV file's text: x, y in mm, an optional header naming x, y and dwell columns."""
    lines = text.splitlines()
    first = None
    for i, ln in enumerate(lines):
        s = ln.strip()
        if s and not s.startswith("#"):
            first = i
            break
    if first is None:
        raise InputError(f"{path}: empty file, no points")
    fl = lines[first].strip()
    if "," in fl:
        delim = ","
    elif ";" in fl:
        delim = ";"
    elif "\t" in fl:
        delim = "\t"
    else:
        delim = None
    fields = _split(fl, delim)
    # a header has no numeric field among the first two; "1,abc" is bad data
    header = not any(_is_number(f) for f in fields[:2])
    cols = [0, 1]
    names = ["x", "y"]
    dwell_col = None
    start = first
    if header:
        hdr = [f.strip().strip("\"'").strip().lower() for f in fields]
        if len(hdr) == 1:
            raise InputError(f"{path}:{first + 1}: only one column ({_excerpt(fields[0])!r}), expected x,y")
        xi = next((k for k, h in enumerate(hdr) if _X_NAME.match(h)), None)
        yi = next((k for k, h in enumerate(hdr) if _Y_NAME.match(h)), None)
        if xi is None or yi is None or xi == yi:
            xi, yi = 0, 1
        cols = [xi, yi]
        dwell_col = next((k for k, h in enumerate(hdr) if h == "dwell" or h.startswith("dwell")), None)
        if dwell_col is not None:
            cols.append(dwell_col)
            names.append("dwell")
        start = first + 1
    elif len(fields) == 1:
        raise InputError(f"{path}:{first + 1}: only one column, expected x,y")

    body = lines[start:]
    if not any(ln.strip() and not ln.strip().startswith("#") for ln in body):
        raise InputError(f"{path}: no points (only a header line)")

    arr = None
    try:
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            arr = np.loadtxt(
                body,
                delimiter=delim,
                usecols=cols,
                ndmin=2,
                dtype=np.float64,
                comments="#",
                **({"quotechar": '"'} if '"' in text else {}),  # "1.5" is the number 1.5 (slower: only then)
            )
    except (ValueError, IndexError, TypeError):
        arr = None
    if arr is not None and arr.shape[0] == 0:
        raise InputError(f"{path}: no points")
    if arr is None or not np.isfinite(arr).all() or (np.abs(arr[:, :2]) > MAX_COORD).any():
        _csv_scan(path, lines, start, delim, cols, names)
        raise InputError(f"{path}: cannot parse as CSV of x,y numbers")
    xy = np.ascontiguousarray(arr[:, :2], dtype=np.float64)
    dwell = np.ascontiguousarray(arr[:, 2], dtype=np.float64) if dwell_col is not None else None
    if dwell is not None and (dwell < 0).any():
        i = int(np.argmax(dwell < 0))
        rows = [k for k, ln in enumerate(lines[start:], start) if ln.strip() and not ln.strip().startswith("#")]
        raise InputError(f"{path}:{rows[i] + 1}: dwell {float(dwell[i]):g} s is negative; dwell must be >= 0 s")
    meta = {"header": bool(header), "delimiter": delim or "whitespace", "columns": cols[:2]}
    return PointSet(
        xy=xy,
        tool=np.zeros(len(xy), dtype=np.int64),
        tools=_default_tools(),
        dwell=dwell,
        source=str(path),
        fmt="csv",
        meta=meta,
    )
