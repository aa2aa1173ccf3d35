"""Checking a plan against its input (``coverplan verify``).

:func:`verify_plan` reads the input again as the plan recorded it
(:func:`coverplan.io.read.recorded.read_as_recorded`) and checks the plan
against it: every rule of the contract, optionally under another spacing rule
and on a machine's kinematics in continuous time.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from coverplan.io.read.recorded import read_as_recorded
from coverplan.kinematics import check_motion, resolve_machine_spec
from coverplan.machine import Machine
from coverplan.plan import Plan, check_plan, read_plan_json

__all__ = ["Verdict", "verify_plan"]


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
    known = ps.slots or ps.fmt == "excellon"  # a points CSV does not know the slots
    problems = check_plan(ps.xy, raw, slots=ps.slots if known else None)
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
