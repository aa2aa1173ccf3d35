"""--objective time: 2-opt on true move times."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
from conftest import assert_valid_plan

import coverplan
from coverplan import Machine, Plan
from coverplan.kinematics import pair_move_time, preset
from coverplan.order.timed import time_two_opt


def _plan_cli(src, out, *options) -> dict:
    """``coverplan plan SRC -o OUT OPTIONS -q`` in a subprocess (must succeed); the plan file read back."""
    cmd = [sys.executable, "-m", "coverplan.cli.app", "plan", str(src), "-o", str(out), *options, "-q"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return json.loads(out.read_text())


def _closed_time(pos, spec):
    return float(pair_move_time(pos, np.roll(pos, -1, axis=0), spec).sum())


def test_two_opt_on_move_times_never_slower_and_keeps_the_plan_valid():
    rng = np.random.default_rng(5)
    pts = np.column_stack([rng.uniform(0, 400, 600), rng.uniform(0, 300, 600)])
    spec = preset("laser")
    p = coverplan.solve(pts, Machine(2), search="none", threads=1).plan
    order = rng.permutation(p.n_steps)  # a poor order: much to gain
    steps, pos = p.steps[order], p.positions[order]
    s2, p2, info = time_two_opt(steps, pos, spec)
    assert info["moves"] > 0
    assert _closed_time(p2, spec) < _closed_time(pos, spec)
    assert sorted(map(tuple, s2.tolist())) == sorted(map(tuple, steps.tolist()))
    assert_valid_plan(pts, Plan(Machine(2), 600, s2, p2))


def test_objective_time_is_not_slower_than_travel(tmp_path, data_dir):
    src = data_dir / "tsplib" / "pcb1173.tsp"
    span = {}
    for objective in ("travel", "time"):
        d = _plan_cli(
            src, tmp_path / f"{objective}.json", "--fit", "450", "--kinematics", "laser", "--objective", objective
        )
        span[objective] = d["metrics"]["time"]["synchronous"]
    assert span["time"] <= span["travel"]


def test_objective_time_pairs_similar_dwell(tmp_path):
    # two dwell classes (0.05 s and 1 s) mixed at random: with --objective time steps mix them less
    rng = np.random.default_rng(9)
    n = 800
    pts = np.column_stack([rng.uniform(0, 400, n), rng.uniform(0, 200, n)])
    dwell = np.where(rng.random(n) < 0.5, 0.05, 1.0)
    src = tmp_path / "dwell.csv"
    src.write_text(
        "x,y,dwell\n"
        + "".join(f"{float(x)!r},{float(y)!r},{float(d)!r}\n" for (x, y), d in zip(pts, dwell, strict=True))
    )
    mixed, span = {}, {}
    for objective in ("travel", "time"):
        d = _plan_cli(src, tmp_path / f"{objective}.json", "--kinematics", "mechanical", "--objective", objective)
        steps = np.asarray(d["steps"])
        full = steps[(steps >= 0).all(axis=1)]
        mixed[objective] = int((dwell[full[:, 0]] != dwell[full[:, 1]]).sum())
        span[objective] = d["metrics"]["time"]["synchronous"]
        assert_valid_plan(pts, d)
    assert mixed["time"] < mixed["travel"]
    assert span["time"] < span["travel"]
