"""The points to process, as every reader returns them: :class:`PointSet` (coordinates, tools, dwell)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from coverplan.exceptions import InputError
from coverplan.resources import MAX_COORD

__all__ = ["PointSet", "checked_point_set"]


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
    slots : list of list of int
        Drilled slots: each the indices of its hits (points) in drilling
        order, at least 2; a point belongs to at most one slot.  Empty for
        files without slots.
    """

    xy: np.ndarray
    tool: np.ndarray
    tools: list
    dwell: np.ndarray | None = None
    source: str = ""
    fmt: str = "csv"
    meta: dict = field(default_factory=dict)
    slots: list = field(default_factory=list)

    def __len__(self) -> int:
        return int(self.xy.shape[0])

    @property
    def n(self) -> int:
        """Number of points."""
        return len(self)


def _default_tools() -> list:
    return [{"index": 0, "name": "T01", "diameter": None, "plated": None}]


def checked_point_set(ps, what: str = "points") -> PointSet:
    """``ps`` checked at a public function's door: a :class:`PointSet` whose arrays agree with each other.

    ``xy`` (N, 2) finite numbers within +-MAX_COORD, ``tool`` (N,) whole numbers >= 0 (and below
    ``len(tools)`` when tools are listed), ``dwell`` None or (N,) finite numbers >= 0, ``slots`` lists of
    point indices.  Returns a point set whose arrays are float64 / int64 (``ps`` itself when they are
    already); InputError with one line otherwise.
    """
    if not isinstance(ps, PointSet):
        raise InputError(f"{what} must be a coverplan.PointSet, got {type(ps).__name__}")
    xy = np.asarray(ps.xy)
    if xy.dtype.kind not in "iuf" or xy.ndim != 2 or xy.shape[1] != 2:
        raise InputError(f"{what}: xy must be an (N, 2) array of numbers, got {xy.dtype} of shape {xy.shape}")
    xy = np.ascontiguousarray(xy, dtype=np.float64)
    if not np.isfinite(xy).all() or (xy.size and np.abs(xy).max() > MAX_COORD):
        raise InputError(f"{what}: coordinates must be finite and within +-{MAX_COORD:g} mm")
    n = xy.shape[0]
    tool = np.asarray(ps.tool)
    if tool.shape != (n,) or (n and tool.dtype.kind not in "iu"):
        raise InputError(
            f"{what}: tool must be ({n},) whole numbers, one a point, got {tool.dtype} of shape {tool.shape}"
        )
    tool = tool.astype(np.int64, copy=False)
    tools = ps.tools
    if not isinstance(tools, (list, tuple)) or not all(isinstance(t, dict) for t in tools):
        raise InputError(f"{what}: tools must be a list of dicts")
    if n and (tool.min() < 0 or (tools and tool.max() >= len(tools))):
        raise InputError(f"{what}: a point's tool is not one of its {len(tools)} tools")
    dwell = ps.dwell
    if dwell is not None:
        dwell = np.asarray(dwell)
        if dwell.shape != (n,) or (n and dwell.dtype.kind not in "iuf"):
            raise InputError(f"{what}: dwell must be None or ({n},) numbers, got shape {dwell.shape}")
        dwell = dwell.astype(np.float64, copy=False)
        if not np.isfinite(dwell).all() or (n and dwell.min() < 0):
            raise InputError(f"{what}: dwell must be finite seconds >= 0")
    slots = ps.slots
    if not isinstance(slots, (list, tuple)):
        raise InputError(f"{what}: slots must be a list of lists of point indices")
    for sl in slots:
        if not isinstance(sl, (list, tuple)) or not all(
            isinstance(i, (int, np.integer)) and not isinstance(i, bool) and 0 <= i < n for i in sl
        ):
            raise InputError(f"{what}: a slot must list point indices in 0..{n - 1}")
    if not isinstance(ps.meta, dict):
        raise InputError(f"{what}: meta must be a dict")
    if xy is ps.xy and tool is ps.tool and dwell is ps.dwell:
        return ps

    return replace(ps, xy=xy, tool=tool, dwell=dwell)
