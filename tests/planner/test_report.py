"""The job report's why: the bound on the steps holds for the plan it is written for, slots included."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
from conftest import assert_valid_plan

import coverplan
from coverplan.io import PointSet

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "order"))
from test_slots import board_with_slots  # noqa: E402


def _bound(why: list[str]) -> tuple[int, int]:
    m = re.match(r"(\d+) steps for \d+ holes.*no plan has fewer than (\d+)", why[0])
    assert m, why[0]
    return int(m[1]), int(m[2])


def test_with_slots_the_bound_counts_the_slots_hits_that_pair():
    """Slots 60 mm apart on a 40 mm machine pair, and idle heads beside a run take holes: the split's bound over
    the holes in no slot would claim fewer pairs than the plan has."""
    slots = [((x, y), (x, y + 2.0)) for x in (5.0, 65.0) for y in (5.0, 25.0, 45.0)]
    ps = board_with_slots(n_holes=40, slots=slots, tools=False)
    p = coverplan.solve(ps, coverplan.Machine(2, 8.0, 40.0), report=True).plan
    assert_valid_plan(ps.xy, p)
    steps, lb = _bound(p.report.why)
    assert steps == p.n_steps and lb <= steps
    assert "slots' hits" in p.report.why[0]


def test_without_slots_the_bound_is_the_splits():
    rng = np.random.default_rng(4)
    ps = PointSet(xy=rng.uniform(0, [120, 60], (200, 2)), tool=np.zeros(200, dtype=np.int64), tools=[])
    p = coverplan.solve(ps, coverplan.Machine(2, 8.0, 40.0), report=True).plan
    steps, lb = _bound(p.report.why)
    assert lb == 200 - p.split.upper_bound and lb <= steps
