"""Several drill files of one job as one point set: one plan, one set of programs.

KiCad, Altium and Eagle write plated and non-plated holes in separate files; the shop drills them in
one set-up.  :func:`combine` joins point sets in the order given: the points of file ``k`` are the
indices ``first .. stop - 1`` of the result (``meta["files"][k]``), in that file's own order.

Tool passes (``SolveParams.tools = "passes"``):

* by default each file is its own group of passes, in the order the files are given, smallest drill
  first within a file (every tool keeps a ``group``: its file's index, which
  :func:`coverplan.planner.run.tool_passes` orders by first);
* with ``merge_files`` the tools of equal diameter (within :data:`SAME_DIAMETER_MM`) of all files are
  one tool and one pass, smallest first across the files (tools without a diameter stay their file's
  own).

:func:`coverplan.io.read_points` of a list of paths reads the files (each in its own units, all in mm
after) and combines them; an Excellon ``units`` override that contradicts the units a file states is
refused there (with one file the override simply wins).  :func:`coverplan.io.read.recorded.read_as_recorded`
reads them again as a plan's ``input`` block records (for ``coverplan verify``).

Drilled slots (a point set's ``slots``: each the indices of its hits) follow their points: the slots
of file ``k`` are offset by its ``first``.
"""

from __future__ import annotations

import os

import numpy as np

from coverplan.checks import flag
from coverplan.exceptions import InputError
from coverplan.io.read.pointset import PointSet, checked_point_set
from coverplan.io.read.transform import Transform

__all__ = [
    "SAME_DIAMETER_MM",
    "combine",
    "file_reports",
    "input_record",
    "files_summary",
]

#: Drill diameters closer than this (mm) are one size for ``merge_files``.
SAME_DIAMETER_MM = 1e-3

#: The reader's facts about a file that the plan's ``files`` entry keeps.
_FILE_KEYS = ("units", "number_format", "zeros", "units_source", "slots", "generator")


def _plain(v):
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating,)):
        return float(v)
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v


def combine(point_sets, *, merge_files: bool = False) -> PointSet:
    """One point set of several, in the order given.

    Parameters
    ----------
    point_sets
        :class:`PointSet` objects (e.g. one per drill file).  One alone is returned as it is.
    merge_files
        One tool (and pass) per drill diameter across the files, instead of each file its own
        group of tools.

    Returns
    -------
    PointSet
        The points file by file; ``tools`` with ``group`` (the file's index; without
        ``merge_files``) and ``file`` (its path); ``meta["files"]``: per file ``path``,
        ``format``, the reader's units, number format and zeros, ``points``, ``first`` and
        ``stop`` (its points are ``first .. stop - 1``), ``tools`` (their names);
        ``meta["merge_files"]``.  A panel of the result (:func:`~coverplan.io.read.panel.panelise`)
        adds per file ``ranges``, its points in every copy.
    """
    if isinstance(point_sets, PointSet) or not isinstance(point_sets, (list, tuple)):
        raise InputError(f"combine takes a list of PointSets, got {type(point_sets).__name__}")
    merge_files = flag("merge_files", merge_files)
    sets = list(point_sets)
    if not sets:
        raise InputError("no input files")
    for k, s in enumerate(sets):
        if not isinstance(s, PointSet):
            raise InputError(f"combine takes PointSets, got {type(s).__name__}")
        sets[k] = s = checked_point_set(s, f"point set {k + 1}")
        if (s.meta or {}).get("transform") is not None:
            raise InputError(f"{s.source}: transformed already; combine the files first, then transform")
        if (s.meta or {}).get("files"):
            raise InputError(f"{s.source}: combined already")
    if len(sets) == 1:
        return sets[0]
    tools: list[dict] = []
    tool_parts, files, slots = [], [], []
    first = 0
    by_size: dict[int, int] = {}
    for k, s in enumerate(sets):
        stools = s.tools or [{"index": 0, "name": "T01", "diameter": None, "plated": None}]
        remap = np.empty(len(stools), dtype=np.int64)
        for j, t in enumerate(stools):
            d = t.get("diameter")
            key = None if (not merge_files or d is None) else int(round(float(d) / SAME_DIAMETER_MM))
            if key is not None and key in by_size:
                m = tools[by_size[key]]
                if m.get("plated") != t.get("plated"):
                    m["plated"] = None
                m["files"].append(k)
                remap[j] = by_size[key]
                continue
            new = dict(t, index=len(tools), file=str(s.source))
            if merge_files:
                new["files"] = [k]
            else:
                new["group"] = k
            if key is not None:
                by_size[key] = len(tools)
            remap[j] = len(tools)
            tools.append(new)
        n = len(s)
        tool_parts.append(remap[np.asarray(s.tool, dtype=np.int64)] if n else np.zeros(0, dtype=np.int64))
        meta = s.meta or {}
        entry = {"path": str(s.source), "format": s.fmt, "points": n, "first": first, "stop": first + n}
        entry.update({key: _plain(meta[key]) for key in _FILE_KEYS if meta.get(key) is not None})
        entry["tools"] = [str(t.get("name", "")) for t in stools]
        entry["report"] = {key: meta.get(key) for key in ("guessed", "doubt", "copy", "warnings") if meta.get(key)}
        files.append(entry)
        slots += [[first + int(i) for i in sl] for sl in (s.slots or [])]
        first += n
    dwell = None
    if any(s.dwell is not None for s in sets):
        dwell = np.concatenate(
            [np.zeros(len(s)) if s.dwell is None else np.asarray(s.dwell, dtype=np.float64) for s in sets]
        )
    fmts = {s.fmt for s in sets}
    units = {(s.meta or {}).get("units") for s in sets}
    meta = {
        "files": files,
        "merge_files": bool(merge_files),
        "units": units.pop() if len(units) == 1 else "mixed",
        "slots": int(sum(int((s.meta or {}).get("slots") or 0) for s in sets)),
    }
    for key in ("slot_cusp", "skip_routes"):  # how the files' slots were read: one option for all of them
        given = {(s.meta or {}).get(key) for s in sets} - {None}
        if len(given) == 1:
            meta[key] = given.pop()
    return PointSet(
        xy=np.ascontiguousarray(np.concatenate([np.asarray(s.xy, dtype=np.float64).reshape(-1, 2) for s in sets])),
        tool=np.concatenate(tool_parts),
        tools=tools,
        dwell=dwell,
        source=" + ".join(str(s.source) for s in sets),
        fmt=fmts.pop() if len(fmts) == 1 else "mixed",
        meta=meta,
        slots=slots,
    )


def file_reports(ps) -> list[tuple[str, dict]]:
    """``(source, meta)`` of each file read, for what the reader says on stderr (guesses, doubts, warnings)."""
    meta = ps.meta or {}
    if not meta.get("files"):
        return [(ps.source, meta)]
    return [(f["path"], dict(f.get("report") or {}, slots=f.get("slots"))) for f in meta["files"]]


def input_record(ps) -> dict:
    """What the plan's ``input`` block records beyond the reader's scalars: ``files``, ``transform``."""
    meta = ps.meta or {}
    out = {}
    if meta.get("files"):
        out["files"] = [{k: v for k, v in f.items() if k != "report"} for f in meta["files"]]
        out["merge_files"] = bool(meta.get("merge_files"))
    if meta.get("transform") is not None:
        out["transform"] = meta["transform"]
    return out


def files_summary(inp: dict, pass_tools=None) -> list[tuple[str, str]]:
    """Rows for the summary: the files and how their tools were grouped into passes, the transform."""
    rows = []
    files = inp.get("files") if isinstance(inp, dict) else None
    if files:
        names = ", ".join(f"{os.path.basename(str(f.get('path')))} ({f.get('points')})" for f in files)
        how = (
            "equal drill sizes merged across the files, smallest first"
            if inp.get("merge_files")
            else "each file its own tool passes, in this order"
        )
        rows.append(("files", f"{names}: {how}"))
    rec = inp.get("transform") if isinstance(inp, dict) else None
    if rec is not None:
        rows.append(("transform", Transform.from_dict(rec).describe()))
    return rows
