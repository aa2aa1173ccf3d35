"""A plan: steps, head positions and metrics, in the ``coverplan-plan/1`` format.

The format is the contract of ``shared/contract/PLAN_FORMAT.md``: ``steps``
(T, K) point indices (-1 = idle head), ``positions`` (T, 2K) head positions
``[x_0, y_0, ..., x_{K-1}, y_{K-1}]`` and ``metrics.steps`` /
``metrics.travel``, the closed tour length in the 2K-dimensional Chebyshev
metric.  :func:`check_plan` re-checks every rule of the contract on its own.
"""

from __future__ import annotations

import json
import os
import stat
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from .machine import SPACINGS, InputError, Machine

FORMAT = "coverplan-plan/1"
TOL = 1e-6


def closed_travel(positions: np.ndarray) -> float:
    """Closed tour length over the rows of ``positions`` in the Chebyshev metric."""
    from .machine import closed_chebyshev_travel

    positions = np.asarray(positions, dtype=np.float64)
    if positions.shape[0] <= 1:
        return 0.0
    return float(closed_chebyshev_travel(np.ascontiguousarray(positions.reshape(positions.shape[0], -1))))


def _known(v, kinds):
    """``v`` when it is of ``kinds`` (a bool is no number), else None: what a reader does not understand is ignored."""
    if isinstance(v, (bool, np.bool_)) and bool not in kinds:
        return None
    return v if isinstance(v, kinds) else None


def _float_or_none(v) -> float | None:
    """A number read back (None, e.g. a non-finite figure written as null, stays None)."""
    v = _known(v, (int, float))
    return None if v is None else float(v)


def _int_or_none(v) -> int | None:
    v = _known(v, (int,))
    return None if v is None else int(v)


def _block(v) -> dict:
    """A nested object of the plan file, or an empty one when it is absent or not an object."""
    return v if isinstance(v, dict) else {}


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
class ExactCheck:
    """The exact plan of a tiny set against the heuristic one (``metrics.exact``).

    Attributes
    ----------
    used
        The exact plan replaced the heuristic one (it had fewer steps, or as
        many and less travel).
    optimal
        The exact search finished (its plan is optimal) within its time.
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
    def from_dict(cls, d: dict) -> ExactCheck:
        h = d["heuristic"]
        return cls(bool(d["used"]), bool(d["optimal"]), int(h["steps"]), float(h["travel"]))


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
    exact
        The exact plan of a tiny set against the heuristic one.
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
    exact: ExactCheck | None = None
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
            d[f.name] = v.to_dict() if hasattr(v, "to_dict") else v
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
            exact=ExactCheck.from_dict(d["exact"]) if _block(d.get("exact")) else None,
            chosen=_known(d.get("chosen"), (str,)),
            time=TimeMetrics.from_dict(d["time"]) if _block(d.get("time")) else None,
            objective=_known(d.get("objective"), (str,)),
        )


def _full_key(robots: int) -> str:
    """The name of the count of full tuples: ``"pairs"`` for K = 2, ``"full"`` otherwise."""
    return "pairs" if robots == 2 else "full"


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

    def to_dict(self, robots: int) -> dict:
        d = {
            "method": self.method,
            _full_key(robots): self.full,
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

    def to_dict(self, robots: int) -> dict:
        return {"pass": self.pass_id, "points": self.points, "steps": self.steps, _full_key(robots): self.full}

    @classmethod
    def from_dict(cls, d: dict) -> PassRecord:
        return cls(int(d["pass"]), int(d["points"]), int(d["steps"]), int(d["pairs"] if "pairs" in d else d["full"]))


@dataclass
class ExactStats:
    """How the exact planner (:func:`coverplan.optimum.joint_optimum`) found its plan (the plan's ``exact`` block).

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
    def from_dict(cls, d: dict) -> ExactStats:
        return cls(int(d["lp_calls"]), int(d["partitions"]), bool(d["optimal"]), float(d["seconds"]))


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
    exact
        :class:`ExactStats` of a plan made by the exact planner, else None.
    single_order
        The single-head baseline's order of the points, or None (not written
        to the plan file).
    schedule
        The overlapped :class:`~coverplan.kinematics.TimeReport` when the plan
        was timed, or None (not written to the plan file).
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
    exact: ExactStats | None = None
    single_order: np.ndarray | None = field(default=None, repr=False, compare=False)
    schedule: object = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.steps = np.asarray(self.steps, dtype=np.int64).reshape(-1, self.machine.robots)
        self.positions = np.asarray(self.positions, dtype=np.float64).reshape(-1, 2 * self.machine.robots)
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
        return [self.steps[self.steps[:, r] >= 0, r] for r in range(self.machine.robots)]

    def to_dict(self) -> dict:
        """The plan-file object (``coverplan-plan/1``): the contract's keys, then the optional blocks that apply."""
        k = self.machine.robots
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
        if self.exact is not None:
            d["exact"] = _plain(self.exact.to_dict())
        return d

    def to_json_text(self) -> str:
        return json.dumps(self.to_dict(), separators=(",", ":"), allow_nan=False) + "\n"

    def to_json(self, path, *, force: bool = True) -> None:
        """Write the plan atomically (temp file in the same directory + rename)."""
        from .io import atomic_write

        atomic_write(path, self.to_json_text(), force=force)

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
                exact=ExactStats.from_dict(d["exact"]) if _block(d.get("exact")) else None,
            )
        except InputError:
            raise
        except (KeyError, TypeError, ValueError, OverflowError, RecursionError, MemoryError, AttributeError) as e:
            raise InputError(f"malformed plan: {type(e).__name__}: {str(e)[:200]}") from None

    @classmethod
    def from_json(cls, path) -> Plan:
        return cls.from_dict(read_plan_json(path))

    def verify(self, points: np.ndarray) -> list[str]:
        """The problems of this plan against ``points`` (empty list = valid)."""
        return check_plan(points, self.to_dict())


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
    k = machine.robots
    if steps.ndim != 2 or steps.shape[1] != k or positions.shape != (steps.shape[0], 2 * k):
        raise InputError(
            f"malformed plan: steps {steps.shape} and positions {positions.shape} are not T x {k} and T x {2 * k}"
        )
    return machine, steps, positions


def read_plan(path) -> Plan:
    """A plan file read into a :class:`Plan` (raises :class:`InputError` when it is not one)."""
    return Plan.from_dict(read_plan_json(path))


#: The largest plan file read (bytes); a plan of 10^7 points with K = 8 is about 600 MB.
MAX_PLAN_BYTES = 2 * 2**30


def read_plan_json(path, *, max_bytes: int | None = None) -> dict:
    """The plan file as a dict, exactly as written.

    Raises :class:`InputError` (the file is not a plan at all) when it cannot
    be read, is larger than ``max_bytes`` (default :data:`MAX_PLAN_BYTES`, or
    a tenth of the memory available, whichever is smaller), holds binary
    data, is not JSON (nesting too deep for the parser included) or is not a
    JSON object.  The size is checked before reading, and the read stops at
    the cap, so an endless stream (``/dev/zero``, a FIFO) ends too.
    """
    path = Path(path)
    cap = _plan_cap() if max_bytes is None else int(max_bytes)
    try:
        if path.is_dir():
            raise InputError(f"{path}: is a directory, not a plan file")
        with open(path, "rb") as fh:
            try:
                size = os.fstat(fh.fileno()).st_size if stat.S_ISREG(os.fstat(fh.fileno()).st_mode) else None
            except OSError:
                size = None
            if size is not None and size > cap:
                raise InputError(f"{path}: {_mb(size)} is larger than the {_mb(cap)} a plan file may have")
            chunks, total = [], 0
            while True:
                chunk = fh.read(1 << 20)
                if not chunk:
                    break
                if b"\x00" in chunk:
                    raise InputError(f"{path}: binary data (NUL byte), not a JSON plan")
                total += len(chunk)
                if total > cap:
                    raise InputError(f"{path}: more than the {_mb(cap)} a plan file may have, not a plan")
                chunks.append(chunk)
    except InputError:
        raise
    except OSError as e:
        raise InputError(f"{path}: cannot read: {e.strerror or e}") from None
    try:
        d = json.loads(b"".join(chunks))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InputError(f"{path}: not a JSON plan: {str(e)[:200]}") from None
    except RecursionError:
        raise InputError(f"{path}: not a JSON plan: nested too deeply") from None
    except (MemoryError, ValueError) as e:  # ValueError: e.g. an integer of too many digits
        raise InputError(f"{path}: not a JSON plan: {type(e).__name__}: {str(e)[:200]}") from None
    if not isinstance(d, dict):
        raise InputError(f"{path}: not a JSON plan object (the document is a {type(d).__name__})")
    return d


def _plan_cap() -> int:
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return min(MAX_PLAN_BYTES, int(line.split()[1]) * 1024 // 10)
    except (OSError, ValueError, IndexError):
        pass
    return MAX_PLAN_BYTES


def _mb(n: int) -> str:
    return f"{n / 2**20:.1f} MB" if n >= 2**20 else f"{n} bytes"


def _plain(v):
    """JSON-ready value: numpy scalars and arrays to Python, non-finite floats to None."""
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, np.ndarray):
        return _plain(v.tolist())
    if isinstance(v, (np.bool_, bool)):
        return bool(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return v if np.isfinite(v) else None
    return v


def _whole(v) -> bool:
    """A whole number: a Python or numpy integer, never a bool or a float."""
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))


def _number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def _rows_of_whole(raw) -> bool:
    """``steps`` as written: an integer array, or a list of rows (lists) of whole numbers."""
    if isinstance(raw, np.ndarray):
        return raw.dtype.kind in "iu"
    return isinstance(raw, list) and all(
        isinstance(row, (list, np.ndarray)) and all(_whole(v) for v in row) for row in raw
    )


def _short(v, n: int = 60) -> str:
    """``repr(v)`` cut to ``n`` characters (a problem line never echoes a huge value)."""
    s = repr(v)
    return s if len(s) <= n else s[:n] + "…"


def check_plan(points: np.ndarray, plan: dict) -> list[str]:
    """Check a plan (as a dict) against every rule of the contract.

    Returns the list of problems found; empty when the plan is valid.  Never
    raises for a malformed plan: every defect (wrong types, NaN, huge or
    fractional indices, ragged or nested arrays, an unknown spacing) is a
    problem.  This is coverplan's own checker; ``shared/contract/verify_plan.py``
    is the independent one, and the two give the same verdict on every plan.
    """
    try:
        return _check_plan(np.asarray(points, dtype=np.float64).reshape(-1, 2), plan)
    except (TypeError, ValueError, OverflowError, RecursionError, MemoryError, IndexError, KeyError) as e:
        return [f"malformed plan: {type(e).__name__}: {str(e)[:200]}"]


def _check_plan(points: np.ndarray, plan) -> list[str]:
    with np.errstate(invalid="ignore", over="ignore"):
        return _check_rules(points, plan)


def _check_rules(points: np.ndarray, plan) -> list[str]:
    """Every rule of the contract, in the order a reader meets them; a defect that hides the rest ends the check."""
    if not isinstance(plan, dict):
        return [f"a plan is a JSON object, got {type(plan).__name__}"]
    machine, problems = _check_machine(plan)
    if machine is None:
        return problems
    k, delta, s_min = machine
    problems += _check_n_points(plan, points.shape[0])
    arrays, shape_problems = _check_arrays(plan, k)
    if arrays is None:
        return problems + shape_problems
    steps, pos = arrays
    if not np.isfinite(pos).all():
        problems.append("positions hold NaN or infinity")
    coverage = _check_coverage(steps, points.shape[0])
    if coverage is None:
        return problems + ["steps hold a point index outside -1..N-1"]
    problems += coverage
    problems += _check_heads_at_points(points, steps, pos)
    spacing = plan["machine"].get("spacing", "gantry")
    if spacing not in SPACINGS:
        problems.append(f"machine.spacing is {_short(spacing)}, expected one of {', '.join(SPACINGS)} (default gantry)")
    if k > 1:
        problems += _check_x_spacing(pos[:, 0::2], k, delta, s_min, spacing)
        problems += _check_y_window(pos[:, 1::2], delta)
    return problems + _check_metrics(plan, steps.shape[0], pos)


def _check_machine(plan: dict) -> tuple[tuple[int, float, float] | None, list[str]]:
    """``(K, delta, s_min)`` of the machine block (None when it is unusable) and the problems so far (the format's too)."""
    m = plan.get("machine", {})
    if not isinstance(m, dict):
        return None, [f"machine must be an object, got {type(m).__name__}"]
    r = m.get("robots", 0)
    if not _whole(r):
        return None, [f"machine.robots must be a whole number, got {_short(r)}"]
    try:
        k, delta, s_min = int(r), float(m.get("delta", -1)), float(m.get("s_min", -1))
    except (TypeError, ValueError, OverflowError):
        return None, [
            f"bad machine block: delta and s_min must be numbers, got {_short(m.get('delta'))}, "
            f"{_short(m.get('s_min'))}"
        ]
    problems = []
    if plan.get("format") != FORMAT:
        problems.append(f"format is {_short(plan.get('format'))}, expected {FORMAT!r}")
    if k < 1 or not (np.isfinite(delta) and delta > 0) or not (np.isfinite(s_min) and s_min >= 0):
        problems.append(f"bad machine block: robots {k} (>= 1), delta {delta:g} (> 0), s_min {s_min:g} (>= 0)")
        return None, problems
    return (k, delta, s_min), problems


def _check_n_points(plan: dict, n: int) -> list[str]:
    n_pts = plan.get("n_points")
    if not _whole(n_pts) or n_pts != n:
        return [f"n_points is {_short(n_pts)}, the input has {n} points"]
    return []


def _check_arrays(plan: dict, k: int) -> tuple[tuple[np.ndarray, np.ndarray] | None, list[str]]:
    """``(steps, positions)`` as arrays when their structure holds (non-empty T x K and T x 2K), else the problem."""
    raw_steps = plan.get("steps", [])
    if not _rows_of_whole(raw_steps):
        return None, ["steps must be rows of whole numbers (point indices or -1)"]
    try:
        steps = np.asarray(raw_steps, dtype=np.int64)
        pos = np.asarray(plan.get("positions", []), dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as e:
        return None, [f"steps/positions are not rectangular numeric arrays: {str(e)[:200]}"]
    if steps.ndim != 2 or steps.shape[1] != k or steps.shape[0] == 0:
        return None, [f"steps must be a non-empty T x {k} array, got shape {steps.shape}"]
    t = steps.shape[0]
    if pos.shape != (t, 2 * k):
        return None, [f"positions must be {t} x {2 * k}, got shape {pos.shape}"]
    return (steps, pos), []


def _check_coverage(steps: np.ndarray, n: int) -> list[str] | None:
    """Every point processed exactly once and no empty step; None when an index is outside -1..N-1."""
    busy = steps >= 0
    if (steps < -1).any() or (steps[busy] >= n).any():
        return None
    problems = []
    counts = np.bincount(steps[busy], minlength=n)
    if (counts == 0).any():
        problems.append(
            f"{int((counts == 0).sum())} points are never processed, e.g. {np.flatnonzero(counts == 0)[:5].tolist()}"
        )
    if (counts > 1).any():
        problems.append(
            f"{int((counts > 1).sum())} points are processed more than once, e.g. {np.flatnonzero(counts > 1)[:5].tolist()}"
        )
    empty = ~busy.any(axis=1)
    if empty.any():
        problems.append(f"{int(empty.sum())} steps process no point, e.g. step {int(np.argmax(empty))}")
    return problems


def _check_heads_at_points(points: np.ndarray, steps: np.ndarray, pos: np.ndarray) -> list[str]:
    """Every busy head at the coordinates of its point (to :data:`TOL`)."""
    if not points.shape[0]:
        return []
    xs, ys = pos[:, 0::2], pos[:, 1::2]
    busy = steps >= 0
    idx = np.where(busy, steps, 0)
    px, py = np.where(busy, points[idx, 0], xs), np.where(busy, points[idx, 1], ys)
    off = np.maximum(np.abs(px - xs), np.abs(py - ys))
    if (off > TOL).any():
        return [f"{int((off > TOL).sum())} busy heads are not at their point (worst {np.nanmax(off):.3g} mm)"]
    return []


def _check_x_spacing(xs: np.ndarray, k: int, delta: float, s_min: float, spacing) -> list[str]:
    """The x rule for every pair of heads (a, a + d), as the contract words it; one problem naming the worst pair."""
    short_steps = np.zeros(xs.shape[0], dtype=bool)
    worst = None
    for d in range(1, k):
        need = (s_min if spacing == "paper" else d * s_min) - 2.0 * delta
        gap = xs[:, d:] - xs[:, :-d] - need
        bad = gap < -TOL
        if bad.any():
            rows = bad.any(axis=1)
            short_steps |= rows
            s = int(np.argmax(rows))
            a = int(np.argmax(bad[s]))
            if worst is None or -gap[s, a] > worst[3]:
                worst = (s, a, a + d, float(-gap[s, a]), need)
    if worst is None:
        return []
    s, a, b, by, need = worst
    rule = "paper" if spacing == "paper" else "gantry"
    return [
        f"{int(short_steps.sum())} steps break the x spacing ({rule} rule), e.g. step {s}, "
        f"heads {a},{b} need x_{b} - x_{a} >= {need:g} mm, short by {by:.4g} mm"
    ]


def _check_y_window(ys: np.ndarray, delta: float) -> list[str]:
    """All heads of a step within one footprint band: ``max y - min y <= 2 delta``."""
    over = ys.max(axis=1) - ys.min(axis=1) - 2.0 * delta
    if (over > TOL).any():
        return [
            f"{int((over > TOL).sum())} steps break the y window, e.g. step {int(np.argmax(over > TOL))} by {np.nanmax(over):.4g} mm"
        ]
    return []


def _check_metrics(plan: dict, t: int, pos: np.ndarray) -> list[str]:
    """``metrics.steps`` and ``metrics.travel`` agree with the steps and positions."""
    met = plan.get("metrics", {})
    if not isinstance(met, dict):
        return [f"metrics must be an object, got {type(met).__name__}"]
    problems = []
    if not _whole(met.get("steps")) or met.get("steps") != t:
        problems.append(f"metrics.steps is {_short(met.get('steps'))}, the plan has {t} steps")
    travel = closed_travel(pos)
    rep = met.get("travel")
    rep_f = float(rep) if _number(rep) else float("nan")
    if not np.isfinite(rep_f) or not abs(rep_f - travel) <= TOL * max(1.0, travel):
        problems.append(f"metrics.travel is {_short(rep)}, the positions give {travel:.6f}")
    return problems
