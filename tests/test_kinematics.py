"""Tests of the time model: profiles, machine files, schedules, continuous-time check."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coverplan import kinematics as km
from coverplan.io import read_points
from coverplan.machine import InputError, Machine
from coverplan.plan import Plan

V, A = 1000.0, 10000.0


def spec(**kw) -> km.MachineSpec:
    base = dict(x=km.AxisLimits(V, A), y=km.AxisLimits(500.0, 5000.0), settle=0.005, dwell=0.002)
    base.update(kw)
    return km.MachineSpec(**base)


def make_plan(k: int, steps, positions, n=None, delta=8.0, s_min=96.0, spacing="gantry") -> Plan:
    steps = np.asarray(steps, dtype=np.int64).reshape(-1, k)
    n = int(steps.max()) + 1 if n is None else n
    return Plan(Machine(k, delta, s_min, spacing=spacing), n, steps, positions)


# ---------------------------------------------------------------------------
# move_time
# ---------------------------------------------------------------------------


def test_trapezoid_short_move_never_reaches_top_speed():
    # v^2/a = 100 mm: a 1 mm move is a triangle, t = 2 sqrt(d/a)
    assert km.move_time(1.0, V, A) == pytest.approx(2 * math.sqrt(1.0 / A))
    assert km.move_time(25.0, V, A) == pytest.approx(0.1)


def test_trapezoid_long_move_cruises():
    assert km.move_time(1000.0, V, A) == pytest.approx(1000 / V + V / A)  # 1.1 s
    assert km.move_time(-1000.0, V, A) == pytest.approx(1.1)


def test_trapezoid_continuous_at_the_switch_and_vectorised():
    d = np.array([0.0, 99.999999, 100.0, 100.000001, 500.0])
    t = km.move_time(d, V, A)
    assert t.shape == d.shape and t[0] == 0.0
    assert t[1:4] == pytest.approx([0.2, 0.2, 0.2], abs=1e-7)
    assert np.all(np.diff(t) >= 0)


def test_scurve_cases():
    j = 1e6
    # pure jerk phases (tiny move): t = 4 (d / 2j)^(1/3)
    assert km.move_time(1e-3, V, A, j) == pytest.approx(4 * (1e-3 / (2 * j)) ** (1 / 3))
    # cruise reached with a constant-acceleration phase (v >= a^2/j): t = d/v + v/a + a/j
    assert km.move_time(1000.0, V, A, j) == pytest.approx(1.0 + 0.1 + 0.01)
    # very large jerk converges to the trapezoid
    d = np.array([0.5, 10.0, 300.0])
    assert km.move_time(d, V, A, 1e12) == pytest.approx(km.move_time(d, V, A), rel=1e-4)
    assert np.all(km.move_time(d, V, A, j) >= km.move_time(d, V, A))


@settings(max_examples=60, deadline=None)
@given(d=st.floats(1e-4, 5000.0), jerk=st.sampled_from([None, 2e5, 1e6, 1e8]))
def test_profile_phases_match_move_time_and_limits(d, jerk):
    lim = km.AxisLimits(V, A, jerk)
    ph = km._profile_phases(d, lim)
    dur = sum(p[0] for p in ph)
    assert dur == pytest.approx(km.move_time(d, V, A, jerk), rel=1e-9, abs=1e-12)
    track = km._Track(0.0, 0.0)
    track.move(0.0, ph, 0.0, 1.0)
    tr = track.done()
    assert tr(dur + 1.0) == pytest.approx(d, rel=1e-12, abs=1e-12)
    ts = np.linspace(0, dur, 401)
    tay = tr.taylor(ts)
    assert np.all(tay[:, 1] <= V * (1 + 1e-9) + 1e-9)
    assert np.all(np.abs(2 * tay[:, 2]) <= A * (1 + 1e-9) + 1e-9)
    assert np.all(np.diff(tay[:, 0]) >= -1e-9)


# ---------------------------------------------------------------------------
# machine files
# ---------------------------------------------------------------------------


def test_presets_load_with_stated_numbers():
    las, mec = km.preset("laser"), km.preset("mechanical")
    assert (las.x.vmax, las.x.amax, las.y.vmax, las.y.amax) == (1000, 10000, 500, 5000)
    assert (las.settle, las.dwell) == (0.005, 0.002)
    assert (mec.x.vmax, mec.y.vmax, mec.settle, mec.dwell, mec.tool_change) == (500, 300, 0.02, 0.15, 8.0)
    assert km.resolve_machine_spec("laser") == las
    with pytest.raises(InputError, match="unknown machine preset"):
        km.preset("plasma")


def _toml(tmp_path, text):
    p = tmp_path / "m.toml"
    p.write_text(text)
    return p


GOOD = """
[machine]
name = "t"
delta = 5.0
[x]
vmax = 100
amax = 1000
jerk = 50000
[y]
vmax = 50.0
amax = 500.0
[process]
settle = 0.01
dwell = {default = 0.1, T02 = 0.3}
tool_change = 2
"""


def test_load_machine_spec_good(tmp_path):
    s = km.load_machine_spec(_toml(tmp_path, GOOD))
    assert s.x.jerk == 50000 and s.y.jerk is None and s.delta == 5.0 and s.s_min is None
    assert s.dwell == {"default": 0.1, "T02": 0.3}
    d = km.point_dwell(s, 3, tool=[0, 1, 1], tools=[{"name": "T01"}, {"name": "T02"}])
    assert d.tolist() == [0.1, 0.3, 0.3]
    assert s.machine(3).delta == 5.0 and s.machine(3).s_min == 96.0


@pytest.mark.parametrize("text, message", [
    ("[x]\nvmax = 1\namax = 1\n", r"missing section \[y\]"),
    ("[x]\nvmax = 1\n[y]\nvmax = 1\namax = 1\n", "missing key x.amax"),
    ("[x]\nvmax = 1\namax = 1\nspeed = 3\n[y]\nvmax = 1\namax = 1\n", "unknown key x.speed"),
    ("[x]\nvmax = -1\namax = 1\n[y]\nvmax = 1\namax = 1\n", r"\[x\] vmax must be a finite number > 0"),
    ("[x]\nvmax = 'fast'\namax = 1\n[y]\nvmax = 1\namax = 1\n", "vmax must be a number"),
    ("[x]\nvmax = 1\namax = 1\n[y]\nvmax = 1\namax = 1\n[process]\nsettle = -0.1\n", "settle must be a finite number >= 0"),
    ("[x]\nvmax = 1\namax = 1\n[y]\nvmax = 1\namax = 1\n[machine]\ndelta = 0\n", "delta must be > 0"),
    ("[x]\nvmax = 1\namax = 1\n[y]\nvmax = 1\namax = 1\n[z]\nvmax = 1\n", "unknown section or key 'z'"),
    ("[x\nvmax = 1\n", "invalid TOML"),
    ("x = 3\n", "unknown section or key 'x'|must be a table"),
])
def test_load_machine_spec_errors_are_clear(tmp_path, text, message):
    with pytest.raises(InputError, match=message) as e:
        km.load_machine_spec(_toml(tmp_path, text))
    assert str(tmp_path) in str(e.value)


def test_load_machine_spec_missing_file(tmp_path):
    with pytest.raises(InputError, match="no such machine file"):
        km.load_machine_spec(tmp_path / "nope.toml")


def test_dwell_table_without_default_names_the_tool(tmp_path):
    s = spec(dwell={"T01": 0.1})
    with pytest.raises(InputError, match="no entry for tool T02"):
        km.point_dwell(s, 2, tool=[0, 1], tools=[{"name": "T01"}, {"name": "T02"}])
    with pytest.raises(InputError, match="dwell of point 1"):
        km.point_dwell(s, 2, dwell=[0.1, -1.0])


# ---------------------------------------------------------------------------
# table offsets and centres
# ---------------------------------------------------------------------------


@settings(max_examples=80, deadline=None)
@given(st.lists(st.tuples(st.floats(-50, 50), st.floats(0, 16)), min_size=1, max_size=7))
def test_table_offsets_are_least_travel(bands):
    # one busy head per step: interval [y - 8, y + 8]; compare with an exact DP over endpoints
    ys = np.array([[b[0]] for b in bands])
    busy = np.ones_like(ys, dtype=bool)
    y = km._table_offsets(ys, busy, 8.0)
    lo, hi = ys[:, 0] - 8, ys[:, 0] + 8
    assert np.all(y >= lo - 1e-9) and np.all(y <= hi + 1e-9)
    cand = np.unique(np.concatenate([lo, hi]))
    best = np.where((cand >= lo[0]) & (cand <= hi[0]), 0.0, np.inf)
    for t in range(1, len(lo)):
        ok = (cand >= lo[t]) & (cand <= hi[t])
        best = np.where(ok, (best[None, :] + np.abs(cand[:, None] - cand[None, :])).min(axis=1), np.inf)
    assert np.abs(np.diff(y)).sum() <= best.min() + 1e-9


def test_centres_keep_chain_and_footprint():
    xs = np.array([[0.0, 82.0, 170.0], [10.0, 90.0, 250.0]])
    busy = np.array([[True, True, False], [True, False, True]])
    c = km._centres(xs, busy, 8.0, 96.0)
    assert np.all(np.diff(c, axis=1) >= 96.0 - 1e-9)
    assert np.all(np.abs(c - xs)[busy] <= 8.0 + 1e-9)


# ---------------------------------------------------------------------------
# schedules
# ---------------------------------------------------------------------------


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
    assert rc.makespan == pytest.approx(km.time_plan(make_plan(1, [[0], [1]], [[0, 0], [300, 0]]), s).makespan
                                        + km.move_time(300 - 8, V, A))  # centre 0 -> 292 and back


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


def _crossing_plan():
    """K = 2, table still: head 0 is quick at step 0, head 1 dwells long; both then move right 72 mm."""
    return make_plan(2, [[0, 1], [2, 3]], [[0, 0, 100, 0], [80, 0, 180, 0]]), np.array([0.001, 0.5, 0.001, 0.001])


def test_checker_catches_mid_move_collision():
    plan, dwell = _crossing_plan()
    assert plan.verify(np.array([[0, 0], [100, 0], [80, 0], [180, 0]])) == []  # valid at the steps
    s = spec()
    bad = km.check_motion(plan, s, policy="eager", dwell=dwell)
    assert len(bad) == 1 and "heads 0,1" in bad[0] and "< s_min" in bad[0]
    assert km.check_motion(plan, s, policy="eager", dwell=dwell, samples=0) == bad  # exact analysis alone
    assert km.check_motion(plan, s, policy="overlapped", dwell=dwell) == []
    assert km.check_motion(plan, s, policy="synchronous", dwell=dwell) == []


def test_overlapped_idle_head_waits_for_the_table():
    # head 1 is idle while the table moves 300 mm, then works at once at the same table offset
    plan = make_plan(2, [[0, 1], [2, -1], [3, 4]], [[0, 0, 100, 0], [0, 300, 100, 300], [0, 300, 100, 300]])
    s = spec()
    over = km.time_plan(plan, s, policy="overlapped")
    assert over.dwell_start[2, 1] >= over.dwell_start[1, 0] - 1e-12
    assert km.check_motion(plan, s, report=over) == []
    assert over.makespan <= km.time_plan(plan, s).makespan + 1e-12


def test_checker_catches_dwell_outside_footprint():
    s = spec()
    plan = make_plan(1, [[0], [1]], [[0, 0], [300, 0]])
    rep = km.time_plan(plan, s)
    rep.dwell_start[1] = rep.move_start[1]  # pretend processing starts while moving
    bad = km.check_motion(plan, s, report=rep)
    assert len(bad) == 1 and "footprint in x" in bad[0]
    rep2 = km.time_plan(plan, s)
    assert km.check_motion(plan, s, report=rep2, points=[[0, 0], [300, 30]])[0].startswith("head 0: 1 dwells leave the footprint in y")


def test_checker_exact_finds_dip_between_samples():
    # a gap that dips only between breakpoints: both heads move, right one starts late
    left, right = km._Track(0.0, 0.0), km._Track(0.0, 200.0)
    lim = km.AxisLimits(V, A)
    left.move(0.0, km._profile_phases(150.0, lim), 0.0, 1.0)
    right.move(0.01, km._profile_phases(150.0, lim), 200.0, 1.0)
    gap, when = km._min_difference(right.done(), left.done(), 1.0, samples=0)
    ts = np.linspace(0, 1, 100001)
    dense = (right.done()(ts) - left.done()(ts)).min()
    assert gap <= dense + 1e-9 and gap == pytest.approx(dense, abs=1e-3)
    assert 0 < when < 1


def test_overlapped_is_faster_on_unequal_dwell():
    plan, dwell = _crossing_plan()
    plan = make_plan(2, [[0, 1], [2, 3]], [[0, 0, 300, 0], [80, 0, 310, 0]])
    s = spec()
    sync = km.time_plan(plan, s, policy="synchronous", dwell=dwell)
    over = km.time_plan(plan, s, policy="overlapped", dwell=dwell)
    assert over.makespan < sync.makespan - 0.1
    assert km.check_motion(plan, s, report=over) == []
    summ = km.time_summary(plan, s, dwell=dwell,
                           single_plan=make_plan(1, [[0], [1], [2], [3]], [[0, 0], [300, 0], [80, 0], [310, 0]]))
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


@pytest.mark.parametrize("k", [3, 4, 6])
def test_gantry_plans_are_proved_in_continuous_time(k):
    import coverplan

    rng = np.random.default_rng(k)
    pts = rng.uniform(0, [k * 110.0, 40.0], (60, 2))
    plan = coverplan.solve(pts, Machine(k, 8.0, 96.0))
    assert plan.verify(pts) == []
    assert (plan.steps >= 0).sum(axis=1).max() >= 3  # steps with three or more heads at work
    for policy in ("synchronous", "overlapped"):
        assert km.check_motion(plan, spec(), policy=policy, points=pts) == []


def test_machine_geometry_mismatch_is_reported():
    plan = make_plan(2, [[0, 1]], [[0, 0, 85, 0]])
    assert km.check_motion(plan, spec()) == []
    assert "cannot keep s_min = 110" in km.check_motion(plan, spec(s_min=110.0))[0]
    with pytest.raises(InputError, match="the machine has 3 heads"):
        km.time_plan(plan, spec(robots=3))
    with pytest.raises(InputError, match="policy"):
        km.time_plan(plan, spec(), policy="fast")


# ---------------------------------------------------------------------------
# dwell from CSV
# ---------------------------------------------------------------------------


def test_per_point_dwell_from_csv(tmp_path):
    f = tmp_path / "pts.csv"
    f.write_text("x,y,dwell\n0,0,0.5\n0,0,0.25\n")
    ps = read_points(f)
    assert ps.dwell is not None and ps.dwell.tolist() == [0.5, 0.25]
    plan = make_plan(1, [[0], [1]], [[0, 0], [0, 0]])
    r = km.time_plan(plan, spec(), points=ps)
    assert r.makespan == pytest.approx(0.75)
    assert km.time_plan(plan, spec(), points=ps, dwell=0.1).makespan == pytest.approx(0.2)


# ---------------------------------------------------------------------------
# time-objective helpers
# ---------------------------------------------------------------------------


def test_axis_scaled_coords_and_pair_move_time():
    s = spec()
    pos = np.array([[0.0, 0.0, 100.0, 5.0], [1000.0, 500.0, 1100.0, 505.0]])
    sc = km.axis_scaled_coords(pos, s)
    assert sc[1].tolist() == [1.0, 1.0, 1.1, 1.01]
    t = km.pair_move_time(pos[0], pos[1], s)
    assert t == pytest.approx(max(km.move_time(1000, V, A), km.move_time(500, 500, 5000)))
    assert km.pair_move_time(pos[0], pos[0], s) == 0.0
    assert km.pair_move_time(pos[None, 0], pos[None, 1], s, settle=True) == pytest.approx([t + 0.005])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-500, 500), min_size=12, max_size=12))
def test_pair_move_time_triangle_inequality(v):
    s = km.preset("mechanical")
    a, b, c = np.array(v).reshape(3, 4)
    ab, bc, ac = (km.pair_move_time(p, q, s) for p, q in ((a, b), (b, c), (a, c)))
    assert ac <= ab + bc + 1e-9


def test_dwell_compatibility_weight():
    assert km.dwell_compatibility_weight(0.1, 0.3) == pytest.approx(0.1)
    w = km.dwell_compatibility_weight(np.array([0.1, 0.2, 0.0]), np.array([0.1, 0.1, 0.0]), relative=True)
    assert w.tolist() == [1.0, 0.5, 1.0]
    # processing time of a split = sum(d) - sum of pair weights
    d = np.array([0.1, 0.1, 0.3, 0.3])
    for pairs in itertools.permutations(range(4)):
        p = [(pairs[0], pairs[1]), (pairs[2], pairs[3])]
        assert sum(max(d[i], d[j]) for i, j in p) == pytest.approx(d.sum() - sum(km.dwell_compatibility_weight(d[i], d[j]) for i, j in p))
