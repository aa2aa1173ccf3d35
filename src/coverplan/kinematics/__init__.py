"""The kinematic time model (see :mod:`coverplan.kinematics.simulate` for its description)."""

from .simulate import *  # noqa: F403
from .simulate import (  # noqa: F401
    GEOMETRIES,
    POLICIES,
    TOL,
    Trajectory,
    __all__,  # noqa: F401
    _centres,
    _cubic_min,
    _min_difference,
    _plan_arrays,
    _profile_phases,
    _range_over,
    _table_offsets,
    _Track,
)
