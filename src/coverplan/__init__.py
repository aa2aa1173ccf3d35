"""coverplan: plan multi-head coverage of planar point sets (multi-head PCB drilling).

    >>> import numpy as np, coverplan
    >>> pts = np.array([[0.0, 0.0], [100.0, 1.0], [5.0, 30.0], [110.0, 31.0]])
    >>> p = coverplan.solve(pts, coverplan.Machine(heads=2, delta=8, s_min=96))
    >>> p.n_steps
    2

The public API, imported lazily (PEP 562) so that ``import coverplan`` is
cheap until a name is used:

- :class:`Machine` (geometry and spacing rule), :class:`MachineSpec` and
  :func:`load_machine_spec` / :func:`machine_preset` (kinematics);
- :class:`PointSet`, :func:`read_points`, :func:`panelise`, :func:`combine`
  (several files as one) and :class:`Transform` (registration) (input);
- :class:`SolveParams`, :func:`solve` (the one planning call; its parts are
  the modules of :mod:`coverplan.solve`);
- :class:`Plan`, :func:`check_plan`, :func:`read_plan` (the plan file);
- :func:`write_outputs` (plan, picture, page, steps CSV, head programs,
  committed together);
- :class:`InputError`.
"""

from __future__ import annotations

import importlib

from ._numba_cache import ensure_cache_dir

ensure_cache_dir()  # before numba is imported: a writable cache even for a read-only install

__version__ = "0.1.0"

_EXPORTS = {
    "InputError": ("coverplan.exceptions", "InputError"),
    "Machine": ("coverplan.machine", "Machine"),
    "MachineSpec": ("coverplan.kinematics", "MachineSpec"),
    "load_machine_spec": ("coverplan.kinematics", "load_machine_spec"),
    "machine_preset": ("coverplan.kinematics", "preset"),
    "PointSet": ("coverplan.io", "PointSet"),
    "read_points": ("coverplan.io", "read_points"),
    "panelise": ("coverplan.io.panel", "panelise"),
    "combine": ("coverplan.io.combine", "combine"),
    "Transform": ("coverplan.io.transform", "Transform"),
    "SolveParams": ("coverplan.solve", "SolveParams"),
    "solve": ("coverplan.solve", "solve"),
    "Plan": ("coverplan.plan", "Plan"),
    "check_plan": ("coverplan.plan", "check_plan"),
    "read_plan": ("coverplan.plan", "read_plan"),
    "write_outputs": ("coverplan.io.outputs", "write_outputs"),
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    try:
        module, attr = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'coverplan' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), attr)
    globals()[name] = value
    return value


def __dir__():
    return sorted(list(globals()) + list(_EXPORTS))
