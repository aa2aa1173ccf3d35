"""Tests of :mod:`coverplan.kinematics.simulate`: schedules of the policies, makespans, dwell."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coverplan import kinematics as km
from coverplan.exceptions import InputError
from coverplan.io import read_points

from .helpers import A, V, crossing_plan, make_plan, spec


def test_single_head_synchronous_by_hand():
    s = spec()
    p = make_plan(1, [[0], [1], [2]], [[0, 0], [100 + 8, 0], [100 + 8, 1000 + 8 + 8]])
    r = km.time_plan(p, s, policy="synchronous")
    # x: centre moves 100 (footprint slack 8 used); y: table 1000 after the slack
    t1 = km.move_time(100.0, V, A)
    t2 = km.move_time(1000.0, 500.0, 5000.0)
    assert r.makespan == pytest.approx(0.002 + t1 + 0.005 + 0.002 + t2 + 0.005 + 0.002)
    assert r.end[-1] == pytest.approx(r.makespan)
    assert np.all(r.start[1:] == pytest.approx(r.end[:-1]))
    assert km.check_motion(p, s) == []


def test_tool_change_and_closed_tour():
    s = spec(tool_change=2.0)
    p = make_plan(1, [[0], [1]], [[0, 0], [0, 0]])
    r = km.time_plan(p, s, tool=[0, 1])
    assert r.makespan == pytest.approx(0.002 + 2.0 + 0.002)
    rc = km.time_plan(make_plan(1, [[0], [1]], [[0, 0], [300, 0]]), s, closed=True)
    assert rc.makespan == pytest.approx(
        km.time_plan(make_plan(1, [[0], [1]], [[0, 0], [300, 0]]), s).makespan + km.move_time(300 - 8, V, A)
    )  # centre 0 -> 292 and back


def test_bit_changes_stop_the_machine_once_per_step():
    s = spec(bit_change_s=3.0)
    p = make_plan(2, [[0, 1], [2, 3], [4, 5]], [[0, 0, 100, 0]] * 3)
    base = km.time_plan(p, spec(), tool=[0] * 6).makespan
    one = km.time_plan(p, s, tool=[0] * 6, bit_changes=[(0, 1), (1, 1)])  # both heads at one step: one stop
    assert one.makespan == pytest.approx(base + 3.0)
    assert one.totals["bit_change"] == pytest.approx(3.0) and one.totals["tool_change"] == 0
    two = km.time_plan(p, s, tool=[0] * 6, bit_changes=[(0, 1), (1, 2)])  # apart: two stops
    assert two.makespan == pytest.approx(base + 6.0)
    assert two.parts.sum() == pytest.approx(two.makespan) and two.parts[:, 3].sum() == pytest.approx(6.0)
    over = km.time_plan(p, s, policy="overlapped", tool=[0] * 6, bit_changes=[(0, 1), (1, 1)])
    assert base + 3.0 - 1e-9 <= over.makespan <= one.makespan + 1e-9
    # without a list: the plan's own, else the tools' hit limits
    tools = [{"index": 0, "name": "T01", "max_hits": 2}]
    assert km.time_plan(p, s, tool=[0] * 6, tools=tools).makespan == pytest.approx(base + 3.0)
    p.bit_changes = []
    assert km.time_plan(p, s, tool=[0] * 6, tools=tools).makespan == pytest.approx(base)


def test_bit_stop_seconds_are_shared_per_step():
    from coverplan.io import PointSet
    from coverplan.machine import Machine
    from coverplan.plan import Plan

    steps = np.array([[0, 1], [2, 3], [4, 5]])
    pos = np.array([[0, 0, 100, 0], [1, 0, 101, 0], [2, 0, 102, 0]], dtype=float)
    xy = pos.reshape(-1, 2)[[0, 1, 2, 3, 4, 5]]
    ps = PointSet(xy=xy, tool=np.zeros(6, np.int64), tools=[{"index": 0, "name": "T01", "max_hits": 2}])
    plan = Plan(machine=Machine(2), n_points=6, steps=steps, positions=pos)
    mech = km.preset("mechanical")
    assert km.bit_stop_seconds(plan, ps, mech) == pytest.approx(mech.bit_change_s)  # two heads, one stop


@st.composite
def k2_plans(draw):
    """Valid K = 2 plans built by hand: pairs with dx >= s_min - 2 delta, |dy| <= 2 delta, singletons."""
    t = draw(st.integers(1, 12))
    steps, pos, n = [], [], 0
    for _ in range(t):
        kind = draw(st.sampled_from(["pair", "left", "right"]))
        x0 = draw(st.floats(0, 300))
        y0 = draw(st.one_of(st.sampled_from([0.0, 4.0, 150.0]), st.floats(0, 300)))  # table often stays
        dx = draw(st.floats(80.0, 200.0))
        dy = draw(st.floats(-16.0, 16.0))
        if kind == "pair":
            steps.append([n, n + 1])
            n += 2
        elif kind == "left":
            steps.append([n, -1])
            n += 1
        else:
            steps.append([-1, n])
            n += 1
        pos.append([x0, y0, x0 + dx, y0 + dy if kind == "pair" else y0])
    dwell = draw(st.lists(st.floats(0.0, 0.3), min_size=n, max_size=n))
    return make_plan(2, steps, pos, n), np.array(dwell)


@st.composite
def k1_plans(draw):
    pts = draw(st.lists(st.tuples(st.floats(0, 400), st.floats(0, 400)), min_size=1, max_size=15))
    dwell = draw(st.lists(st.floats(0.0, 0.3), min_size=len(pts), max_size=len(pts)))
    n = len(pts)
    return make_plan(1, np.arange(n)[:, None], np.array(pts), n), np.array(dwell)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(k1_plans(), k2_plans()), st.sampled_from(["laser", "mechanical"]), st.booleans())
def test_overlapped_never_slower_and_both_safe(case, machine, closed):
    plan, dwell = case
    s = km.preset(machine)
    assert plan.verify(np.zeros((plan.n_points, 2))) is not None  # plan object is well formed
    sync = km.time_plan(plan, s, policy="synchronous", dwell=dwell, closed=closed)
    over = km.time_plan(plan, s, policy="overlapped", dwell=dwell, closed=closed)
    assert over.makespan <= sync.makespan + 1e-9
    assert np.all(over.dwell_end <= sync.end[:, None] + 1e-9)
    for rep in (sync, over):
        assert km.check_motion(plan, s, report=rep) == []


def test_overlapped_idle_head_waits_for_the_table():
    # head 1 is idle while the table moves 300 mm, then works at once at the same table offset
    plan = make_plan(2, [[0, 1], [2, -1], [3, 4]], [[0, 0, 100, 0], [0, 300, 100, 300], [0, 300, 100, 300]])
    s = spec()
    over = km.time_plan(plan, s, policy="overlapped")
    assert over.dwell_start[2, 1] >= over.dwell_start[1, 0] - 1e-12
    assert km.check_motion(plan, s, report=over) == []
    assert over.makespan <= km.time_plan(plan, s).makespan + 1e-12


def test_overlapped_is_faster_on_unequal_dwell():
    plan, dwell = crossing_plan()
    plan = make_plan(2, [[0, 1], [2, 3]], [[0, 0, 300, 0], [80, 0, 310, 0]])
    s = spec()
    sync = km.time_plan(plan, s, policy="synchronous", dwell=dwell)
    over = km.time_plan(plan, s, policy="overlapped", dwell=dwell)
    assert over.makespan < sync.makespan - 0.1
    assert km.check_motion(plan, s, report=over) == []
    summ = km.time_summary(
        plan, s, dwell=dwell, single_plan=make_plan(1, [[0], [1], [2], [3]], [[0, 0], [300, 0], [80, 0], [310, 0]])
    )
    assert summ["overlapped"] == pytest.approx(over.makespan)
    assert summ["gain_overlapped"] >= summ["gain_synchronous"] > 1.0


def test_k3_paper_valid_but_no_gantry_can_carry_it():
    # pairwise gaps 82.8 and 86.5 >= 80 (Eq. 6), but the middle head cannot use its slack both ways:
    # the gantry rule needs x_2 - x_0 >= 2*96 - 16 = 176, and 169.26 is short
    pts = np.array([[77.48, 0], [160.27, 0], [246.74, 0]])
    pos = [[77.48, 0, 160.27, 0, 246.74, 0]]
    paper = make_plan(3, [[0, 1, 2]], pos, spacing="paper")
    assert paper.verify(pts) == []
    gantry = make_plan(3, [[0, 1, 2]], pos)
    problems = gantry.verify(pts)
    assert len(problems) == 1 and "heads 0,2" in problems[0] and "gantry" in problems[0]
    with pytest.raises(InputError, match="heads 0 and 2 cannot keep s_min"):
        km.time_plan(gantry, spec())
    assert "cannot keep s_min" in km.check_motion(gantry, spec())[0]
    with pytest.raises(InputError, match="heads 0 and 2 cannot keep s_min"):
        km.time_plan(paper, spec(), geometry="gantry")
    # a paper plan is timed on the paper's terms: centres at the positions, s_min - 2*delta apart
    assert km.time_plan(paper, spec()).makespan == pytest.approx(0.002)
    assert km.check_motion(paper, spec()) == []


def test_machine_geometry_mismatch_is_reported():
    plan = make_plan(2, [[0, 1]], [[0, 0, 85, 0]])
    assert km.check_motion(plan, spec()) == []
    assert "cannot keep s_min = 110" in km.check_motion(plan, spec(s_min=110.0))[0]
    with pytest.raises(InputError, match="the machine has 3 heads"):
        km.time_plan(plan, spec(heads=3))
    with pytest.raises(InputError, match="policy"):
        km.time_plan(plan, spec(), policy="fast")


def test_per_point_dwell_from_csv(tmp_path):
    f = tmp_path / "pts.csv"
    f.write_text("x,y,dwell\n0,0,0.5\n0,0,0.25\n")
    ps = read_points(f)
    assert ps.dwell is not None and ps.dwell.tolist() == [0.5, 0.25]
    plan = make_plan(1, [[0], [1]], [[0, 0], [0, 0]])
    r = km.time_plan(plan, spec(), points=ps)
    assert r.makespan == pytest.approx(0.75)
    assert km.time_plan(plan, spec(), points=ps, dwell=0.1).makespan == pytest.approx(0.2)
