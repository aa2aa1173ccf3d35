"""The bit stops of the joint search's time objective: every move priced exactly, the tables kept exact.

The oracle is the planner's own count, :func:`coverplan.kinematics.bit_stop_seconds` over
:func:`coverplan.drill.bits.bit_changes`, on the plan a move makes.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from coverplan import Machine, Plan
from coverplan.io import PointSet
from coverplan.kinematics import bit_stop_seconds, point_dwell, preset
from coverplan.kinematics.compiled import _kin_vector
from coverplan.order._search_kernels import _apply, _move_arrays, _propose, _scratch
from coverplan.order._stop_kernels import _stop_build, _stop_delta, _stop_scratch, _stop_span, _stop_update
from coverplan.order.idle import tuple_positions
from coverplan.order.search import _neighbour_table, _Search
from coverplan.split import split as split_points


def _case(kind: str, seed: int, k: int = 2, n: int = 160, hits=(3, 12)):
    """Points, a poor plan, each point's tool and pass, the tools' records (limits in ``hits``): ``kind``
    "passes" (one tool a pass, the passes one after the other), "merge" (one pass, tools mixed within steps) or
    "spread" (a tool in two passes: one group of all tools)."""
    rng = np.random.default_rng(seed)
    pts = np.column_stack([rng.uniform(0, 110 * k, n), rng.uniform(0, 60, n)])
    m = Machine(k)
    sp = split_points(pts, m, "greedy")
    steps = sp.tuples[rng.permutation(sp.tuples.shape[0])]
    t_n = steps.shape[0]
    tool = np.zeros(n, dtype=np.int64)
    passes = np.zeros(n, dtype=np.int64)
    if kind == "passes":
        for t, row in enumerate(steps):
            tool[row[row >= 0]] = 3 * t // t_n
        passes = tool.copy()
    elif kind == "merge":
        tool = rng.integers(0, 3, n).astype(np.int64)
    else:
        for t, row in enumerate(steps):
            passes[row[row >= 0]] = 2 * t // t_n
        tool = rng.integers(0, 2, n).astype(np.int64)
    tools = [{"index": i, "name": f"T{i + 1:02d}", "max_hits": int(h)} for i, h in enumerate(rng.integers(*hits, 3))]
    return pts, m, steps, tuple_positions(pts, steps, m.sep, m.window), tool, passes, tools


def _oracle(st, m, spec, pts, tool, tools) -> float:
    """The stop seconds of the search's plan as the planner counts them."""
    plan = Plan(m, pts.shape[0], st.plan[0][: st.T].copy(), st.plan[1][: st.T].copy())
    return bit_stop_seconds(plan, PointSet(xy=pts, tool=tool, tools=tools), spec)


def _tables(bits, T):
    return [np.array(a[:T]) for a in bits[5:]]


@pytest.mark.parametrize(
    "kind,k,controller,n,hits",
    [
        ("passes", 2, True, 160, (3, 12)),
        ("passes", 3, False, 160, (3, 12)),
        ("merge", 2, True, 160, (3, 12)),
        ("merge", 3, False, 160, (3, 12)),
        ("spread", 2, False, 160, (3, 12)),
        ("passes", 2, False, 600, (25, 60)),  # long stretches between the stops: crossed from event to event
        ("merge", 2, False, 600, (25, 60)),
    ],
)
def test_every_move_is_priced_with_the_stops_it_makes(kind, k, controller, n, hits):
    pts, m, steps, pos, tool, passes, tools = _case(kind, 7 + k, k, n, hits)
    n = pts.shape[0]
    spec = replace(preset("mechanical"), bit_change_s=30.0, tool_change=8.0)
    if not controller:
        spec = replace(spec, controller=None)
    limits = np.array([t["max_hits"] for t in tools], dtype=np.int64)
    st = _Search(
        pts,
        steps,
        pos,
        m,
        2,
        _kin_vector(spec, m),
        passes=passes,
        dwell=point_dwell(spec, n),
        tool=tool,
        nbr=None,
        weight=0.5,
        single=None,
        window=3,
        seed=0,
        limits=limits,
        spec=spec,
    )
    assert st.bits[0]
    assert (st.bits[3] != 0).any() == (kind == "passes")  # groups: the passes, or one of all tools
    nbr = _neighbour_table(pts, 8)
    S, at, slot = st.plan[0], st.plan[4], st.plan[5]
    scratch = _scratch(k, 3, S.shape[0])
    bscr = _stop_scratch(k, st.bits[6].shape[2], S.shape[0])
    move = _move_arrays(k)
    row = np.empty(k, dtype=np.int64)
    rng = np.random.default_rng(k)
    total = st.stop_seconds()
    assert total == pytest.approx(_oracle(st, m, spec, pts, tool, tools), abs=1e-9)
    priced = changed = 0
    for _ in range(4000):
        p = int(rng.integers(n))
        i, r = int(at[p]), int(slot[p])
        nb_i = int((S[i] >= 0).sum())
        mk = int(rng.integers(9))
        if mk >= 7:
            c, j = p, i
        else:
            c = int(nbr[p, rng.integers(nbr.shape[1])])
            j = int(at[c])
            if j == i or passes[c] != passes[p]:
                continue
        nsub = k if mk in (0, 7) else (2 * k - 1 if mk == 8 else 1)
        sub = int(rng.integers(nsub))
        if not _propose(mk, sub, p, c, i, j, r, nb_i, S, st.T, slot, st.rules, True, True, row, move):
            continue
        d = _stop_delta(st.plan, st.T, move, tool, st.bits, bscr)
        a, b, z, shift = _stop_span(st.plan, st.T, move, tool, st.bits, bscr)
        T_old = st.T
        st.T = int(_apply(st.plan, st.T, move, pts, st.model[3], st.model[4], scratch[6], scratch[7]))
        assert st.T - T_old == shift
        d_up = _stop_update(st.plan, st.T, a, b, z, shift, T_old, tool, st.bits, bscr)
        truth = _oracle(st, m, spec, pts, tool, tools)
        assert total + d == pytest.approx(truth, abs=1e-9), (mk, i, j)
        assert d_up == pytest.approx(d, abs=1e-9)
        kept = _tables(st.bits, st.T)
        _stop_build(st.plan[0], st.T, tool, st.bits, bscr[2], bscr[3])
        for x, y in zip(kept, _tables(st.bits, st.T), strict=True):
            assert np.array_equal(x, y), (mk, i, j)
        total = truth
        priced += 1
        changed += abs(d) > 0
    assert priced > 300 and changed > 20  # many moves, and many that add or remove a stop
