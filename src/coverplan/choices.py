"""The registries of planning and input/output choices: one per concept, read by the CLI, the sweep and SolveParams.

Ground floor (pure data, imports nothing of coverplan), so that the CLI can
offer the choices without importing the planner.  Each registry maps a name
to what the rest of the code needs to know about it:

- :data:`OBJECTIVES`: what the plan is judged on (its sort key, the joint
  search's objective, whether it needs the single-head baseline or
  kinematics, whether the sweep offers it);
- :data:`SPLIT_METHODS`, :data:`TOOL_MODES`, :data:`SEARCHES`: the other
  planning choices of :class:`coverplan.SolveParams` (which validates them);
- :data:`INPUT_FORMATS`: the readers of :func:`coverplan.read_points`, each
  entry naming its reader (imported on first use), and :data:`READ_OPTIONS`;
- :data:`OUTPUTS`: the files :func:`coverplan.write_outputs` can write, each
  entry naming its render function (imported on first use).

Adding an objective is one entry here plus its kernel code (the search's
objective in :mod:`coverplan.order.search`); adding a split method, an
input format or an output is one entry here plus the module that does it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

__all__ = [
    "INPUT_FORMATS",
    "OBJECTIVES",
    "OUTPUTS",
    "READ_OPTIONS",
    "SEARCHES",
    "SPLIT_METHODS",
    "TOOL_MODES",
    "InputFormat",
    "Objective",
    "Output",
]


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
    step_worth
        ``step_worth(n_points, steps, travel, single_travel, weight)``: the
        travel (mm) one step fewer is worth on it, at a plan of ``steps`` steps
        and ``travel`` mm (``single_travel`` the single head's, or None); the
        stages that trade steps for travel read it (the drilled slots' idle
        heads taking lone points).  Default 0: a step fewer counts only
        without more travel.
    """

    search: str
    key: Callable
    needs_baseline: bool = False
    needs_kinematics: bool = False
    in_sweep: bool = True
    help: str = ""
    step_worth: Callable = lambda n_points, steps, travel, single_travel, weight: 0.0


def _gain_key(plan, seconds) -> tuple:
    g = plan.metrics.gain
    return (-(g if g is not None else math.inf),)


def _gain_step_worth(n_points, steps, travel, single_travel, weight) -> float:
    """Eq. 5 at the margin: one step fewer raises ``w N / T^2``, one mm more lowers ``(1 - w) Tt(1) / Tt(K)^2``."""
    if weight >= 1.0 or single_travel is None or not travel or not single_travel:
        return math.inf
    if weight <= 0.0:
        return 0.0
    per_step = weight * n_points / max(steps, 1) ** 2
    per_mm = (1.0 - weight) * single_travel / travel**2
    return per_step / per_mm


OBJECTIVES: dict[str, Objective] = {
    "travel": Objective(
        search="steps-then-travel",
        key=lambda plan, seconds: (plan.n_steps, plan.travel),
        help="fewest steps, then the least closed travel (mm)",
        step_worth=lambda n_points, steps, travel, single_travel, weight: math.inf,
    ),
    "gain": Objective(
        search="gain",
        key=_gain_key,
        needs_baseline=True,
        in_sweep=False,
        help="the largest gain of Eq. 5 with --weight (steps traded for travel)",
        step_worth=_gain_step_worth,
    ),
    "time": Objective(
        search="time",
        key=lambda plan, seconds: (seconds(plan),),
        needs_kinematics=True,
        help="the machine's makespan (needs --kinematics)",
    ),
}

#: Split methods of :func:`coverplan.split.split` (``exact``: K = 2 only).
SPLIT_METHODS: dict[str, str] = {
    "best": "the best of the greedy and the exact split (K = 2), or of the k-tuple heuristics",
    "greedy": "the band greedy alone",
    "exact": "the maximum matching with a proof of optimality (K = 2 only)",
}

#: How drill tools become passes (:func:`coverplan.planner.tool_passes`).
TOOL_MODES: dict[str, str] = {
    "passes": "each drill tool its own pass, smallest diameter first",
    "merge": "all holes as one set",
}

#: What follows the pipeline (:mod:`coverplan.order.search`).
SEARCHES: dict[str, str] = {
    "joint": "the joint local search of partners and order on the objective",
    "none": "the pipeline's plan as it is",
}


def _load(ref: str):
    """The object ``"module:name"`` names (``module`` relative to this package), imported on first use."""
    from importlib import import_module

    module, name = ref.split(":")
    return getattr(import_module(module, __package__), name)


@dataclass(frozen=True)
class InputFormat:
    """One input format of :func:`coverplan.read_points`.

    Attributes
    ----------
    help
        One line for ``--help``.
    title
        The format's name in messages.
    reader
        ``"module:function"`` (imported on first use): ``function(path, text, **options) -> PointSet``
        reads the decoded text of one file.
    options
        The read options it takes besides the common ones (scale, fit, transform), passed by name;
        ``limits`` is the :class:`~coverplan.io.read.text.ReadLimits` of the reading.
    lenient_text
        Its text is decoded leniently (bytes that are not UTF-8 or Latin-1 do not stop the reading).
    """

    help: str
    title: str
    reader: str
    options: tuple[str, ...] = ()
    lenient_text: bool = False

    def read(self, path, text: str, **options):
        """The :class:`~coverplan.io.PointSet` of ``text``, read by :attr:`reader` with the options it takes."""
        return _load(self.reader)(path, text, **{k: options.get(k) for k in self.options})


#: Input formats of :func:`coverplan.read_points`: a new format is an entry here and its reader's module.
INPUT_FORMATS: dict[str, InputFormat] = {
    "csv": InputFormat("x,y in mm (optional tool, dwell columns)", "CSV", ".io.read.csvfile:read_csv_points"),
    "tsplib": InputFormat(
        "TSPLIB .tsp with 2-D node coordinates", "TSPLIB", ".io.read.tsplib:read_tsplib_points", options=("limits",)
    ),
    "excellon": InputFormat(
        "Excellon drill file",
        "Excellon",
        ".io.read.excellon:read_excellon_text",
        options=("units", "number_format", "zeros", "slot_cusp", "skip_routes", "limits"),
        lenient_text=True,
    ),
}

#: The read options of :func:`coverplan.read_points` that a plan records and the CLI offers, each described once.
READ_OPTIONS: dict[str, str] = {
    "fmt": "Input format: csv, tsplib or excellon (default: detected from the content and the extension).",
    "scale": "Multiply input coordinates by this (e.g. TSPLIB units to mm); not with fit.",
    "fit": "Shift the minimum corner to the origin and scale so the larger side of the bounding box spans"
    " WIDTH_MM; not with scale.",
    "units": "Excellon: units (mm or inch) for files that don't say.",
    "number_format": "Excellon: integer and decimal digits, e.g. 2.5, for files that don't say.",
    "zeros": "Excellon: which zeros (leading or trailing) the file suppresses, for files that don't say.",
    "slot_cusp": "Excellon: cusp height in mm that spaces the hits of a drilled slot (default 0.01 mm, at least"
    " 1e-6 mm; a slot of more than 100000 hits is refused).",
    "skip_routes": "Excellon: leave out routs that cannot be drilled as hits (arcs) instead of refusing the file;"
    " the plan's input.left_out records them.",
}
"""The read options of :func:`coverplan.read_points` (and of ``coverplan plan``, ``verify``, ``sweep``):
each one's only description, the command line's help text too."""


@dataclass(frozen=True)
class Output:
    """One output of :func:`coverplan.write_outputs` (its keyword is the registry's key).

    Attributes
    ----------
    help
        What it writes, for ``--help`` ("Also write ...").
    what
        The target's name in messages ("plan file").
    render
        ``"module:function"`` (imported on first use): ``function(job, target) -> [(path, bytes), ...]``
        renders the files of ``target`` in memory (``job``: :class:`coverplan.io.write.outputs.OutputJob`).
    suffixes
        The names it may end in (None: any).
    files
        ``"module:function"``: ``function(target, heads, job_options) -> [path, ...]`` the files it
        writes for ``target`` when they are not ``[target]`` (checked like it), or None.
    folder
        The target is a folder (of :attr:`files`), not a file.
    sets
        ``((part, pattern), ...)``: the files of ``part`` (a key of what :attr:`files` returns) are one set
        in a folder of their own, named as ``pattern`` (a regular expression of the whole name) says; a file
        of that pattern that an earlier set left there and the new set does not replace is removed in the
        same commit (never a file of another name).
    """

    help: str
    what: str
    render: str
    suffixes: tuple[str, ...] | None = None
    files: str | None = None
    folder: bool = False
    sets: tuple[tuple[str, str], ...] = ()

    def rendered(self, job, target) -> list:
        return _load(self.render)(job, target)

    def targets(self, target, heads: int, options: dict) -> list:
        return [target] if self.files is None else _load(self.files)(target, heads, options)


#: Files :func:`coverplan.write_outputs` writes, in the order they are made (the G-code program first: a plan
#: the machine cannot take writes nothing); a new output is an entry here and its module's render function.
OUTPUTS: dict[str, Output] = {
    "gcode": Output(
        "one synchronised G-code program for LinuxCNC (a block a step: one G0 for table and heads, every head "
        "fired at once through LinuxCNC's I/O, each acknowledge waited for) and a sample LinuxCNC configuration "
        "beside it",
        "G-code program",
        ".io.write.gcode:render_gcode",
        files=".io.write.gcode:gcode_targets",
        # the configuration's fixed files and the M-code scripts M100+r (fire head r), M150+r (its fresh bit)
        sets=(
            (
                "linuxcnc",
                r"coverplan\.ini|coverplan\.hal|heads-sim\.hal|logger\.hal|fire-log\.sh|tool\.tbl|M1[0-9][0-9]",
            ),
        ),
    ),
    "points_csv": Output(
        "the points as planned (holes, slot hits, after --panel), x,y in the plan's index order",
        "points CSV",
        ".io.write.points:render_points_csv",
    ),
    "plan_json": Output("the plan file", "plan file", ".plan.records:render_plan_json"),
    "plot": Output(
        "a picture of the plan (.png, .svg, .pdf)",
        "plot file",
        ".pictures.plotting:render_plot",
        suffixes=(".png", ".svg", ".pdf"),
    ),
    "html": Output("a self-contained page that plays the plan step by step", "HTML page", ".pictures.html:render_html"),
    "steps_csv": Output(
        "one CSV row a step: step, pass, tool, and x, y, point of each head",
        "steps CSV",
        ".io.write.outputs:render_steps_csv",
    ),
    "excellon_dir": Output(
        "one Excellon program per head (head0.drl, ...) into this folder",
        "head program",
        ".io.write.heads:render_heads",
        files=".io.write.heads:head_targets",
        folder=True,
        sets=(("excellon", r"head[0-9]+\.drl"),),
    ),
    "report": Output(
        "the job report (.md, .csv or .json): per pass the bit, tools, holes, hits per head, bit changes, "
        "travel and seconds; totals against one head; why the gain is what it is",
        "job report",
        ".io.write.report:render_report",
        suffixes=(".md", ".csv", ".json"),
    ),
}
