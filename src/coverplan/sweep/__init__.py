"""Machine design sweeps (see :mod:`coverplan.sweep.runner` for the description)."""

from .runner import *  # noqa: F403
from .runner import OBJECTIVES, TOOL_MODES, __all__  # noqa: F401
