"""Slots in plans: each slot's hits by one head in consecutive steps, pairs side by side, passes kept."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_valid_plan, contract_problems

from coverplan.clock import Clock
from coverplan.io import PointSet
from coverplan.io.read.excellon import slot_hits
from coverplan.machine import Machine
from coverplan.order.slots import ENTRY_KERNELS, compile_kernels, insert_slots, pair_slots, toy_insert
from coverplan.plan.check import slot_block_problems
from coverplan.planner import solve


def board_with_slots(n_holes=60, seed=0, slots=None, tools=True):
    """Random holes (tool 0, 0.6 mm) and slots (tool 1, 1.0 mm) on a 200 x 60 mm board."""
    rng = np.random.default_rng(seed)
    xy = [np.column_stack([rng.uniform(0, 200, n_holes), rng.uniform(0, 60, n_holes)])]
    tool = [np.zeros(n_holes, dtype=np.int64)]
    if slots is None:
        slots = [((10, 10), (10, 12)), ((110, 10.5), (110, 12.5)), ((50, 40), (53, 40)), ((150, 30), (150, 31))]
    idx, start = [], n_holes
    for a, b in slots:
        h = slot_hits([a, b], 1.0, 0.01)
        xy.append(h)
        tool.append(np.ones(len(h), dtype=np.int64))
        idx.append(list(range(start, start + len(h))))
        start += len(h)
    ts = [
        {"index": 0, "name": "T01", "diameter": 0.6, "plated": True},
        {"index": 1, "name": "T02", "diameter": 1.0, "plated": True},
    ]
    t = np.concatenate(tool) if tools else np.zeros(start, dtype=np.int64)
    return PointSet(xy=np.vstack(xy), tool=t, tools=ts if tools else [], fmt="excellon", slots=idx)


def slot_runs(plan):
    """(head, first step, last step) of each slot."""
    t_of, h_of = {}, {}
    for t, row in enumerate(plan.steps):
        for r, v in enumerate(row):
            if v >= 0:
                t_of[int(v)], h_of[int(v)] = t, r
    out = []
    for s in plan.slots:
        ts = [t_of[i] for i in s]
        assert len({h_of[i] for i in s}) == 1
        assert np.all(np.diff(ts) == 1) or np.all(np.diff(ts) == -1)
        out.append((h_of[s[0]], min(ts), max(ts)))
    return out


@pytest.mark.parametrize("k", [1, 2, 3])
def test_every_slot_is_one_heads_run(k):
    ps = board_with_slots()
    p = solve(ps, Machine(heads=k), time_limit=5, tools="merge").plan
    assert_valid_plan(ps.xy, p)
    assert p.slots == ps.slots and p.n_points == len(ps)
    assert sorted(int(v) for v in p.steps[p.steps >= 0]) == list(range(len(ps)))
    slot_runs(p)
    assert p.metrics.steps == p.n_steps and p.travel == pytest.approx(
        float(np.abs(np.diff(np.vstack([p.positions, p.positions[:1]]), axis=0)).max(axis=1).sum())
    )


def test_slot_checkers_catch_a_broken_run():
    ps = board_with_slots()
    p = solve(ps, time_limit=5, tools="merge").plan
    d = p.to_dict()
    s = d["slots"][0]
    steps = np.array(d["steps"])
    pos = np.array(d["positions"])
    # swap the hits of a slot's first two steps with two other steps: coverage holds, the run does not
    t0 = int(np.nonzero((steps == s[0]).any(axis=1))[0][0])
    other = (t0 + len(s) + 3) % len(steps)
    steps[[t0, other]] = steps[[other, t0]]
    pos[[t0, other]] = pos[[other, t0]]
    bad = dict(d, steps=steps.tolist(), positions=pos.tolist())
    from coverplan.plan import check_plan

    assert any("consecutive" in m for m in contract_problems(ps.xy, bad))
    assert any("consecutive" in m for m in check_plan(ps.xy, bad))


def test_two_slots_far_apart_are_drilled_side_by_side():
    m = Machine(heads=2)
    ps = board_with_slots(n_holes=0, slots=[((10, 10), (10, 12)), ((110, 10.5), (110, 12.5))])
    runs = pair_slots(ps.xy, ps.slots, [0, 0], m)
    assert len(runs) == 1 and len(runs[0]) == 4
    p = solve(ps, m).plan  # no limit: the pairing does not depend on how busy the machine is
    assert_valid_plan(ps.xy, p)
    assert p.n_steps == max(len(s) for s in ps.slots)  # both slots in the steps of the longer one
    (h0, a0, b0), (h1, a1, b1) = slot_runs(p)
    assert {h0, h1} == {0, 1} and (a0, b0) == (a1, b1)


def test_slots_too_close_are_not_paired():
    m = Machine(heads=2)
    ps = board_with_slots(n_holes=0, slots=[((10, 10), (10, 12)), ((50, 10), (50, 12))])
    assert all(len(r) == 1 for r in pair_slots(ps.xy, ps.slots, [0, 0], m))
    p = solve(ps, m).plan
    assert_valid_plan(ps.xy, p)
    assert p.n_steps == sum(len(s) for s in ps.slots)


def test_slots_stay_in_their_tools_pass():
    ps = board_with_slots()
    p = solve(ps, time_limit=5).plan  # tools as passes: the 0.6 mm holes, then the 1.0 mm slots
    assert_valid_plan(ps.xy, p)
    assert p.step_pass is not None and list(p.step_pass) == sorted(p.step_pass)
    for _, a, b in slot_runs(p):
        assert (p.step_pass[a : b + 1] == 1).all()
    assert sum(r.steps for r in p.passes) == p.n_steps
    assert [r.points for r in p.passes] == [60, len(ps) - 60]
    assert p.pass_tools == ["T01", "T02"]


def test_slot_in_a_pass_between_two_others():
    ps = board_with_slots()
    tool = ps.tool.copy()
    tool[:20] = 2  # some holes with a larger drill: passes T01 holes, T02 slots, T03 holes
    tools = ps.tools + [{"index": 2, "name": "T03", "diameter": 2.0, "plated": True}]
    ps = PointSet(xy=ps.xy, tool=tool, tools=tools, fmt="excellon", slots=ps.slots)
    p = solve(ps, time_limit=5).plan
    assert_valid_plan(ps.xy, p)
    assert list(p.step_pass) == sorted(p.step_pass) and set(p.step_pass.tolist()) == {0, 1, 2}
    for _, a, b in slot_runs(p):
        assert (p.step_pass[a : b + 1] == 1).all()


def test_baseline_and_gain_count_the_slots():
    ps = board_with_slots()
    p = solve(ps, time_limit=5, baseline=True, tools="merge").plan
    assert_valid_plan(ps.xy, p)
    order = p.single_order
    assert sorted(order.tolist()) == list(range(len(ps)))
    one = ps.xy[order]
    assert p.metrics.single_robot_travel == pytest.approx(
        float(np.abs(np.diff(np.vstack([one, one[:1]]), axis=0)).max(axis=1).sum())
    )
    assert p.metrics.gain is not None


def test_time_objective_with_slots():
    ps = board_with_slots(n_holes=30)
    p = solve(ps, time_limit=5, objective="time", kinematics="mechanical", tools="merge").plan
    assert_valid_plan(ps.xy, p)
    slot_runs(p)
    assert p.metrics.time is not None and p.metrics.time.synchronous > 0


def test_insert_into_an_empty_tour_and_block_problems():
    m = Machine(heads=2)
    ps = board_with_slots(n_holes=0, slots=[((10, 10), (10, 12))])
    s, pos, sp = insert_slots(np.zeros((0, 2), dtype=np.int64), np.zeros((0, 4)), None, ps.xy, ps.slots, None, m)
    assert sp is None and s.shape == (len(ps.slots[0]), 2)
    assert slot_block_problems(ps.slots, [ps.slots[0][::-1]]) == []
    assert slot_block_problems(ps.slots, None) and slot_block_problems(ps.slots, [])
    assert slot_block_problems([], [[0, 1]])
    assert slot_block_problems([], None) == []


def test_a_plan_without_slots_has_no_slots_block():
    ps = board_with_slots(n_holes=40, slots=[])
    p = solve(ps, time_limit=5).plan
    assert p.slots is None and "slots" not in p.to_dict()


def test_many_slots_close_together_keep_their_runs():
    """Runs go into the tour one after the other: a later one never splits an earlier one."""
    slots = [((x, y), (x, y + 1.5)) for x in (5, 25, 45, 105, 125, 145) for y in (5, 15, 25, 35)]
    for k, holes in ((2, 30), (2, 0), (1, 10), (3, 30)):
        ps = board_with_slots(n_holes=holes, slots=slots, seed=k)
        p = solve(ps, Machine(heads=k)).plan  # no limit: the pairs do not depend on how busy the machine is
        assert_valid_plan(ps.xy, p)
        runs = slot_runs(p)
        if k == 2:
            paired = sum(
                1 for i, (h, a, b) in enumerate(runs) for j, other in enumerate(runs) if i != j and other[1:] == (a, b)
            )
            assert paired >= 12  # the slots 100 mm apart are drilled side by side


# ---------------------------------------------------------------- near-linear: neighbours instead of every gap


def _random_slots(n, seed, holes=0, width=250.0, height=80.0):
    """``n`` short random slots (1 mm drill, 1-4 mm, across or along) and ``holes`` holes, one tool."""
    rng = np.random.default_rng(seed)
    xy = [np.column_stack([rng.uniform(0, width, holes), rng.uniform(0, height, holes)])]
    slots, start = [], holes
    for i in range(n):
        a = rng.uniform(0, [width, height])
        b = a + (rng.uniform(1, 4), 0.0) if i % 2 else a + (0.0, rng.uniform(1, 4))
        h = slot_hits([a, b], 1.0, 0.01)
        xy.append(h)
        slots.append(list(range(start, start + len(h))))
        start += len(h)
    return PointSet(xy=np.vstack(xy), tool=np.zeros(start, dtype=np.int64), tools=[], fmt="excellon", slots=slots)


@pytest.mark.parametrize("seed", range(3))
def test_pairs_are_feasible_and_no_two_lone_slots_could_pair(seed):
    """Every pair is a step of the machine at each hit (its own predicate, as the oracle); among the slots left
    alone no two could be drilled side by side (on small sets the neighbours tried are all the slots)."""
    m = Machine(heads=2, s_min=60)
    ps = _random_slots(24, seed)
    runs = pair_slots(ps.xy, ps.slots, None, m)
    lone = [r[0] for r in runs if len(r) == 1]
    for r in runs:
        if len(r) == 4:
            left, right = r[2], r[3]
            for a, b in zip(left, right, strict=False):
                assert m.feasible_tuple(ps.xy[[a, b]])
    for i in lone:
        for j in lone:
            if i == j:
                continue
            for left in (ps.slots[i], ps.slots[i][::-1]):
                for right in (ps.slots[j], ps.slots[j][::-1]):
                    n = min(len(left), len(right))
                    assert not all(m.feasible_tuple(ps.xy[[left[t], right[t]]]) for t in range(n)), (i, j)


@pytest.mark.parametrize("k, holes", [(1, 200), (2, 300), (2, 0), (3, 200)])
def test_the_gap_of_the_neighbours_is_the_cheapest_of_all_gaps(k, holes):
    """Run after run, the gap found beside the nearest elements costs what the cheapest of every gap of the tour
    costs (an exhaustive search with the same prices), within 8 % in all (what it misses: a long edge of a sparse
    tour passing by the run, whose ends are not among the nearest)."""
    from coverplan.order import _slot_kernels as kern
    from coverplan.order import slots as S

    m = Machine(heads=k)
    ps = _random_slots(60, k + holes, holes=holes)
    keep = np.arange(holes)
    if holes:
        sub = PointSet(xy=ps.xy[keep], tool=np.zeros(holes, dtype=np.int64), tools=[])
        base = solve(sub, m, search="none").plan  # no limit: the same tour on a busy machine
        steps, pos = base.steps, np.ascontiguousarray(base.positions)
    else:
        steps, pos = np.zeros((0, k), dtype=np.int64), np.zeros((0, 2 * k))
    runs = S._Runs(ps.slots, None)
    runs.paired(*S._pairs(ps.xy, runs, m, None)) if k >= 2 else runs.alone()
    tour = S._Tour(ps.xy, runs, steps, pos, np.zeros(steps.shape[0], dtype=np.int64), m)
    js = tour.open_pass(0)
    rows = (np.empty(2 * k), np.empty(2 * k), np.empty(k, dtype=np.bool_), np.empty(2 * k))
    scratch = (np.empty(kern.MAX_NEAR, np.int64), np.empty(kern.MAX_NEAR), np.empty(256, np.int64))
    nxt, ends = tour.tour[0], tour.tour[2]
    found_total = best_total = 0.0
    for i, j in enumerate(js.tolist()):
        if ends[0] >= 0:
            found, a, _, _ = kern._cheapest(j, False, tour.run, tour.els, tour.tour, tour.grid, rows, *scratch)
            best, e = np.inf, ends[0]
            while True:
                for c in range(k - runs.table[j, 0] + 1):
                    for d in range(2):
                        best = min(best, kern._gap_cost(e, nxt[e], j, c, d, rows, tour.run, tour.els))
                e = nxt[e]
                if e == ends[0]:
                    break
            assert found >= best - 1e-9
            if a >= 0:
                found_total += found
                best_total += best
        tour.insert(js, i, i + 1, False)
    assert found_total <= best_total + 0.08 * abs(best_total) + 1e-6


@pytest.mark.parametrize("clock", ["deadline passed", "stopped"])
def test_with_the_time_up_every_slot_still_gets_its_run(clock):
    """The quick rule: no pairs, no idle heads moved, yet every slot in consecutive steps of one head."""
    m = Machine(heads=2)
    ps = _random_slots(40, 7, holes=100)
    base = solve(PointSet(xy=ps.xy[:100], tool=np.zeros(100, dtype=np.int64), tools=[]), m, search="none").plan
    c = Clock(deadline=0.0) if clock == "deadline passed" else Clock(stop=lambda: True)
    s, pos, _ = insert_slots(base.steps, base.positions, None, ps.xy, ps.slots, None, m, clock=c)
    d = {
        "format": "coverplan-plan/1",
        "machine": m.to_dict(),
        "n_points": len(ps),
        "steps": s.tolist(),
        "positions": pos.tolist(),
        "metrics": {"steps": len(s), "travel": float(np.abs(pos - np.roll(pos, -1, axis=0)).max(axis=1).sum())},
        "slots": ps.slots,
    }
    assert_valid_plan(ps.xy, d)
    assert len(s) == base.n_steps + sum(len(x) for x in ps.slots)  # the quick rule pairs none


def test_a_lone_slots_idle_head_works_the_lone_holes_beside_it():
    """A slot on the left and holes 96 mm to its right, each in a step of its own: the other head drills them
    in the slot's steps, the slot's hits still consecutive on its head and in order."""
    m = Machine(heads=2)
    hits = slot_hits([(10.0, 10.0), (10.0, 12.0)], 1.0, 0.01)  # 12 hits along y
    holes = np.column_stack([np.full(5, 106.0), 10.0 + 0.4 * np.arange(5)])
    far = 5 + len(hits)  # and a hole on the left, far away: it pairs with none
    xy = np.vstack([holes, hits, [[10.0, 60.0]]])
    slot = list(range(5, far))
    steps = np.array([[-1, 0], [-1, 1], [-1, 2], [-1, 3], [-1, 4], [far, -1]], dtype=np.int64)
    pos = np.zeros((len(steps), 4))
    for t, r in enumerate(steps):  # the busy head at its point, the other 96 mm beside it
        busy = int(np.argmax(r >= 0))
        pos[t, 2 * busy : 2 * busy + 2] = xy[r[busy]]
        pos[t, 2 * (1 - busy)] = xy[r[busy], 0] + (96.0 if busy == 0 else -96.0)
        pos[t, 2 * (1 - busy) + 1] = xy[r[busy], 1]
    s0, p0, _ = insert_slots(steps, pos, None, xy, [slot], None, m, fill=False)
    s1, p1, _ = insert_slots(steps, pos, None, xy, [slot], None, m)
    assert len(s1) == len(s0) - 5  # each hole joined a step of the slot
    d = {
        "format": "coverplan-plan/1",
        "machine": m.to_dict(),
        "n_points": len(xy),
        "steps": s1.tolist(),
        "positions": p1.tolist(),
        "metrics": {"steps": len(s1), "travel": float(np.abs(p1 - np.roll(p1, -1, axis=0)).max(axis=1).sum())},
        "slots": [slot],
    }
    assert_valid_plan(xy, d)
    rows = [t for t, r in enumerate(s1) if r[0] in slot]
    assert [int(s1[t, 0]) for t in rows] in (slot, slot[::-1]) and np.all(np.diff(rows) == 1)
    assert sorted(int(s1[t, 1]) for t in rows if s1[t, 1] >= 0) == [0, 1, 2, 3, 4]


def test_idle_heads_take_no_point_that_adds_travel_when_a_step_is_worth_nothing():
    m = Machine(heads=3, s_min=40)
    ps = _random_slots(30, 11, holes=150)
    sub = PointSet(xy=ps.xy[:150], tool=np.zeros(150, dtype=np.int64), tools=[])
    base = solve(sub, m, search="none").plan

    def travel(p):
        return float(np.abs(p - np.roll(p, -1, axis=0)).max(axis=1).sum())

    s0, p0, _ = insert_slots(base.steps, base.positions, None, ps.xy, ps.slots, None, m, fill=False)
    s1, p1, _ = insert_slots(base.steps, base.positions, None, ps.xy, ps.slots, None, m, worth=0.0)
    s2, p2, _ = insert_slots(base.steps, base.positions, None, ps.xy, ps.slots, None, m)
    assert len(s1) <= len(s0) and travel(p1) <= travel(p0) + 1e-6
    assert len(s2) <= len(s1)
    for s, p in ((s0, p0), (s1, p1), (s2, p2)):
        d = {"format": "coverplan-plan/1", "machine": m.to_dict(), "n_points": len(ps), "steps": s.tolist()}
        d.update(positions=p.tolist(), metrics={"steps": len(s), "travel": travel(p)}, slots=ps.slots)
        assert_valid_plan(ps.xy, d)


# ---------------------------------------------------------------- the door and the check of the returned plan


@pytest.mark.parametrize(
    "slots, says",
    [
        ([[0, 1, 2], [2, 3]], "slots 0 and 1 share point 2"),
        ([[0, 1], [3]], "slot 1 has 1 hit"),
        ([[0, 1], [3, 99]], "a slot must list point indices in 0..5"),
        ([[0, 1, 0]], "slot 0 lists point 0 more than once"),
        ([[0, 1], [2.0, 3.0]], "a slot must list point indices in 0..5"),
        ("0,1", "slots must be a list"),
    ],
)
def test_bad_slots_are_refused_at_the_door_in_one_line(slots, says):
    from coverplan.exceptions import InputError

    ps = PointSet(xy=np.column_stack([np.arange(6.0), np.zeros(6)]), tool=np.zeros(6, dtype=np.int64), tools=[])
    ps.slots = slots
    with pytest.raises(InputError, match=says) as e:
        solve(ps, Machine(heads=2), time_limit=1)
    assert "\n" not in str(e.value)


def test_the_plan_that_solve_returns_is_checked_after_the_slots(monkeypatch):
    """A slot stage that broke a run would not get its plan out of solve: the contract check comes last."""
    import coverplan.order.slots as S
    import coverplan.planner.stages as stages

    real = S.with_slot_runs

    def broken(*a, **kw):
        p = real(*a, **kw)
        p.steps = p.steps[::-1].copy()  # same points, travel and steps, but the steps of no slot in order
        p.steps[[0, -1]] = p.steps[[-1, 0]]
        p.positions = p.positions[::-1].copy()
        p.positions[[0, -1]] = p.positions[[-1, 0]]
        return p

    monkeypatch.setattr(stages, "with_slot_runs", broken)
    with pytest.raises(RuntimeError, match="invalid plan"):
        solve(board_with_slots(n_holes=20), time_limit=2, tools="merge")


def test_the_single_head_order_drills_each_slot_in_a_row():
    ps = board_with_slots()
    p = solve(ps, time_limit=5, baseline=True).plan
    assert_valid_plan(ps.xy, p)
    where = np.empty(len(ps), dtype=np.int64)
    where[p.single_order] = np.arange(len(ps))
    for s in ps.slots:
        d = np.diff(where[s])
        assert np.all(d == 1) or np.all(d == -1)
    assert list(p.passes[0].__dict__) and [int(v) for v in ps.tool[p.single_order]] == sorted(ps.tool.tolist())


def test_the_stage_compiles_its_kernels_before_its_clock_runs():
    """After the toy set, planning real slots compiles nothing more (no new signature of any kernel)."""
    m = Machine(heads=2)
    compile_kernels(m)
    toy_insert(m)  # loaded from the cache when compile_kernels found them there
    before = {kernel: len(kernel.signatures) for kernel in ENTRY_KERNELS}
    assert all(before.values()), "a kernel the stage calls was not compiled by the toy set"
    ps = _random_slots(40, 3, holes=120)
    sub = PointSet(xy=ps.xy[:120], tool=np.zeros(120, dtype=np.int64), tools=[])
    base = solve(sub, m, search="none").plan
    insert_slots(base.steps, base.positions, None, ps.xy, ps.slots, None, m)
    assert {kernel: len(kernel.signatures) for kernel in ENTRY_KERNELS} == before
