"""One Excellon program per head: :func:`write_excellon_heads` writes ``head0.drl``, ``head1.drl``, ...

For each head its holes in processing order, with the input's tools (``M48``
header with ``T``-codes and diameters, ``METRIC``, coordinates with a decimal
point so no number format is needed, a tool change whenever the tool
changes).  A comment block names the head, the machine and the plan.  A
drilled slot is written as its hits, in the plan's drilling order, after a
``; slot: ...`` comment (so the program drills exactly the planned hits).  With
K = 1 the single file is the input drill file reordered along the planned
tour, usable on any single-spindle machine.  :func:`tool_codes` (the
T-numbers) is shared with the G-code writer.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np

from coverplan.exceptions import InputError
from coverplan.io.read.pointset import PointSet
from coverplan.io.write.files import NAME_MAX, atomic_write, check_target
from coverplan.plan import Plan

__all__ = ["excellon_head_text", "tool_codes", "write_excellon_heads"]

_TNUM = re.compile(r"^T(\d{1,3})$", re.IGNORECASE)


def _points_xy(points) -> np.ndarray:
    """Coordinates of a PointSet or an (N, 2) array."""
    xy = points.xy if isinstance(points, PointSet) else points
    return np.asarray(xy, dtype=np.float64).reshape(-1, 2)


def _check_passes(plan: Plan, passes) -> np.ndarray | None:
    """Validate the optional pass index per step."""
    if passes is None:
        return None
    a = np.asarray(passes)
    if a.shape != (plan.n_steps,):
        raise InputError(f"passes must hold one pass index per step ({plan.n_steps}), got shape {a.shape}")
    if a.size and (not np.issubdtype(a.dtype, np.integer) or a.min() < 0):
        raise InputError("passes must be whole numbers >= 0")
    return a.astype(np.int64)


def _check_match(plan: Plan, points) -> None:
    n = _points_xy(points).shape[0]
    if n != plan.n_points:
        raise InputError(f"the plan is for {plan.n_points} points, the input has {n}")


def tool_codes(tools: list) -> list[int]:
    """Excellon tool numbers for a PointSet's tools.

    The input's own numbers (``"T03"`` -> 3) are kept when every tool has one
    and they are distinct and between 1 and 999; otherwise tools are numbered
    ``1 .. n`` in their order.

    Parameters
    ----------
    tools : list of dict
        :attr:`PointSet.tools`.

    Returns
    -------
    list of int
        The T-number of each tool.
    """
    nums = []
    for t in tools:
        m = _TNUM.match(str(t.get("name", "")))
        nums.append(int(m[1]) if m else None)
    if all(n is not None and 1 <= n <= 999 for n in nums) and len(set(nums)) == len(nums):
        return nums
    return list(range(1, len(tools) + 1))


def _num(v: float, decimals: int = 4) -> str:
    """A number with an explicit decimal point (so no number format is needed)."""
    s = f"{v:.{decimals}f}"
    if s.startswith("-") and float(s) == 0.0:
        s = s[1:]
    return s


def excellon_head_text(plan: Plan, ps: PointSet, head: int, *, passes=None, machine_name: str = "coverplan") -> str:
    """The Excellon program of one head.

    Parameters
    ----------
    plan : Plan
        The plan.
    ps : PointSet
        The planned points with their tools.
    head : int
        Head index, 0 = leftmost.
    passes : array_like of int, optional
        ``(T,)`` pass index per step; a comment marks each new pass.
    machine_name : str
        Name of the machine for the header comment.

    Returns
    -------
    str
        The file's text (``M48`` header, body, ``M30``).
    """
    k = plan.machine.heads
    if not 0 <= head < k:
        raise InputError(f"head {head} does not exist (K = {k})")
    pa = _check_passes(plan, passes)
    col = plan.steps[:, head]
    sel = np.flatnonzero(col >= 0)
    pts = col[sel]
    xy = _points_xy(ps)
    tool_of = np.asarray(ps.tool, dtype=np.int64)
    codes = tool_codes(ps.tools)
    used = list(dict.fromkeys(tool_of[pts].tolist()))
    m = plan.machine
    met = plan.metrics
    head_xy = plan.positions[:, 2 * head : 2 * head + 2]
    own = float(np.abs(np.diff(head_xy[sel], axis=0)).max(axis=1).sum()) if sel.size > 1 else 0.0
    safe_name = re.sub(r"[\r\n]+", " ", str(machine_name))
    lines = [
        "M48",
        f"; coverplan drill program for head {head} of {k} (head 0 is the leftmost)",
        f"; machine {safe_name}: K={k} heads, delta={m.delta:g} mm, s_min={m.s_min:g} mm",
        f"; plan: {plan.n_points} points, {plan.n_steps} steps, travel {float(met.travel):.3f} mm"
        + (
            f", single-head travel {float(met.single_robot_travel):.3f} mm"
            if met.single_robot_travel is not None
            else ""
        )
        + (f", gain {float(met.gain):.4f}" if met.gain is not None else ""),
        f"; this head: {int(pts.size)} holes in processing order, {len(used)} tools, {own:.3f} mm between its holes",
    ]
    files = [f.get("path") for f in (ps.meta or {}).get("files") or [] if isinstance(f, dict)]
    for name in files if files else [ps.source] if ps.source else []:  # several files: a line each
        lines.append("; input: " + re.sub(r"[\r\n]+", " ", os.path.basename(str(name))))
    lines += ["FMAT,2", "METRIC"]
    inst, inst_tool, inst_code = _bit_instances(plan, head, sel, tool_of[pts], codes)
    last_plated = None
    for j in sorted(range(len(inst_tool)), key=lambda j: inst_code[j]):
        i = inst_tool[j]
        t = ps.tools[i]
        plated = t.get("plated")
        if plated is not None and plated != last_plated:  # gerbonara / Altium: the type holds until changed
            lines.append(";TYPE=PLATED" if plated else ";TYPE=NON_PLATED")
            last_plated = plated
        dia = t.get("diameter")
        if dia is None or not math.isfinite(float(dia)):
            lines.append(f"; T{inst_code[j]:02d} ({t.get('name')}): diameter unknown in the input")
            dia = 0.0
        if inst_code[j] != codes[i]:
            nth = sum(1 for q in range(j + 1) if inst_tool[q] == i)
            lim = t.get("max_hits")
            lines.append(
                f"; T{inst_code[j]:02d}: bit {nth} of {t.get('name')} ({float(dia):.3f} mm)"
                + (f", at most {int(lim)} hits" if lim else "")
            )
        feed, speed = t.get("feed"), t.get("speed")
        words = ""
        if feed is not None or speed is not None:  # the tool map's: plunge feed and spindle speed
            lines.append(
                f"; T{inst_code[j]:02d}:"
                + (f" feed {float(feed):g} mm/min (F)" if feed is not None else "")
                + (f" speed {float(speed):g} rpm (S, in thousands)" if speed is not None else "")
            )
            words = (f"F{_num(float(feed), 3)}" if feed is not None else "") + (
                f"S{_num(float(speed) / 1000.0, 3)}" if speed is not None else ""
            )
        lines.append(f"T{inst_code[j]:02d}C{_num(float(dia), 4)}{words}")
    lines += ["%", "G90", "G05"]
    cur = None
    started: set = set()  # the bits this head has drilled with so far
    cur_pass = None
    run_start = {}  # this head's slots: first hit in drilling order -> (hits, last hit)
    t_of = np.full(xy.shape[0], -1, dtype=np.int64)
    t_of[pts] = sel
    for sl in plan.slots or []:
        if t_of[sl[0]] >= 0:
            a, b = (sl[0], sl[-1]) if t_of[sl[0]] < t_of[sl[-1]] else (sl[-1], sl[0])
            run_start[int(a)] = (len(sl), int(b))
    for h, (s, p) in enumerate(zip(sel.tolist(), pts.tolist(), strict=True)):
        if pa is not None and pa[s] != cur_pass:
            cur_pass = int(pa[s])
            lines.append(f"; pass {cur_pass}")
        if inst[h] != cur:
            if inst[h] not in started and inst_tool[inst[h]] in {inst_tool[j] for j in started}:
                lines.append("; fresh bit: the last one reached its hit limit")
            lines.append(f"T{inst_code[inst[h]]:02d}")
            cur = inst[h]
            started.add(cur)
        if p in run_start:
            m_hits, last = run_start[p]
            lines.append(
                f"; slot: {m_hits} hits from X{_num(xy[p, 0])}Y{_num(xy[p, 1])} to X{_num(xy[last, 0])}Y{_num(xy[last, 1])}"
            )
        lines.append(f"X{_num(xy[p, 0])}Y{_num(xy[p, 1])}")
    lines.append("M30")
    return "\n".join(lines) + "\n"


def _bit_instances(plan: Plan, head: int, sel: np.ndarray, hole_tool: np.ndarray, codes: list[int]):
    """The bits a head uses: ``(bit of each hole, tool of each bit, T-number of each bit)``.

    Without bit changes for the head, a bit is a tool with the tool's own
    number; with them, every fresh bit (a tool's first hole, or a change of
    ``plan.bit_changes`` before the hole's step) gets the next number 1, 2, ...,
    and a return to a tool takes up its bit again under the same number.
    """
    changes = sorted(int(t) for r, t in (plan.bit_changes or []) if int(r) == head)
    if not changes:
        tools = list(dict.fromkeys(int(t) for t in hole_tool.tolist()))
        index = {t: j for j, t in enumerate(tools)}
        return [index[int(t)] for t in hole_tool.tolist()], tools, [codes[t] for t in tools]
    inst: list[int] = []
    inst_tool: list[int] = []
    bit_of: dict[int, int] = {}  # tool -> the head's bit of it now
    ci = 0
    for s, t in zip(sel.tolist(), hole_tool.tolist(), strict=True):
        fresh = False
        while ci < len(changes) and changes[ci] <= s:
            fresh = True
            ci += 1
        if fresh or int(t) not in bit_of:
            bit_of[int(t)] = len(inst_tool)
            inst_tool.append(int(t))
        inst.append(bit_of[int(t)])
    return inst, inst_tool, list(range(1, len(inst_tool) + 1))


def write_excellon_heads(
    dirpath, plan: Plan, ps: PointSet, *, passes=None, machine_name: str = "coverplan"
) -> list[Path]:
    """Write one Excellon drill file per head, ``head0.drl`` ... ``head{K-1}.drl``.

    Each file holds the head's holes in processing order with the input's
    tools: an ``M48`` header defining the tools it uses (``TnnC<diameter>``,
    ``;TYPE=PLATED`` / ``;TYPE=NON_PLATED`` where known), ``METRIC``,
    coordinates in mm with a decimal point, and a tool change whenever the
    tool changes.  A comment block names the head, the machine (K, delta,
    s_min) and the plan (steps, travel).

    Parameters
    ----------
    dirpath : str or os.PathLike
        Directory; created (with parents) if missing.
    plan : Plan
        The plan.
    ps : PointSet
        The planned points with their tools (same order as planned).
    passes : array_like of int, optional
        ``(T,)`` pass index per step; each new pass is marked by a comment.
    machine_name : str
        Machine name for the header comment.

    Returns
    -------
    list of pathlib.Path
        The files written, head 0 first.

    Raises
    ------
    InputError
        If the plan does not fit the points, or the directory cannot be
        created or written.
    """
    _check_match(plan, ps)
    d = Path(os.fspath(dirpath))
    if d.exists() and not d.is_dir():
        raise InputError(f"cannot write Excellon files into {d}: it is not a directory")
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"cannot create directory {d}: {e.strerror or e}") from None
    texts = [
        excellon_head_text(plan, ps, r, passes=passes, machine_name=machine_name) for r in range(plan.machine.heads)
    ]
    out = []
    for r, text in enumerate(texts):
        p = d / f"head{r}.drl"
        atomic_write(p, text)
        out.append(p)
    return out


def head_targets(folder: Path, heads: int, options: dict) -> dict:
    """The files of the per-head Excellon output (:data:`coverplan.choices.OUTPUTS`), checked: head0.drl, ..."""
    if len(os.fsencode(folder.name)) > NAME_MAX:  # before the file system is asked about it
        raise InputError(
            f"{folder}: the folder name is too long ({len(os.fsencode(folder.name))} bytes of at most {NAME_MAX})"
        )
    if os.path.exists(folder) and not folder.is_dir():
        raise InputError(f"{folder}: exists and is not a folder (for the heads' Excellon programs)")
    files = [folder / f"head{r}.drl" for r in range(heads)]
    for f in files:
        check_target(f, "head program", force=options["force"], folder_may_be_missing=True)
    return {"excellon": files}


def render_heads(job, files) -> list[tuple]:
    """The per-head Excellon output: one program a head, with the points' tools."""
    plan, points = job.plan, job.points
    if not isinstance(points, PointSet):
        raise InputError("the heads' Excellon programs need the points with their tools (a PointSet)")
    _check_match(plan, points)
    return [
        (f, excellon_head_text(plan, points, r, passes=job.step_pass, machine_name=job.machine_name).encode())
        for r, f in enumerate(files)
    ]
