"""The job report's renderers: a :class:`~coverplan.plan.report.JobReport` as Markdown, CSV or JSON.

:func:`report_text` renders it as Markdown (``.md``), CSV (``.csv``: one row a
pass, then a totals row) or JSON (``.json``), chosen by the file name;
:func:`report_table` is its table for the player page; :func:`render_report`
is the ``report`` output of :data:`coverplan.choices.OUTPUTS`.  They render a
report and compute nothing: the report is made by the planner's report stage
(:func:`coverplan.planner.report.job_report`).
"""

from __future__ import annotations

import csv
import io
import json

from coverplan.exceptions import InputError
from coverplan.plan.report import JobReport, PassReport

__all__ = ["REPORT_SUFFIXES", "render_report", "report_table", "report_text"]

REPORT_SUFFIXES = (".md", ".csv", ".json")


# -- rendering -----------------------------------------------------------------


def _f(v, nd=3) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.{nd}f}"
    return str(v)


def _sizes(sizes) -> str:
    return " ".join("?" if s is None else f"{s:.4g}" for s in sizes)


def report_text(report: JobReport, fmt: str) -> str:
    """The report as ``"md"``, ``"csv"`` or ``"json"`` text."""
    if fmt == "json":
        return json.dumps(report.to_dict(), indent=1, allow_nan=False) + "\n"
    if fmt == "csv":
        return _csv(report)
    if fmt == "md":
        return _markdown(report)
    raise InputError(f"a report is .md, .csv or .json, not {fmt!r}")


def _columns(report: JobReport) -> list[str]:
    k = report.robots
    cols = ["pass", "bit", "size_mm", "file_tools", "finished_mm", "holes", "steps"]
    cols += [f"hits_head{r}" for r in range(k)]
    cols += ["bit_changes", "stops", "travel_mm"]
    if any(p.seconds for p in report.passes):
        cols += ["moves_s", "dwell_s", "tool_changes_s", "bit_changes_s", "total_s"]
    return cols


def _row(p: PassReport, timed: bool) -> list:
    row = [p.pass_id, p.bit, _f(p.size, 4), " ".join(p.tools), _sizes(p.sizes), p.holes, p.steps]
    row += p.hits_per_head
    row += [p.bit_changes, p.stops, _f(p.travel)]
    if timed:
        s = p.seconds or {}
        row += [_f(s.get(k)) for k in ("moves", "dwell", "tool_changes", "bit_changes", "total")]
    return row


def _total_row(report: JobReport, timed: bool) -> list:
    tt = report.totals
    row = ["total", "", "", "", "", tt["holes"], tt["steps"]]
    row += tt["hits_per_head"]
    row += [tt["bit_changes"], tt["bit_stops"], _f(tt["travel"])]
    if timed:
        s = tt.get("seconds") or {}
        row += [_f(s.get(k)) for k in ("moves", "dwell", "tool_changes", "bit_changes", "total")]
    return row


def report_table(report: JobReport) -> dict:
    """The report's table as ``{"columns": [...], "rows": [[...], ...]}`` (the passes, then the totals row)."""
    timed = any(p.seconds for p in report.passes)
    rows = [_row(p, timed) for p in report.passes] + [_total_row(report, timed)]
    return {"columns": _columns(report), "rows": [[str(c) for c in r] for r in rows]}


def _csv(report: JobReport) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    timed = any(p.seconds for p in report.passes)
    w.writerow(_columns(report))
    for p in report.passes:
        w.writerow(_row(p, timed))
    w.writerow(_total_row(report, timed))
    return buf.getvalue()


def _markdown(report: JobReport) -> str:
    timed = any(p.seconds for p in report.passes)
    cols = _columns(report)
    lines = ["# Job report", "", "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for p in report.passes:
        lines.append("| " + " | ".join(str(c) for c in _row(p, timed)) + " |")
    lines.append("| " + " | ".join(f"**{c}**" if str(c) else "" for c in _total_row(report, timed)) + " |")
    tt = report.totals
    lines += ["", "## Totals", ""]
    lines.append(f"- {tt['holes']} holes in {tt['steps']} steps, {tt['passes']} passes, travel {tt['travel']:.3f} mm")
    if tt.get("single_head_travel") is not None:
        lines.append(
            f"- one head: {tt['single_head_steps']} steps, travel {tt['single_head_travel']:.3f} mm;"
            f" step gain {tt['step_gain']:.3f}" + (f", gain (Eq. 5) {tt['gain']:.4f}" if tt.get("gain") else "")
        )
    s = tt.get("seconds")
    if s:
        lines.append(
            f"- {s['total']:.1f} s: moves {s['moves']:.1f} s, drilling (dwell) {s['dwell']:.1f} s,"
            f" tool changes {s['tool_changes']:.1f} s, bit changes {s['bit_changes']:.1f} s"
            + (f"; one head {s['single_head']:.1f} s (time gain {s['time_gain']:.3f})" if "single_head" in s else "")
        )
    if tt["bit_changes"]:
        lines.append(
            f"- bit changes: {tt['bit_changes']} in {tt['bit_stops']} stops; synchronised {tt['bit_synchronised']}"
            f" / {tt['bit_changes']} ({100 * tt['synchronised_share']:.0f} %)"
        )
        for r, hits in enumerate(report.hits_per_bit):
            lines.append(f"- head {r}: hits per bit {' '.join(map(str, hits))}")
    if report.notes:
        lines += ["", "## Guessed, merged, mapped", ""] + [f"- {n}" for n in report.notes]
    if report.why:
        lines += ["", "## Why the gain is what it is", ""] + [f"- {w}" for w in report.why]
    return "\n".join(lines) + "\n"


def render_report(job, target) -> list[tuple]:
    """The job report output: the plan's report (:func:`coverplan.io.write.outputs.write_outputs` gives a plan
    without one its report first)."""
    if job.plan.report is None:
        raise ValueError("the plan has no job report to write (plan it with SolveParams(report=True))")
    return [(target, report_text(job.plan.report, target.suffix.lower().lstrip(".")).encode())]
