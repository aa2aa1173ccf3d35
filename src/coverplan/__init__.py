"""coverplan: plan multi-head coverage of planar point sets (multi-head PCB drilling).

    >>> import numpy as np, coverplan
    >>> pts = np.array([[0.0, 0.0], [100.0, 1.0], [5.0, 30.0], [110.0, 31.0]])
    >>> r = coverplan.solve(pts, coverplan.Machine(heads=2, delta=8, s_min=96))
    >>> r.plan.n_steps
    2

The public API, imported lazily (PEP 562) so that ``import coverplan`` is
cheap until a name is used:

- :class:`Machine` (geometry and spacing rule), :class:`MachineSpec` and
  :func:`load_machine_spec` / :func:`machine_preset` (kinematics);
- :class:`PointSet`, :func:`read_points`, :func:`panelise`, :func:`combine`
  (several files as one) and :class:`Transform` (registration) (input);
- :class:`SolveParams`, :func:`solve` (the one planning call; its parts are
  the package :mod:`coverplan.planner`);
- :class:`Result` (what :func:`solve` returns), :class:`Plan`, :func:`check_plan`, :func:`read_plan` (the plan file);
- :func:`write_outputs` (plan, picture, page, steps CSV, head programs,
  committed together);
- :class:`InputError`.
"""

from __future__ import annotations

from coverplan.jit.cache import ensure_cache_dir
from coverplan.lazy import faces

ensure_cache_dir()  # before numba is imported: a writable cache even for a read-only install

__version__ = "0.1.0"

_NAMES = {
    "InputError": "coverplan.exceptions",
    "Machine": "coverplan.machine",
    "MachineSpec": "coverplan.kinematics",
    "load_machine_spec": "coverplan.kinematics",
    "machine_preset": "coverplan.kinematics:preset",
    "PointSet": "coverplan.io.read.pointset",
    "read_points": "coverplan.io.read.points",
    "panelise": "coverplan.io.read.panel",
    "combine": "coverplan.io.read.combine",
    "Transform": "coverplan.io.read.transform",
    "SolveParams": "coverplan.planner.params",
    "solve": "coverplan.planner",
    "Plan": "coverplan.plan",
    "Result": "coverplan.plan",
    "check_plan": "coverplan.plan",
    "read_plan": "coverplan.plan",
    "write_outputs": "coverplan.io.write.outputs",
}

__all__ = sorted(_NAMES)
__getattr__, __dir__ = faces(__name__, _NAMES)
