"""Bit life: no bit over its limit, changes shared between heads, counts recomputed naively."""

from __future__ import annotations

import numpy as np
import pytest

from coverplan.drill.bits import (
    bit_change_matrix,
    bit_change_summary,
    bit_changes,
    hits_per_bit,
    tool_limits,
)


def naive_hits(steps, tool, changes):
    """Per head, the hits of each bit, by walking the steps (an independent count)."""
    k = steps.shape[1]
    fresh = {(r, t) for r, t in changes}
    out = []
    for r in range(k):
        bits, cur, n = [], None, 0
        for t in range(steps.shape[0]):
            p = steps[t, r]
            new_tool = p >= 0 and tool[p] != cur
            if ((r, t) in fresh or new_tool) and n:
                bits.append(n)
                n = 0
            if p >= 0:
                cur = tool[p]
                n += 1
        if n:
            bits.append(n)
        out.append(bits)
    return out


def random_plan(seed, t=600, k=2, idle=0.05, tools=2):
    rng = np.random.default_rng(seed)
    steps = np.arange(t * k).reshape(t, k)
    steps = np.where(rng.random((t, k)) < idle, -1, steps)
    steps[np.all(steps < 0, axis=1), 0] = 0
    busy = steps >= 0
    steps[busy] = np.arange(busy.sum())
    n = int(busy.sum())
    tool = np.zeros(n, dtype=np.int64)
    cut = np.linspace(0, t, tools + 1).astype(int)
    for j in range(tools):
        rows = steps[cut[j] : cut[j + 1]]
        tool[rows[rows >= 0]] = j
    return steps, tool


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("k", [1, 2, 3])
def test_no_bit_exceeds_its_limit(seed, k):
    steps, tool = random_plan(seed, k=k, idle=0.1)
    limits = np.array([100, 70])
    ch = bit_changes(steps, tool, limits)
    hits = naive_hits(steps, tool, ch)
    assert hits == hits_per_bit(steps, tool, ch)
    # the bits of each head, tool by tool: none over its tool's limit
    for r in range(k):
        col = steps[:, r]
        rows = np.flatnonzero(col >= 0)
        fresh = bit_change_matrix(steps.shape, ch)[:, r]
        n, cur = 0, None
        for t in range(steps.shape[0]):
            if fresh[t]:
                n = 0
            if col[t] >= 0:
                if tool[col[t]] != cur:
                    cur, n = tool[col[t]], 0
                n += 1
                assert n <= limits[cur]
        assert rows.size == sum(hits[r])


def test_busy_heads_change_together():
    steps, tool = random_plan(3, t=2000, k=2, idle=0.01, tools=1)
    ch = bit_changes(steps, tool, np.array([500]))
    s = bit_change_summary(steps, tool, ch)
    assert s["changes"] >= 4 and s["synchronised"] == s["changes"] and s["stops"] * 2 == s["changes"]
    # only the heads that must change: more stops, none shared when the counts differ
    alone = bit_changes(steps, tool, np.array([500]), share=1.0)
    assert bit_change_summary(steps, tool, alone)["stops"] >= s["stops"]


def test_a_new_tool_starts_a_fresh_bit_unlisted():
    steps = np.array([[0, 1], [2, 3], [4, 5], [6, 7]])
    tool = np.array([0, 0, 0, 0, 1, 1, 1, 1])
    assert bit_changes(steps, tool, np.array([2, 2])) == []
    assert bit_changes(steps, tool, np.array([1, 0])) == [(0, 1), (1, 1)]


def test_no_limits_no_changes():
    steps, tool = random_plan(0)
    assert bit_changes(steps, tool, np.zeros(2, np.int64)) == []
    assert tool_limits([{"index": 0}, {"index": 1, "max_hits": 5}]).tolist() == [0, 5]
