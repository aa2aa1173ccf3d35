"""Bit life: when each head's bit is replaced, changes shared between heads.

A bit is good for a number of hits (its tool's ``"max_hits"``).  Every head
starts each tool on a fresh bit (not listed); a head that returns to a tool
it drilled before (``--tools merge``: the tools of one pass interleave) goes
on with its bit of that tool where it left off, so a bit is changed only when
its limit is reached.  :func:`bit_changes` walks the steps and counts each
head's hits on its bit of each tool; the rule that keeps the heads' changes
together:

*when some head's next hit, at step t, would exceed its bit's limit, the
machine stops at step t and every head whose bit has used at least*
``share`` *(default 0.5) of its life -- and that still works this tool after
step t -- gets a fresh bit there too.*

So no bit ever exceeds its limit, and heads whose counts are close (a K-head
split keeps them close: each busy step adds one hit to every busy head)
change at one stop instead of K.  A change ``(r, t)`` means head r gets a
fresh bit before it works step t (whether or not it is busy at t).  A stop is
*synchronised* when every head still working the tool after it changes at
it; :func:`bit_change_summary` counts the changes of such stops.

Counts only (numpy, nothing else of coverplan): the kinematic model counts
the stops (:func:`coverplan.kinematics.bit_stop_seconds`), the planner records
the changes of its finished plan (:func:`coverplan.planner.stages.bits_stage`).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "bit_changes",
    "bit_change_matrix",
    "bit_change_summary",
    "hits_per_bit",
    "limit_bit_changes",
    "plan_bit_changes",
    "tool_limits",
]

#: Default share of a bit's life from which a head joins another head's change.
SHARE = 0.5


def tool_limits(tools, n_tools: int | None = None) -> np.ndarray:
    """(n,) hit limit per tool index from ``PointSet.tools`` (``"max_hits"``; 0 = no limit)."""
    n = len(tools or []) if n_tools is None else int(n_tools)
    out = np.zeros(max(n, 0), dtype=np.int64)
    for t in tools or []:
        i = int(t.get("index", 0))
        if 0 <= i < out.size and t.get("max_hits"):
            out[i] = int(t["max_hits"])
    return out


def _next_tool(steps: np.ndarray, tool: np.ndarray) -> np.ndarray:
    """(T, K): the tool of head r's next busy step at or after t (-1: none)."""
    t_n, k = steps.shape
    out = np.full((t_n + 1, k), -1, dtype=np.int64)
    for t in range(t_n - 1, -1, -1):
        row = steps[t]
        out[t] = np.where(row >= 0, tool[np.where(row >= 0, row, 0)], out[t + 1])
    return out[:t_n]


def bit_changes(steps, tool, limits, *, share: float = SHARE) -> list[tuple[int, int]]:
    """The bit changes ``[(head, step), ...]`` of a plan, in step order (heads ascending).

    Parameters
    ----------
    steps
        (T, K) point of head r at step t, or -1.
    tool
        (N,) tool index of each point.
    limits
        (n_tools,) hit limit per tool (0 or less: no limit); see :func:`tool_limits`.
    share
        A head joins another's change when its bit has used at least this
        share of its life (1.0: only the heads that must change).
    """
    steps = np.asarray(steps, dtype=np.int64)
    if steps.ndim != 2 or steps.size == 0:
        return []
    tool = np.asarray(tool, dtype=np.int64)
    limits = np.asarray(limits, dtype=np.int64)
    if not (limits > 0).any():
        return []
    t_n, k = steps.shape
    nxt = _next_tool(steps, tool)
    n_tools = max(int(limits.size), int(tool.max(initial=-1)) + 1)
    lim_of = np.zeros(n_tools, dtype=np.int64)
    lim_of[: limits.size] = limits
    count = np.zeros((k, n_tools), dtype=np.int64)  # hits on head r's bit of each tool: kept while it drills others
    cur = np.full(k, -1, dtype=np.int64)
    out: list[tuple[int, int]] = []
    for t in range(t_n):
        row = steps[t]
        busy = np.flatnonzero(row >= 0)
        for r in busy:
            cur[r] = tool[row[r]]
        must = [int(r) for r in busy if lim_of[cur[r]] > 0 and count[r, cur[r]] + 1 > lim_of[cur[r]]]
        if must:
            changed = set(must)
            for r in range(k):
                if r in changed or cur[r] < 0 or lim_of[cur[r]] <= 0 or nxt[t, r] != cur[r]:
                    continue
                if count[r, cur[r]] >= share * lim_of[cur[r]]:
                    changed.add(r)
            for r in sorted(changed):
                out.append((r, t))
                count[r, cur[r]] = 0
        count[busy, cur[busy]] += 1
    return out


def bit_change_matrix(shape, changes) -> np.ndarray:
    """(T, K) bool: True where head r gets a fresh bit before step t."""
    m = np.zeros(shape, dtype=bool)
    for r, t in changes:
        m[int(t), int(r)] = True
    return m


def hits_per_bit(steps, tool, changes) -> list[list[int]]:
    """Per head, the hits of each bit it used, in the order of their first hit.

    A head's bit of a tool goes on where it left off when the head returns to the tool; a listed change
    ``(r, t)`` gives head r a fresh bit of the tool of its next hit at or after step t.
    """
    steps = np.asarray(steps, dtype=np.int64)
    tool = np.asarray(tool, dtype=np.int64)
    k = steps.shape[1] if steps.ndim == 2 else 0
    ch = bit_change_matrix(steps.shape, changes)
    out: list[list[int]] = [[] for _ in range(k)]
    for r in range(k):
        bit_of: dict[int, int] = {}  # tool -> index in out[r] of the head's bit of that tool
        fresh = False
        for t in range(steps.shape[0]):
            fresh = fresh or bool(ch[t, r])
            p = steps[t, r]
            if p < 0:
                continue
            tl = int(tool[p])
            if fresh or tl not in bit_of:
                bit_of[tl] = len(out[r])
                out[r].append(0)
                fresh = False
            out[r][bit_of[tl]] += 1
    return out


def bit_change_summary(steps, tool, changes) -> dict:
    """``changes``, ``stops`` (steps with a change), ``synchronised`` (changes at stops every working head shares)."""
    steps = np.asarray(steps, dtype=np.int64)
    tool = np.asarray(tool, dtype=np.int64)
    if not changes:
        return {"changes": 0, "stops": 0, "synchronised": 0}
    nxt = _next_tool(steps, tool)
    by_step: dict[int, set] = {}
    for r, t in changes:
        by_step.setdefault(int(t), set()).add(int(r))
    sync = 0
    for t, heads in by_step.items():
        row = steps[t]
        busy = row[row >= 0]
        tl = int(tool[busy[0]]) if busy.size else -1
        working = {r for r in range(steps.shape[1]) if nxt[t, r] == tl and tl >= 0}
        if working <= heads:
            sync += len(heads)
    return {"changes": len(changes), "stops": len(by_step), "synchronised": sync}


def plan_bit_changes(plan, tool, tools) -> list[tuple[int, int]]:
    """The plan's own ``bit_changes`` where it has them, else those of the tools' hit limits."""
    own = getattr(plan, "bit_changes", None)
    if own is not None:
        return [(int(r), int(t)) for r, t in own]
    return limit_bit_changes(plan.steps, tool, tools)


def limit_bit_changes(steps, tool, tools) -> list[tuple[int, int]]:
    """The bit changes of the steps under the hit limits of ``tools`` (``PointSet.tools``; none: ``[]``)."""
    if not tools or not any(t.get("max_hits") for t in tools):
        return []
    tool = np.asarray(tool, dtype=np.int64)
    return bit_changes(steps, tool, tool_limits(tools, max(len(tools), int(np.max(tool, initial=-1)) + 1)))
