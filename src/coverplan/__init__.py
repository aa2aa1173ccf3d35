"""coverplan: plan multi-head coverage of planar point sets (multi-head PCB drilling).

    >>> import numpy as np, coverplan
    >>> pts = np.array([[0.0, 0.0], [100.0, 1.0], [5.0, 30.0], [110.0, 31.0]])
    >>> p = coverplan.plan(pts, coverplan.Machine(robots=2, delta=8, s_min=96))
    >>> p.n_steps
    2
"""

from .io import read_points
from .machine import InputError, Machine
from .pipeline import plan
from .plan import Plan, check_plan

__all__ = ["InputError", "Machine", "Plan", "check_plan", "plan", "read_points"]
__version__ = "0.1.0"
