"""verify as a library: the input read as the plan recorded it, every rule checked, the motion too."""

from __future__ import annotations

import json

import numpy as np

import coverplan
from coverplan import Machine
from coverplan.io import write_points_csv
from coverplan.verify import input_block, read_input, verify_plan


def _planned(tmp_path, fit=None):
    rng = np.random.default_rng(3)
    src = tmp_path / "pts.csv"
    write_points_csv(src, rng.uniform(0, 50, (40, 2)))
    read = {"fmt": None, "scale": None, "fit": fit, "units": None, "number_format": None, "zeros": None}
    ps = read_input(src, read)
    p = coverplan.solve(ps, Machine(2), search="none", threads=1)
    p.input = input_block(ps, src, read, {"panel": None, "pitch": None, "gap": None}, "passes")
    out = tmp_path / "plan.json"
    out.write_text(p.to_json_text())
    return src, out


def test_a_plan_holds_on_the_input_read_as_recorded(tmp_path):
    src, plan = _planned(tmp_path, fit=450.0)
    v = verify_plan(src, plan)  # the recorded --fit 450 is applied again
    assert v.problems == [] and v.plan.n_points == 40 and v.motion is None
    assert float(v.points.xy.max()) > 400
    v = verify_plan(src, plan, kinematics="laser", spacing="paper")
    assert v.problems == [] and v.motion and v.plan.machine.spacing == "paper"


def test_a_broken_plan_is_reported(tmp_path):
    src, plan = _planned(tmp_path)
    d = json.loads(plan.read_text())
    d["steps"][0], d["steps"][1] = d["steps"][1], d["steps"][0]  # heads no longer at their points
    plan.write_text(json.dumps(d))
    assert verify_plan(src, plan).problems
