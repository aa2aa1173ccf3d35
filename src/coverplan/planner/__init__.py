"""One call that plans: :func:`solve` with the choices of :class:`SolveParams`.

Everything ``coverplan plan`` can do is one Python call::

    >>> import numpy as np, coverplan
    >>> pts = np.array([[0.0, 0.0], [100.0, 1.0], [5.0, 30.0], [110.0, 31.0]])
    >>> r = coverplan.solve(pts, coverplan.Machine(heads=2), coverplan.SolveParams(seed=0))
    >>> r.plan.n_steps
    2

Where each part lives (a change goes where its part is):

- :mod:`~coverplan.planner.params`: :class:`SolveParams`, the one place a planning choice is validated
  (its vocabularies are the registries of :mod:`coverplan.choices`);
- :mod:`~coverplan.planner.run`: :class:`Run`, the context every stage reads (points, passes, machine,
  params, kinematics, progress, threads), and :func:`tool_passes`;
- :mod:`~coverplan.planner.budget`: :class:`Budget`, the limit, the stop and the table of time shares;
- :mod:`~coverplan.planner.pipeline`: the paper's pipeline (split, order, insert, assemble, check);
- :mod:`~coverplan.planner.baseline`: the single-head baseline;
- :mod:`~coverplan.planner.stages`: the stages after the pipeline (joint search, exact plan, guarantee,
  the time objective's candidates, the bits of the finished plan), each returning a new plan;
- :mod:`~coverplan.planner.flows`: the stages put together per objective;
- :mod:`~coverplan.planner.report`: the job report of the finished plan (its what-if analysis within the budget);
- :mod:`~coverplan.planner.timing`: the makespan (one model), time metrics, the time local search.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import TYPE_CHECKING

from coverplan.exceptions import InputError
from coverplan.lazy import faces
from coverplan.planner.params import SolveParams

if TYPE_CHECKING:  # the command line reads SolveParams without the plan records (and numba)
    from coverplan.plan.result import Result

__all__ = ["Run", "SolveParams", "solve", "tool_passes"]


def solve(
    points,
    machine=None,
    params: SolveParams | None = None,
    *,
    passes=None,
    input_meta=None,
    progress=None,
    stop=None,
    **overrides,
) -> Result:
    """Plan the processing of ``points`` by the heads of ``machine``.

    Parameters
    ----------
    points
        A :class:`~coverplan.io.PointSet` (its tools give the tool passes, its
        dwell the per-point dwell), a list of them (joined by
        :func:`coverplan.io.read.combine.combine`: each its own group of tool
        passes), or (N, 2) coordinates in mm.
    machine
        The :class:`~coverplan.machine.Machine`; default ``Machine()`` (K = 2, Δ = 8, s_min = 96, gantry spacing).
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
    Result
        ``result.points``: the points as planned (files combined, panel, transform, the bits as tools), made
        here once for every writer; ``result.plan``: the :class:`~coverplan.plan.records.Plan`, with
        ``single_order`` (the baseline's order, or None),
        ``schedule`` (the overlapped :class:`~coverplan.kinematics.TimeReport`
        with kinematics, or None), ``tools`` and ``bit_changes`` (with a tool
        map or hit limits, see ``SolveParams.drills``) and ``report`` (the
        :class:`~coverplan.plan.report.JobReport` of the finished plan with
        ``SolveParams.report``, made within the time limit).
    """
    # lazy: the command line starts without numba and the planner
    from coverplan.plan.result import Result
    from coverplan.planner.flows import steps_flow, time_flow, with_slots
    from coverplan.planner.run import Run
    from coverplan.planner.stages import bits_stage
    from coverplan.planner.timing import time_metrics
    from coverplan.resources import check_memory

    if params is not None and not isinstance(params, SolveParams):
        raise InputError(f"params must be a coverplan.SolveParams or None, got {type(params).__name__}")
    if stop is not None and not callable(stop):
        raise InputError(f"stop must be a function stop() -> bool or None, got {stop!r}")
    params = (params or SolveParams()).with_overrides(overrides)
    run = Run.of(points, machine, params, passes=passes, input_meta=input_meta, progress=progress)
    check_memory(run.n, run.machine.heads, None if params.max_memory_mb is None else float(params.max_memory_mb))
    # lazy: the command line starts without numba and the planner
    from coverplan.jit.warmup import finish, start

    if params.search != "none":
        start(run.machine, params, run.threads)
    flow = time_flow if run.objective.needs_kinematics else steps_flow
    budget = run.budget(stop)
    report = params.report and run.machine.heads > 1  # one head: a report without a what-if analysis
    try:
        p = bits_stage(run, with_slots(run, flow, budget.part("planning_before_report") if report else budget))
    finally:
        finish()
    if run.spec is not None:  # the makespans of the finished plan: a stage of its own, after the time limit's
        t0 = time.perf_counter()
        timed, schedule = time_metrics(p, run.ps, run.spec)
        timings = {**p.timings, "makespans": time.perf_counter() - t0}
        p = replace(
            p, metrics=replace(p.metrics, time=timed, objective=params.objective), schedule=schedule, timings=timings
        )
    if p.step_pass is not None and run.pass_tools is not None:
        p = replace(p, pass_tools=run.pass_tools)
    if params.report:
        # lazy: the command line starts without numba and the planner
        from coverplan.planner.report import report_stage

        p = report_stage(run, p, budget.clock("report_seconds", keep=budget.reserve()))
    return Result(p, run.ps)


#: :class:`Run` and :func:`tool_passes` on first use (the CLI reads :mod:`.params` without numba)
__getattr__, __dir__ = faces(__name__, {"Run": "coverplan.planner.run", "tool_passes": "coverplan.planner.run"})
