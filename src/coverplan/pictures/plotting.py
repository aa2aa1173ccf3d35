"""Pictures of a plan (like the paper's Figs. 3-5): points coloured by head, the heads' tours.

Functions return a matplotlib ``Figure`` and never call ``show()``; the CLI
saves it.  The Agg backend is used, so no display is needed.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import io as _io

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from coverplan.plan import Plan  # noqa: E402

HEAD_COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"]


def plot_plan(
    points: np.ndarray,
    plan: Plan,
    *,
    title: str | None = None,
    tours: bool = True,
    max_tour_points: int = 60000,
    report=None,
) -> Figure:
    """Draw the points coloured by the head that processes them and each head's tour.

    Points processed in a step where some head is idle are drawn as crosses
    (singletons for K = 2).  Tours are drawn when the plan has at most
    ``max_tour_points`` steps (beyond that lines only hide the points).
    With ``report`` (a :class:`coverplan.kinematics.TimeReport`) a Gantt strip
    below shows when each head processes (its dwells) over the makespan.
    """
    points = np.asarray(points, dtype=float)
    k = plan.machine.heads
    fig = Figure(figsize=(10, 9.0 if report is not None else 7.5), dpi=110)
    if report is not None:
        grid = fig.add_gridspec(2, 1, height_ratios=[5, 1])
        ax = fig.add_subplot(grid[0])
        _gantt(fig.add_subplot(grid[1]), plan, report)
    else:
        ax = fig.add_subplot(111)
    steps = plan.steps
    full = (steps >= 0).all(axis=1)
    for r in range(k):
        col = HEAD_COLOURS[r % len(HEAD_COLOURS)]
        sel = steps[:, r] >= 0
        idx_full = steps[sel & full, r]
        idx_part = steps[sel & ~full, r]
        ax.scatter(points[idx_full, 0], points[idx_full, 1], s=4, color=col, label=f"head {r}", zorder=3)
        if idx_part.size:
            ax.scatter(
                points[idx_part, 0],
                points[idx_part, 1],
                s=22,
                color=col,
                marker="x",
                linewidths=1.0,
                zorder=4,
                label=f"head {r}, partner idle ({idx_part.size})",
            )
        if tours and plan.n_steps <= max_tour_points and plan.n_steps > 1:
            xy = plan.positions[:, 2 * r : 2 * r + 2]
            xy = np.vstack([xy, xy[:1]])
            ax.plot(xy[:, 0], xy[:, 1], color=col, lw=0.5, alpha=0.55, zorder=2)
    m = plan.metrics
    if title is None:
        bits = [f"N = {plan.n_points}", f"K = {k}", f"steps = {plan.n_steps}", f"travel = {m.travel:.1f} mm"]
        if m.single_robot_travel is not None:
            bits.append(f"1-head travel = {m.single_robot_travel:.1f} mm")
        if m.gain is not None:
            bits.append(f"gain = {m.gain:.3f}")
        title = ", ".join(bits)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="upper right", fontsize=8, markerscale=2, framealpha=0.85)
    ax.grid(True, lw=0.3, alpha=0.5)
    fig.tight_layout()
    return fig


def _gantt(ax, plan: Plan, report) -> None:
    """Head utilisation over time: one row per head, a bar per dwell."""
    k = plan.machine.heads
    ds, de = np.asarray(report.dwell_start), np.asarray(report.dwell_end)
    for r in range(k):
        busy = plan.steps[:, r] >= 0
        bars = np.column_stack([ds[busy, r], de[busy, r] - ds[busy, r]])
        ax.broken_barh(bars.tolist(), (r - 0.4, 0.8), color=HEAD_COLOURS[r % len(HEAD_COLOURS)], lw=0)
    ax.set_yticks(range(k), [f"head {r}" for r in range(k)])
    ax.set_xlim(0, max(float(report.makespan), 1e-9))
    ax.set_xlabel(f"seconds (makespan {report.makespan:.1f} s; bars: processing)")
    ax.invert_yaxis()


def figure_bytes(fig: Figure, fmt: str = "png") -> bytes:
    """The figure rendered as ``fmt`` (png, svg, pdf), in memory."""
    buf = _io.BytesIO()
    fig.savefig(buf, format=fmt)
    return buf.getvalue()


def render_plot(job, target) -> list[tuple]:
    """The picture output: the plan drawn (a Gantt strip when timed), as the target's suffix says."""
    fig = plot_plan(job.xy, job.plan, report=job.plan.schedule, title=job.title)
    return [(target, figure_bytes(fig, target.suffix.lstrip(".").lower()))]
