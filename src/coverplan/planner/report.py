"""The job report stage: what a plan costs per pass, bit and head, and why its gain is what it is.

:func:`report_stage` gives a finished plan its :class:`~coverplan.plan.report.JobReport`
(:func:`job_report`, from the plan and its points with the bits that drill them,
see :mod:`coverplan.drill.toolmap`) within the clock the run's budget gives it;
the writers of :mod:`coverplan.io.write.report` render it.

Per pass: the bit (name, size), the file tools and finished sizes it serves,
holes, hits per head, bit changes (and the stops they take), travel (the
closed travel split by the step a move leaves from; the closing move counts
to the last pass, so the passes sum to the plan's travel) and, with
kinematics, the synchronous seconds split into moves (with settle), dwell,
tool changes and bit changes.  Totals against one head (with a baseline);
the notes of the reader (guessed settings) and of the tool map (merged and
mapped sizes); and the *why*: the steps against the split's proved bound and,
when the geometry caps the gain (the points narrower than ``s_min - 2Δ``, a
proved step-gain cap below :data:`CAPPED`, or without a bound a step gain below
it on a board narrower than ``2 (s_min - 2Δ)``), what a 2 x 1 panel or a head spacing
that fits the board would give: the pairs of the exact two-head split, the
what-if analysis.  It is the one part that takes time (the split of three
times the board's points); it runs within its clock, and when its splits do
not finish in it (a proved maximum matching) the report leaves the estimates
out and says so in its notes.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from coverplan.clock import Clock
from coverplan.drill.bits import bit_change_summary, hits_per_bit, plan_bit_changes
from coverplan.exceptions import InputError
from coverplan.io.read.pointset import PointSet
from coverplan.kinematics import time_plan
from coverplan.machine import Machine
from coverplan.plan import Plan
from coverplan.plan.report import JobReport, PassReport
from coverplan.planner.budget import Budget
from coverplan.planner.run import Run
from coverplan.split import EXACT_BUILD_S_PER_POINT, split

__all__ = ["CAPPED", "job_report", "report_stage"]

#: A proved step-gain cap below this counts as the board's geometry capping the gain.
CAPPED = 1.5


def report_stage(run: Run, p: Plan, clock: Clock) -> Plan:
    """``p`` with its job report; the what-if splits of a narrow board within ``clock``.

    With the run's kinematics the report has the seconds; when the what-if
    splits do not fit in ``clock`` one line of the report's notes says that
    they were not computed in the time limit (or in the stage's seconds
    without one).
    """
    within = "the time limit" if run.params.time_limit is not None else None
    return replace(p, report=job_report(p, run.ps, spec=run.spec, clock=clock, within=within))


def _step_travel(positions: np.ndarray) -> np.ndarray:
    """(T,) the Chebyshev move from step t to step t+1 (the last: back to step 0)."""
    pos = np.asarray(positions, dtype=np.float64)
    if pos.shape[0] < 2:
        return np.zeros(pos.shape[0])
    return np.abs(np.roll(pos, -1, axis=0) - pos).max(axis=1)


def job_report(
    plan, points, *, spec=None, geometry: bool = True, clock: Clock | None = None, within: str | None = None
) -> JobReport:
    """The report of ``plan`` (its points as planned: a PointSet with tools, or (N, 2)).

    Parameters
    ----------
    plan
        A :class:`~coverplan.plan.Plan` (with ``tools`` / ``bit_changes`` where it has them).
    points
        The points as planned (:attr:`coverplan.plan.Result.points`: the bits as
        tools) or coordinates.
    spec
        A :class:`~coverplan.kinematics.MachineSpec`: adds the seconds.
    geometry
        Estimate what a panel or another spacing would give when the board is
        narrower than ``s_min - 2Δ`` (runs the exact split, K = 2 figures).
    clock
        The time of those estimates (None: the ``report_seconds`` share of
        :data:`~coverplan.planner.budget.SHARES` from now); when their splits do
        not finish in it they are left out, and a note says so.
    within
        How that note names the clock's time (None: its seconds, ``"10 s"``).
    """
    xy = np.asarray(points.xy if isinstance(points, PointSet) else points, dtype=np.float64).reshape(-1, 2)
    if xy.shape[0] != plan.n_points:
        raise InputError(f"the plan is for {plan.n_points} points, the input has {xy.shape[0]}")
    steps = np.asarray(plan.steps, dtype=np.int64)
    k = plan.machine.heads
    tools = list(points.tools) if isinstance(points, PointSet) and points.tools else []
    tool = np.asarray(points.tool, dtype=np.int64) if isinstance(points, PointSet) else np.zeros(xy.shape[0], np.int64)
    changes = plan_bit_changes(plan, tool, tools)
    step_tool = tool[steps.max(axis=1)]
    step_pass = plan.step_pass if plan.step_pass is not None else np.zeros(steps.shape[0], np.int64)
    travel = _step_travel(plan.positions)
    parts = _seconds(plan, points, spec, changes)
    served = _served(plan)
    passes = []
    for pid in np.unique(step_pass):
        rows = np.flatnonzero(step_pass == pid)
        sub = steps[rows]
        t_ids = list(dict.fromkeys(int(x) for x in step_tool[rows]))
        ti = t_ids[0]
        name = str(tools[ti].get("name", f"T{ti + 1:02d}")) if ti < len(tools) else f"T{ti + 1:02d}"
        size = tools[ti].get("diameter") if ti < len(tools) else None
        file_tools, sizes = served.get(name, ([name] if tools else [], [size] if tools else []))
        ch = [(r, t) for r, t in changes if step_pass[t] == pid]
        sec = None
        if parts is not None:
            p = parts[rows].sum(axis=0)
            sec = {
                "moves": float(p[0] + p[1]),
                "dwell": float(p[4]),
                "tool_changes": float(p[2]),
                "bit_changes": float(p[3]),
                "total": float(p.sum()),
            }
        passes.append(
            PassReport(
                pass_id=int(pid),
                bit="+".join(str(tools[i].get("name", "")) for i in t_ids) if tools else "",
                size=None if size is None else float(size),
                tools=list(file_tools),
                sizes=list(sizes),
                holes=int((sub >= 0).sum()),
                steps=int(rows.size),
                hits_per_head=[int(v) for v in (sub >= 0).sum(axis=0)],
                bit_changes=len(ch),
                stops=len({t for _, t in ch}),
                travel=float(travel[rows].sum()),
                seconds=sec,
            )
        )
    summ = bit_change_summary(steps, tool, changes)
    totals = {
        "holes": int((steps >= 0).sum()),
        "steps": int(steps.shape[0]),
        "passes": len(passes),
        "travel": float(plan.metrics.travel),
        "hits_per_head": [int(v) for v in (steps >= 0).sum(axis=0)],
        **{f"bit_{key}": int(v) for key, v in summ.items()},
    }
    totals["synchronised_share"] = summ["synchronised"] / summ["changes"] if summ["changes"] else None
    met = plan.metrics
    if met.single_robot_travel is not None:
        totals["single_head_travel"] = float(met.single_robot_travel)
        totals["single_head_steps"] = int(plan.n_points)
        totals["step_gain"] = plan.n_points / plan.n_steps if plan.n_steps else None
        totals["gain"] = met.gain
    if parts is not None:
        totals["seconds"] = {
            "moves": float(parts[:, 0].sum() + parts[:, 1].sum()),
            "dwell": float(parts[:, 4].sum()),
            "tool_changes": float(parts[:, 2].sum()),
            "bit_changes": float(parts[:, 3].sum()),
            "total": float(parts.sum()),
        }
        if met.time is not None and met.time.single_head is not None:
            totals["seconds"]["single_head"] = float(met.time.single_head)
            totals["seconds"]["time_gain"] = met.time.gain_synchronous
    if clock is None:
        clock = Budget(None, xy.shape[0]).clock("report_seconds")
    why, missing = _why(plan, xy, step_pass, clock if geometry else None)
    notes = _notes(plan)
    if missing:
        seconds = f"{Budget.share('report_seconds'):g} s"
        notes.append(f"what-if estimates ({missing}) not computed: their splits did not fit in {within or seconds}")
    return JobReport(
        robots=k,
        passes=passes,
        totals=totals,
        hits_per_bit=hits_per_bit(steps, tool, changes),
        bits=dict(summ),
        notes=notes,
        why=why,
    )


def _seconds(plan, points, spec, changes):
    """(T, 5) synchronous seconds per step, or None without kinematics."""
    if spec is None:
        return None

    rep = time_plan(
        plan, spec, policy="synchronous", points=points if isinstance(points, PointSet) else None, bit_changes=changes
    )
    return rep.parts


def _served(plan) -> dict:
    """Bit name -> (file tool names, finished sizes) from the plan's ``tools`` block."""
    out: dict = {}
    rec = getattr(plan, "tools", None)
    if rec is None:
        return out
    for m in rec.map:
        names, sizes = out.setdefault(str(m["bit"]), ([], []))
        names.append(str(m["tool"]))
        sizes.append(None if m.get("size") is None else float(m["size"]))
    return out


def _notes(plan) -> list[str]:
    """What was guessed (the reader's settings), merged or mapped (the tool map)."""
    notes = []
    inp = plan.input or {}
    for key in ("guessed", "doubt"):
        if inp.get(key):
            notes.append(f"read: {inp[key]}")
    rec = getattr(plan, "tools", None)
    if rec is not None:
        if rec.stock:
            notes.append(
                f"stock of {len(rec.stock)} bits, tolerance {rec.tolerance:g} mm,"
                f" plating allowance {rec.plating_allowance:g} mm"
            )
        limits = {}
        for b in rec.bits:
            serves = [m for m in rec.map if m["bit"] == b["bit"]]
            if rec.stock:
                sizes = ", ".join(
                    f"{m['tool']} {m['size']:.4g} mm" + (" plated" if m.get("plated") else "") for m in serves
                )
                verb = "merged" if len(serves) > 1 else "mapped"
                notes.append(f"{verb}: {sizes} -> bit {b['bit']} {b['size']:g} mm")
            if b.get("max_hits"):
                limits.setdefault(int(b["max_hits"]), []).append(str(b["bit"]))
        for lim, names in limits.items():
            notes.append(f"at most {lim} hits a bit: {', '.join(names)}")
        for how, label in (("name", "the file name"), ("option", "the --plated option")):
            for flag in (True, False):
                names = [str(m["tool"]) for m in rec.map if m.get("plated_from") == how and m.get("plated") is flag]
                if names:
                    state = "plated" if flag else "not plated"
                    notes.append(f"plating from {label} ({state}): {', '.join(names)}")
    return notes


def _why(plan, xy: np.ndarray, step_pass: np.ndarray, clock: Clock | None) -> tuple[list[str], str | None]:
    """Why the gain is what it is: the steps against the proved bound, and the geometry's cap; with a ``clock``
    the what-if estimates of a capped board.  Returns the lines and what was not estimated in the clock's
    time (None: nothing left out)."""
    out = []
    m = plan.machine
    n, t = plan.n_points, plan.n_steps
    sp = plan.split
    lb = None
    hits = sum(len(sl) for sl in plan.slots or [])
    if hits:  # the split's bound covers the holes in no slot; slots' hits pair too (in pairs of slots, beside holes)
        pairs = None
        if m.heads == 2 and n >= 2:
            pairs = _pairs(xy, _point_pass(plan, step_pass, n), m, clock if clock is not None else Clock())
        if pairs is not None:  # the slot rule only takes plans away: the matching over all the points bounds them
            lb = n - pairs
            out.append(
                f"{t} steps for {n} holes ({hits} of them slots' hits); no plan has fewer than {lb} (at most {pairs}"
                f" pairs can be formed over all the points, proved optimal), {t - lb} steps above the bound"
            )
        else:
            out.append(f"{t} steps for {n} holes ({hits} of them slots' hits; step gain {n / t:.3f})")
    elif sp is not None and sp.upper_bound is not None and m.heads == 2:
        lb = n - int(sp.upper_bound)
        out.append(
            f"{t} steps for {n} holes; no plan has fewer than {lb} (at most {sp.upper_bound} pairs"
            f" can be formed{', proved optimal' if sp.certified else ''}), {t - lb} steps above the bound"
        )
    elif sp is not None and sp.details.get("lower_bound") is not None:
        lb = int(sp.details["lower_bound"])
        out.append(f"{t} steps for {n} holes; no plan has fewer than {lb} steps")
    else:
        out.append(f"{t} steps for {n} holes (step gain {n / t:.3f})" if t else "no steps")
    if m.heads < 2 or n == 0:
        return out, None
    width = float(np.ptp(xy[:, 0]))
    reach = m.s_min - 2 * m.delta
    cap = n / lb if lb else None
    got = n / t if t else 1.0
    narrowish = (
        cap is None and got < CAPPED and width < 2 * reach
    )  # no bound: the plan's own gain, a board barely wider
    if width >= reach and (cap is None or cap >= CAPPED) and not narrowish:
        out.append(
            f"the board is {width:.1f} mm wide, wider than s_min - 2*delta = {reach:g} mm: heads can pair across it"
        )
        return out, None
    if width < reach:
        out.append(
            f"the board is {width:.1f} mm wide, narrower than s_min - 2*delta = {reach:g} mm:"
            " two heads cannot drill one copy together, so no holes pair"
        )
    else:
        out.append(
            f"the geometry caps the gain: the board is {width:.1f} mm wide against s_min - 2*delta = {reach:g} mm,"
            " so only holes near its opposite edges pair; "
            + (f"no plan gains more than {cap:.3f} in steps" if cap is not None else f"step gain {got:.3f}")
        )
    if clock is None:
        return out, None
    estimates = _estimates(xy, step_pass, plan, m, width, clock)
    if estimates is None:
        return out, "a 2 x 1 panel, heads spaced to fit the board"
    return out + estimates, None


def _point_pass(plan, step_pass, n: int) -> np.ndarray:
    """``(n,)`` the pass of each point, from the steps that drill it."""
    point_pass = np.zeros(n, np.int64)
    steps = np.asarray(plan.steps)
    busy = steps >= 0
    point_pass[steps[busy]] = np.broadcast_to(np.asarray(step_pass)[:, None], steps.shape)[busy]
    return point_pass


def _pairs(xy, point_pass, machine, clock: Clock) -> int | None:
    """Pairs of the exact two-head split, pass by pass; None when a split did not prove its pairs the most
    (it was cut short by ``clock``)."""
    two = Machine(2, machine.delta, machine.s_min, machine.y_rule, machine.spacing)
    total = 0
    for pid in np.unique(point_pass):
        idx = np.flatnonzero(point_pass == pid)
        if idx.size >= 2:
            s = split(xy[idx], two, "best", clock=clock)
            if not s.certified:
                return None
            total += int(s.full)
    return total


def _estimates(xy, step_pass, plan, machine, width, clock: Clock) -> list[str] | None:
    """The pairs (and steps) a 2 x 1 panel, or a spacing that fits the board, would give (exact two-head split);
    None when the splits do not fit in ``clock``: not started when building their candidate graphs (three
    times the board's points) would not, or cut short."""
    point_pass = _point_pass(plan, step_pass, xy.shape[0])
    n = xy.shape[0]
    out = []
    if not clock.fits(EXACT_BUILD_S_PER_POINT * 3 * n):
        return None
    shift = max(width + 5.0, machine.s_min - 2 * machine.delta)  # a 5 mm gap, at least the heads' reach
    pxy = np.vstack([xy, xy + [shift, 0.0]])
    ppass = np.concatenate([point_pass, point_pass])
    pairs = _pairs(pxy, ppass, machine, clock)
    if pairs is None:
        return None
    steps2 = 2 * n - pairs
    out.append(
        f"a 2 x 1 panel (pitch {shift:.1f} mm): {pairs} pairs, {steps2} steps for {2 * n} holes"
        f" (step gain {2 * n / steps2:.3f})"
    )
    s_fit = width / 2 + 2 * machine.delta
    fit = Machine(2, machine.delta, s_fit, machine.y_rule, machine.spacing)
    pairs_fit = _pairs(xy, point_pass, fit, clock)
    if pairs_fit is None:
        return None
    out.append(
        f"heads spaced s_min = {s_fit:.1f} mm (half the board + 2*delta): {pairs_fit} pairs,"
        f" {n - pairs_fit} steps (step gain {n / max(1, n - pairs_fit):.3f})"
    )
    return out
