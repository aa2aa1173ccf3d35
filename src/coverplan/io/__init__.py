"""Input and output: :mod:`coverplan.io.read` (point sets from CSV, TSPLIB, Excellon; panels, several files,
registration) and :mod:`coverplan.io.write` (the all-or-nothing commit of a run's outputs and their renderers).

>>> from coverplan.io import read_points
>>> ps = read_points("board.drl")          # doctest: +SKIP
>>> ps.xy.shape, ps.slots                  # doctest: +SKIP

The names below are the two floors' faces, imported on first use.
"""

from coverplan.lazy import faces

_NAMES = {
    "FORMATS": "coverplan.io.read.points",
    "TSPLIB_2D_TYPES": "coverplan.io.read.tsplib",
    "PointSet": "coverplan.io.read.pointset",
    "ReadLimits": "coverplan.io.read.text",
    "Transform": "coverplan.io.read.transform",
    "combine": "coverplan.io.read.combine",
    "detect_format": "coverplan.io.read.points",
    "read_limits": "coverplan.io.read.text",
    "read_points": "coverplan.io.read.points",
    "atomic_write": "coverplan.io.write.files",
    "write_points_csv": "coverplan.io.write.points",
}
__all__ = sorted(_NAMES)
__getattr__, __dir__ = faces(__name__, _NAMES)
