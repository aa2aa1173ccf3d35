"""A self-contained HTML page that shows a plan and plays it step by step.

:func:`write_html` writes one file: the page template
(``coverplan/data/viewer.html``, vanilla JavaScript, no external resources --
a Content-Security-Policy forbids any network access) with the plan embedded
as JSON.  The page shows the points coloured by the head that processes them
(singletons -- points processed while another head is idle -- as crosses),
each head's closed path, the heads' footprints at the current step, and the
summary figures (points, K, steps, travel, single-head travel and gain when
known).  It plays the plan: play/pause, speed, a scrub slider, single steps,
wheel zoom, drag pan.

Large plans (10^5 steps and more) stay responsive: the paths and points are
drawn once per view into an offscreen canvas, processed points are added
incrementally to a second one, and an animation frame only blits these and
draws the heads.  While zooming or panning the layers are stretched and
redrawn once the view settles.
"""

from __future__ import annotations

import html as _html
import json
import os
from importlib import resources

import numpy as np

from coverplan.exceptions import InputError
from coverplan.io.read.pointset import PointSet
from coverplan.io.write.files import atomic_write
from coverplan.io.write.report import report_table
from coverplan.plan import Plan

__all__ = ["write_html", "html_text", "HEAD_COLOURS"]

#: Head colours, the same as :data:`coverplan.pictures.plotting.HEAD_COLOURS`.
HEAD_COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"]


def _template() -> str:
    return resources.files("coverplan").joinpath("data/viewer.html").read_text(encoding="utf-8")


def _round_list(a: np.ndarray, decimals: int = 3) -> list:
    """Flat list of floats rounded to 1 µm; integral values as ints to keep the JSON short."""
    r = np.round(np.asarray(a, dtype=np.float64).ravel(), decimals)
    r[r == 0] = 0.0  # no "-0.0"
    return [int(v) if v.is_integer() and abs(v) < 2**53 else v for v in r.tolist()]


def _input_names(points) -> str:
    """The input's file name, or the names of all its files (``a.drl + b.drl``) for a job of several."""
    if not isinstance(points, PointSet):
        return ""
    files = (points.meta or {}).get("files") or []
    paths = [f.get("path", "") for f in files if isinstance(f, dict)] or [points.source]
    return " + ".join(os.path.basename(str(p)) for p in paths if p)


def _default_title(plan: Plan, points) -> str:
    name = _input_names(points) or "plan"
    panel = points.meta.get("panel") if isinstance(points, PointSet) else None
    if isinstance(panel, dict) and panel.get("nx") and panel.get("ny"):
        name += f" (panel {panel['nx']}x{panel['ny']})"
    return f"{name}: {plan.n_points} points, K = {plan.machine.heads}, {plan.n_steps} steps"


def plan_view_data(
    plan: Plan, points, *, title: str | None = None, passes=None, tools=None, report=None, job=None
) -> dict:
    """The data the page embeds.

    Parameters
    ----------
    plan : Plan
        The plan.
    points : PointSet or array_like
        The planned points.
    title : str, optional
        Page title; by default the input's name (every file's, for a job of several files) with N,
        K and T.
    passes : array_like of int, optional
        ``(T,)`` pass index per step, shown with the current step.
    tools : list of str, optional
        Tool name per pass.
    report : TimeReport, optional
        A schedule from :func:`coverplan.kinematics.time_plan`: the page then
        shows a Gantt strip of each head's processing and the current time.
    job : JobReport, optional
        The job report (:func:`coverplan.planner.report.job_report`): the page
        shows its table (one row a pass, then the totals).

    Returns
    -------
    dict
        JSON-ready: ``k, n, T, delta, s_min, metrics, pts, pos, steps, head,
        single, per_head, colours, title, source`` and optionally ``passes``,
        ``tools``.
    """
    xy = np.asarray(points.xy if isinstance(points, PointSet) else points, dtype=np.float64).reshape(-1, 2)
    if xy.shape[0] != plan.n_points:
        raise InputError(f"the plan is for {plan.n_points} points, the input has {xy.shape[0]}")
    k, n, t_n = plan.machine.heads, plan.n_points, plan.n_steps
    steps = plan.steps
    busy = steps >= 0
    head = np.full(n, -1, dtype=np.int64)
    single = np.zeros(n, dtype=bool)
    partial = ~busy.all(axis=1) if k > 1 else np.zeros(t_n, dtype=bool)
    for r in range(k):
        sel = busy[:, r]
        head[steps[sel, r]] = r
        single[steps[sel & partial, r]] = True
    d = {
        "title": title if title is not None else _default_title(plan, points),
        "source": _input_names(points),
        "k": k,
        "n": n,
        "T": t_n,
        "delta": plan.machine.delta,
        "s_min": plan.machine.s_min,
        "metrics": plan.metrics.to_dict(),
        "pts": _round_list(xy),
        "pos": _round_list(plan.positions),
        "steps": steps.ravel().tolist(),
        "head": head.tolist(),
        "single": np.flatnonzero(single).tolist(),
        "per_head": busy.sum(axis=0).tolist(),
        "colours": HEAD_COLOURS,
    }
    if passes is not None:
        pa = np.asarray(passes)
        if pa.shape != (t_n,):
            raise InputError(f"passes must hold one pass index per step ({t_n}), got shape {pa.shape}")
        d["passes"] = pa.astype(np.int64).tolist()
    if tools is not None:
        d["tools"] = [str(x) for x in tools]
    if report is not None:
        ds, de = np.asarray(report.dwell_start), np.asarray(report.dwell_end)
        if ds.shape != (t_n, k) or de.shape != (t_n, k):
            raise InputError(f"the schedule has {ds.shape[0]} steps, the plan {t_n}")
        d["times"] = {
            "makespan": float(report.makespan),
            "start": np.round(np.asarray(report.start, dtype=float), 4).tolist(),
            "ds": np.round(np.where(busy, ds, -1.0), 4).ravel().tolist(),
            "de": np.round(np.where(busy, de, -1.0), 4).ravel().tolist(),
        }
    if job is not None:
        d["job"] = report_table(job)
    return d


def html_text(plan: Plan, points, *, title: str | None = None, passes=None, tools=None, report=None, job=None) -> str:
    """The page as a string (see :func:`write_html` for the parameters)."""
    data = plan_view_data(plan, points, title=title, passes=passes, tools=tools, report=report, job=job)
    js = json.dumps(data, separators=(",", ":"), allow_nan=False)
    # safe inside <script>: no "</script>", no "<!--"
    js = js.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
    js = js.replace("\u2028", "\\u2028").replace("\u2029", "\\u2029")
    head, sep, tail = _template().partition("__DATA__")
    if not sep:
        raise RuntimeError("viewer template has no data placeholder")
    return head.replace("__TITLE__", _html.escape(data["title"]), 1) + js + tail


def write_html(path, plan: Plan, points, *, title: str | None = None, passes=None, tools=None, report=None) -> None:
    """Write a self-contained HTML page that shows and plays the plan.

    The page needs no network access: script, style and data are all inside
    the file (the plan as JSON).  It shows the points coloured by head,
    singletons marked, each head's path, and the summary figures, and plays
    the plan step by step (play/pause, speed, scrub slider, wheel zoom, drag
    pan).  The step counter is the element with id ``step-counter``.

    Parameters
    ----------
    path : str or os.PathLike
        Target file (written atomically).
    plan : Plan
        The plan.
    points : PointSet or array_like
        The planned points (N, 2).
    title : str, optional
        Page title; default the input name with N, K and T.
    passes : array_like of int, optional
        ``(T,)`` pass index per step, shown with the current step.
    tools : list of str, optional
        Tool name per pass.
    report : TimeReport, optional
        A schedule (:func:`coverplan.kinematics.time_plan`): adds a Gantt strip
        of the heads' processing with a cursor at the current step.

    Raises
    ------
    InputError
        If the plan does not fit the points or the file cannot be written.
    """
    atomic_write(path, html_text(plan, points, title=title, passes=passes, tools=tools, report=report))


def render_html(job, target) -> list[tuple]:
    """The player page output."""
    p = job.plan
    page = html_text(p, job.points, passes=job.step_pass, tools=job.pass_tools, report=p.schedule, job=p.report)
    return [(target, page.encode())]
