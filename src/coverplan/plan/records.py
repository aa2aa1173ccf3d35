"""The plan as typed records: :class:`Plan` and its blocks (metrics, split, passes, timings), to and from the file's dict.

``Plan.to_dict`` writes the ``coverplan-plan/1`` object, ``Plan.from_dict``
reads one back (its structure checked; the rules are :mod:`coverplan.plan.check`'s).
A new optional block of the plan file is a field here, written in
``to_dict`` and read in ``from_dict``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields

import numpy as np

from coverplan.drill.toolmap import ToolMapping
from coverplan.exceptions import InputError
from coverplan.machine import SPACINGS, Machine
from coverplan.metrics import closed_travel
from coverplan.plan._values import _block, _float_or_none, _int_or_none, _known, _plain, _rows_of_whole, _short, _whole
from coverplan.plan.check import FORMAT, check_plan
from coverplan.plan.report import JobReport

__all__ = [
    "OptimumCheck",
    "OptimumStats",
    "JointSearchRecord",
    "Metrics",
    "PassRecord",
    "Plan",
    "SplitRecord",
    "TimeMetrics",
]


@dataclass
class TimeMetrics:
    """Makespans of the plan on a machine's kinematics (``metrics.time``).

    Attributes
    ----------
    machine
        The name of the machine description (None when it has none).
    synchronous
        Seconds when every step waits for all heads (the search's objective).
    overlapped
        Seconds when each head moves on as soon as the gantry allows.
    overlap_saving
        ``1 - overlapped / synchronous``.
    utilisation
        Per head, the share of the overlapped makespan it spends processing.
    single_head
        The single-head baseline's makespan, or None without a baseline.
    gain_synchronous, gain_overlapped
        ``single_head`` / the K-head makespan (None without a baseline, or
        when the K-head makespan is zero).
    geometry
        The spacing rule of the timed geometry (``"gantry"`` or ``"paper"``).
    """

    synchronous: float
    overlapped: float
    overlap_saving: float
    utilisation: list[float]
    machine: str | None = None
    single_head: float | None = None
    gain_synchronous: float | None = None
    gain_overlapped: float | None = None
    geometry: str | None = None

    def to_dict(self) -> dict:
        d = {
            "machine": self.machine,
            "synchronous": self.synchronous,
            "overlapped": self.overlapped,
            "overlap_saving": self.overlap_saving,
            "utilisation": list(self.utilisation),
        }
        if self.single_head is not None:
            d.update(
                single_head=self.single_head,
                gain_synchronous=self.gain_synchronous,
                gain_overlapped=self.gain_overlapped,
            )
        if self.geometry is not None:
            d["geometry"] = self.geometry
        return d

    @classmethod
    def from_dict(cls, d: dict) -> TimeMetrics:
        return cls(
            synchronous=float(d["synchronous"]),
            overlapped=float(d["overlapped"]),
            overlap_saving=float(d.get("overlap_saving", 0.0)),
            utilisation=[float(u) for u in d.get("utilisation", [])],
            machine=_known(d.get("machine"), (str,)),
            single_head=_float_or_none(d.get("single_head")),
            gain_synchronous=_float_or_none(d.get("gain_synchronous")),
            gain_overlapped=_float_or_none(d.get("gain_overlapped")),
            geometry=_known(d.get("geometry"), (str,)),
        )


@dataclass
class JointSearchRecord:
    """What the joint local search of partners and order did (``metrics.joint_search``).

    Attributes
    ----------
    moves
        Moves kept (0 when the search found nothing better, or its result was refused).
    sweeps
        Passes over all points.
    evaluations
        Candidate moves evaluated.
    kicks, kicks_improving
        Perturbations of the iterated search on small plans, and how many of
        them led to a better plan (0 and 0 on large plans: no kicks).
    two_opt
        Improving reversals of runs of steps (small plans only).
    """

    moves: int
    sweeps: int
    evaluations: int
    kicks: int = 0
    kicks_improving: int = 0
    two_opt: int = 0

    def to_dict(self) -> dict:
        d = {"moves": self.moves, "sweeps": self.sweeps, "evaluations": self.evaluations}
        for key in ("kicks", "kicks_improving", "two_opt"):
            if getattr(self, key):
                d[key] = getattr(self, key)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> JointSearchRecord:
        extra = {k: int(d[k]) for k in ("kicks", "kicks_improving", "two_opt") if isinstance(d.get(k), int)}
        return cls(int(d["moves"]), int(d["sweeps"]), int(d["evaluations"]), **extra)


@dataclass
class OptimumCheck:
    """The joint optimum of a tiny set against the heuristic plan (``metrics.optimum``, written as ``exact``).

    Attributes
    ----------
    used
        The optimum replaced the heuristic plan (it had fewer steps, or as
        many and less travel).
    optimal
        The search for the optimum finished (its plan is optimal) within its time.
    heuristic_steps, heuristic_travel
        Steps and travel of the heuristic plan it was compared with.
    """

    used: bool
    optimal: bool
    heuristic_steps: int
    heuristic_travel: float

    def to_dict(self) -> dict:
        return {
            "used": self.used,
            "optimal": self.optimal,
            "heuristic": {"steps": self.heuristic_steps, "travel": self.heuristic_travel},
        }

    @classmethod
    def from_dict(cls, d: dict) -> OptimumCheck:
        h = d["heuristic"]
        return cls(bool(d["used"]), bool(d["optimal"]), int(h["steps"]), float(h["travel"]))


#: Metrics fields written under another key in the plan file (the file's keys are the contract's and stay).
_METRICS_KEYS = {"optimum": "exact"}


@dataclass
class Metrics:
    """The ``metrics`` block of a plan: what the plan costs and how it was found.

    Every field but ``steps`` and ``travel`` is optional: None means the
    figure does not apply to this plan (and it is not written).

    Attributes
    ----------
    steps
        T, the number of steps (the contract's processing cost).
    travel
        The closed tour length in the 2K-dimensional Chebyshev metric (the contract's).
    tour_stages
        The one free-form block: tour length after each stage of the ordering
        that reports one (``tour_<stage>`` keys of
        :func:`coverplan.order.order_tuples`, summed over passes); the stages
        depend on the ordering strategy.
    order_strategy
        The ordering strategy used (one per pass when there are several).
    exchange_moves
        Partner exchanges kept by the ordering's repair.
    single_robot_travel
        Closed travel of the single-head baseline (None without a baseline).
    weight
        w of Eq. 5 (with a baseline).
    gain
        The gain of Eq. 5 (with a baseline; None written as null when infinite).
    time_search_moves
        Moves kept by the local search on move times (time objective).
    time_order
        Which candidate order won on time: ``"travel"`` or ``"axis-scaled"``.
    joint_search
        What the joint local search did, or None when it did not run (or its
        plan lost to one head).
    search_start
        Time objective: where the kept joint search started (``"pipeline"``
        or ``"one head"``).
    optimum
        The joint optimum of a tiny set against the heuristic plan (written as ``exact``).
    chosen
        ``"K heads"`` or ``"one head"``: which plan came back from the
        guarantee never to be worse than one head.
    time
        The makespans on the machine's kinematics.
    objective
        The objective planned for (with kinematics).
    """

    steps: int | None = None
    travel: float | None = None
    tour_stages: dict[str, float] | None = None
    order_strategy: str | list[str] | None = None
    exchange_moves: int | None = None
    single_robot_travel: float | None = None
    weight: float | None = None
    gain: float | None = None
    time_search_moves: int | None = None
    time_order: str | None = None
    joint_search: JointSearchRecord | None = None
    search_start: str | None = None
    optimum: OptimumCheck | None = None
    chosen: str | None = None
    time: TimeMetrics | None = None
    objective: str | None = None

    def to_dict(self) -> dict:
        """The JSON-ready block: the fields that apply, in this order (``gain`` with the baseline, even if null)."""
        d = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if v is None and not (f.name == "gain" and self.single_robot_travel is not None):
                continue
            d[_METRICS_KEYS.get(f.name, f.name)] = v.to_dict() if hasattr(v, "to_dict") else v
        return _plain(d)

    @classmethod
    def from_dict(cls, d: dict) -> Metrics:
        """The block as read; a figure of an unexpected kind is ignored (None), as readers ignore what they do not know."""
        strategy = d.get("order_strategy")
        if not (
            isinstance(strategy, str) or (isinstance(strategy, list) and all(isinstance(s, str) for s in strategy))
        ):
            strategy = None
        stages = _block(d.get("tour_stages")) if "tour_stages" in d else None
        return cls(
            steps=_int_or_none(d.get("steps")),
            travel=_float_or_none(d.get("travel")),
            tour_stages=None if stages is None else {str(k): float(v) for k, v in stages.items()},
            order_strategy=strategy,
            exchange_moves=_int_or_none(d.get("exchange_moves")),
            single_robot_travel=_float_or_none(d.get("single_robot_travel")),
            weight=_float_or_none(d.get("weight")),
            gain=_float_or_none(d.get("gain")),
            time_search_moves=_int_or_none(d.get("time_search_moves")),
            time_order=_known(d.get("time_order"), (str,)),
            joint_search=JointSearchRecord.from_dict(d["joint_search"]) if _block(d.get("joint_search")) else None,
            search_start=_known(d.get("search_start"), (str,)),
            optimum=OptimumCheck.from_dict(d["exact"]) if _block(d.get("exact")) else None,
            chosen=_known(d.get("chosen"), (str,)),
            time=TimeMetrics.from_dict(d["time"]) if _block(d.get("time")) else None,
            objective=_known(d.get("objective"), (str,)),
        )


def _full_key(heads: int) -> str:
    """The name of the count of full tuples: ``"pairs"`` for K = 2, ``"full"`` otherwise."""
    return "pairs" if heads == 2 else "full"


@dataclass
class SplitRecord:
    """What the split found (the plan's ``split`` block).

    Attributes
    ----------
    method
        The split method (``"greedy"``, ``"exact"``, ``"bands"``, ...;
        ``"mixed"`` when the passes used different ones).
    full
        Tuples with every head busy (written ``pairs`` for K = 2, ``full`` otherwise).
    singletons
        Tuples of one point.
    tuples
        All tuples (= steps before insertion).
    by_size
        Tuples by their number of points, ``{"1": ..., "K": ...}``.
    upper_bound
        K = 2: an upper bound on the pairs of any split, or None.
    certified
        True when ``full == upper_bound`` (the split is optimal), or None.
    passes
        The number of passes merged into this record (None: one pass).
    details
        The figures of the split method itself (band offset, variant,
        bands, lower bound, ...; one pass only), as the method reports them.
    """

    method: str
    full: int
    singletons: int
    tuples: int
    by_size: dict[str, int] = field(default_factory=dict)
    upper_bound: int | None = None
    certified: bool | None = None
    passes: int | None = None
    details: dict = field(default_factory=dict)

    _KNOWN = ("method", "pairs", "full", "singletons", "tuples", "by_size", "upper_bound", "certified", "passes")

    def to_dict(self, heads: int) -> dict:
        d = {
            "method": self.method,
            _full_key(heads): self.full,
            "singletons": self.singletons,
            "tuples": self.tuples,
            "by_size": dict(self.by_size),
        }
        for key in ("upper_bound", "certified", "passes"):
            if getattr(self, key) is not None:
                d[key] = getattr(self, key)
        d.update(self.details)
        return _plain(d)

    @classmethod
    def from_dict(cls, d: dict) -> SplitRecord:
        return cls(
            method=str(d["method"]),
            full=int(d["pairs"] if "pairs" in d else d["full"]),
            singletons=int(d["singletons"]),
            tuples=int(d["tuples"]),
            by_size={str(k): int(v) for k, v in _block(d.get("by_size")).items()},
            upper_bound=_int_or_none(d.get("upper_bound")),
            certified=_known(d.get("certified"), (bool,)),
            passes=_int_or_none(d.get("passes")),
            details={k: v for k, v in d.items() if k not in cls._KNOWN},
        )


@dataclass
class PassRecord:
    """One tool pass of a plan of several (an entry of the plan's ``passes`` list).

    Attributes
    ----------
    pass_id
        The pass (written ``pass``): passes are processed in increasing order.
    points
        Its points.
    steps
        Its steps in the plan.
    full
        The full tuples of its split (written ``pairs`` for K = 2, ``full`` otherwise).
    """

    pass_id: int
    points: int
    steps: int
    full: int

    def to_dict(self, heads: int) -> dict:
        return {"pass": self.pass_id, "points": self.points, "steps": self.steps, _full_key(heads): self.full}

    @classmethod
    def from_dict(cls, d: dict) -> PassRecord:
        return cls(int(d["pass"]), int(d["points"]), int(d["steps"]), int(d["pairs"] if "pairs" in d else d["full"]))


@dataclass
class OptimumStats:
    """How :func:`coverplan.optimum.joint_optimum` found its plan (``plan.optimum``, the file's ``exact`` block).

    Attributes
    ----------
    lp_calls
        Linear programs solved.
    partitions
        Partitions of the points into tuples enumerated.
    optimal
        The search finished: the plan is optimal (False when the time ran out).
    seconds
        Time of the search.
    """

    lp_calls: int
    partitions: int
    optimal: bool
    seconds: float

    def to_dict(self) -> dict:
        return {
            "lp_calls": self.lp_calls,
            "partitions": self.partitions,
            "optimal": self.optimal,
            "seconds": self.seconds,
        }

    @classmethod
    def from_dict(cls, d: dict) -> OptimumStats:
        return cls(int(d["lp_calls"]), int(d["partitions"]), bool(d["optimal"]), float(d["seconds"]))


#: The former names of :class:`OptimumCheck` and :class:`OptimumStats`.


@dataclass
class Plan:
    """A verified-by-construction multi-head plan.

    Attributes
    ----------
    machine
        The machine planned for.
    n_points
        N, the number of input points.
    steps
        (T, K) int64, point of head r at step t or -1.
    positions
        (T, 2K) float64, where every head is at every step.
    metrics
        :class:`Metrics`: ``steps`` and ``travel`` always, the rest where it applies.
    split
        :class:`SplitRecord`, what the split found (None for plans not made by a split).
    timings
        Seconds per stage, ``{stage: seconds}`` in the order the stages were
        recorded (``read``, ``split``, ``order``, ``insert``, ``baseline``,
        ``split_<part>``, ``search``, ``exact``, where they ran); written
        rounded to 0.1 ms, and not at all when empty.
    input
        What was read (path, format, read options; written as given).
    step_pass
        (T,) int64, the pass of each step, for plans of several passes (else None).
    passes
        One :class:`PassRecord` a pass, for plans of several passes (else empty).
    pass_tools
        The drill tool name of each pass, when the passes are tools (else None).
    interrupted
        The run was stopped: the plan is the best valid one found by then.
    optimum
        :class:`OptimumStats` of a plan made by the joint optimum
        (:func:`coverplan.optimum.joint_optimum`; written as ``exact``), else None.
    slots
        The drilled slots, each its hits (point indices) in drilling order, or
        None for inputs without slots (then not written).
    single_order
        The single-head baseline's order of the points, or None (not written
        to the plan file).
    schedule
        The overlapped :class:`~coverplan.kinematics.TimeReport` when the plan
        was timed, or None (not written to the plan file).
    tools
        :class:`~coverplan.drill.toolmap.ToolMapping`: file tool -> bit -> pass
        (the ``tools`` block), or None.
    bit_changes
        ``[(head, step), ...]``: head r gets a fresh bit before step t (the
        ``bit_changes`` block), or None.
    report
        The :class:`~coverplan.plan.report.JobReport` when asked for, or None
        (not written to the plan file).
    """

    machine: Machine
    n_points: int
    steps: np.ndarray
    positions: np.ndarray
    metrics: Metrics = field(default_factory=Metrics)
    split: SplitRecord | None = None
    timings: dict[str, float] = field(default_factory=dict)
    input: dict = field(default_factory=dict)
    step_pass: np.ndarray | None = None
    passes: list[PassRecord] = field(default_factory=list)
    pass_tools: list[str] | None = None
    interrupted: bool = False
    optimum: OptimumStats | None = None
    slots: list | None = None
    single_order: np.ndarray | None = field(default=None, repr=False, compare=False)
    schedule: object = field(default=None, repr=False, compare=False)
    tools: ToolMapping | None = None
    bit_changes: list | None = None
    report: JobReport | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.steps = np.asarray(self.steps, dtype=np.int64).reshape(-1, self.machine.heads)
        self.positions = np.asarray(self.positions, dtype=np.float64).reshape(-1, 2 * self.machine.heads)
        if self.metrics.steps is None:
            self.metrics.steps = int(self.steps.shape[0])
        if self.metrics.travel is None:
            self.metrics.travel = closed_travel(self.positions)
        if self.step_pass is not None:
            self.step_pass = np.asarray(self.step_pass, dtype=np.int64)

    @property
    def travel(self) -> float:
        return float(self.metrics.travel)

    @property
    def n_steps(self) -> int:
        return int(self.steps.shape[0])

    def head_tours(self) -> list[np.ndarray]:
        """For each head, the indices of its points in processing order."""
        return [self.steps[self.steps[:, r] >= 0, r] for r in range(self.machine.heads)]

    def to_dict(self) -> dict:
        """The plan-file object (``coverplan-plan/1``): the contract's keys, then the optional blocks that apply."""
        k = self.machine.heads
        d = {
            "format": FORMAT,
            "machine": self.machine.to_dict(),
            "n_points": int(self.n_points),
            "steps": self.steps.tolist(),
            "positions": self.positions.tolist(),
            "metrics": self.metrics.to_dict(),
        }
        if self.split is not None:
            d["split"] = self.split.to_dict(k)
        if self.timings:
            d["timings"] = {key: round(float(v), 4) for key, v in self.timings.items()}
        if self.input:
            d["input"] = {key: _plain(v) for key, v in self.input.items()}
        if self.interrupted:
            d["interrupted"] = True
        if self.step_pass is not None:
            d["step_pass"] = _plain(self.step_pass)
        if self.passes:
            d["passes"] = [rec.to_dict(k) for rec in self.passes]
        if self.pass_tools is not None:
            d["pass_tools"] = [str(t) for t in self.pass_tools]
        if self.optimum is not None:
            d["exact"] = _plain(self.optimum.to_dict())
        if self.slots is not None:
            d["slots"] = [[int(i) for i in s] for s in self.slots]
        if self.tools is not None:
            d["tools"] = _plain(self.tools.to_dict())
        if self.bit_changes is not None:
            d["bit_changes"] = [{"head": int(r), "step": int(t)} for r, t in self.bit_changes]
        return d

    def to_json_text(self) -> str:
        return json.dumps(self.to_dict(), separators=(",", ":"), allow_nan=False) + "\n"

    @classmethod
    def from_dict(cls, d: dict) -> Plan:
        """The plan of a plan-file dict; :class:`InputError` (one line) for anything malformed.

        Only the structure is checked here (types, shapes, whole-number
        indices); :func:`check_plan` checks the rules against the points.
        Keys the format does not define are ignored.
        """
        try:
            machine, steps, positions = _read_sequence(d)
            for key in ("metrics", "timings", "input"):
                if not isinstance(d.get(key) or {}, dict):
                    raise InputError(f"malformed plan: {key} must be an object, got {type(d[key]).__name__}")
            return cls(
                machine=machine,
                n_points=int(d["n_points"]),
                steps=steps,
                positions=positions,
                metrics=Metrics.from_dict(d.get("metrics") or {}),
                split=SplitRecord.from_dict(d["split"]) if _block(d.get("split")) else None,
                timings={str(k): float(v) for k, v in (d.get("timings") or {}).items()},
                input=dict(d.get("input") or {}),
                step_pass=None if d.get("step_pass") is None else np.asarray(d["step_pass"], dtype=np.int64),
                passes=[PassRecord.from_dict(rec) for rec in d.get("passes") or []],
                pass_tools=None if d.get("pass_tools") is None else [str(t) for t in d["pass_tools"]],
                interrupted=d.get("interrupted") is True,
                optimum=OptimumStats.from_dict(d["exact"]) if _block(d.get("exact")) else None,
                slots=None if d.get("slots") is None else [[int(i) for i in s] for s in d["slots"]],
                tools=_tools_block(d.get("tools")),
                bit_changes=None
                if d.get("bit_changes") is None
                else [(int(c["head"]), int(c["step"])) for c in d["bit_changes"]],
            )
        except InputError:
            raise
        except (KeyError, TypeError, ValueError, OverflowError, RecursionError, MemoryError, AttributeError) as e:
            raise InputError(f"malformed plan: {type(e).__name__}: {str(e)[:200]}") from None

    def verify(self, points: np.ndarray) -> list[str]:
        """The problems of this plan against ``points`` (empty list = valid)."""
        return check_plan(points, self.to_dict())


def _tools_block(v):
    """The ``tools`` block as a :class:`~coverplan.drill.toolmap.ToolMapping` (None when absent)."""
    if not _block(v) or "map" not in v:
        return None
    return ToolMapping.from_dict(v)


def _read_sequence(d) -> tuple[Machine, np.ndarray, np.ndarray]:
    """The machine, steps and positions of a plan-file dict, their structure checked."""
    if not isinstance(d, dict):
        raise InputError(f"a plan is a JSON object, got {type(d).__name__}")
    if d.get("format") != FORMAT:
        raise InputError(f"not a {FORMAT} plan (format is {_short(d.get('format'))})")
    m = d.get("machine")
    if not isinstance(m, dict):
        raise InputError("malformed plan: the machine block is not an object")
    if not _whole(m.get("robots")):
        raise InputError(f"malformed plan: machine.robots must be a whole number, got {_short(m.get('robots'))}")
    spacing = m.get("spacing", "gantry")
    if spacing not in SPACINGS:
        raise InputError(f"malformed plan: machine.spacing is {_short(spacing)}, expected one of {', '.join(SPACINGS)}")
    # delta and s_min read as the contract's checker reads them (float() of the value)
    machine = Machine(int(m["robots"]), float(m.get("delta", -1)), float(m.get("s_min", -1)), spacing=spacing)
    if not _whole(d.get("n_points")):
        raise InputError(f"malformed plan: n_points must be a whole number, got {_short(d.get('n_points'))}")
    if not _rows_of_whole(d.get("steps")):
        raise InputError("malformed plan: steps must be rows of whole numbers (point indices or -1)")
    steps = np.asarray(d["steps"], dtype=np.int64)
    positions = np.asarray(d.get("positions"), dtype=np.float64)
    k = machine.heads
    if steps.ndim != 2 or steps.shape[1] != k or positions.shape != (steps.shape[0], 2 * k):
        raise InputError(
            f"malformed plan: steps {steps.shape} and positions {positions.shape} are not T x {k} and T x {2 * k}"
        )
    return machine, steps, positions


def render_plan_json(job, target) -> list[tuple]:
    """The plan file output (:data:`coverplan.choices.OUTPUTS`)."""
    return [(target, job.plan.to_json_text().encode())]
