"""Step and repeat: make an ``nx`` x ``ny`` panel out of one board.

:func:`panelise` copies a :class:`~coverplan.io.read.points.PointSet` onto a grid.
Copy ``(i, j)`` (column ``i`` from the left, row ``j`` from the bottom) is the
board moved by ``(i * px, j * py)``.  The offset ``(px, py)`` is either given
directly (``pitch``, the distance between the same hole on neighbouring
copies) or derived from a ``gap`` between the copies' bounding boxes:
``p = extent + gap`` per axis, where the extent is that of the board's holes.

Points are numbered copy by copy, row-major (copy ``c = j * nx + i`` holds
points ``c * N .. c * N + N - 1`` in the board's own order), and keep their
tools.  ``meta["panel"]`` records the layout; a board of several files gets,
per file, the index range of its points in every copy (``ranges``).

:func:`parse_panel` and :func:`parse_pair` turn the command-line spellings
``"3x4"`` and ``"10,20"`` into numbers; every bad value raises
:class:`~coverplan.machine.InputError` with a one-line message.
"""

from __future__ import annotations

import math
import re

import numpy as np

from coverplan.checks import number, whole
from coverplan.exceptions import InputError
from coverplan.io.read.pointset import PointSet, checked_point_set
from coverplan.resources import MAX_COORD

__all__ = ["panelise", "parse_panel", "parse_pair"]

#: Most copies a panel may have.
MAX_COPIES = 10_000

_PANEL = re.compile(r"^\s*(\d+)\s*[xX\u00d7*]\s*(\d+)\s*$")


def parse_panel(text: str) -> tuple[int, int]:
    """Parse a panel layout such as ``"3x4"``.

    Parameters
    ----------
    text : str
        ``NXxNY``: columns, the letter ``x`` (or ``X``, ``*``, ``×``), rows.

    Returns
    -------
    tuple of int
        ``(nx, ny)``, both >= 1.

    Raises
    ------
    InputError
        If the text is not two whole numbers >= 1 joined by ``x``.
    """
    m = _PANEL.match(str(text))
    if not m:
        raise InputError(f"panel must be NXxNY with whole numbers, e.g. 3x4, got {text!r}")
    nx, ny = int(m[1]), int(m[2])
    if nx < 1 or ny < 1:
        raise InputError(f"panel counts must be >= 1, got {text!r}")
    if nx * ny > MAX_COPIES:
        raise InputError(f"panel {nx}x{ny} has {nx * ny} copies; at most {MAX_COPIES} are supported")
    return nx, ny


def parse_pair(text: str, *, name: str = "value", allow_single: bool = False) -> tuple[float, float]:
    """Parse two numbers such as ``"10,20"`` (mm).

    Parameters
    ----------
    text : str
        ``A,B`` (spaces allowed); with ``allow_single`` also a single ``A``,
        which gives ``(A, A)``.
    name : str
        What the pair is, for the error message (e.g. ``"pitch"``).
    allow_single : bool
        Accept one number for both.

    Returns
    -------
    tuple of float
        ``(a, b)``, finite and >= 0.

    Raises
    ------
    InputError
        If the text is not one or two finite numbers >= 0.
    """
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) == 1 and allow_single:
        parts = parts * 2
    if len(parts) != 2:
        want = "A,B or A" if allow_single else "A,B"
        raise InputError(f"{name} must be {want} (mm), e.g. 10,20, got {text!r}")
    vals = []
    for p in parts:
        try:
            v = float(p)
        except ValueError:
            raise InputError(f"{name}: {p!r} is not a number (in {text!r})") from None
        if not math.isfinite(v) or v < 0:
            raise InputError(f"{name} must be finite and >= 0 mm, got {p!r}")
        vals.append(v)
    return vals[0], vals[1]


def _pair(value, name: str) -> tuple[float, float]:
    """A pitch or gap given as a number, a pair or a string, checked."""
    if isinstance(value, str):
        return parse_pair(value, name=name, allow_single=True)
    parts = list(np.ravel(np.asarray(value, dtype=object))) if isinstance(value, (list, tuple, np.ndarray)) else [value]
    if len(parts) == 1:
        parts = parts * 2
    if len(parts) != 2:
        raise InputError(f"{name} must be a number or a pair of numbers (mm), got {value!r}")
    a, b = (number(name, v) for v in parts)
    if a < 0 or b < 0:
        raise InputError(f"{name} must be finite and >= 0 mm, got {value!r}")
    return a, b


def panelise(ps: PointSet, nx: int, ny: int, *, pitch=None, gap=None) -> PointSet:
    """Step and repeat a board into an ``nx`` x ``ny`` panel.

    Parameters
    ----------
    ps : PointSet
        The board.
    nx, ny : int
        Copies along x (columns) and along y (rows), each >= 1.
    pitch : float or (float, float), optional
        Offset between neighbouring copies, mm.  Must be at least the board's
        extent along each axis that has more than one copy.
    gap : float or (float, float), optional
        Space between the copies' bounding boxes, mm; the pitch is then the
        board's extent plus the gap.  Give ``pitch`` or ``gap``, not both;
        with neither the gap is 0 (bounding boxes touching), which is only
        accepted when no two holes of different copies coincide.

    Returns
    -------
    PointSet
        ``nx * ny * N`` points, copy by copy (row-major from the bottom left),
        with the board's tools; ``meta["panel"]`` holds ``nx``, ``ny``,
        ``pitch``, ``gap`` (or None), ``board_points`` and ``board_extent``.
        A board of several files (``meta["files"]``, :func:`~coverplan.io.read.combine.combine`)
        keeps each file's ``points``, ``first`` and ``stop`` (its points on one board, in the first
        copy) and gets ``ranges``: ``[[first, stop], ...]``, the file's points in each copy, copy by copy.

    Raises
    ------
    InputError
        For counts below 1, a negative or non-finite pitch or gap, both
        given, a pitch that makes copies overlap, or a panel whose
        coordinates would exceed :data:`coverplan.resources.MAX_COORD`.
    """
    ps = checked_point_set(ps, "the board")
    nx, ny = (whole(f"panel {name}", v, lo=1) for name, v in (("nx", nx), ("ny", ny)))
    if nx * ny > MAX_COPIES:
        raise InputError(f"panel {nx}x{ny} has {nx * ny} copies; at most {MAX_COPIES} are supported")
    if pitch is not None and gap is not None:
        raise InputError("give either a panel pitch or a gap, not both")
    n = len(ps)
    xy = np.asarray(ps.xy, dtype=np.float64).reshape(-1, 2)
    if n == 0:
        raise InputError("cannot panelise a board without points")
    lo = xy.min(axis=0)
    ext = xy.max(axis=0) - lo
    if pitch is not None:
        px, py = _pair(pitch, "pitch")
        for axis, count, p, e in (("x", nx, px, ext[0]), ("y", ny, py, ext[1])):
            if count > 1 and p < e - 1e-9:
                raise InputError(
                    f"pitch {axis} = {p:g} mm is smaller than the board's {axis} extent {e:.4g} mm:"
                    f" the copies would overlap (use a pitch >= {e:.4g} mm or a gap)"
                )
        gx_gy = None
    else:
        gx, gy = _pair(0.0 if gap is None else gap, "gap")
        px, py = float(ext[0] + gx), float(ext[1] + gy)
        gx_gy = [gx, gy]
    if nx == 1:
        px = 0.0 if pitch is None else px
    if ny == 1:
        py = 0.0 if pitch is None else py
    copies = nx * ny
    ii, jj = np.meshgrid(np.arange(nx), np.arange(ny))  # row-major: j outer, i inner
    offs = np.column_stack([ii.ravel() * px, jj.ravel() * py])  # (C, 2)
    out = (xy[None, :, :] + offs[:, None, :]).reshape(-1, 2)
    if not np.isfinite(out).all() or np.abs(out).max() > MAX_COORD:
        raise InputError(f"panel {nx}x{ny} reaches beyond +-{MAX_COORD:g} mm")
    if copies > 1:
        # copies touching (gap 0 / pitch == extent) may put holes on top of each other
        dup_board = n - len(np.unique(np.round(xy, 6), axis=0))
        dup_panel = len(out) - len(np.unique(np.round(out, 6), axis=0))
        if dup_panel > copies * dup_board:
            raise InputError(
                f"panel {nx}x{ny} with pitch {px:g},{py:g} mm puts {dup_panel - copies * dup_board} holes of"
                " neighbouring copies on top of each other: the copies overlap (use a larger pitch or a gap > 0)"
            )
    meta = dict(ps.meta)
    if meta.get("files"):  # several files: where each file's points are in every copy, not the first only
        meta["files"] = [
            dict(f, ranges=[[c * n + int(f["first"]), c * n + int(f["stop"])] for c in range(copies)])
            for f in meta["files"]
        ]
    meta["panel"] = {
        "nx": nx,
        "ny": ny,
        "pitch": [float(px), float(py)],
        "gap": gx_gy,
        "board_points": int(n),
        "board_extent": [float(ext[0]), float(ext[1])],
    }
    return PointSet(
        xy=np.ascontiguousarray(out),
        tool=np.tile(np.asarray(ps.tool, dtype=np.int64), copies),
        tools=[dict(t) for t in ps.tools],
        dwell=None if ps.dwell is None else np.tile(np.asarray(ps.dwell, dtype=np.float64), copies),
        source=ps.source,
        fmt=ps.fmt,
        meta=meta,
        slots=[[c * n + i for i in s] for c in range(copies) for s in ps.slots],
    )


def panel_of(ps: PointSet, panel: str, pitch: str | None = None, gap: str | None = None) -> PointSet:
    """Step and repeat ``ps`` into the panel ``"NXxNY"`` with the texts of ``--pitch PX,PY`` / ``--gap G|GX,GY``."""
    nx, ny = parse_panel(panel)
    return panelise(
        ps,
        nx,
        ny,
        pitch=parse_pair(pitch, name="pitch") if pitch else None,
        gap=parse_pair(gap, name="gap", allow_single=True) if gap else None,
    )
