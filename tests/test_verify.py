"""verify as a library: the input read as the plan recorded it, every rule checked, the motion too."""

from __future__ import annotations

import json

import numpy as np
import pytest

import coverplan
from coverplan import Machine
from coverplan.io import write_points_csv
from coverplan.io.read.recorded import input_block, read_input
from coverplan.verify import verify_plan


def _planned(tmp_path, fit=None):
    rng = np.random.default_rng(3)
    src = tmp_path / "pts.csv"
    write_points_csv(src, rng.uniform(0, 50, (40, 2)))
    read = {"fmt": None, "scale": None, "fit": fit, "units": None, "number_format": None, "zeros": None}
    ps = read_input(src, read)
    p = coverplan.solve(ps, Machine(2), search="none", threads=1).plan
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


def test_a_plan_of_two_files_and_a_transform_is_verified_on_both_files_mapped(tmp_path):
    from coverplan import InputError, Transform

    rng = np.random.default_rng(5)
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    write_points_csv(a, rng.uniform(0, 50, (20, 2)))
    write_points_csv(b, rng.uniform(60, 110, (15, 2)))
    read = {"fmt": None, "scale": None, "fit": None, "units": None, "number_format": None, "zeros": None}
    t = Transform.compose(scale_ppm=100, rotate=90.0, offset="5,-3")
    ps = read_input([a, b], read, transform=t)
    assert len(ps) == 35 and ps.meta["files"][1]["first"] == 20
    p = coverplan.solve(ps, Machine(2), search="none", threads=1).plan
    p.input = input_block(ps, [a, b], read, {"panel": None, "pitch": None, "gap": None}, "passes")
    assert p.input["path"] == f"{a} {b}" and [f["points"] for f in p.input["files"]] == [20, 15]
    assert p.input["transform"] == t.to_dict()
    plan = tmp_path / "plan.json"
    plan.write_text(p.to_json_text())
    v = verify_plan([a, b], plan)  # both files read again and mapped by the recorded transform
    assert v.problems == [] and v.plan.n_points == 35
    assert np.array_equal(v.points.xy, ps.xy)
    with pytest.raises(InputError, match="not the input it was planned for"):  # the files in another order
        verify_plan([b, a], plan)
    d = json.loads(plan.read_text())
    del d["input"]["transform"]
    plan.write_text(json.dumps(d))
    assert verify_plan([a, b], plan).problems  # without the transform the design points do not fit the plan
    with pytest.raises(InputError, match="2 files, 1 given"):
        verify_plan(a, plan)
