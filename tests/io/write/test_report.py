"""The job report of a hand-made plan: every figure by hand, the three formats, the geometry note and its
what-if estimates within their clock."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from coverplan.clock import Clock
from coverplan.exceptions import InputError
from coverplan.io import PointSet
from coverplan.io.write.report import report_table, report_text
from coverplan.kinematics import preset
from coverplan.machine import Machine
from coverplan.plan import Plan
from coverplan.planner.report import job_report


def hand_plan():
    # two passes: T01 (points 0-3, steps 0-1), T02 (points 4-5, step 2 head 0, step 3 head 1)
    xy = np.array([[0, 0], [100, 0], [10, 0], [110, 0], [20, 0], [120, 5]], dtype=float)
    steps = np.array([[0, 1], [2, 3], [4, -1], [-1, 5]])
    pos = np.array([[0, 0, 100, 0], [10, 0, 110, 0], [20, 0, 116, 0], [4, 0, 120, 5]], dtype=float)
    tools = [
        {"index": 0, "name": "T01", "diameter": 0.3, "plated": True, "max_hits": 1},
        {"index": 1, "name": "T02", "diameter": 0.8, "plated": True},
    ]
    ps = PointSet(xy=xy, tool=np.array([0, 0, 0, 0, 1, 1]), tools=tools)
    plan = Plan(machine=Machine(2), n_points=6, steps=steps, positions=pos, step_pass=np.array([0, 0, 1, 1]))
    return plan, ps


def test_figures_by_hand():
    plan, ps = hand_plan()
    rep = job_report(plan, ps)
    a, b = rep.passes
    assert (a.bit, a.size, a.holes, a.steps, a.hits_per_head) == ("T01", 0.3, 4, 2, [2, 2])
    assert (b.bit, b.holes, b.steps, b.hits_per_head) == ("T02", 2, 2, [1, 1])
    # limit 1 hit: both heads change at step 1, one stop
    assert (a.bit_changes, a.stops, b.bit_changes) == (2, 1, 0)
    assert rep.bits == {"changes": 2, "stops": 1, "synchronised": 2}
    assert rep.hits_per_bit == [[1, 1, 1], [1, 1, 1]]
    # travel: moves 0->1: 10, 1->2: 10, 2->3: 16, 3->0 (closing): 20
    assert a.travel == pytest.approx(20.0) and b.travel == pytest.approx(36.0)
    assert rep.totals["travel"] == pytest.approx(plan.metrics.travel) == pytest.approx(56.0)
    assert rep.totals["hits_per_head"] == [3, 3] and rep.totals["synchronised_share"] == 1.0


def test_seconds_split_sums_to_the_makespan():
    from dataclasses import replace

    from coverplan.kinematics import time_plan

    plan, ps = hand_plan()
    # without a controller each head changes its tool when it next works: head 0 at step 2, head 1 at step 3;
    # run by a controller (the preset's [controller]) one M6 changes every head's tool, at step 2
    for spec, tool_s in ((replace(preset("mechanical"), controller=None), 16.0), (preset("mechanical"), 8.0)):
        rep = job_report(plan, ps, spec=spec)
        s = rep.totals["seconds"]
        full = time_plan(plan, spec, points=ps).makespan
        assert s["total"] == pytest.approx(full)
        assert s["bit_changes"] == pytest.approx(spec.bit_change_s) and s["tool_changes"] == pytest.approx(tool_s)
        assert s["dwell"] == pytest.approx(4 * 0.15)
        assert sum(p.seconds["total"] for p in rep.passes) == pytest.approx(full)


def test_formats():
    plan, ps = hand_plan()
    rep = job_report(plan, ps)
    d = json.loads(report_text(rep, "json"))
    assert d["totals"]["bit_changes"] == 2 and len(d["passes"]) == 2
    rows = list(csv.reader(io.StringIO(report_text(rep, "csv"))))
    assert rows[0][:3] == ["pass", "bit", "size_mm"] and rows[-1][0] == "total" and len(rows) == 4
    md = report_text(rep, "md")
    assert "| 0 | T01 |" in md and "synchronised 2 / 2 (100 %)" in md
    assert report_table(rep)["rows"][-1][0] == "total"
    with pytest.raises(InputError):
        report_text(rep, "txt")


def narrow_plan():
    rng = np.random.default_rng(2)
    xy = np.column_stack([rng.uniform(0, 40, 30), rng.uniform(0, 60, 30)])  # 40 mm wide < 96 - 16
    steps = np.arange(30)[:, None] * np.array([1, 0]) + np.array([0, -1])
    steps[:, 0] = np.arange(30)
    from coverplan.order.idle import tuple_positions

    m = Machine(2)
    pos = tuple_positions(xy, steps, m.sep, m.window)
    return Plan(machine=m, n_points=30, steps=steps, positions=pos), xy


def test_a_narrow_board_gets_the_panel_estimate():
    plan, xy = narrow_plan()
    rep = job_report(plan, xy)
    assert any("narrower than s_min - 2*delta = 80 mm" in w for w in rep.why)
    panel = next(w for w in rep.why if w.startswith("a 2 x 1 panel"))
    pairs = int(panel.split(": ")[1].split(" pairs")[0])
    assert pairs > 20  # the copies pair with each other
    assert any(w.startswith("heads spaced s_min = ") for w in rep.why)
    assert not any("not computed" in n for n in rep.notes)


@pytest.mark.parametrize("clock", [Clock.of(0.0), Clock(stop=lambda: True)])
def test_the_estimate_that_does_not_fit_its_clock_is_left_out_with_a_note(clock):
    plan, xy = narrow_plan()
    rep = job_report(plan, xy, clock=clock, within="the time limit")
    assert any("narrower than s_min - 2*delta = 80 mm" in w for w in rep.why)  # the why without the what-if
    assert not any(w.startswith(("a 2 x 1 panel", "heads spaced")) for w in rep.why)
    missing = [n for n in rep.notes if "not computed" in n]
    assert len(missing) == 1 and missing[0].endswith("did not fit in the time limit")
    assert missing[0] in report_text(rep, "md")


def test_a_split_cut_short_by_the_clock_leaves_the_estimate_out(monkeypatch):
    # a split that returns without proving its pairs the most (the clock ended its matching) is no estimate
    import coverplan.planner.report as report_module

    real = report_module.split

    def cut_short(*args, **kwargs):
        s = real(*args, **kwargs)
        s.certified = False
        return s

    monkeypatch.setattr(report_module, "split", cut_short)  # where the report stage calls it
    plan, xy = narrow_plan()
    rep = job_report(plan, xy)
    assert not any(w.startswith("a 2 x 1 panel") for w in rep.why)
    assert [n for n in rep.notes if "not computed" in n][0].endswith("did not fit in 10 s")
