"""One call that plans: :func:`solve` with the choices of :class:`SolveParams`.

Everything ``coverplan plan`` can do is one Python call::

    >>> import numpy as np, coverplan
    >>> pts = np.array([[0.0, 0.0], [100.0, 1.0], [5.0, 30.0], [110.0, 31.0]])
    >>> p = coverplan.solve(pts, coverplan.Machine(robots=2), coverplan.SolveParams(seed=0))
    >>> p.n_steps
    2

``solve`` takes a :class:`~coverplan.io.PointSet` (its tools give the tool
passes, its dwell the per-point dwell) or loose (N, 2) coordinates, the
:class:`~coverplan.machine.Machine` and the parameters; it returns a
:class:`~coverplan.plan.Plan` that holds the contract's fields and, as typed
attributes that are not written to the plan file, the single-head order of
the baseline and the overlapped schedule of the time model.  The CLI, the
sweep and the tests all call it.

Stages and budget: the tool passes are planned one after another
(:func:`coverplan.pipeline.plan`: split, order, insert, evaluate); with
``objective="time"`` two candidate orders (the travel order and the
axis-scaled order) are each improved on true move times and the faster is
kept, so the time objective is never slower than the travel one.  A
``time_limit`` is shared by every stage (each candidate half of it).
"""

from __future__ import annotations

import time
from contextlib import nullcontext
from dataclasses import dataclass, fields, replace

import numpy as np

from .exceptions import InputError
from .machine import Machine

__all__ = ["OBJECTIVES", "TOOL_MODES", "SolveParams", "solve", "tool_passes"]

OBJECTIVES = ("travel", "gain", "time")
TOOL_MODES = ("passes", "merge")
SEARCHES = ("joint", "none")


@dataclass(frozen=True)
class SolveParams:
    """Every planning choice of :func:`solve` (the CLI's options, by the same names).

    Attributes
    ----------
    split
        ``"best"`` (default), ``"greedy"`` or ``"exact"`` (K = 2 only).
    objective
        ``"travel"`` (fewest steps, then the least closed travel),
        ``"gain"`` (the largest gain of Eq. 5 with ``weight``: steps traded
        for travel) or ``"time"`` (the machine's makespan; needs
        ``kinematics``).  Whatever the objective, the plan is never worse on
        it than the single-head plan of the same points (the K-head plan that
        works like one head, the others parked); ``metrics.chosen`` says
        which came back (``"K heads"`` or ``"one head"``).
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

    def __post_init__(self) -> None:
        from .split import METHODS

        if self.split not in METHODS:
            raise InputError(f"split must be one of {', '.join(METHODS)}, got {self.split!r}")
        if self.objective not in OBJECTIVES:
            raise InputError(f"objective must be one of {', '.join(OBJECTIVES)}, got {self.objective!r}")
        if self.search not in SEARCHES:
            raise InputError(f"search must be one of {', '.join(SEARCHES)}, got {self.search!r}")
        if isinstance(self.exact, bool) or not isinstance(self.exact, (int, np.integer)) or self.exact < 0:
            raise InputError(f"exact must be a whole number of points >= 0, got {self.exact!r}")
        if self.tools not in TOOL_MODES:
            raise InputError(f"tools must be one of {', '.join(TOOL_MODES)}, got {self.tools!r}")
        if self.objective == "time" and self.kinematics is None:
            raise InputError(
                "the time objective needs kinematics (a machine TOML file, or the preset laser or mechanical)"
            )
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            raise InputError(f"seed must be a whole number, got {self.seed!r}")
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
            raise InputError(f"max memory must be > 0 MB, got {self.max_memory_mb}")
        if self.threads is not None and (
            isinstance(self.threads, bool) or not isinstance(self.threads, (int, np.integer)) or self.threads < 1
        ):
            raise InputError(f"threads must be a whole number >= 1 (or None: every core), got {self.threads!r}")

    def thread_count(self) -> int:
        """The threads to use: :attr:`threads`, or the cores this process may use."""
        if self.threads is not None:
            return int(self.threads)
        from .tsp import available_threads

        return available_threads()

    def spec(self):
        """The kinematics as a :class:`~coverplan.kinematics.MachineSpec`, or None."""
        if self.kinematics is None:
            return None
        from .kinematics import MachineSpec, resolve_machine_spec

        return self.kinematics if isinstance(self.kinematics, MachineSpec) else resolve_machine_spec(self.kinematics)


def tool_passes(ps, mode: str = "passes") -> tuple[np.ndarray | None, list[str] | None]:
    """Pass of each point: one pass per drill tool, smallest diameter first (unknown last).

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

    def key(i):
        d = by_index.get(int(i), {}).get("diameter")
        return (d is None, d if d is not None else 0.0, int(i))

    order = sorted(used.tolist(), key=key)
    rank = {t: r for r, t in enumerate(order)}
    passes = np.array([rank[int(t)] for t in ps.tool], dtype=np.int64)
    names = [str(by_index.get(int(t), {}).get("name", f"T{int(t)}")) for t in order]
    return passes, names


def _as_point_set(points):
    from .io import PointSet
    from .machine import as_points

    if isinstance(points, PointSet):
        return points
    xy = as_points(points)
    return PointSet(xy=xy, tool=np.zeros(xy.shape[0], dtype=np.int64), tools=[])


def solve(
    points,
    machine: Machine | None = None,
    params: SolveParams | None = None,
    *,
    passes=None,
    input_meta: dict | None = None,
    progress=None,
    stop=None,
    **overrides,
):
    """Plan the processing of ``points`` by the heads of ``machine``.

    Parameters
    ----------
    points
        A :class:`~coverplan.io.PointSet` (tools and dwell used) or (N, 2)
        coordinates in mm.
    machine
        The machine; default ``Machine()`` (K = 2, Δ = 8, s_min = 96, gantry spacing).
    params
        :class:`SolveParams`; default ``SolveParams()``.
    passes
        Optional (N,) int pass of each point, instead of the tool passes.
    input_meta
        What was read (written to the plan's ``input`` block).
    progress
        Optional ``progress(stage, fraction)`` callback.
    stop
        Optional ``stop() -> bool``, polled during optimisation; once true the
        best valid plan so far comes back with ``interrupted`` set.  Before a
        plan exists, KeyboardInterrupt.
    **overrides
        Fields of :class:`SolveParams` to change, e.g. ``baseline=True``.

    Returns
    -------
    Plan
        With ``single_order`` (the baseline's order, or None) and
        ``schedule`` (the overlapped :class:`~coverplan.kinematics.TimeReport`
        with kinematics, or None).
    """
    from .pipeline import check_memory

    params = _with_overrides(params or SolveParams(), overrides)
    ps = _as_point_set(points)
    spec = params.spec()
    machine = machine or Machine()
    if spec is not None:
        machine = spec.machine(robots=machine.robots, base=machine)
    n = ps.xy.shape[0]
    if n == 0:
        raise InputError("there are no points to plan")
    pass_tools = None
    if passes is None:
        passes, pass_tools = tool_passes(ps, params.tools)
    check_memory(n, machine.robots, None if params.max_memory_mb is None else float(params.max_memory_mb))
    plan_for = _solve_for_time if params.objective == "time" else _solve_for_steps
    p = plan_for(ps, machine, params, spec, passes, input_meta, progress, stop)
    if spec is not None:
        p.metrics.time, p.schedule = time_metrics(p, ps, spec)
        p.metrics.objective = params.objective
    if p.step_pass is not None and pass_tools is not None:
        p.pass_tools = pass_tools
    return p


def _with_overrides(params: SolveParams, overrides: dict) -> SolveParams:
    """``params`` with the fields named in ``overrides`` changed (TypeError for unknown names)."""
    if not overrides:
        return params
    names = {f.name for f in fields(SolveParams)}
    unknown = sorted(set(overrides) - names)
    if unknown:
        raise TypeError(f"solve() got unknown parameters {', '.join(unknown)}")
    return replace(params, **overrides)


def _solve_for_steps(ps, machine, params, spec, passes, input_meta, progress, stop):
    """The travel and gain objectives: the pipeline, the joint search, the exact plan of tiny sets, the guarantee.

    With 2 or more threads and a baseline, the single-head baseline runs on
    its own thread beside all of the K-head work, and is waited for where its
    result is needed: before the joint search on gain, else before the guarantee.
    """
    t_start = time.perf_counter()
    with_baseline = params.baseline or params.objective == "gain"
    share = 1.0 if params.search == "none" else 0.8
    limit = None if params.time_limit is None else share * params.time_limit
    threads = params.thread_count()
    tsp_threads, base_threads = _thread_shares(threads, with_baseline)
    beside = None
    if base_threads:
        beside = _single_head_baseline(ps, passes, params, limit, stop, base_threads).start()
    with nullcontext() if beside is None else beside.cancelled_on_error():
        p = _k_head_steps_plan(
            ps, machine, params, passes, input_meta, progress, stop, t_start, limit, beside, tsp_threads
        )
    if beside is not None and params.objective != "gain":  # on gain, it was added before the search
        _add_baseline(p, ps, beside, params, stop)
    _guard(p, ps, params, passes, spec, t_start, stop)
    return p


def _k_head_steps_plan(ps, machine, params, passes, input_meta, progress, stop, t_start, limit, beside, tsp_threads):
    """The pipeline's plan (``limit`` seconds), then the joint search and the exact plan of tiny sets.

    The baseline is planned by the pipeline, or by ``beside`` on its own
    thread (added here before the search on gain, which needs it).
    """
    p = _plan_once(
        ps,
        machine,
        params,
        passes,
        input_meta,
        progress,
        stop,
        limit,
        None,
        (params.baseline or params.objective == "gain") and beside is None,
        threads=params.thread_count() if beside is None else tsp_threads,
    )
    if beside is not None and params.objective == "gain":  # the search on gain needs the single-head travel
        _add_baseline(p, ps, beside, params, stop)
    if params.search == "joint" and machine.robots > 1 and not p.interrupted:
        tl = None if params.time_limit is None else 0.9 * params.time_limit - _guard_reserve(p, params)
        _joint(p, ps, params, passes, _left(tl, t_start), stop)
    if params.exact and p.n_points <= params.exact and params.objective == "travel" and passes is None:
        _exact(p, ps, params, _left(params.time_limit, t_start))
    return p


#: CPU seconds per point and head of the never-worse guard (the one-head plan's positions and travel).
GUARD_S_PER_CELL = 0.35e-6


def _guard_reserve(p, params) -> float:
    """Seconds of the time limit kept back for :func:`_guard` after the search (it cannot be cut short)."""
    if p.machine.robots == 1 or (params.objective == "travel" and p.n_steps < p.n_points):
        return 0.0  # the guard returns at once
    return min(0.3 * float(params.time_limit), GUARD_S_PER_CELL * p.n_points * p.machine.robots)


def _thread_shares(threads: int, baseline: bool) -> tuple[int, int]:
    from .pipeline import thread_shares

    return thread_shares(threads, baseline)


def _single_head_baseline(ps, passes, params, time_limit, stop, threads):
    """The single-head baseline of ``ps`` by passes, with ``time_limit`` seconds from now (not started)."""
    from .pipeline import Clock, SingleHeadBaseline

    return SingleHeadBaseline(
        ps.xy,
        _point_passes(ps.xy.shape[0], passes),
        seed=int(params.seed),
        clock=Clock(time_limit, ps.xy.shape[0]),
        stop=stop,
        threads=threads,
        deterministic=params.deterministic,
    )


def _add_baseline(p, ps, beside, params, stop) -> None:
    """Wait for the baseline running beside and give ``p`` its results (not when ``p`` was interrupted)."""
    from .pipeline import add_baseline

    if p.interrupted:
        beside.result()
    else:
        add_baseline(p, ps.xy, beside, float(params.weight), stop)


def _left(time_limit, t_start):
    """Seconds of ``time_limit`` left since ``t_start`` (None: no limit)."""
    if time_limit is None:
        return None
    return max(0.0, float(time_limit) - (time.perf_counter() - t_start))


def _search_objective(objective: str) -> str:
    return {"travel": "steps-then-travel", "gain": "gain", "time": "time"}[objective]


def _point_passes(n: int, passes) -> np.ndarray:
    return np.zeros(n, dtype=np.int64) if passes is None else np.asarray(passes, dtype=np.int64).reshape(-1)


def _set_sequence(p, steps, positions, passes) -> None:
    """New steps and positions for ``p``: travel, steps, step passes and the gain follow."""
    from .plan import closed_travel

    p.steps = np.ascontiguousarray(steps, dtype=np.int64)
    p.positions = np.ascontiguousarray(positions, dtype=np.float64)
    p.metrics.steps = int(p.steps.shape[0])
    p.metrics.travel = closed_travel(p.positions)
    if p.step_pass is not None:
        p.step_pass = _point_passes(p.n_points, passes)[p.steps.max(axis=1)]
        for rec in p.passes:
            rec.steps = int((p.step_pass == rec.pass_id).sum())
    _update_gain(p, p.metrics.weight if p.metrics.weight is not None else 0.5)


def _update_gain(p, weight: float) -> None:
    """The gain of Eq. 5 of ``p`` again, when it has a single-head travel."""
    from .metrics import gain

    if p.metrics.single_robot_travel is not None:
        p.metrics.gain = gain(p.n_points, p.n_steps, p.travel, p.metrics.single_robot_travel, weight)


def _dwell_tool(ps, spec, n):
    from .kinematics import point_dwell

    return point_dwell(spec, n, dwell=ps.dwell, tool=ps.tool, tools=ps.tools), np.asarray(ps.tool, dtype=np.int64)


def _joint(p, ps, params, passes, time_limit, stop, spec=None, *, objective=None) -> dict:
    """The joint local search on ``p`` in place, on the objective; never worse on it."""
    from .order.search import joint_search
    from .plan import JointSearchRecord

    objective = _search_objective(objective or params.objective)
    single = p.metrics.single_robot_travel
    if objective == "gain" and single is None:
        objective = "steps-then-travel"
    dw = tl = None
    if objective == "time":
        dw, tl = _dwell_tool(ps, spec, p.n_points)
    t0 = time.perf_counter()
    S, P, info = joint_search(
        ps.xy,
        p.steps,
        p.positions,
        p.machine,
        objective=objective,
        spec=spec,
        dwell=dw,
        tool=tl,
        passes=_point_passes(p.n_points, passes),
        weight=float(params.weight),
        single_travel=single,
        time_limit=time_limit,
        stop=stop,
        seed=int(params.seed),
    )
    if objective != "time" and info["moves"]:  # no move: the ordered plan, smoothed already
        grace = None if time_limit is None else t0 + 1.05 * time_limit
        _smooth_idle_heads(S, P, p.machine, grace, stop)
    p.timings["search"] = p.timings.get("search", 0.0) + time.perf_counter() - t0
    if info["moves"] and objective == "time" and not _faster(S, P, p, ps, spec):
        info["moves"] = 0  # the estimate is confirmed, or nothing
    if info["moves"]:
        _set_sequence(p, S, P, passes)
    p.metrics.joint_search = JointSearchRecord(
        int(info["moves"]),
        int(info["sweeps"]),
        int(info["evaluations"]),
        kicks=int(info.get("kicks", 0)),
        kicks_improving=int(info.get("kicks_improving", 0)),
        two_opt=int(info.get("two_opt", 0)),
    )
    return info


def _smooth_idle_heads(S, P, machine, deadline=None, stop=None) -> None:
    """Idle heads re-placed between both neighbours, in place, until ``deadline``: never longer."""
    from .order.idle import smooth_idle, sync_tuples

    if S.shape[0] > 1:
        busy = S >= 0
        seq = np.arange(S.shape[0], dtype=np.int64)
        sep = np.ascontiguousarray(machine.sep, dtype=np.float64)
        smooth_idle(seq, P, busy, sep, float(machine.window), 2, deadline, stop)
        sync_tuples(S, busy)


def _faster(S, P, p, ps, spec) -> bool:
    """The sequence ``S``, ``P`` has a shorter synchronous makespan than ``p``."""
    from .plan import Plan

    trial = Plan(machine=p.machine, n_points=p.n_points, steps=S, positions=P)
    return _seconds(trial, ps, spec) < _seconds(p, ps, spec)


def _exact(p, ps, params, time_limit) -> None:
    """Replace ``p`` by the joint optimum of a tiny set when it is better (fewest steps, then travel)."""
    from .optimum import MAX_POINTS, joint_optimum
    from .plan import ExactCheck

    if p.n_points > MAX_POINTS:
        return
    tl = 10.0 if time_limit is None else max(0.05, min(10.0, time_limit))
    t0 = time.perf_counter()
    e = joint_optimum(ps.xy, p.machine, time_limit=tl)
    p.timings["exact"] = time.perf_counter() - t0
    check = ExactCheck(used=False, optimal=bool(e.exact.optimal), heuristic_steps=p.n_steps, heuristic_travel=p.travel)
    if (e.n_steps, e.travel) < (p.n_steps, p.travel - 1e-9):
        _set_sequence(p, e.steps, e.positions, None)
        check.used = True
    p.metrics.exact = check


def one_head_plan(points, order, machine: Machine):
    """The K-head plan that works like one head: head 0 takes the points in ``order``, the others parked beside it."""
    from .order.idle import tuple_positions
    from .plan import Plan

    k = machine.robots
    steps = np.full((len(order), k), -1, dtype=np.int64)
    steps[:, 0] = order
    pos = tuple_positions(np.ascontiguousarray(points, dtype=np.float64), steps, machine.sep, machine.window)
    return Plan(machine=machine, n_points=int(np.asarray(points).shape[0]), steps=steps, positions=pos)


def _objective_key(p, params, ps, spec):
    """Smaller is better: the chosen objective of a plan."""
    if params.objective == "time":
        return (_seconds(p, ps, spec),)
    if params.objective == "gain":
        g = p.metrics.gain
        return (-(g if g is not None else float("inf")),)
    return (p.n_steps, p.travel)


def _single_head_order(ps, passes, params, t_start, stop) -> np.ndarray:
    """One head's order of all points, pass after pass, in the time left of the run."""
    from .metrics import single_robot_order
    from .pipeline import chain_orders, pass_indices

    _, indices = pass_indices(_point_passes(ps.xy.shape[0], passes))
    orders = []
    for idx in indices:
        tl = _left(params.time_limit, t_start)
        orders.append(idx[single_robot_order(ps.xy[idx], seed=int(params.seed), time_limit=tl, stop=stop)])
    return chain_orders(ps.xy, orders)


def _guard(p, ps, params, passes, spec, t_start, stop, one=None) -> None:
    """Never worse than one head: swap in the one-head plan when it is better on the objective."""
    from .metrics import gain
    from .plan import closed_travel

    p.metrics.chosen = "K heads"
    if p.machine.robots == 1 or p.interrupted:
        return
    if params.objective == "travel" and p.n_steps < p.n_points:
        return  # fewer steps than one head: better whatever the travel
    if p.single_order is None:
        p.single_order = _single_head_order(ps, passes, params, t_start, stop)
    if one is None:
        one = one_head_plan(ps.xy, p.single_order, p.machine)
    if p.step_pass is not None:
        one.step_pass = _point_passes(p.n_points, passes)[one.steps[:, 0]]
    single = closed_travel(ps.xy[p.single_order])
    one.metrics.gain = gain(p.n_points, one.n_steps, one.travel, single, float(params.weight))
    _update_gain(p, float(params.weight))
    if _objective_key(one, params, ps, spec) < _objective_key(p, params, ps, spec):
        _set_sequence(p, one.steps, one.positions, passes)
        p.metrics.chosen = "one head"
        p.metrics.joint_search = None


def _plan_once(
    ps, machine, params, passes, input_meta, progress, stop, time_limit, axis_weights, baseline, threads=None
):
    from .pipeline import plan

    return plan(
        ps.xy,
        machine,
        split=params.split,
        seed=int(params.seed),
        time_limit=time_limit,
        baseline=baseline,
        weight=float(params.weight),
        passes=passes,
        progress=progress,
        input_meta=input_meta,
        check=params.check,
        stop=stop,
        axis_weights=axis_weights,
        threads=params.thread_count() if threads is None else threads,
        deterministic=params.deterministic,
    )


def _solve_for_time(ps, machine, params, spec, passes, input_meta, progress, stop):
    """Two orders, each improved on true move times; the faster wins, so never slower than ``travel``.

    Then (``search="joint"``) the joint search on time from the winner and from
    the single-head plan, and the guarantee: never slower than one head.
    """
    t_start = time.perf_counter()
    joint = params.search == "joint"
    cands = _time_candidates(ps, machine, params, spec, passes, input_meta, progress, stop, share=0.2 if joint else 0.5)
    p = min(cands, key=lambda c: (c[0], c[1]))[2]
    p.metrics.time_order = "axis-scaled" if p is not cands[0][2] else "travel"
    if any(c[2].interrupted for c in cands) or (stop is not None and stop()):
        p.interrupted = True
    if p is not cands[0][2]:  # the baseline was planned with the first candidate
        _take_baseline(p, cands[0][2], params)
    one = None
    if p.single_order is not None and machine.robots > 1:
        one = one_head_plan(ps.xy, p.single_order, p.machine)
    if joint and machine.robots > 1 and not p.interrupted:  # one head: the baseline's own plan
        # the searches end early enough for the checks, timings and the guarantee after them
        end = None if params.time_limit is None else 0.85 * params.time_limit
        _joint_on_time(p, one, ps, params, passes, spec, stop, t_start, end)
    _guard(p, ps, params, passes, spec, t_start, stop, one=one)
    return p


def _time_candidates(ps, machine, params, spec, passes, input_meta, progress, stop, *, share: float) -> list:
    """``(seconds, i, plan)`` of the travel order (i = 0, with the baseline) and the axis-scaled one (i = 1).

    Each is planned by the pipeline and improved on true move times; with 2
    or more threads both run side by side (each on half the threads, with
    both shares of the time).  Stopped during the first, the second is not planned.
    """
    half = None if params.time_limit is None else params.time_limit * share
    weightings = (None, (1.0 / spec.x.vmax, 1.0 / spec.y.vmax))
    threads = params.thread_count()

    def candidate(i, time_limit, inner_threads, prog):
        c = _plan_once(
            ps,
            machine,
            params,
            passes,
            input_meta,
            prog,
            stop,
            time_limit,
            weightings[i],
            i == 0,
            threads=inner_threads,
        )
        if not c.interrupted:
            time_local_search(c, ps, spec, stop=stop)
        return (_seconds(c, ps, spec), i, c)

    if threads >= 2:
        from concurrent.futures import ThreadPoolExecutor

        both = None if half is None else 2 * half
        with ThreadPoolExecutor(max_workers=2, thread_name_prefix="coverplan-candidate") as pool:
            futs = [
                pool.submit(candidate, i, both, max(1, threads // 2), progress if i == 0 else None) for i in range(2)
            ]
            return [f.result() for f in futs]
    cands = []
    for i in range(2):
        if cands and stop is not None and stop():
            break  # stopped during the first candidate: it is the best plan so far
        cands.append(candidate(i, half, 1, progress))
    return cands


def _take_baseline(p, first, params) -> None:
    """Give ``p`` the baseline planned with the candidate ``first``: its order, travel, weight, gain and seconds."""
    p.single_order = first.single_order
    if first.metrics.single_robot_travel is not None:
        p.metrics.single_robot_travel = first.metrics.single_robot_travel
    if first.metrics.weight is not None:
        p.metrics.weight = first.metrics.weight
    _update_gain(p, float(params.weight))
    p.timings["baseline"] = first.timings.get("baseline", 0.0)


def _joint_on_time(p, one, ps, params, passes, spec, stop, t_start, end) -> None:
    """The joint search on time from ``p`` and from the one-head plan ``one``; ``p`` becomes the faster result."""
    from .plan import Plan

    left = _left(end, t_start)
    _joint(p, ps, params, passes, None if left is None else 0.5 * left, stop, spec)
    if one is None or (stop is not None and stop()):
        return
    start = Plan(machine=one.machine, n_points=one.n_points, steps=one.steps.copy(), positions=one.positions.copy())
    _joint(start, ps, params, passes, _left(end, t_start), stop, spec)
    if _seconds(start, ps, spec) < _seconds(p, ps, spec):
        _set_sequence(p, start.steps, start.positions, passes)
        p.metrics.joint_search = start.metrics.joint_search
        p.metrics.search_start = "one head"
    else:
        p.metrics.search_start = "pipeline"


def _seconds(plan, ps, spec) -> float:
    """The synchronous makespan by the compiled model of the search (the same model as :func:`makespan`)."""
    from .order.search import plan_seconds

    if spec.x.jerk is not None or spec.y.jerk is not None or plan.machine.spacing != "gantry":
        return makespan(plan, ps, spec)  # S-curves and the paper's geometry: the kinematic model itself
    dw, tl = _dwell_tool(ps, spec, plan.n_points)
    return plan_seconds(ps.xy, plan.steps, plan.positions, plan.machine, spec, dw, tl)


def makespan(plan, ps, spec) -> float:
    """The synchronous makespan of ``plan`` on ``spec`` (seconds)."""
    from .kinematics import time_plan

    return time_plan(plan, spec, policy="synchronous", points=ps).makespan


def time_local_search(plan, ps, spec, *, stop=None) -> None:
    """Partner exchange on time (with uneven dwell), then 2-opt on true move times, within each pass.

    Changes ``plan`` in place, and only when its synchronous makespan drops.
    """
    from .kinematics import point_dwell
    from .order.repair import partner_exchange
    from .order.timed import time_two_opt
    from .plan import closed_travel

    steps, pos = plan.steps.copy(), plan.positions.copy()
    sp = plan.step_pass if plan.step_pass is not None else np.zeros(plan.n_steps, np.int64)
    dwell = point_dwell(spec, plan.n_points, dwell=ps.dwell, tool=ps.tool, tools=ps.tools)
    uneven = dwell.size > 0 and float(np.ptp(dwell)) > 0
    moves = 0
    for pid in np.unique(sp):
        if stop is not None and stop():
            break
        idx = np.flatnonzero(sp == pid)
        if uneven and plan.machine.robots > 1:  # partners of similar dwell: a step lasts its longest dwell
            s2, p2, info = partner_exchange(
                ps.xy,
                steps[idx],
                pos[idx],
                plan.machine,
                axis_scale=(1.0 / spec.x.vmax, 1.0 / spec.y.vmax),
                dwell=dwell,
            )
            steps[idx], pos[idx] = s2, p2
            moves += info["moves"]
        s2, p2, info = time_two_opt(steps[idx], pos[idx], spec)
        steps[idx], pos[idx] = s2, p2
        moves += info["moves"]
    if moves == 0:
        return
    before = _seconds(plan, ps, spec)
    old = (plan.steps, plan.positions, plan.metrics.travel)
    plan.steps, plan.positions = steps, pos
    plan.metrics.travel = closed_travel(pos)
    if _seconds(plan, ps, spec) >= before:
        plan.steps, plan.positions, plan.metrics.travel = old
        return
    plan.metrics.time_search_moves = int(moves)
    _update_gain(plan, plan.metrics.weight if plan.metrics.weight is not None else 0.5)


def time_metrics(plan, ps, spec):
    """Makespans (synchronous, overlapped), the single-head makespan and the time gain on ``spec``.

    Returns ``(metrics, schedule)``: the :class:`~coverplan.plan.TimeMetrics`
    for ``metrics.time`` and the overlapped :class:`~coverplan.kinematics.TimeReport` (for the steps CSV
    and the Gantt strip).
    """
    import math

    from .kinematics import time_plan
    from .plan import Plan, TimeMetrics

    over = time_plan(plan, spec, policy="overlapped", points=ps)
    sync = _seconds(plan, ps, spec)
    d = TimeMetrics(  # the figures of kinematics.time_summary
        machine=spec.name,
        synchronous=sync,
        overlapped=over.makespan,
        overlap_saving=1.0 - over.makespan / sync if sync > 0 else 0.0,
        utilisation=over.utilisation.tolist(),
    )
    if plan.single_order is not None:
        order = plan.single_order
        single = Plan(
            machine=Machine(1, plan.machine.delta, plan.machine.s_min),
            n_points=plan.n_points,
            steps=order[:, None],
            positions=ps.xy[order],
        )
        one = _seconds(single, ps, spec)
        d.single_head = one
        d.gain_synchronous = one / sync if sync > 0 else math.inf
        d.gain_overlapped = one / over.makespan if over.makespan > 0 else math.inf
    d.geometry = plan.machine.spacing
    return d, over
