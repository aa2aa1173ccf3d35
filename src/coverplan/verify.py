"""Reading an input as a plan recorded it, and checking the plan against it (``coverplan verify``).

:func:`input_block` is what a plan records of its input (what the reader
reported and the options it was read with); :func:`read_as_recorded` reads
the input again the same way; :func:`verify_plan` checks a plan file against
its input: every rule of the contract, optionally under another spacing rule
and on a machine's kinematics in continuous time.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .choices import INPUT_FORMATS
from .io import read_points
from .io.panel import panel_of
from .machine import Machine
from .plan import Plan, check_plan, read_plan_json

__all__ = ["READ_OPTIONS", "Verdict", "input_block", "read_as_recorded", "read_input", "verify_plan"]

#: The read options of :func:`coverplan.read_points` a plan records (and the CLI offers).
READ_OPTIONS = ("fmt", "scale", "fit", "units", "number_format", "zeros", "slot_cusp", "skip_routes")


def read_input(path, read: dict, panel: dict | None = None, *, limits=None):
    """The points of ``path`` read with ``read`` (:data:`READ_OPTIONS`), stepped into ``panel`` when it names one."""
    ps = read_points(path, limits=limits, **read)
    if panel and panel.get("panel"):
        ps = panel_of(ps, panel["panel"], panel.get("pitch"), panel.get("gap"))
    return ps


def input_block(ps, path, read: dict, panel: dict, tools: str) -> dict:
    """The plan's ``input`` block: what the reader reported, and the options it was read with (as verify reads them)."""
    meta = {
        f"read_{k}" if k in ("scale", "fit", "offset") else k: v
        for k, v in (ps.meta or {}).items()
        if isinstance(v, (int, float, str, bool))
    }
    read_as = ps.meta or {}  # what the reader used (detected or given), so that verify reads it the same
    meta.update(
        {
            "path": str(path),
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
    return meta


def read_as_recorded(path, raw: dict, given: dict):
    """The points of ``path`` read as the plan ``raw`` says its input was read; ``given`` read options win."""
    inp = raw.get("input") if isinstance(raw.get("input"), dict) else {}

    def rec(key, kinds):  # a recorded read option, ignored when it is not of its kind
        v = inp.get(key)
        return v if isinstance(v, kinds) and not isinstance(v, bool) else None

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
    panel = {"panel": rec("panel", str), "pitch": rec("pitch", str), "gap": rec("gap", str)}
    return read_input(path, read, panel)


@dataclass
class Verdict:
    """What :func:`verify_plan` found: the problems (empty: the plan holds), the plan, the motion checked on."""

    problems: list[str]
    plan: Plan | None = None
    motion: str | None = None
    points: object = field(default=None, repr=False)


def verify_plan(input_path, plan_path, *, read: dict | None = None, kinematics=None, spacing=None) -> Verdict:
    """Check the plan file ``plan_path`` against its input ``input_path``.

    The input is read as the plan says it was read (its recorded read
    options and panel) unless ``read`` gives options.  With ``spacing`` the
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
        from .order.slots import slot_block_problems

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
        p.machine = Machine(p.machine.robots, p.machine.delta, p.machine.s_min, spacing=spacing)
    motion = None
    if kinematics is not None:
        from .kinematics import check_motion, resolve_machine_spec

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
