"""Seconds, not millimetres: a kinematic time model for plans.

The machine
-----------
K heads ride one gantry along x; the table (the plate) moves along y under
it, so the table offset ``y_t`` is shared by every head.  Head ``r`` has its
*centre* ``c_r`` on the gantry and processes one point ``p`` at a time inside
its square footprint::

    |p.x - c_r| <= delta      and      |p.y - y_t| <= delta

(addressing the point inside the footprint -- galvo mirrors, a short
spindle offset -- is taken to be part of the dwell).  Neighbouring centres
keep ``c_{r+1} - c_r >= s_min`` at *all* times.  The ``positions`` of a plan
(contract ``coverplan-plan/1``) are the points' coordinates; the centres and
the table offsets are chosen by the model (:mod:`.placement`).

The parts
---------
One concern a module; everything is importable from here.

:mod:`.spec`
    The machine: :class:`AxisLimits`, :class:`MachineSpec`, TOML files
    (:func:`load_machine_spec`), the presets (:func:`preset`,
    :func:`resolve_machine_spec`), the dwell of every point
    (:func:`point_dwell`).
:mod:`.profiles`
    Rest-to-rest motion profiles (:func:`move_time`) and the piecewise-cubic
    axis trajectories (:class:`Trajectory`).
:mod:`.placement`
    The table offsets (optimal for table travel) and the head centres of
    every step (:func:`head_placement`).
:mod:`.simulate`
    The execution policies and the schedule: :func:`time_plan` gives a
    :class:`TimeReport` (with the :class:`Motion` of every axis),
    :func:`time_summary` both policies' makespans and the gains;
    :func:`bit_stop_seconds` the stops of a plan's bit changes.
:mod:`.check`
    The continuous-time proof that a schedule is safe (:func:`check_motion`).
:mod:`.objective`
    Helpers for a time objective: :func:`axis_scaled_coords`,
    :func:`pair_move_time`, :func:`dwell_compatibility_weight`.
"""

# Besides __all__, the helpers that tests and other modules use (_centres, _Track, POLICIES,
# TOL, ...) stay importable from here, hence the noqa.
from coverplan.kinematics.check import _min_difference, _range_over, check_motion  # noqa: F401
from coverplan.kinematics.objective import axis_scaled_coords, dwell_compatibility_weight, pair_move_time
from coverplan.kinematics.placement import _centres, _table_offsets, head_placement  # noqa: F401
from coverplan.kinematics.profiles import Trajectory, _cubic_min, _profile_phases, _Track, move_time  # noqa: F401
from coverplan.kinematics.simulate import (  # noqa: F401
    GEOMETRIES,
    POLICIES,
    Motion,
    TimeReport,
    _plan_arrays,
    bit_stop_seconds,
    time_plan,
    time_summary,
)
from coverplan.kinematics.spec import (  # noqa: F401
    PRESETS,
    TOL,
    AxisLimits,
    MachineSpec,
    load_machine_spec,
    point_dwell,
    preset,
    resolve_machine_spec,
)

__all__ = [
    "AxisLimits",
    "MachineSpec",
    "PRESETS",
    "Motion",
    "head_placement",
    "TimeReport",
    "load_machine_spec",
    "preset",
    "resolve_machine_spec",
    "move_time",
    "point_dwell",
    "time_plan",
    "time_summary",
    "bit_stop_seconds",
    "check_motion",
    "axis_scaled_coords",
    "pair_move_time",
    "dwell_compatibility_weight",
]
