"""Reading point sets (CSV, TSPLIB, Excellon) and writing files atomically.

Every reader returns a :class:`PointSet` with coordinates in mm.  Every kind of
bad input -- a missing or unreadable file, binary garbage, an empty file, a
field that is not a number, NaN or infinity, a single column, a coordinate
beyond :data:`coverplan.machine.MAX_COORD`, a wrong TSPLIB header, an Excellon
file that cannot be parsed or whose size is implausible -- raises
:class:`coverplan.machine.InputError` with one line naming the file, the line
where there is one, and the problem.  No other exception escapes
:func:`read_points` for bad *content*.

The CSV happy path is parsed by :func:`numpy.loadtxt` (fast for millions of
rows); only when that fails is the text scanned line by line to find and name
the offending line.

Writers go through :func:`atomic_write`: the data is written to a temporary
file in the target directory and moved into place with :func:`os.replace`, so
a reader never sees a half-written file and a failure never damages an
existing one.
"""

from __future__ import annotations

import gzip
import math
import os
import re
import stat
import tempfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from coverplan.machine import MAX_COORD, InputError

__all__ = [
    "PointSet",
    "read_points",
    "write_points_csv",
    "atomic_write",
    "FORMATS",
    "TSPLIB_2D_TYPES",
    "ReadLimits",
    "read_limits",
]

FORMATS = ("csv", "tsplib", "excellon")

#: EDGE_WEIGHT_TYPEs of TSPLIB whose instances carry 2-D node coordinates.
TSPLIB_2D_TYPES = ("EUC_2D", "CEIL_2D", "ATT", "GEO", "MAX_2D", "MAN_2D")


@dataclass
class PointSet:
    """Points to process, in mm, with their tools.

    Attributes
    ----------
    xy : numpy.ndarray
        ``(N, 2)`` float64 coordinates in mm.
    tool : numpy.ndarray
        ``(N,)`` int64 index into :attr:`tools` per point (0 when the format
        has no tools).
    tools : list of dict
        One dict per tool: ``{"index": i, "name": "T01", "diameter": mm or
        None, "plated": True / False / None}``; ``tools[i]["index"] == i``.
    dwell : numpy.ndarray or None
        ``(N,)`` float64 dwell per point (CSV column ``dwell``) or None.
    source : str
        The path read.
    fmt : str
        ``"csv"``, ``"tsplib"`` or ``"excellon"``.
    meta : dict
        Format details, e.g. ``{"slots": 3, "units": "inch"}`` for Excellon,
        ``{"name": ..., "edge_weight_type": ...}`` for TSPLIB, the applied
        ``scale`` / ``fit``.
    """

    xy: np.ndarray
    tool: np.ndarray
    tools: list
    dwell: np.ndarray | None = None
    source: str = ""
    fmt: str = "csv"
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.xy.shape[0])

    @property
    def n(self) -> int:
        """Number of points."""
        return len(self)


def _default_tools() -> list:
    return [{"index": 0, "name": "T01", "diameter": None, "plated": None}]


# ---------------------------------------------------------------------------
# raw file access
# ---------------------------------------------------------------------------


#: Longest line a points file may have (characters); a longer one is refused.
MAX_LINE = 65536
#: Text bytes allowed per point on top of :data:`BYTES_SLACK` (comments, headers, wide CSV rows).
BYTES_PER_POINT = 128
BYTES_SLACK = 16 * 2**20
CHUNK = 1 << 20

# lines that may hold a point: CSV / TSPLIB rows start with a number, Excellon hits with X or Y
_DATA_LINE = re.compile(rb"(?m)^[ \t]*[-+.0-9\"XY]")


@dataclass(frozen=True)
class ReadLimits:
    """How much a reader may take in before it refuses the input.

    Attributes
    ----------
    max_points
        Most points (None: no limit); counted while reading, before parsing.
    max_bytes
        Most bytes of text (after gzip); a regular file larger than this is
        refused from its size, before it is read.
    max_line
        Longest line, in characters.
    why
        What sets the limits, for the error line (e.g. ``"--max-memory 500
        MB allows about 330000 points with K = 2"``).
    """

    max_points: int | None = None
    max_bytes: int | None = None
    max_line: int = MAX_LINE
    why: str = ""

    @classmethod
    def for_points(cls, max_points: int, why: str = "", memory_bytes: float | None = None) -> ReadLimits:
        """Limits for at most ``max_points`` points: text bytes in proportion, at most a quarter of
        ``memory_bytes`` (the text, its lines and the parsed arrays live at once)."""
        max_points = max(0, int(max_points))
        nbytes = BYTES_SLACK + BYTES_PER_POINT * max_points
        if memory_bytes is not None:
            nbytes = min(nbytes, max(CHUNK, int(memory_bytes / 4)))
        return cls(max_points, nbytes, MAX_LINE, why or f"the limit is {max_points} points")


def read_limits(max_memory_mb: float | None = None, robots: int = 1) -> ReadLimits:
    """Reading limits from the planner's memory model for K = ``robots`` heads.

    ``max_memory_mb`` None: the memory available now (K = 1 by default, the
    loosest estimate, so that only inputs no plan could be made of are
    refused at reading).  The model is
    :func:`coverplan.pipeline.estimate_memory_mb`.
    """
    from coverplan.pipeline import MEMORY_BASE_MB, MEMORY_PER_POINT_BYTES, available_memory_mb

    robots = max(1, int(robots))
    if max_memory_mb is None:
        limit = available_memory_mb()
        if limit is None:
            return ReadLimits(why="no memory limit could be read")
        what = f"the memory available now ({limit:.0f} MB)"
    else:
        limit = float(max_memory_mb)
        if limit == math.inf:
            return ReadLimits(why="--max-memory inf: no limit")
        what = f"--max-memory {limit:g} MB"
    per = MEMORY_PER_POINT_BYTES * (1.0 + robots / 4.0) / 2**20
    n = int(max(0.0, limit - MEMORY_BASE_MB) / per)
    if n == 0:
        why = f"{what} allows no points (the planner alone needs about {MEMORY_BASE_MB:.0f} MB)"
    else:
        why = f"{what} allows about {n} points with K = {robots}"
    return ReadLimits.for_points(n, why, memory_bytes=limit * 2**20)


def _excerpt(s, n: int = 60) -> str:
    """At most ``n`` characters of ``s`` (text or bytes), with "…" when cut; an error never echoes more."""
    if isinstance(s, (bytes, bytearray)):
        s = bytes(s[: 4 * n]).decode("utf-8", "replace")
    s = str(s)
    return s if len(s) <= n else s[:n] + "…"


def _size(n: int) -> str:
    if n >= 2**30:
        return f"{n / 2**30:.2f} GB"
    if n >= 2**20:
        return f"{n / 2**20:.2f} MB"
    return f"{n} bytes"


def _read_bytes(path: Path, limits: ReadLimits | None = None) -> bytes:
    """Read a file (gzip too), counting as it reads; every OS error becomes an :class:`InputError`.

    Refused before the memory is spent: a regular file larger than
    ``limits.max_bytes`` (from its size, unread), more text than that (a
    gzip bomb, an endless stream such as ``/dev/zero`` or a FIFO), more lines
    that may hold a point than ``limits.max_points``, a line longer than
    ``limits.max_line``, and binary data (a NUL byte, seen in the first chunk
    that has one).
    """
    limits = limits or ReadLimits()
    why = f"; {limits.why}" if limits.why else ""
    try:
        if path.is_dir():
            raise InputError(f"{path}: is a directory, not a file")
        with open(path, "rb") as fh:
            head = fh.read(2)
            zipped = head == b"\x1f\x8b"
            try:
                st = os.fstat(fh.fileno())
                size = st.st_size if stat.S_ISREG(st.st_mode) else None
            except OSError:
                size = None
            if size is not None and not zipped and limits.max_bytes is not None and size > limits.max_bytes:
                raise InputError(
                    f"{path}: {_size(size)} is more than the {_size(limits.max_bytes)} of text this run may read{why}"
                )
            if zipped:
                if size is not None:
                    fh.seek(0)
                src = gzip.GzipFile(fileobj=fh if size is not None else _Prefixed(head, fh), mode="rb")
                return _stream(path, src, b"", limits, why)
            return _stream(path, fh, head, limits, why)
    except InputError:
        raise
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except PermissionError:
        raise InputError(f"{path}: permission denied (cannot read the file)") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, not a file") from None
    except (EOFError, zlib.error, gzip.BadGzipFile) as e:
        raise InputError(f"{path}: broken gzip file: {_excerpt(e, 120)}") from None
    except OSError as e:
        raise InputError(f"{path}: cannot read the file: {e.strerror or _excerpt(e, 120)}") from None


class _Prefixed:
    """A non-seekable stream with its first bytes (already read) put back in front."""

    def __init__(self, head: bytes, fh):
        self.head, self.fh = head, fh

    def read(self, n=-1):
        if self.head:
            out, self.head = self.head, b""
            if n is None or n < 0:
                return out + self.fh.read()
            return out + self.fh.read(max(0, n - len(out)))
        return self.fh.read(n)


def _stream(path: Path, src, first: bytes, limits: ReadLimits, why: str) -> bytes:
    chunks: list[bytes] = []
    total = 0
    carry = b""  # the unfinished last line
    lineno = 1  # the line number carry starts on
    count = 0  # lines that may hold a point
    max_line = limits.max_line
    cap_points = None if limits.max_points is None else limits.max_points + 1  # + a header "X,Y"
    chunk = first
    cr_only = None  # old Mac line ends (CR only): decided by the first chunk that ends a line
    while True:
        if not chunk:
            chunk = src.read(CHUNK)
            if not chunk:
                break
        total += len(chunk)
        if cr_only is None and (b"\n" in chunk or b"\r" in chunk):
            cr_only = b"\n" not in chunk
        if cr_only:
            chunk = chunk.replace(b"\r", b"\n")
        if limits.max_bytes is not None and total > limits.max_bytes:
            raise InputError(
                f"{path}: more than the {_size(limits.max_bytes)} of text this run may read "
                f"(stopped at line {lineno}){why}"
            )
        nul = chunk.find(b"\x00")
        if nul >= 0:
            line = lineno + carry.count(b"\n") + chunk.count(b"\n", 0, nul)
            raise InputError(f"{path}:{line}: binary data (NUL byte), not a text file")
        buf = carry + chunk
        last = buf.rfind(b"\n")
        if last >= 0:
            done, carry = buf[: last + 1], buf[last + 1 :]
            if len(done) > max_line:
                _check_lines(path, done, lineno, max_line)
            count += len(_DATA_LINE.findall(done))
            lineno += done.count(b"\n")
        else:
            carry = buf
        if len(carry) > max_line:
            raise InputError(
                f"{path}:{lineno}: a line longer than {max_line} characters ({_excerpt(carry)!r}), not a points file"
            )
        if cap_points is not None and count > cap_points:
            raise InputError(f"{path}: more than {limits.max_points} points (stopped at line {lineno}){why}")
        chunks.append(chunk)
        chunk = b""
    if carry and _DATA_LINE.match(carry):
        count += 1
    if cap_points is not None and count > cap_points:
        raise InputError(f"{path}: more than {limits.max_points} points{why}")
    return b"".join(chunks)


def _check_lines(path, done: bytes, lineno: int, max_line: int) -> None:
    for i, ln in enumerate(done.split(b"\n")):
        if len(ln) > max_line:
            raise InputError(
                f"{path}:{lineno + i}: a line longer than {max_line} characters ({_excerpt(ln)!r}), not a points file"
            )


def _decode(path: Path, data: bytes, *, strict: bool = True) -> str:
    """Decode file contents as text; refuse binary data with a clear message."""
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    nul = data.find(b"\x00")
    if nul >= 0:
        line = data.count(b"\n", 0, nul) + 1
        raise InputError(f"{path}:{line}: binary data (NUL byte), not a text file")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        if not strict:
            return data.decode("latin-1")
        line = data.count(b"\n", 0, e.start) + 1
        raise InputError(f"{path}:{line}: undecodable byte 0x{data[e.start]:02x}, not a UTF-8 text file") from None


# ---------------------------------------------------------------------------
# format detection
# ---------------------------------------------------------------------------

_TSP_KEY = re.compile(
    r"^\s*(NAME|TYPE|COMMENT|DIMENSION|EDGE_WEIGHT_TYPE|NODE_COORD_SECTION|NODE_COORD_TYPE)\b",
    re.MULTILINE,
)
_EXC_LINE = re.compile(r"^\s*(M48|M72|M71|INCH|METRIC|T\d+(C[\d.]+)?|[XY][-+]?[\d.]+.*)\s*$")
_EXC_EXT = (".drl", ".xln", ".xnc", ".ncd", ".cnc", ".drd", ".exc", ".nc", ".tap")


def detect_format(path: str | os.PathLike, text: str) -> str:
    """Guess the format of a file from its content (and, weakly, its name).

    Parameters
    ----------
    path
        File name; the extension ``.tsp`` or ``.csv`` decides when the content
        does not.
    text
        The file's text.

    Returns
    -------
    str
        ``"tsplib"``, ``"excellon"`` or ``"csv"`` (``"excellon"`` also for Gerber
        and Excellon route files, which the Excellon reader refuses as such).
    """
    head = text[:20000]
    from coverplan.io.excellon import sniff_kind

    if sniff_kind(path, text) is not None:  # Gerber or route file: the Excellon reader says which
        return "excellon"
    if _TSP_KEY.search(head) and ("NODE_COORD_SECTION" in text or "DIMENSION" in head):
        return "tsplib"
    lines = [ln.strip() for ln in head.splitlines()[:400] if ln.strip()]
    if lines:
        if any(ln in ("M48", "M72", "M71") or ln.startswith(("INCH", "METRIC")) for ln in lines[:50]):
            return "excellon"
        exc = sum(1 for ln in lines if _EXC_LINE.match(ln) or ln in ("%", "G90", "G05", "M30"))
        has_xy = any(re.match(r"^[XY][-+]?[\d.]", ln) for ln in lines)
        if has_xy and exc >= 0.5 * len(lines):
            return "excellon"
    ext = Path(path).suffix.lower()
    if ext == ".tsp" or (ext == ".gz" and Path(path).stem.lower().endswith(".tsp")):
        return "tsplib"
    return "csv"


# ---------------------------------------------------------------------------
# CSV
# ---------------------------------------------------------------------------

_X_NAME = re.compile(r"^x(?:[_ \-\[(].*)?$")
_Y_NAME = re.compile(r"^y(?:[_ \-\[(].*)?$")


def _split(line: str, delim: str | None) -> list[str]:
    if delim is None:
        return line.split()
    return [f.strip() for f in line.split(delim)]


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _check_value(path, lineno, s: str) -> float:
    try:
        v = float(s)
    except ValueError:
        if s == "":
            raise InputError(f"{path}:{lineno}: empty field, expected a number") from None
        raise InputError(f"{path}:{lineno}: {_excerpt(s)!r} is not a number") from None
    if not math.isfinite(v):
        raise InputError(f"{path}:{lineno}: {_excerpt(s)!r} is not a finite number")
    return v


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


def _read_csv(path: Path, text: str) -> PointSet:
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


# ---------------------------------------------------------------------------
# TSPLIB
# ---------------------------------------------------------------------------


def _read_tsplib(path: Path, text: str, limits: ReadLimits | None = None) -> PointSet:
    """A TSPLIB instance with 2-D node coordinates as a PointSet (:mod:`coverplan.io.tsplib` parses it)."""
    from coverplan.io.tsplib import parse_tsplib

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


# ---------------------------------------------------------------------------
# entry point
# ---------------------------------------------------------------------------


def _finite_positive(name: str, v) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {_excerpt(repr(v))}") from None
    if not math.isfinite(f) or f <= 0:
        raise InputError(f"{name} must be a finite number > 0, got {_excerpt(repr(v))}")
    return f


def read_points(
    path,
    *,
    fmt=None,
    scale=None,
    fit=None,
    units=None,
    number_format=None,
    zeros=None,
    max_points=None,
    limits: ReadLimits | None = None,
) -> PointSet:
    """Read a point set from a CSV, TSPLIB or Excellon file.

    Parameters
    ----------
    path : str or os.PathLike
        The file (gzip-compressed files are accepted too).
    fmt : {None, "csv", "tsplib", "excellon"}
        Format; None detects it from the content (and the extension).
    scale : float, optional
        Multiply every coordinate by this factor (e.g. TSPLIB units to mm).
    fit : float, optional
        Width in mm: shift the minimum corner to (0, 0) and scale so that the
        larger side of the bounding box spans ``fit`` mm.  Not with ``scale``.
    units : {None, "mm", "inch"}
        Excellon only: units for files that do not state them.
    number_format : tuple of int or str, optional
        Excellon only: ``(integer_digits, decimal_digits)`` or ``"2.5"``.
    zeros : {None, "leading", "trailing"}
        Excellon only: which zeros the file suppresses.
    max_points : int, optional
        Refuse more points than this (counted while reading, before parsing).
    limits : ReadLimits, optional
        All reading limits at once, e.g. ``read_limits(max_memory_mb, robots)``
        from the planner's memory model.  Default: ``max_points`` when given,
        else what the memory available now allows.  A file larger than the
        limits is refused from its size, a stream (gzip, FIFO) as soon as it
        exceeds them; a line longer than ``limits.max_line`` is refused too.

    Returns
    -------
    PointSet
        Coordinates in mm.

    Raises
    ------
    InputError
        For every kind of bad input, with one line naming the file, the line
        number where relevant, and the problem.
    """
    p = Path(os.fspath(path))
    if fmt is not None and fmt not in FORMATS:
        raise InputError(f"unknown input format {_excerpt(repr(fmt))} (expected one of {', '.join(FORMATS)})")
    if scale is not None and fit is not None:
        raise InputError("give either a scale factor or a fit width, not both")
    if scale is not None:
        scale = _finite_positive("scale", scale)
    if fit is not None:
        fit = _finite_positive("fit width", fit)
    if limits is None:
        limits = read_limits() if max_points is None else ReadLimits.for_points(max_points)
    elif max_points is not None:
        limits = ReadLimits(
            min(int(max_points), limits.max_points if limits.max_points is not None else int(max_points)),
            limits.max_bytes,
            limits.max_line,
            limits.why,
        )
    data = _read_bytes(p, limits)
    if fmt is None:
        if not data.strip():
            raise InputError(f"{p}: empty file, no points")
        probe = _decode(p, data[:65536], strict=False) if b"\x00" not in data[:65536] else None
        if probe is None:
            _decode(p, data)  # raises on the NUL byte
        fmt = detect_format(p, probe)
    if fmt == "excellon":
        from coverplan.io.excellon import read_excellon_text

        text = _decode(p, data, strict=False)
        del data
        ps = read_excellon_text(p, text, units=units, number_format=number_format, zeros=zeros)
    else:
        if units is not None or number_format is not None or zeros is not None:
            raise InputError(f"{p}: units, number format and zeros apply to Excellon files only")
        text = _decode(p, data)
        del data
        ps = _read_tsplib(p, text, limits) if fmt == "tsplib" else _read_csv(p, text)
    del text
    if len(ps) == 0:
        raise InputError(f"{p}: no points")
    if limits.max_points is not None and len(ps) > limits.max_points:
        raise InputError(
            f"{p}: {len(ps)} points, more than {limits.max_points}" + (f"; {limits.why}" if limits.why else "")
        )
    if scale is not None:
        ps.xy = ps.xy * scale
        ps.meta["scale"] = scale
    elif fit is not None:
        lo = ps.xy.min(axis=0)
        side = float((ps.xy.max(axis=0) - lo).max())
        factor = fit / side if side > 0 else 1.0
        ps.xy = (ps.xy - lo) * factor
        ps.meta["fit"] = fit
        ps.meta["scale"] = factor
        ps.meta["offset"] = [float(-lo[0]), float(-lo[1])]
    if scale is not None or fit is not None:
        if not np.isfinite(ps.xy).all() or (np.abs(ps.xy) > MAX_COORD).any():
            raise InputError(f"{p}: scaled coordinates exceed +-{MAX_COORD:g} mm")
    ps.xy = np.ascontiguousarray(ps.xy, dtype=np.float64)
    return ps


# ---------------------------------------------------------------------------
# writing
# ---------------------------------------------------------------------------


def atomic_write(path, data, *, force: bool = True) -> None:
    """Write ``data`` to ``path`` atomically.

    The data goes to a temporary file in the same directory, which is flushed,
    synced and renamed over ``path`` with :func:`os.replace`.  On any failure
    the temporary file is removed and an existing ``path`` is left intact.

    Parameters
    ----------
    path : str or os.PathLike
        Target file.
    data : str or bytes
        Content (str is written as UTF-8).
    force : bool
        Overwrite an existing file (default).  If False and ``path`` exists,
        raise :class:`InputError`.

    Raises
    ------
    InputError
        If the file exists and ``force`` is False, or the directory is missing
        or not writable, or ``path`` is a directory.
    """
    p = Path(os.fspath(path))
    if isinstance(data, str):
        data = data.encode("utf-8")
    elif not isinstance(data, (bytes, bytearray, memoryview)):
        raise TypeError("data must be str or bytes")
    if p.is_dir():
        raise InputError(f"cannot write {p}: it is a directory")
    if not force and (p.exists() or p.is_symlink()):
        raise InputError(f"{p} already exists; refusing to overwrite it")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.exists():
        raise InputError(f"cannot write {p}: directory {parent} does not exist")
    if not parent.is_dir():
        raise InputError(f"cannot write {p}: {parent} is not a directory")
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(dir=parent, prefix=f".{p.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
        except BaseException:
            raise
        try:
            mode = os.stat(p).st_mode & 0o7777 if p.exists() else (0o666 & ~_umask())
            os.chmod(tmp, mode)
        except OSError:
            pass
        os.replace(tmp, p)
        tmp = None
    except InputError:
        raise
    except PermissionError:
        raise InputError(f"cannot write {p}: permission denied") from None
    except OSError as e:
        raise InputError(f"cannot write {p}: {e.strerror or e}") from None
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass


def _umask() -> int:
    m = os.umask(0o022)
    os.umask(m)
    return m


def write_points_csv(path, xy) -> None:
    """Write points as CSV: a ``x,y`` header and one ``x,y`` line per point.

    Floats are written with :func:`repr`, so reading the file back gives the
    exact same values.  The file is written atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Target file.
    xy : array_like
        ``(N, 2)`` coordinates.
    """
    atomic_write(path, points_csv_text(xy))


def points_csv_text(xy) -> str:
    """Points as CSV text: a ``x,y`` header and one ``x,y`` line per point (floats by :func:`repr`)."""
    a = np.asarray(xy, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 2:
        raise ValueError(f"xy must have shape (N, 2), got {a.shape}")
    rows = a.tolist()
    body = "\n".join(f"{x!r},{y!r}" for x, y in rows)
    return "x,y\n" + body + ("\n" if rows else "")
