"""Every planning choice of :func:`coverplan.solve`: :class:`SolveParams`, the one place that validates them.

The choices come from the registries of :mod:`coverplan.choices`; the CLI's
options and the sweep's arguments become a ``SolveParams`` and are checked
here, nowhere else.  A new planning choice is a field here (documented in
the class docstring, which the CLI's help refers to) and its check in
``__post_init__``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from ..choices import OBJECTIVES, SEARCHES, SPLIT_METHODS, TOOL_MODES
from ..exceptions import InputError

__all__ = ["SolveParams"]


def _one_of(name: str, value, registry) -> None:
    if not isinstance(value, str) or value not in registry:
        raise InputError(f"{name} must be one of {', '.join(registry)}, got {value!r}")


@dataclass(frozen=True)
class SolveParams:
    """Every planning choice of :func:`coverplan.solve` (the CLI's options, by the same names).

    Attributes
    ----------
    split
        ``"best"`` (default), ``"greedy"`` or ``"exact"`` (K = 2 only):
        :data:`coverplan.choices.SPLIT_METHODS`.
    objective
        ``"travel"`` (fewest steps, then the least closed travel),
        ``"gain"`` (the largest gain of Eq. 5 with ``weight``: steps traded
        for travel) or ``"time"`` (the machine's makespan; needs
        ``kinematics``): :data:`coverplan.choices.OBJECTIVES`.  Whatever the
        objective, the plan is never worse on it than the single-head plan of
        the same points (the K-head plan that works like one head, the others
        parked); ``metrics.chosen`` says which came back (``"K heads"`` or
        ``"one head"``).
    search
        ``"joint"`` (default): after the pipeline, the joint local search of
        :mod:`coverplan.order.search` changes partners and order together on
        the objective; ``"none"``: the pipeline's plan as it is.
    exact
        Plan exactly (:func:`coverplan.optimum.joint_optimum`) when there are
        at most this many points, one pass and ``objective="travel"``; the
        better of the exact and the heuristic plan is kept (0: never).
    kinematics
        A :class:`~coverplan.kinematics.MachineSpec`, a TOML path or a preset
        name (``"laser"``, ``"mechanical"``): adds the makespans to the
        metrics (``metrics.time``); its geometry (Δ, s_min, K) wins over
        the machine's where it gives one.
    tools
        ``"passes"``: each drill tool its own pass, smallest diameter first
        (the heads of one gantry carry the same tool); ``"merge"``: all
        points as one set.
    baseline
        Also plan one head over all points (``metrics.single_robot_travel``,
        ``metrics.gain``, Eq. 5 with ``weight``).
    weight
        w of Eq. 5, in [0, 1].
    seed
        Same seed, same plan.
    time_limit
        Seconds for the planning, or None to run every stage to its end.
    max_memory_mb
        Refuse, before any work, inputs whose estimated peak memory exceeds
        this; None: the memory available now; 0 or negative is an error;
        ``float("inf")`` never refuses.
    check
        Re-check the finished plan against the contract (raises on failure).
    threads
        Threads for the planning (>= 1; None: the cores this process may
        use).  With 2 or more, independent stages run side by side (the
        single-head baseline beside all of the K-head work -- split,
        ordering, joint search -- until the guarantee or the gain needs it;
        the two candidate orders of the time objective), and the K-head
        ordering's TSP improves tour segments on several threads at once.
        Without a time limit the plan is the same for every thread count only
        with ``deterministic``.  Default None.
    deterministic
        Make the TSP engine's result independent of the thread count (see
        :func:`coverplan.tsp.solve`), so that without a time limit the plan
        is the same for 1, 2 or any number of threads.
    drills
        A :class:`~coverplan.io.toolmap.ToolMap`: the shop's bits (file
        tools mapped to the nearest stock bit, sizes sharing a bit share a
        pass) and their hit limits (the plan gets ``tools`` and
        ``bit_changes``); None: the file's tools (its ``H`` words still limit the hits).
    report
        Give the plan its :class:`~coverplan.io.report.JobReport` (``plan.report``).
    transform
        A :class:`~coverplan.io.transform.Transform` (registration): the
        points are mapped to machine coordinates before planning, and the
        plan records it (``input.transform``); None: as given.
    """

    split: str = "best"
    objective: str = "travel"
    search: str = "joint"
    exact: int = 0
    kinematics: object = None
    tools: str = "passes"
    baseline: bool = False
    weight: float = 0.5
    seed: int = 0
    time_limit: float | None = None
    max_memory_mb: float | None = None
    check: bool = True
    threads: int | None = None
    deterministic: bool = False
    drills: object = None
    report: bool = False
    transform: object = None

    def __post_init__(self) -> None:
        from ..io.transform import Transform

        if self.transform is not None and not isinstance(self.transform, Transform):
            raise InputError(f"transform must be a coverplan.Transform or None, got {type(self.transform).__name__}")
        _one_of("split", self.split, SPLIT_METHODS)
        _one_of("objective", self.objective, OBJECTIVES)
        _one_of("search", self.search, SEARCHES)
        if isinstance(self.exact, bool) or not isinstance(self.exact, (int, np.integer)) or self.exact < 0:
            raise InputError(f"exact must be a whole number of points >= 0, got {self.exact!r}")
        _one_of("tools", self.tools, TOOL_MODES)
        if OBJECTIVES[self.objective].needs_kinematics and self.kinematics is None:
            raise InputError(
                f"the {self.objective} objective needs kinematics (--machine: a machine TOML file, or the preset "
                "laser or mechanical)"
            )
        if isinstance(self.seed, (bool, np.bool_)) or not isinstance(self.seed, (int, np.integer)):
            raise InputError(f"seed must be a whole number, got {str(self.seed)[:60]}")
        if not 0 <= int(self.seed) < 2**63:
            raise InputError(f"seed must be in [0, 2**63), got {self.seed}")
        try:
            w = float(self.weight)
        except (TypeError, ValueError):
            raise InputError(f"weight must be a number in [0, 1], got {self.weight!r}") from None
        if not 0.0 <= w <= 1.0:
            raise InputError(f"weight must be in [0, 1], got {self.weight}")
        if self.time_limit is not None:
            if isinstance(self.time_limit, (bool, str, bytes)):
                raise InputError(f"time limit must be a number of seconds, got {self.time_limit!r}")
            try:
                tl = float(self.time_limit)
            except (TypeError, ValueError):
                raise InputError(f"time limit must be a number of seconds, got {self.time_limit!r}") from None
            if not (tl > 0 and np.isfinite(tl)):
                raise InputError(f"time limit must be a finite number of seconds > 0, got {self.time_limit}")
        if self.max_memory_mb is not None and not float(self.max_memory_mb) > 0:
            raise InputError(f"max memory (--max-memory) must be > 0 MB, got {self.max_memory_mb}")
        if self.threads is not None and (
            isinstance(self.threads, bool) or not isinstance(self.threads, (int, np.integer)) or self.threads < 1
        ):
            raise InputError(f"threads must be a whole number >= 1 (or None: every core), got {self.threads!r}")
        if self.drills is not None:
            from ..io.toolmap import ToolMap

            if not isinstance(self.drills, ToolMap):
                raise InputError(f"drills must be a ToolMap, got {type(self.drills).__name__}")
        if not isinstance(self.report, (bool, np.bool_)):
            raise InputError(f"report must be True or False, got {self.report!r}")

    def with_overrides(self, overrides: dict) -> SolveParams:
        """These parameters with the fields named in ``overrides`` changed (TypeError for unknown names)."""
        if not overrides:
            return self
        names = {f.name for f in fields(SolveParams)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise TypeError(f"solve() got unknown parameters {', '.join(unknown)}")
        return replace(self, **overrides)

    @property
    def wants_baseline(self) -> bool:
        """The single-head baseline is planned: asked for, or needed by the objective."""
        return bool(self.baseline) or OBJECTIVES[self.objective].needs_baseline

    def thread_count(self) -> int:
        """The threads to use: :attr:`threads`, or the cores this process may use."""
        if self.threads is not None:
            return int(self.threads)
        from ..resources import available_threads

        return available_threads()

    def spec(self):
        """The kinematics as a :class:`~coverplan.kinematics.MachineSpec`, or None."""
        if self.kinematics is None:
            return None
        from ..kinematics import MachineSpec, resolve_machine_spec

        return self.kinematics if isinstance(self.kinematics, MachineSpec) else resolve_machine_spec(self.kinematics)

    def timing_only(self):
        """The kinematics without their geometry (robots, Δ, s_min: the machine's own), or None."""
        from dataclasses import replace as _replace

        spec = self.spec()
        return None if spec is None else _replace(spec, robots=None, delta=None, s_min=None)

    def machine_of(self, machine):
        """The machine planned for: ``machine`` (default ``Machine()``) with the kinematics' geometry where they give one."""
        from ..machine import Machine

        machine = machine or Machine()
        spec = self.spec()
        return machine if spec is None else spec.machine(robots=machine.robots, base=machine)
