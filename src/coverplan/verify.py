"""Reading an input as a plan recorded it, and checking the plan against it (``coverplan verify``).

:func:`input_block` is what a plan records of its input (what the reader
reported and the options it was read with, the files of a plan of several
and the registration transform); :func:`read_as_recorded` reads the input
again the same way; :func:`verify_plan` checks a plan file against
its input: every rule of the contract, optionally under another spacing rule
and on a machine's kinematics in continuous time.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

from coverplan import choices
from coverplan.choices import INPUT_FORMATS
from coverplan.exceptions import InputError
from coverplan.io import read_points
from coverplan.io.read.combine import combine, input_record
from coverplan.io.read.panel import panel_of
from coverplan.io.read.transform import apply_transform, transform_of
from coverplan.machine import Machine
from coverplan.plan import Plan, check_plan, read_plan_json

__all__ = ["READ_OPTIONS", "Verdict", "input_block", "read_as_recorded", "read_input", "read_recorded", "verify_plan"]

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
        return _as_planned(ps, panel, inp)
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


@dataclass
class Verdict:
    """What :func:`verify_plan` found: the problems (empty: the plan holds), the plan, the motion checked on."""

    problems: list[str]
    plan: Plan | None = None
    motion: str | None = None
    points: object = field(default=None, repr=False)


def verify_plan(input_path, plan_path, *, read: dict | None = None, kinematics=None, spacing=None) -> Verdict:
    """Check the plan file ``plan_path`` against its input ``input_path`` (a path, or a list of them).

    The input is read as the plan says it was read (its recorded read
    options, files, panel and transform) unless ``read`` gives options.  With ``spacing`` the
    plan must hold as written and under that rule too; with ``kinematics``
    (a :class:`~coverplan.kinematics.MachineSpec`, a TOML path or a preset
    name) its motion is also proven safe in continuous time under both
    policies.  InputError when the plan file is not a plan at all or the
    input cannot be read.
    """
    raw = read_plan_json(plan_path)  # checked as written, not as re-read into a Plan
    ps = read_as_recorded(input_path, raw, read or {})
    problems = check_plan(ps.xy, raw)
    if not problems and (ps.slots or ps.fmt == "excellon"):  # a points CSV does not know the slots
        from coverplan.order.slots import slot_block_problems

        problems = slot_block_problems(ps.slots, raw.get("slots"))
    m = raw.get("machine")
    if not problems and spacing is not None and m.get("spacing", "gantry") != spacing:
        problems = [
            f"--spacing {spacing}: {msg}" for msg in check_plan(ps.xy, dict(raw, machine=dict(m, spacing=spacing)))
        ]
    if problems:
        return Verdict(problems, points=ps)
    p = Plan.from_dict(raw)
    if spacing is not None:
        p.machine = Machine(p.machine.heads, p.machine.delta, p.machine.s_min, spacing=spacing)
    motion = None
    if kinematics is not None:
        from coverplan.kinematics import check_motion, resolve_machine_spec

        spec = resolve_machine_spec(kinematics)
        for policy in ("synchronous", "overlapped"):
            problems += [
                f"{policy}: {msg}"
                for msg in check_motion(
                    p, spec, policy=policy, points=ps.xy, dwell=ps.dwell, tool=ps.tool, tools=ps.tools
                )
            ]
        motion = spec.name or str(kinematics)
    return Verdict(problems, p, motion, ps)
