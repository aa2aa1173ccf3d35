"""The readers: a file's bytes become a :class:`~coverplan.io.read.pointset.PointSet` in mm.

- :mod:`~coverplan.io.read.points`: :func:`read_points` (bounded reading, format detection, decoding, scale and
  fit), the one door; :mod:`~coverplan.io.read.text` the bounded bytes and their decoding;
- the formats: :mod:`~coverplan.io.read.csvfile`, :mod:`~coverplan.io.read.tsplib`,
  :mod:`coverplan.io.read.excellon`;
- what a job makes of point sets: :mod:`~coverplan.io.read.panel` (step and repeat),
  :mod:`~coverplan.io.read.combine` (several files as one), :mod:`~coverplan.io.read.transform` (registration);
- :mod:`~coverplan.io.read.recorded`: the inputs of a plan read again as its ``input`` block recorded them.

No reader imports the machine model or the kinematics.
"""

from coverplan.lazy import faces

_NAMES = {
    "FORMATS": "coverplan.io.read.points",
    "PointSet": "coverplan.io.read.pointset",
    "ReadLimits": "coverplan.io.read.text",
    "Transform": "coverplan.io.read.transform",
    "combine": "coverplan.io.read.combine",
    "detect_format": "coverplan.io.read.points",
    "panelise": "coverplan.io.read.panel",
    "read_limits": "coverplan.io.read.text",
    "read_points": "coverplan.io.read.points",
}
__all__ = sorted(_NAMES)
__getattr__, __dir__ = faces(__name__, _NAMES)
