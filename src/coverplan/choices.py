"""The registries of planning and input/output choices: one per concept, read by the CLI, the sweep and SolveParams.

Ground floor (pure data, imports nothing of coverplan), so that the CLI can
offer the choices without importing the planner.  Each registry maps a name
to what the rest of the code needs to know about it:

- :data:`OBJECTIVES`: what the plan is judged on (its sort key, the joint
  search's objective, whether it needs the single-head baseline or
  kinematics, whether the sweep offers it);
- :data:`SPLIT_METHODS`, :data:`TOOL_MODES`, :data:`SEARCHES`: the other
  planning choices of :class:`coverplan.SolveParams` (which validates them);
- :data:`INPUT_FORMATS`: the readers of :func:`coverplan.read_points`;
- :data:`OUTPUTS`: the files :func:`coverplan.write_outputs` can write.

Adding an objective is one entry here plus its kernel code (the search's
objective in :mod:`coverplan.order.search`); adding a split method, an
input format or an output is one entry here plus the function that does it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["INPUT_FORMATS", "OBJECTIVES", "OUTPUTS", "SEARCHES", "SPLIT_METHODS", "TOOL_MODES", "Objective"]


@dataclass(frozen=True)
class Objective:
    """One objective of the planning.

    Attributes
    ----------
    search
        The joint search's objective (:data:`coverplan.order.search.OBJECTIVES`).
    key
        ``key(plan, seconds)``: smaller is better; ``seconds(plan)`` gives the
        plan's synchronous makespan (only the time objective calls it).
    needs_baseline
        The single-head baseline is planned for it (the gain of Eq. 5 needs its travel).
    needs_kinematics
        It needs a machine's kinematics (``SolveParams.kinematics``).
    in_sweep
        ``coverplan sweep`` offers it.
    help
        One line for ``--help``.
    """

    search: str
    key: Callable
    needs_baseline: bool = False
    needs_kinematics: bool = False
    in_sweep: bool = True
    help: str = ""


def _gain_key(plan, seconds) -> tuple:
    g = plan.metrics.gain
    return (-(g if g is not None else math.inf),)


OBJECTIVES: dict[str, Objective] = {
    "travel": Objective(
        search="steps-then-travel",
        key=lambda plan, seconds: (plan.n_steps, plan.travel),
        help="fewest steps, then the least closed travel (mm)",
    ),
    "gain": Objective(
        search="gain",
        key=_gain_key,
        needs_baseline=True,
        in_sweep=False,
        help="the largest gain of Eq. 5 with --weight (steps traded for travel)",
    ),
    "time": Objective(
        search="time",
        key=lambda plan, seconds: (seconds(plan),),
        needs_kinematics=True,
        help="the machine's makespan (needs --machine)",
    ),
}

#: Split methods of :func:`coverplan.split.split` (``exact``: K = 2 only).
SPLIT_METHODS: dict[str, str] = {
    "best": "the best of the greedy and the exact split (K = 2), or of the k-tuple heuristics",
    "greedy": "the band greedy alone",
    "exact": "the maximum matching with a proof of optimality (K = 2 only)",
}

#: How drill tools become passes (:func:`coverplan.solve.tool_passes`).
TOOL_MODES: dict[str, str] = {
    "passes": "each drill tool its own pass, smallest diameter first",
    "merge": "all holes as one set",
}

#: What follows the pipeline (:mod:`coverplan.order.search`).
SEARCHES: dict[str, str] = {
    "joint": "the joint local search of partners and order on the objective",
    "none": "the pipeline's plan as it is",
}

#: Input formats of :func:`coverplan.read_points` (the reader of each is in :mod:`coverplan.io.points`).
INPUT_FORMATS: dict[str, str] = {
    "csv": "x,y in mm (optional tool, dwell columns)",
    "tsplib": "TSPLIB .tsp with 2-D node coordinates",
    "excellon": "Excellon drill file",
}

#: Files :func:`coverplan.write_outputs` writes (the keyword of each; the writer is in :mod:`coverplan.io.outputs`).
OUTPUTS: dict[str, str] = {
    "plan_json": "the plan file",
    "plot": "a picture of the plan (.png, .svg, .pdf)",
    "html": "a self-contained page that plays the plan step by step",
    "steps_csv": "one CSV row a step",
    "excellon_dir": "one Excellon program per head",
    "gcode": "one synchronised G-code program for LinuxCNC",
    "points_csv": "the planned points as CSV",
    "report": "the job report (.md, .csv, .json): per pass the bit, hits per head, bit changes, travel, seconds",
}
