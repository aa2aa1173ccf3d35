"""Seeded plan tampering: valid plans mutated in every way a plan file can be broken.

Used by test_plan.py and test_faults.py to hold coverplan's own checker to the
contract's: both must give the same verdict (valid / invalid) on every plan.
"""

from __future__ import annotations

import copy
import json

import numpy as np

from coverplan.plan import check_plan

BAD_VALUES = [
    float("nan"),
    float("inf"),
    float("-inf"),
    "5",
    "x",
    "",
    True,
    False,
    None,
    5.4,
    2.0,
    0.5,
    2**70,
    -(2**70),
    2**63,
    -1,
    -2,
    0,
    1,
    3,
    [],
    {},
    [1],
    [[1]],
    [[[0]]],
    1e308,
    -1e308,
    10**400,
    "NaN",
    "gantry",
    "paper",
    "Gantry",
]

TOP_KEYS = ["format", "machine", "n_points", "steps", "positions", "metrics"]


def base_plans(seed: int = 0) -> list[tuple[np.ndarray, dict]]:
    """Small valid plans (points, plan dict) for K = 1..4 under both spacing rules."""
    import coverplan

    rng = np.random.default_rng(seed)
    out = []
    for k, spacing, n in [
        (1, "gantry", 9),
        (2, "gantry", 14),
        (2, "paper", 11),
        (3, "gantry", 16),
        (3, "paper", 13),
        (4, "gantry", 20),
    ]:
        pts = np.column_stack([rng.uniform(0, 320, n), rng.uniform(0, 40, n)])
        pts[: n // 3] = pts[n // 3 : 2 * (n // 3)]  # some duplicates
        p = coverplan.solve(pts, coverplan.Machine(heads=k, spacing=spacing), seed=seed).plan
        out.append((pts, json.loads(p.to_json_text())))
    return out


def _pick(rng, seq):
    return seq[int(rng.integers(len(seq)))]


def mutate(plan: dict, rng: np.random.Generator) -> tuple[dict, str]:
    """One random mutation of a deep copy of ``plan``; returns it and what was done."""
    d = copy.deepcopy(plan)
    t = len(d["steps"])
    k = len(d["steps"][0])
    op = int(rng.integers(14))
    bad = _pick(rng, BAD_VALUES)
    if op == 0:  # a top-level value replaced or removed
        key = _pick(rng, TOP_KEYS)
        if rng.random() < 0.3:
            d.pop(key, None)
            return d, f"del {key}"
        d[key] = copy.deepcopy(bad)
        return d, f"{key} = {bad!r:.40}"
    if op == 1:  # a machine value
        key = _pick(rng, ["robots", "delta", "s_min", "spacing"])
        if rng.random() < 0.25:
            d["machine"].pop(key, None)
            return d, f"del machine.{key}"
        if key == "robots" and rng.random() < 0.5:
            d["machine"]["robots"] = k + _pick(rng, [-1, 1, 0.7, -0.3, 0.0])
        else:
            d["machine"][key] = copy.deepcopy(bad)
        return d, f"machine.{key} = {d['machine'][key]!r:.40}"
    if op == 2:  # a metrics value
        key = _pick(rng, ["steps", "travel"])
        r = rng.random()
        if r < 0.2:
            d["metrics"].pop(key, None)
            return d, f"del metrics.{key}"
        if r < 0.5 and key == "travel":
            d["metrics"]["travel"] = d["metrics"]["travel"] * (1 + _pick(rng, [1e-9, 1e-7, 1e-5, -1e-3]))
        elif r < 0.5:
            d["metrics"]["steps"] = _pick(rng, [t + 1, t - 1, float(t), str(t), t])
        else:
            d["metrics"][key] = copy.deepcopy(bad)
        return d, f"metrics.{key} = {d['metrics'][key]!r:.40}"
    if op == 3:  # one step entry
        i, j = int(rng.integers(t)), int(rng.integers(k))
        v = d["steps"][i][j]
        d["steps"][i][j] = copy.deepcopy(_pick(rng, [bad, float(v), str(v), v + 0.4, -1, v + 1, -2, 2**70]))
        return d, f"steps[{i}][{j}] = {d['steps'][i][j]!r:.40}"
    if op == 4:  # one position coordinate
        i, j = int(rng.integers(t)), int(rng.integers(2 * k))
        v = d["positions"][i][j]
        d["positions"][i][j] = copy.deepcopy(_pick(rng, [bad, v + 1e-9, v + 1e-3, v + 50.0, str(v), int(v), True]))
        return d, f"positions[{i}][{j}] = {d['positions'][i][j]!r:.40}"
    if op == 5:  # a row replaced by something else
        key = _pick(rng, ["steps", "positions"])
        i = int(rng.integers(t))
        d[key][i] = copy.deepcopy(_pick(rng, [bad, d[key][i][:-1], d[key][i] + [0], [d[key][i]], {}, "row"]))
        return d, f"{key}[{i}] = {d[key][i]!r:.40}"
    if op == 6:  # rows dropped or duplicated in both arrays (travel kept, or recomputed)
        i = int(rng.integers(t))
        if rng.random() < 0.5:
            del d["steps"][i], d["positions"][i]
        else:
            d["steps"].insert(i, list(d["steps"][i]))
            d["positions"].insert(i, list(d["positions"][i]))
        if rng.random() < 0.5 and d["steps"]:
            d["metrics"]["steps"] = len(d["steps"])
            d["metrics"]["travel"] = _travel(d["positions"])
        return d, f"row {i} dropped or duplicated"
    if op == 7:  # two steps swapped in order (a valid plan when the metrics follow)
        i, j = int(rng.integers(t)), int(rng.integers(t))
        for key in ("steps", "positions"):
            d[key][i], d[key][j] = d[key][j], d[key][i]
        if rng.random() < 0.7:
            d["metrics"]["travel"] = _travel(d["positions"])
        return d, f"steps {i}, {j} swapped"
    if op == 8:  # heads swapped within a step
        i = int(rng.integers(t))
        a, b = int(rng.integers(k)), int(rng.integers(k))
        s, p = d["steps"][i], d["positions"][i]
        s[a], s[b] = s[b], s[a]
        p[2 * a : 2 * a + 2], p[2 * b : 2 * b + 2] = p[2 * b : 2 * b + 2], p[2 * a : 2 * a + 2]
        d["metrics"]["travel"] = _travel(d["positions"])
        return d, f"heads {a}, {b} swapped at step {i}"
    if op == 9:  # extra nesting
        key = _pick(rng, ["steps", "positions", "machine", "metrics"])
        d[key] = [d[key]] if rng.random() < 0.5 else {"value": d[key]}
        return d, f"{key} nested"
    if op == 10:  # an idle head moved (valid while it keeps the rules, with travel recomputed)
        idle = [(i, r) for i in range(t) for r in range(k) if d["steps"][i][r] < 0]
        if not idle:
            return d, "no idle head"
        i, r = _pick(rng, idle)
        d["positions"][i][2 * r + int(rng.integers(2))] += float(_pick(rng, [1e-7, 0.5, -3.0, 40.0, -200.0]))
        d["metrics"]["travel"] = _travel(d["positions"])
        return d, f"idle head {r} at step {i} moved"
    if op == 11:  # harmless: an unknown key, the spacing key spelt out, format string details
        r = rng.random()
        if r < 0.4:
            d[_pick(rng, ["extra", "notes", "split"])] = copy.deepcopy(bad)
            return d, "extra key"
        if r < 0.7:
            d["machine"]["spacing"] = _pick(rng, ["gantry", "paper", "gantry ", "GANTRY", None, 1])
            return d, f"spacing = {d['machine']['spacing']!r}"
        d["format"] = _pick(rng, ["coverplan-plan/1", "coverplan-plan/2", "coverplan-plan/1 ", None])
        return d, f"format = {d['format']!r}"
    if op == 12:  # machine numbers changed (may make the plan break the rules)
        key = _pick(rng, ["delta", "s_min"])
        d["machine"][key] = d["machine"][key] * _pick(rng, [0.5, 0.99, 1.0, 1.01, 2.0, -1.0, 0.0])
        return d, f"machine.{key} = {d['machine'][key]!r}"
    # op 13: n_points
    d["n_points"] = _pick(rng, [d["n_points"] + 1, d["n_points"] - 1, float(d["n_points"]), str(d["n_points"]), bad])
    return d, f"n_points = {d['n_points']!r:.40}"


def _travel(positions) -> float:
    try:
        p = np.asarray(positions, dtype=float)
        return float(np.abs(p - np.roll(p, -1, axis=0)).max(axis=1).sum()) if len(p) > 1 else 0.0
    except (TypeError, ValueError):
        return 0.0


def as_file(d: dict) -> dict:
    """The plan as verify would read it back from a file (NaN and infinity as JSON's extensions)."""
    return json.loads(json.dumps(d))


def contract_verdict(verifier, points, d) -> bool:
    """True when verify_plan.py accepts the plan (its main() turns these exceptions into exit 1)."""
    try:
        problems, _ = verifier.check(points, d)
    except (TypeError, ValueError, OverflowError, RecursionError, MemoryError):
        return False
    return not problems


def own_verdict(points, d) -> bool:
    return not check_plan(points, d)


def disagreements(verifier, bases, trials: int, seed: int) -> tuple[list[str], int, int]:
    """Run ``trials`` mutations; returns (disagreements, valid count, invalid count)."""
    rng = np.random.default_rng(seed)
    out, valid, invalid = [], 0, 0
    for _ in range(trials):
        pts, base = bases[int(rng.integers(len(bases)))]
        d, what = mutate(base, rng)
        d = as_file(d)
        ours, theirs = own_verdict(pts, d), contract_verdict(verifier, pts, d)
        if ours != theirs:
            out.append(
                f"K={base['machine']['robots']} {what}: coverplan {'valid' if ours else 'invalid'}, "
                f"contract {'valid' if theirs else 'invalid'}"
            )
        valid += theirs
        invalid += not theirs
    return out, valid, invalid


__all__ = ["base_plans", "mutate", "as_file", "contract_verdict", "own_verdict", "disagreements"]
