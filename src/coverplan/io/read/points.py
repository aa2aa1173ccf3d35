"""Reading point sets (CSV, TSPLIB, Excellon: the readers of :data:`coverplan.choices.INPUT_FORMATS`).

:func:`read_points` reads the bytes (bounded), detects the format, decodes the
text and hands it to the format's reader, then scales or fits the points.
Every reader returns a :class:`PointSet` with coordinates in mm.  Every kind of
bad input -- a missing or unreadable file, binary garbage, an empty file, a
field that is not a number, NaN or infinity, a single column, a coordinate
beyond :data:`coverplan.resources.MAX_COORD`, a wrong TSPLIB header, an Excellon
file that cannot be parsed or whose size is implausible -- raises
:class:`coverplan.machine.InputError` with one line naming the file, the line
where there is one, and the problem.  No other exception escapes
:func:`read_points` for bad *content*.
"""

from __future__ import annotations

import filecmp
import os
import re
import stat
from pathlib import Path

import numpy as np

from coverplan.checks import flag, number, whole
from coverplan.choices import INPUT_FORMATS
from coverplan.exceptions import InputError
from coverplan.io.read.combine import combine
from coverplan.io.read.excellon import sniff_kind
from coverplan.io.read.pointset import PointSet
from coverplan.io.read.text import ReadLimits, _decode, _excerpt, _read_bytes, read_limits
from coverplan.io.read.transform import Transform, apply_transform
from coverplan.io.read.tsplib import TSPLIB_2D_TYPES
from coverplan.resources import MAX_COORD, MIN_SLOT_CUSP

__all__ = [
    "PointSet",
    "read_points",
    "FORMATS",
    "TSPLIB_2D_TYPES",
    "ReadLimits",
    "read_limits",
]

#: the input formats: the registry :data:`coverplan.choices.INPUT_FORMATS`
FORMATS = tuple(INPUT_FORMATS)

#: The read options that only some formats take (a format's entry names those it takes); given for another
#: format, they are refused.
_FORMAT_OPTIONS = ("units", "number_format", "zeros", "slot_cusp")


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
# entry point
# ---------------------------------------------------------------------------


def _finite_positive(name: str, v) -> float:
    return number(name, v, lo=0.0, lo_open=True)


def _check_read_options(path, **o) -> None:
    """The types of :func:`read_points`' arguments, checked at its door (their values as the readers read them).

    A path (text or ``os.PathLike``) or a list of them; ``fmt``, ``units``, ``zeros`` text; ``number_format``
    text or a pair of whole numbers; ``scale``, ``fit`` and ``slot_cusp`` numbers (a bool is not one);
    ``max_points`` a whole number >= 1; ``skip_routes`` and ``merge_files`` True or False; ``limits`` a
    :class:`ReadLimits`; ``transform`` a :class:`~coverplan.io.read.transform.Transform`.
    """
    paths = path if isinstance(path, (list, tuple)) else [path]
    for p in paths:
        if not isinstance(p, (str, os.PathLike)):
            raise InputError(f"an input path must be text or a path, got {type(p).__name__} {_excerpt(repr(p))}")
    for name in ("fmt", "units", "zeros"):
        if o[name] is not None and not isinstance(o[name], str):
            raise InputError(f"{name} must be text or None, got {_excerpt(repr(o[name]))}")
    nf = o["number_format"]
    if nf is not None and not isinstance(nf, str):
        if not isinstance(nf, (list, tuple)) or len(nf) != 2:
            raise InputError(f"number_format must be text such as '2.4' or a pair of whole numbers, got {nf!r}")
        for d in nf:
            whole("number_format digits", d, lo=0)
    for name in ("scale", "fit"):
        if o[name] is not None:
            _finite_positive(name if name == "scale" else "fit width", o[name])
    if o["slot_cusp"] is not None:
        # a finer cusp spaces a slot's hits closer than a drill is placed, in numbers of hits no plan can use
        if number("slot cusp (mm)", o["slot_cusp"]) < MIN_SLOT_CUSP:
            raise InputError(f"slot cusp must be at least {MIN_SLOT_CUSP:g} mm, got {_excerpt(repr(o['slot_cusp']))}")
    if o["max_points"] is not None:
        whole("max_points", o["max_points"], lo=1)
    if o["limits"] is not None and not isinstance(o["limits"], ReadLimits):
        raise InputError(f"limits must be a ReadLimits or None, got {type(o['limits']).__name__}")
    flag("skip_routes", o["skip_routes"])
    flag("merge_files", o["merge_files"])
    if o["transform"] is not None:
        if not isinstance(o["transform"], Transform):
            raise InputError(f"transform must be a coverplan.Transform or None, got {type(o['transform']).__name__}")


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
    slot_cusp=None,
    skip_routes: bool = False,
    merge_files: bool = False,
    transform=None,
) -> PointSet:
    """Read a point set from a CSV, TSPLIB or Excellon file (or several: one point set).

    Parameters
    ----------
    path : str or os.PathLike, or a list of them
        The file (gzip-compressed files are accepted too).  A list reads every file, each in its
        own units, and joins them in the order given (:func:`coverplan.io.read.combine.combine`:
        each file its own group of tool passes, or with ``merge_files`` one pass per drill size).
    fmt, scale, fit, units, number_format, zeros, slot_cusp, skip_routes
        The read options, each described in :data:`coverplan.choices.READ_OPTIONS`
        (the command line's help text of the same option).
    max_points : int, optional
        Refuse more points than this (counted while reading, before parsing).
    limits : ReadLimits, optional
        All reading limits at once, e.g. ``read_limits(max_memory_mb, heads)``
        from the planner's memory model.  Default: ``max_points`` when given,
        else what the memory available now allows.  A file larger than the
        limits is refused from its size, a stream (gzip, FIFO) as soon as it
        exceeds them; a line longer than ``limits.max_line`` is refused too.
    merge_files : bool
        Several files: equal drill sizes of all files are one tool (and pass).
    transform : coverplan.io.read.transform.Transform, optional
        Map the points to machine coordinates (registration) after reading;
        recorded in ``meta["transform"]``.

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
    _check_read_options(
        path,
        fmt=fmt,
        scale=scale,
        fit=fit,
        units=units,
        number_format=number_format,
        zeros=zeros,
        max_points=max_points,
        limits=limits,
        slot_cusp=slot_cusp,
        skip_routes=skip_routes,
        merge_files=merge_files,
        transform=transform,
    )
    if isinstance(path, (list, tuple)):
        if max_points is not None:
            limits = ReadLimits.for_points(max_points) if limits is None else limits
        read = {"fmt": fmt, "scale": scale, "fit": fit, "number_format": number_format, "zeros": zeros}
        read.update(slot_cusp=slot_cusp, skip_routes=skip_routes)
        ps = _read_several(path, merge_files=merge_files, units=units, limits=limits, **read)
        return apply_transform(ps, transform)
    if transform is not None:
        read = {"fmt": fmt, "scale": scale, "fit": fit, "units": units, "number_format": number_format}
        read.update(slot_cusp=slot_cusp, skip_routes=skip_routes)
        return apply_transform(read_points(path, zeros=zeros, max_points=max_points, limits=limits, **read), transform)
    p = Path(os.fspath(path))
    if fmt is not None and fmt not in INPUT_FORMATS:
        raise InputError(f"unknown input format {_excerpt(repr(fmt))} (expected one of {', '.join(INPUT_FORMATS)})")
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
    read = {"units": units, "number_format": number_format, "zeros": zeros, "slot_cusp": slot_cusp}
    read["skip_routes"] = skip_routes
    data = _read_bytes(p, limits)
    if fmt is None:
        if not data.strip():
            raise InputError(f"{p}: empty file, no points")
        probe = _decode(p, data[:65536], strict=False) if b"\x00" not in data[:65536] else None
        if probe is None:
            _decode(p, data)  # raises on the NUL byte
        fmt = detect_format(p, probe)
    form = INPUT_FORMATS[fmt]
    given = [k for k in _FORMAT_OPTIONS if read[k] is not None and k not in form.options]
    if given:
        takers = " and ".join(f.title for f in INPUT_FORMATS.values() if set(_FORMAT_OPTIONS) <= set(f.options))
        raise InputError(f"{p}: units, number format, zeros and slot cusp apply to {takers} files only")
    text = _decode(p, data, strict=not form.lenient_text)
    del data
    ps = form.read(p, text, limits=limits, **read)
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


def _read_several(paths, *, merge_files: bool = False, units=None, limits=None, **read) -> PointSet:
    """Read several files (each as :func:`coverplan.io.read_points` reads it) and :func:`~coverplan.io.read.combine.combine` them.

    ``units`` (Excellon) is for files that do not state their units: a file that states other units
    is refused (one line naming it), since one override cannot be right for both.  ``limits`` bound
    the points of all files together.
    """
    paths = [os.fspath(p) for p in paths]
    if not paths:
        raise InputError("no input files")
    if len(paths) == 1:
        return read_points(paths[0], units=units, limits=limits, **read)
    distinct_files(paths)
    if read.get("fit") is not None:
        raise InputError("--fit scales each file on its own; with several files give --scale")
    if limits is None:
        limits = read_limits()
    sets, left = [], limits.max_points
    for p in paths:
        lim = limits if left is None else ReadLimits(left, limits.max_bytes, limits.max_line, limits.why)
        s = None
        if units is not None:  # first as the file says: an override may only fill in units it does not state
            try:
                s = read_points(p, limits=lim, **read)
            except InputError:
                s = None
            stated = None if s is None else (s.meta or {}).get("units_stated")
            if stated is not None and stated != units:
                raise InputError(
                    f"{p}: the file states {stated} but --units {units} was given for all files: give --units only"
                    " with files that do not state their units"
                )
            if stated is None:
                s = None
        if s is None:
            s = read_points(p, units=units, limits=lim, **read)
        if left is not None:
            left -= len(s)
        copy = _copy_of(p, paths[: len(sets)])
        if copy is not None:  # proceeds: two boards of one design may be meant, but it is worth a word
            s.meta = dict(s.meta or {}, copy=f"the same bytes as {copy}: each of its holes is planned twice")
        sets.append(s)
    return combine(sets, merge_files=merge_files)


def _identity(path: str):
    """``(device, inode)`` of the file ``path`` names (a hard link or a symlink: the same), else its real path."""
    try:
        st = os.stat(path)
    except OSError:
        return os.path.realpath(path)
    return (st.st_dev, st.st_ino)


def distinct_files(paths) -> None:
    """Refuse one file given twice among ``paths``: the same path, a symlink to it or a hard link of it (the
    same inode), with one line naming both (a plan of several files, and its ``verify``)."""
    seen: dict = {}
    for p in paths:
        key = _identity(p)
        if key in seen:
            q = seen[key]
            what = f"{p}: given twice" if os.path.abspath(p) == os.path.abspath(q) else f"{p}: the same file as {q}"
            raise InputError(f"{what}; each of its holes would be planned twice: give each file once")
        seen[key] = p


def _copy_of(path: str, before) -> str | None:
    """The first of the files ``before`` whose bytes are those of ``path`` (regular files only), else None."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    if not stat.S_ISREG(st.st_mode):
        return None
    for q in before:
        try:
            sq = os.stat(q)
            if stat.S_ISREG(sq.st_mode) and sq.st_size == st.st_size and filecmp.cmp(q, path, shallow=False):
                return q
        except OSError:
            continue
    return None
