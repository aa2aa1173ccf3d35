"""The input of a plan: what its ``input`` block records, and the input read again as it records.

:func:`read_input` reads the files of ``coverplan plan`` (read options, panel, registration);
:func:`input_block` is what a plan records of them (what the reader reported and the options it was read
with, the files of a plan of several and the registration transform); :func:`read_as_recorded` reads the
input again the same way, as ``coverplan verify`` does.
"""

from __future__ import annotations

import os

from coverplan import choices
from coverplan.choices import INPUT_FORMATS
from coverplan.exceptions import InputError
from coverplan.io.read.combine import combine, input_record
from coverplan.io.read.panel import panel_of
from coverplan.io.read.points import distinct_files, read_points
from coverplan.io.read.transform import apply_transform, transform_of

__all__ = ["READ_OPTIONS", "input_block", "read_as_recorded", "read_input", "read_recorded"]

#: The read options of :func:`coverplan.read_points` a plan records (and the CLI offers).
READ_OPTIONS = tuple(choices.READ_OPTIONS)

#: What a reader says that the plan does not record: the units a file states serve only to refuse a
#: ``units`` override that contradicts one of several files (the plan keeps ``units`` and ``units_source``).
_NOT_RECORDED = ("units_stated",)


def read_input(path, read: dict, panel: dict | None = None, *, limits=None, merge_files=False, transform=None):
    """The points of ``path`` read with ``read`` (:data:`READ_OPTIONS`), stepped into ``panel``, then registered.

    ``path`` may be a list of files (one point set, :func:`coverplan.io.read.combine.combine`; ``merge_files``:
    one pass per drill size across them); ``transform`` (a :class:`~coverplan.io.read.transform.Transform`)
    maps the points, the panel included, to machine coordinates.
    """
    ps = read_points(path, limits=limits, merge_files=merge_files, **read)
    if panel and panel.get("panel"):
        ps = panel_of(ps, panel["panel"], panel.get("pitch"), panel.get("gap"))
    return apply_transform(ps, transform)


def input_block(ps, path, read: dict, panel: dict, tools: str) -> dict:
    """The plan's ``input`` block: what the reader reported, and the options it was read with (as verify reads them)."""
    meta = {
        f"read_{k}" if k in ("scale", "fit", "offset") else k: v
        for k, v in (ps.meta or {}).items()
        if isinstance(v, (int, float, str, bool)) and k not in _NOT_RECORDED
    }
    read_as = ps.meta or {}  # what the reader used (detected or given), so that verify reads it the same
    meta.update(
        {
            "path": " ".join(map(str, path)) if isinstance(path, (list, tuple)) else str(path),
            "format": ps.fmt,
            "scale": read["scale"],
            "fit": read["fit"],
            "units": read_as.get("units", read["units"]),
            "number_format": read_as.get("number_format", read["number_format"]),
            "zeros": read_as.get("zeros", read["zeros"]),
            **panel,
            "tools": tools,
        }
    )
    if read_as.get("left_out"):  # what --skip-routes left out, one line each
        meta["left_out"] = list(read_as["left_out"])
    meta.update(input_record(ps))  # several files: each with its points; the registration transform
    return meta


def read_as_recorded(path, raw: dict, given: dict):
    """The points of ``path`` read as the plan ``raw`` says its input was read; ``given`` read options win.

    ``path`` may be a list: a plan of several files takes them all, in the plan's order (each read as
    its ``input.files`` entry says); a recorded registration transform is applied again.
    """
    inp = raw.get("input") if isinstance(raw.get("input"), dict) else {}
    paths = list(path) if isinstance(path, (list, tuple)) else [path]

    def rec(key, kinds):  # a recorded read option, ignored when it is not of its kind
        v = inp.get(key)
        return v if isinstance(v, kinds) and not isinstance(v, bool) else None

    panel = {"panel": rec("panel", str), "pitch": rec("pitch", str), "gap": rec("gap", str)}
    if len(paths) > 1 or inp.get("files"):  # a plan of several files
        if given.get("fit") is not None:
            raise InputError("--fit scales each file on its own; a plan of several files takes --scale")
        ps = read_recorded(paths, inp, **{k: given.get(k) for k in READ_OPTIONS if k != "fit"})
        ps = _as_planned(ps, panel, inp)
        _check_file_ranges(ps, inp)
        return ps
    scale, fit = given.get("scale"), given.get("fit")
    if scale is None and fit is None:
        scale, fit = rec("scale", (int, float)), rec("fit", (int, float))
    rec_fmt = rec("format", str)
    read = {
        "fmt": given.get("fmt") or (rec_fmt if rec_fmt in INPUT_FORMATS else None),
        "scale": scale,
        "fit": fit,
        "units": given.get("units") or rec("units", str),
        "number_format": given.get("number_format") or rec("number_format", str),
        "zeros": given.get("zeros") or rec("zeros", str),
        "slot_cusp": given.get("slot_cusp") or rec("slot_cusp", (int, float)),
        "skip_routes": bool(given.get("skip_routes") or inp.get("skip_routes") is True),
    }
    return read_input(paths[0], read, panel, transform=transform_of(inp))


def _check_file_ranges(ps, inp: dict) -> None:
    """The points of each file, read again, are where the plan's ``input.files`` says (every copy of a panel).

    A file that now has other points than when it was planned is refused with one line, before any rule
    is checked against points that are not the plan's.
    """
    recorded = inp.get("files") if isinstance(inp.get("files"), list) else []
    read = (ps.meta or {}).get("files") or []
    for k, (r, f) in enumerate(zip(recorded, read, strict=False)):
        if not isinstance(r, dict):
            continue
        for key in ("points", "first", "stop", "ranges"):
            if key in r and r[key] != f.get(key):
                raise InputError(
                    f"{f.get('path')}: the plan records file {k + 1}'s {key} as {str(r[key])[:80]}, the file read"
                    f" again gives {str(f.get(key))[:80]}: not the input it was planned for"
                )


def _as_planned(ps, panel: dict, inp: dict):
    """``ps`` stepped into the recorded panel and mapped by the recorded transform (the plan's machine coordinates)."""
    if panel.get("panel"):
        ps = panel_of(ps, panel["panel"], panel.get("pitch"), panel.get("gap"))
    return apply_transform(ps, transform_of(inp))


def read_recorded(
    paths,
    inp: dict,
    *,
    fmt=None,
    scale=None,
    units=None,
    number_format=None,
    zeros=None,
    slot_cusp=None,
    skip_routes=False,
):
    """The files of a plan made of several, read again as its ``input.files`` record says (options given win)."""
    files = inp.get("files") if isinstance(inp.get("files"), list) else []
    paths = [os.fspath(p) for p in paths]
    distinct_files(paths)
    if files and len(files) != len(paths):
        raise InputError(f"the plan was made of {len(files)} files, {len(paths)} given")

    def rec(entry, key, kinds):
        v = entry.get(key) if isinstance(entry, dict) else None
        return v if isinstance(v, kinds) and not isinstance(v, bool) else None

    if scale is None:
        scale = rec(inp, "scale", (int, float))
    sets = []
    for k, p in enumerate(paths):
        e = files[k] if k < len(files) else {}
        rf = rec(e, "format", str)
        excellon = (fmt or rf) == "excellon"
        nf = rec(e, "number_format", (str, list))
        if isinstance(nf, list):
            nf = ".".join(str(int(x)) for x in nf) if len(nf) == 2 else None
        sets.append(
            read_points(
                p,
                fmt=fmt or (rf if rf in INPUT_FORMATS else None),
                scale=scale,
                units=units or (rec(e, "units", str) if excellon else None),
                number_format=number_format or (nf if excellon else None),
                zeros=zeros or (rec(e, "zeros", str) if excellon else None),
                slot_cusp=slot_cusp or rec(inp, "slot_cusp", (int, float)),
                skip_routes=bool(skip_routes or inp.get("skip_routes") is True),
            )
        )
    return combine(sets, merge_files=bool(inp.get("merge_files")))
