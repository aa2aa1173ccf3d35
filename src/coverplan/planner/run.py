"""The context of one planning run: :class:`Run` (points, passes, machine, params, kinematics, progress, threads).

Built once by :func:`coverplan.solve` from what the caller gave; every stage
reads it and none changes it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coverplan.choices import OBJECTIVES, TOOL_MODES, Objective
from coverplan.drill.toolmap import prepare_bits, tool_label
from coverplan.exceptions import InputError
from coverplan.io.read.combine import combine, input_record
from coverplan.io.read.pointset import PointSet, checked_point_set
from coverplan.io.read.transform import apply_transform
from coverplan.machine import Machine, as_points
from coverplan.plan.check import slot_problems
from coverplan.planner.budget import Budget
from coverplan.planner.params import SolveParams

__all__ = ["Run", "as_point_set", "pass_indices", "tool_passes"]


def tool_passes(ps, mode: str = "passes") -> tuple[np.ndarray | None, list[str] | None]:
    """Pass of each point: one pass per drill tool, smallest diameter first (unknown last).

    Tools of several files combined (:func:`coverplan.io.read.combine.combine`) keep their file's
    ``group``: the groups come in the files' order, and their passes are named ``FILE:TOOL``.

    Returns ``(passes, names)``: ``passes`` (N,) int64 and the tool name of
    each pass, or ``(None, None)`` when there is one pass (``mode="merge"`` or
    a single tool).
    """
    if mode not in TOOL_MODES:
        raise InputError(f"tools must be one of {', '.join(TOOL_MODES)}, got {mode!r}")
    tools = getattr(ps, "tools", None) or []
    if mode == "merge" or len(tools) <= 1:
        return None, None
    used = np.unique(ps.tool)
    if used.size <= 1:
        return None, None
    by_index = {int(t["index"]): t for t in tools}

    def key(i):  # the file's group first (several files, coverplan.io.read.combine), then the diameter
        t = by_index.get(int(i), {})
        d = t.get("diameter")
        return (int(t.get("group", 0)), d is None, d if d is not None else 0.0, int(i))

    order = sorted(used.tolist(), key=key)
    rank = {t: r for r, t in enumerate(order)}
    of_used = np.array([rank[int(t)] for t in used.tolist()], dtype=np.int64)  # ``used`` is sorted
    passes = of_used[np.searchsorted(used, ps.tool)]
    names = [tool_label(by_index.get(int(t), {}), int(t)) for t in order]
    return passes, names


def as_point_set(points) -> PointSet:
    """A :class:`PointSet` as it is, a list of them combined (each its own group of tool passes,
    :func:`coverplan.io.read.combine.combine`), or loose (N, 2) coordinates as one (one tool, no dwell)."""
    if isinstance(points, PointSet):
        return checked_point_set(points)
    if isinstance(points, (list, tuple)) and points and all(isinstance(p, PointSet) for p in points):
        return combine(points)  # checks each
    xy = as_points(points)
    return PointSet(xy=xy, tool=np.zeros(xy.shape[0], dtype=np.int64), tools=[])


def pass_indices(passes: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    """The passes in increasing order and, for each, the indices of its points."""
    pass_ids = np.unique(passes)
    return pass_ids, [np.flatnonzero(passes == pid) for pid in pass_ids]


def _checked_passes(passes, n: int) -> np.ndarray:
    passes = np.asarray(passes)
    if passes.ndim != 1 or passes.shape[0] != n:
        raise InputError(f"passes must be a 1-D array of one pass per point ({n}), got shape {passes.shape}")
    if passes.dtype.kind not in "iu" or (passes.dtype.kind == "u" and passes.size and passes.max() > 2**62):
        raise InputError(f"passes must be whole numbers, got an array of {passes.dtype}")
    return passes.astype(np.int64)


@dataclass(frozen=True)
class Run:
    """What every stage of one run reads.

    Attributes
    ----------
    ps
        The points (:class:`PointSet`: tools and dwell); with ``params.drills``
        (or hit limits in the file) their tools are the bits that drill them
        (:func:`coverplan.drill.toolmap.prepare_bits`).
    xy
        Their (N, 2) float64 coordinates, checked.
    passes
        (N,) int64 pass of each point (all 0 for one pass).
    several_passes
        The passes came from the caller or from several tools (else one pass).
    pass_tools
        The tool name of each pass, when the passes are tools.
    machine
        The machine (with the kinematics' geometry where they give one).
    params
        The :class:`SolveParams`.
    spec
        The kinematics (:class:`~coverplan.kinematics.MachineSpec`) or None.
    input_meta
        What was read (the plan's ``input`` block).
    progress
        Optional ``progress(stage, fraction)``.
    threads
        Threads of the run.
    tool_mapping
        The :class:`~coverplan.drill.toolmap.ToolMapping` of the file's tools
        onto the bits (passes not yet filled in), or None.
    """

    ps: PointSet
    xy: np.ndarray
    passes: np.ndarray
    several_passes: bool
    pass_tools: list | None
    machine: Machine
    params: SolveParams
    spec: object
    input_meta: dict | None
    progress: object
    threads: int
    tool_mapping: object = None

    @classmethod
    def of(cls, points, machine, params: SolveParams, *, passes=None, input_meta=None, progress=None) -> Run:
        """The run of the caller's arguments (InputError for no points, bad passes or bad slots: a slot of fewer
        than 2 hits, an index outside the points, a point twice or in two slots)."""
        if machine is not None and not isinstance(machine, Machine):
            raise InputError(f"machine must be a coverplan.Machine or None, got {type(machine).__name__}")
        if input_meta is not None and not isinstance(input_meta, dict):
            raise InputError(f"input_meta must be a dict or None, got {type(input_meta).__name__}")
        if progress is not None and not callable(progress):
            raise InputError(f"progress must be a function progress(stage, fraction) or None, got {progress!r}")
        ps = as_point_set(points)
        if params.transform is not None:  # registration: plan in machine coordinates
            ps = apply_transform(ps, params.transform)

        record = input_record(ps)  # the files and the transform the points came from, into the plan's input block
        if record:
            input_meta = {**record, **(input_meta or {})}
        xy = as_points(ps.xy)
        n = xy.shape[0]
        if n == 0:
            raise InputError("there are no points to plan")
        if ps.slots is not None and not (isinstance(ps.slots, (list, tuple)) and not ps.slots):  # at the door
            problems = slot_problems(ps.slots, n)
            if problems:
                raise InputError(f"the points' slots: {problems[0]}")
        ps, mapping = prepare_bits(ps, params.drills)  # the file's tools onto the shop's bits
        pass_tools = None
        if passes is None:
            passes, pass_tools = tool_passes(ps, params.tools)
        several = passes is not None
        return cls(
            ps=ps,
            xy=xy,
            passes=np.zeros(n, dtype=np.int64) if passes is None else _checked_passes(passes, n),
            several_passes=several,
            pass_tools=pass_tools,
            machine=params.machine_of(machine),
            params=params,
            spec=params.spec(),
            input_meta=input_meta,
            progress=progress,
            threads=params.thread_count(),
            tool_mapping=mapping,
        )

    @property
    def n(self) -> int:
        return int(self.xy.shape[0])

    @property
    def objective(self) -> Objective:
        return OBJECTIVES[self.params.objective]

    def budget(self, stop=None) -> Budget:
        """The budget of the whole run from now."""
        return Budget(self.params.time_limit, self.n, stop)
