"""Input and output of point sets: CSV, TSPLIB and Excellon readers, atomic writers.

>>> from coverplan.io import read_points
>>> ps = read_points("board.drl")          # doctest: +SKIP
>>> ps.xy.shape, ps.meta.get("slots")      # doctest: +SKIP

See :mod:`coverplan.io.points` for the readers and writers and
:mod:`coverplan.io.excellon` for the Excellon specifics.
"""

from .combine import combine
from .points import (
    FORMATS,
    TSPLIB_2D_TYPES,
    PointSet,
    ReadLimits,
    atomic_write,
    detect_format,
    read_limits,
    read_points,
    write_points_csv,
)
from .transform import Transform

__all__ = [
    "FORMATS",
    "TSPLIB_2D_TYPES",
    "PointSet",
    "Transform",
    "combine",
    "ReadLimits",
    "atomic_write",
    "detect_format",
    "read_limits",
    "read_points",
    "write_points_csv",
]
