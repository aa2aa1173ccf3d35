"""The writers: every output of a run rendered in memory, then committed together or not at all.

- :mod:`~coverplan.io.write.files`: target checks and the all-or-nothing commit (:func:`commit_files`;
  :func:`atomic_write` for one file);
- :mod:`~coverplan.io.write.outputs`: :func:`write_outputs`, the registry :data:`coverplan.choices.OUTPUTS` of
  renderers put together;
- the renderers: the plan file (:mod:`coverplan.plan.file`), :mod:`~coverplan.io.write.points` (the points as
  planned), :mod:`~coverplan.io.write.heads` (one Excellon program a head), :mod:`~coverplan.io.write.gcode`
  (the synchronised LinuxCNC program and its configuration), :mod:`~coverplan.io.write.report` (the job report),
  the pictures (:mod:`coverplan.pictures`).

A renderer renders what the planner made; it computes nothing of the plan.
"""

from coverplan.lazy import faces

_NAMES = {
    "atomic_write": "coverplan.io.write.files",
    "commit_files": "coverplan.io.write.files",
    "write_outputs": "coverplan.io.write.outputs",
    "write_points_csv": "coverplan.io.write.points",
}
__all__ = sorted(_NAMES)
__getattr__, __dir__ = faces(__name__, _NAMES)
