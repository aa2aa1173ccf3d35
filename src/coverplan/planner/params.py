"""Every planning choice of :func:`coverplan.solve`: :class:`SolveParams`, the one place that validates them.

The choices come from the registries of :mod:`coverplan.choices`; the CLI's
options and the sweep's arguments become a ``SolveParams`` and are checked
here, nowhere else.  A new planning choice is a field here, described once
in its metadata (the class docstring and the CLI's --help are made from
it), and its check in ``__post_init__``.
"""

from __future__ import annotations

import os
import textwrap
from dataclasses import dataclass, field, fields, replace

from coverplan.checks import flag, number, whole
from coverplan.choices import OBJECTIVES, SEARCHES, SPLIT_METHODS, TOOL_MODES
from coverplan.exceptions import InputError

__all__ = ["SolveParams", "option_help"]


def _one_of(name: str, value, registry) -> None:
    if not isinstance(value, str) or value not in registry:
        raise InputError(f"{name} must be one of {', '.join(registry)}, got {value!r}")


def _choices_help(registry) -> str:
    return "; ".join(f"{name}: {text}" for name, text in registry.items())


def _option(default, help: str, doc: str = ""):
    """A field of :class:`SolveParams` with its description: ``help`` (one line, the CLI's --help) and ``doc``."""
    return field(default=default, metadata={"help": help, "doc": doc})


@dataclass(frozen=True)
class SolveParams:
    """Every planning choice of :func:`coverplan.solve` (the CLI's options, by the same names).

    Each field is described once, in its ``metadata`` (:func:`option_help`
    gives the line the CLI shows); the attributes below are made from it.
    """

    split: str = _option(
        "best",
        "Splitting strategy: " + _choices_help(SPLIT_METHODS) + ".",
        ":data:`coverplan.choices.SPLIT_METHODS`.",
    )
    objective: str = _option(
        "travel",
        "What the joint search of partners and order minimises, never worse than one head.",
        ":data:`coverplan.choices.OBJECTIVES`.  The plan is never worse on the objective than the "
        "single-head plan of the same points (the K-head plan that works like one head, the others parked); "
        '``metrics.chosen`` says which came back (``"K heads"`` or ``"one head"``).',
    )
    search: str = _option(
        "joint",
        "What follows the pipeline: " + _choices_help(SEARCHES) + ".",
        ":mod:`coverplan.order.search` changes partners and order together on the objective.",
    )
    optimum_up_to: int = _option(
        0,
        "Plan the proven optimum when there are at most this many points (0: never).",
        "The joint optimum (:func:`coverplan.optimum.joint_optimum`) of one pass with "
        '``objective="travel"``; the better of it and the heuristic plan is kept (``plan.metrics.optimum``).  '
        "Formerly ``exact``.",
    )
    kinematics: object = _option(
        None,
        "Kinematics (axis speeds, accelerations, dwell): report makespans; needed by the time objective.",
        'A :class:`~coverplan.kinematics.MachineSpec`, a TOML path or a preset name (``"laser"``, '
        '``"mechanical"``): adds the makespans to the metrics (``metrics.time``); its geometry (Δ, s_min, K) '
        "wins over the machine's where it gives one.",
    )
    tools: str = _option(
        "passes",
        _choices_help(TOOL_MODES) + ".",
        "The heads of one gantry carry the same tool.",
    )
    baseline: bool = _option(
        False,
        "Also plan a single head and report the gain (Eq. 5).",
        "``metrics.single_robot_travel``, ``metrics.gain`` (Eq. 5 with ``weight``).",
    )
    weight: float = _option(0.5, "w of Eq. 5, in [0, 1].")
    seed: int = _option(0, "Same seed, same plan.")
    time_limit: float | None = _option(
        None, "Seconds for the planning (default: no limit).", "None: every stage runs to its end."
    )
    max_memory_mb: float | None = _option(
        None,
        "Refuse inputs whose estimated peak memory exceeds this many MB (default: the memory available).",
        'Checked before any work; 0 or negative is an error; ``float("inf")`` never refuses.',
    )
    check: bool = _option(True, "Re-check the finished plan against the contract (raises on failure).")
    threads: int | None = _option(
        None,
        "Threads (>= 1; default: the cores this process may use).",
        "With 2 or more, independent stages run side by side (the single-head baseline beside all of the "
        "K-head work -- split, ordering, joint search -- until the guarantee or the gain needs it; the two "
        "candidate orders of the time objective), and the K-head ordering's TSP improves tour segments on "
        "several threads at once.  Without a time limit the plan is the same for every thread count only "
        "with ``deterministic``.",
    )
    deterministic: bool = _option(
        False,
        "The same plan whatever the thread count.",
        "The TSP engine's result does not depend on the thread count (see :func:`coverplan.tsp.solve`), so "
        "that without a time limit the plan is the same for 1, 2 or any number of threads.",
    )
    drills: object = _option(
        None,
        "The shop's bits (a ToolMap): file tools mapped to stock bits, and their hit limits.",
        "A :class:`~coverplan.drill.toolmap.ToolMap`: sizes sharing a bit share a pass; the plan gets ``tools`` "
        "and ``bit_changes``; None: the file's tools (its ``H`` words still limit the hits).",
    )
    report: bool = _option(
        False,
        "Give the plan its job report (what the report output of coverplan.write_outputs writes).",
        "``plan.report``, a :class:`~coverplan.plan.report.JobReport`.",
    )
    transform: object = _option(
        None,
        "A registration Transform: the points are mapped to machine coordinates before planning.",
        "A :class:`~coverplan.io.read.transform.Transform`; the plan records it (``input.transform``); None: as given.",
    )

    def __post_init__(self) -> None:
        # lazy: the command line starts without numba and the planner
        from coverplan.io.read.transform import Transform

        if self.transform is not None and not isinstance(self.transform, Transform):
            raise InputError(f"transform must be a coverplan.Transform or None, got {type(self.transform).__name__}")
        _one_of("split", self.split, SPLIT_METHODS)
        _one_of("objective", self.objective, OBJECTIVES)
        _one_of("search", self.search, SEARCHES)
        object.__setattr__(self, "optimum_up_to", whole("optimum_up_to", self.optimum_up_to, lo=0))
        _one_of("tools", self.tools, TOOL_MODES)
        if self.kinematics is not None and not isinstance(self.kinematics, (str, os.PathLike)):
            # lazy: the command line starts without numba and the planner
            from coverplan.kinematics.spec import MachineSpec

            if not isinstance(self.kinematics, MachineSpec):
                raise InputError(
                    "kinematics must be a MachineSpec, a TOML path or a preset name (laser, mechanical), got"
                    f" {type(self.kinematics).__name__}"
                )
        if OBJECTIVES[self.objective].needs_kinematics and self.kinematics is None:
            raise InputError(
                f"the {self.objective} objective needs kinematics (--kinematics: a machine TOML file, or the preset "
                "laser or mechanical)"
            )
        object.__setattr__(self, "seed", whole("seed", self.seed, lo=0, hi=2**63 - 1))
        object.__setattr__(self, "weight", number("weight", self.weight, lo=0.0, hi=1.0))
        if self.time_limit is not None:
            tl = number("time limit (seconds)", self.time_limit, lo=0.0, lo_open=True)
            object.__setattr__(self, "time_limit", tl)
        if self.max_memory_mb is not None:  # inf: never refuse
            mm = number("max memory (--max-memory, MB)", self.max_memory_mb, lo=0.0, lo_open=True, finite=False)
            object.__setattr__(self, "max_memory_mb", mm)
        if self.threads is not None:
            object.__setattr__(self, "threads", whole("threads", self.threads, lo=1))
        if self.drills is not None:
            # lazy: the command line starts without numba and the planner
            from coverplan.drill.toolmap import ToolMap

            if not isinstance(self.drills, ToolMap):
                raise InputError(f"drills must be a ToolMap, got {type(self.drills).__name__}")
        for name in ("baseline", "check", "deterministic", "report"):
            object.__setattr__(self, name, flag(name, getattr(self, name)))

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
        # lazy: the command line starts without numba and the planner
        from coverplan.resources import available_threads

        return available_threads()

    def spec(self):
        """The kinematics as a :class:`~coverplan.kinematics.MachineSpec`, or None."""
        if self.kinematics is None:
            return None
        # lazy: the command line starts without numba and the planner
        from coverplan.kinematics import MachineSpec, resolve_machine_spec

        return self.kinematics if isinstance(self.kinematics, MachineSpec) else resolve_machine_spec(self.kinematics)

    def timing_only(self):
        """The kinematics without their geometry (heads, Δ, s_min: the machine's own), or None."""
        from dataclasses import replace as _replace

        spec = self.spec()
        return None if spec is None else _replace(spec, heads=None, delta=None, s_min=None)

    def machine_of(self, machine):
        """The machine planned for: ``machine`` (default ``Machine()``) with the kinematics' geometry where they give one."""
        # lazy: the command line starts without numba and the planner
        from coverplan.machine import Machine

        machine = machine or Machine()
        spec = self.spec()
        return machine if spec is None else spec.machine(heads=machine.heads, base=machine)


def option_help(name: str) -> str:
    """The one line describing the :class:`SolveParams` field ``name`` (the CLI's --help of its option)."""
    return _FIELDS[name].metadata["help"]


_FIELDS = {f.name: f for f in fields(SolveParams)}


def _attributes_doc() -> str:
    lines = ["", "    Attributes", "    ----------"]
    for f in fields(SolveParams):
        text = " ".join(t for t in (f.metadata["help"], f.metadata["doc"]) if t)
        lines.append(f"    {f.name}")
        lines += textwrap.wrap(text, 100, initial_indent=" " * 8, subsequent_indent=" " * 8)
    return "\n".join(lines) + "\n"


SolveParams.__doc__ = (SolveParams.__doc__ or "").rstrip() + "\n" + _attributes_doc()
