"""The plan file: coverplan's checker gives the contract checker's verdict on every plan;
reading a plan file never ends in anything but a plan or one clear error."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import tamper
from conftest import _VERIFIER, VERIFY_SCRIPT

from coverplan.exceptions import InputError
from coverplan.io import write_points_csv
from coverplan.plan import Plan, check_plan, read_plan_json


@pytest.fixture(scope="module")
def bases():
    return tamper.base_plans(seed=0)


def test_both_checkers_agree_on_tampered_plans(bases):
    dis, valid, invalid = tamper.disagreements(_VERIFIER, bases, trials=800, seed=1)
    assert dis == []
    assert valid >= 50 and invalid >= 400  # the mutations reach both verdicts


def test_base_plans_are_valid(bases):
    for pts, d in bases:
        assert check_plan(pts, d) == [] and tamper.contract_verdict(_VERIFIER, pts, d)


def _case(d, path, value):
    d = json.loads(json.dumps(d))
    node = d
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return d


@pytest.mark.parametrize(
    "path,value",
    [
        (("metrics", "travel"), float("nan")),
        (("metrics", "travel"), float("inf")),
        (("metrics", "travel"), "1.0"),
        (("steps", 0, 0), 5.4),
        (("steps", 0, 0), "5"),
        (("steps", 0, 0), 2**70),
        (("steps", 0, 0), True),
        (("machine", "robots"), 2.7),
        (("machine", "robots"), 2.0),
        (("machine", "robots"), True),
        (("machine", "spacing"), "sideways"),
        (("n_points",), 14.0),
        (("metrics", "steps"), True),
        (("positions", 0, 0), float("nan")),
    ],
)
def test_exact_cases_are_invalid_for_both(bases, path, value):
    pts, base = bases[1]  # K = 2
    d = _case(base, path, value)
    problems = check_plan(pts, d)
    assert problems, path
    assert all(len(p) < 400 for p in problems)
    assert not tamper.contract_verdict(_VERIFIER, pts, d)
    with pytest.raises(InputError):  # never a bare exception out of the structure reader either
        if path[0] in ("steps", "machine", "n_points"):
            Plan.from_dict(d)
        else:
            raise InputError("only a rule, not the structure, is broken")


def test_check_plan_never_raises_on_odd_objects():
    pts = np.zeros((3, 2))
    deep = cur = []
    for _ in range(10**5):
        nxt = []
        cur.append(nxt)
        cur = nxt
    for odd in [
        None,
        [],
        "plan",
        5,
        {"machine": None},
        {"machine": {"robots": 10**30}},
        {"machine": {"robots": 2, "delta": 8, "s_min": 96}, "steps": deep},
        {"machine": {"robots": 2, "delta": 8, "s_min": 96}, "steps": [[0, 1]], "positions": deep},
    ]:
        assert check_plan(pts, odd)


def test_read_plan_json_refuses_what_is_not_a_plan(tmp_path):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 10**5 + "]" * 10**5)
    nested = tmp_path / "nested.json"
    nested.write_text('{"a":' * 10**5 + "1" + "}" * 10**5)
    for path, what in [(deep, "nested"), (nested, "nested"), ("/dev/zero", "binary")]:
        with pytest.raises(InputError, match=what):
            read_plan_json(path)
    arr = tmp_path / "list.json"
    arr.write_text("[1, 2]")
    with pytest.raises(InputError, match="object"):
        read_plan_json(arr)
    big = tmp_path / "big.json"
    with open(big, "wb") as f:
        f.truncate(3 * 2**30)  # sparse: refused from its size, never read
    with pytest.raises(InputError, match="larger"):
        read_plan_json(big)
    small = tmp_path / "small.json"
    small.write_text('{"format": "coverplan-plan/1"}' + " " * 5000)
    with pytest.raises(InputError, match="larger"):
        read_plan_json(small, max_bytes=1000)


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "coverplan.cli.app", *map(str, args)], capture_output=True, text=True, timeout=300
    )


def test_verify_exit_codes_match_the_contract_checker(tmp_path, bases):
    pts, base = bases[1]
    csv = tmp_path / "pts.csv"
    write_points_csv(csv, pts)
    cases = {
        "valid": base,
        "nan_travel": _case(base, ("metrics", "travel"), float("nan")),
        "fractional_index": _case(base, ("steps", 0, 0), 5.4),
        "string_index": _case(base, ("steps", 0, 0), "5"),
        "robots_2.7": _case(base, ("machine", "robots"), 2.7),
        "spacing": _case(base, ("machine", "spacing"), "sideways"),
        "huge_index": _case(base, ("steps", 0, 0), 2**70),
        "no_steps": {k: v for k, v in base.items() if k != "steps"},
        "machine_list": _case(base, ("machine",), [1, 2]),
    }
    files = {}
    for name, d in cases.items():
        files[name] = tmp_path / f"{name}.json"
        files[name].write_text(json.dumps(d))
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 10**5 + "]" * 10**5)
    files["deep"] = deep
    files["zero"] = "/dev/zero"
    notjson = tmp_path / "text.json"
    notjson.write_text("hello")
    files["not_json"] = notjson
    lst = tmp_path / "list.json"
    lst.write_text("[]")
    files["list"] = lst
    files["missing"] = tmp_path / "missing.json"
    want = {"valid": 0, "deep": 2, "zero": 2, "not_json": 2, "list": 2, "missing": 2}
    for name, f in files.items():
        r = _cli("verify", csv, f)
        assert r.returncode == want.get(name, 1), (name, r.stdout, r.stderr)
        assert "internal error" not in r.stderr and "Traceback" not in r.stderr, name
        assert len(r.stdout) + len(r.stderr) < 5000
        if name == "zero":  # the contract checker reads a stream whole: not run on an endless one
            continue
        c = subprocess.run(
            [sys.executable, str(VERIFY_SCRIPT), str(csv), str(f)], capture_output=True, text=True, timeout=120
        )
        if name == "list":  # a JSON document, not an object: "not a plan" (2) here, a broken rule (1) there
            assert c.returncode == 1
            continue
        assert c.returncode == r.returncode, (name, c.stdout, r.stdout)
    r = _cli("verify", tmp_path / "nope.csv", files["valid"])
    assert r.returncode == 2 and "error" in r.stderr


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs a FIFO")
def test_plan_from_a_fifo_ends(tmp_path):
    fifo = tmp_path / "plan.fifo"
    os.mkfifo(fifo)
    w = subprocess.Popen(
        [
            sys.executable,
            "-c",
            f"import sys\nf = open({str(fifo)!r}, 'w')\n"
            "try:\n    while True: f.write(' ' * 65536)\nexcept BrokenPipeError: pass\n",
        ]
    )
    try:
        with pytest.raises(InputError, match="more than"):
            read_plan_json(fifo, max_bytes=2**20)
    finally:
        w.kill()
        w.wait()


@pytest.mark.parametrize(
    "kw,match",
    [
        ({"points": np.array([[1 + 2j, 3.0], [4.0, 5.0]])}, "complex"),
        ({"points": [[1j, 2], [3, 4]]}, "complex"),
        ({"points": [["1", "2"], ["3", "4"]]}, "numbers"),
        ({"seed": 1.5}, "seed"),
        ({"seed": 2**64}, "seed"),
        ({"seed": 2**63}, "seed"),
        ({"seed": -1}, "seed"),
        ({"seed": True}, "seed"),
        ({"passes": np.zeros((2, 2), dtype=int)}, "passes"),
        ({"passes": np.zeros(4)}, "passes"),
        ({"passes": np.zeros(3, dtype=int)}, "passes"),
    ],
)
def test_api_door_refuses(kw, match):
    import coverplan

    args = {"points": np.array([[0.0, 0.0], [100.0, 1.0], [5.0, 30.0], [110.0, 31.0]])} | kw
    with pytest.raises(InputError, match=match):
        coverplan.solve(args.pop("points"), **args)


def test_api_door_takes_whole_numpy_seeds():
    import coverplan

    pts = np.array([[0.0, 0.0], [100.0, 1.0], [5.0, 30.0], [110.0, 31.0]])
    a = coverplan.solve(pts, seed=np.int64(2**63 - 1)).plan
    assert a.n_steps == 2


def _round_trip(p: Plan) -> Plan:
    """``p`` written as the plan file's text and read back."""
    q = Plan.from_dict(json.loads(p.to_json_text()))
    assert q.to_dict() == p.to_dict() and q.to_json_text() == p.to_json_text()
    return q


def test_plan_round_trips_with_passes_baseline_and_time():
    from conftest import assert_valid_plan

    from coverplan import Machine, SolveParams, solve
    from coverplan.plan import Metrics, PassRecord, SplitRecord, TimeMetrics

    pts = np.random.default_rng(3).uniform(0, [300, 80], (180, 2))
    passes = np.repeat([0, 1, 2], 60)
    p = solve(pts, Machine(2), SolveParams(baseline=True, kinematics="laser", threads=1), passes=passes).plan
    q = _round_trip(p)
    assert_valid_plan(pts, q.to_dict())
    assert isinstance(q.metrics, Metrics) and isinstance(q.metrics.time, TimeMetrics)
    assert q.metrics.gain == p.metrics.gain and q.metrics.single_robot_travel == p.metrics.single_robot_travel
    assert q.metrics.time.synchronous == p.metrics.time.synchronous and q.metrics.chosen == p.metrics.chosen
    assert isinstance(q.split, SplitRecord) and q.split.passes == 3 and q.split.full == p.split.full
    assert all(isinstance(r, PassRecord) for r in q.passes) and [r.pass_id for r in q.passes] == [0, 1, 2]
    assert sum(r.steps for r in q.passes) == q.n_steps and sum(r.points for r in q.passes) == 180
    assert np.array_equal(q.step_pass, p.step_pass) and not q.interrupted


def test_interrupted_plan_round_trips():
    from coverplan import Machine, SolveParams, solve

    pts = np.random.default_rng(4).uniform(0, [300, 80], (400, 2))
    ordering = {"started": False}

    def progress(stage, fraction):
        ordering["started"] |= stage == "order"

    p = solve(
        pts, Machine(2), SolveParams(baseline=True, threads=1), progress=progress, stop=lambda: ordering["started"]
    ).plan
    assert p.interrupted and p.metrics.single_robot_travel is None  # the baseline is skipped once stopped
    d = p.to_dict()
    assert d["interrupted"] is True and check_plan(pts, d) == []
    assert _round_trip(p).interrupted


def test_exact_plan_round_trips():
    from coverplan.optimum import joint_optimum
    from coverplan.plan import OptimumStats

    pts = np.array([[0.0, 0.0], [100.0, 1.0], [5.0, 30.0], [110.0, 31.0], [50.0, 60.0]])
    e = joint_optimum(pts, time_limit=None)  # proven optimal however busy the machine
    q = _round_trip(e)
    assert isinstance(q.optimum, OptimumStats) and q.optimum.optimal and q.optimum.partitions == e.optimum.partitions


def test_slots_block_round_trip_and_checks():
    from coverplan.machine import Machine

    pts = np.array([[0.0, 0.0], [0.2, 0.0], [0.4, 0.0], [100.0, 0.0]])
    steps = [[0, 3], [1, -1], [2, -1]]
    pos = [[0.0, 0.0, 100.0, 0.0], [0.2, 0.0, 100.0, 0.0], [0.4, 0.0, 100.0, 0.0]]
    p = Plan(machine=Machine(2), n_points=4, steps=steps, positions=pos, slots=[[2, 1, 0]])
    d = p.to_dict()
    assert d["slots"] == [[2, 1, 0]] and Plan.from_dict(d).slots == [[2, 1, 0]]
    assert check_plan(pts, d) == [] and _VERIFIER.check(pts, d)[0] == []
    assert "slots" not in Plan(machine=Machine(2), n_points=4, steps=steps, positions=pos).to_dict()
    for bad in ([[0, 2, 1]], [[0, 3]], [[0, 1], [1, 2]], [[0]], [[0, 9]], "x"):
        mine, theirs = check_plan(pts, dict(d, slots=bad)), _VERIFIER.check(pts, dict(d, slots=bad))[0]
        assert mine and theirs, bad
        assert mine == theirs, bad


def test_with_sequence_rebuilds_from_the_new_steps_with_the_weight_given():
    """The one rebuild of a plan: travel, steps, step passes, the passes' step counts and the gain of Eq. 5
    (with the caller's weight, whatever the metrics recorded) follow the new sequence; the plan given is kept."""
    from coverplan.machine import Machine
    from coverplan.metrics import closed_travel, gain
    from coverplan.plan import PassRecord
    from coverplan.plan.sequence import with_sequence

    pts = np.array([[0.0, 0.0], [100.0, 0.0], [5.0, 3.0], [20.0, 0.0]])
    passes = np.array([0, 0, 1, 1])
    steps = np.array([[0, 1], [2, -1], [3, -1]])
    pos = np.array([[0.0, 0.0, 100.0, 0.0], [5.0, 3.0, 100.0, 3.0], [20.0, 0.0, 116.0, 0.0]])
    p = Plan(machine=Machine(2), n_points=4, steps=steps, positions=pos, step_pass=np.array([0, 1, 1]))
    p.passes = [PassRecord(0, 2, 1, 1), PassRecord(1, 2, 2, 0)]
    p.metrics.single_robot_travel, p.metrics.weight = 250.0, 0.5
    new_steps, new_pos = np.array([[0, 1], [3, -1], [2, -1]]), pos[[0, 2, 1]]
    q = with_sequence(p, new_steps, new_pos, passes, 0.8)
    assert q.n_steps == 3 and q.travel == pytest.approx(closed_travel(new_pos))
    assert q.step_pass.tolist() == [0, 1, 1] and [r.steps for r in q.passes] == [1, 2]
    assert q.metrics.gain == pytest.approx(gain(4, 3, q.travel, 250.0, 0.8))
    assert check_plan(pts, q.to_dict()) == []
    assert p.steps.tolist() == steps.tolist() and p.metrics.gain is None  # the plan given is not changed
    one = with_sequence(p, np.array([[0, 1], [2, 3]]), pos[:2], passes, 0.8, n_points=4)
    assert one.n_steps == 2 and [r.steps for r in one.passes] == [1, 1]
