"""The points to process, as every reader returns them: :class:`PointSet` (coordinates, tools, dwell)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["PointSet"]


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
