"""The one time type: what a Clock answers, its sub-clocks, and that no other module builds a deadline."""

from __future__ import annotations

import ast
import re
import time
from pathlib import Path

import pytest

from coverplan.clock import Clock

SRC = Path(__file__).resolve().parents[1] / "src" / "coverplan"

#: the modules that may build a deadline: the clock itself and the budget that hands out clocks by share
ALLOWED = {"clock.py", "planner/budget.py"}


def test_no_deadline_no_stop_never_ends():
    c = Clock()
    assert not c.over() and c.fits(1e9) and c.left() is None and not c.timed() and c.used() is None
    assert c.end == float("inf") and c.part(5.0).deadline is not None and c.share(0.5).deadline is None


def test_of_builds_the_clock_of_a_call_once():
    far = Clock.of(1000.0)
    assert not far.over() and far.fits(10.0) and not far.fits(2000.0) and 990.0 < far.left() <= 1000.0
    assert Clock.of(None).deadline is None and Clock.of(None, lambda: False).timed()
    assert Clock.of(5.0, clock=far) is far  # a clock given is the call's own
    assert Clock.of(0.0).over() and Clock.of(-1.0).left() == 0.0


def test_the_stop_ends_a_clock_and_travels_to_its_parts():
    asked = {"stop": False}
    c = Clock.of(1000.0, lambda: asked["stop"])
    parts = [c.part(10.0), c.part(None), c.share(0.5), c.later(1.0)]
    assert not any(p.over() for p in parts + [c])
    asked["stop"] = True
    assert c.over() and c.stopped() and not c.fits(0.0) and c.left() == 0.0
    assert all(p.over() for p in parts)
    assert not c.with_stop(None).over()  # the same deadline without the stop


def test_a_part_ends_no_later_than_its_parent():
    parent = Clock.of(100.0)
    assert parent.part(1000.0).deadline <= parent.deadline
    assert parent.part(1.0).deadline < parent.deadline
    assert parent.part(None).deadline == parent.deadline
    spent = Clock(time.perf_counter() - 1.0)
    assert spent.part(5.0).over()
    assert spent.part(5.0, least=100.0).left() > 50.0  # unless it is given a least time to start in


def test_a_share_is_its_fraction_of_the_time_left():
    c = Clock.of(100.0)
    half, rest = c.share(0.5), c.share(1.0, keep=40.0)
    assert 45.0 < half.left() <= 50.0 and 55.0 < rest.left() <= 60.0
    assert half.deadline <= c.deadline and rest.deadline <= c.deadline
    assert c.share(0.5, keep=1000.0).over()  # nothing left once keep is set aside


def test_later_moves_the_deadline_and_used_measures_the_part_spent():
    c = Clock.of(100.0)
    assert c.later(10.0).deadline == pytest.approx(c.deadline + 10.0) and Clock().later(10.0).deadline is None
    assert 0.0 <= c.used() < 0.5 and Clock(time.perf_counter() - 1.0).used() == 1.0


def _wall_clock_call(node) -> bool:
    """``time.perf_counter()``, ``time.monotonic()``, ``time.time()`` (or the bare names)."""
    if not isinstance(node, ast.Call):
        return False
    f = node.func
    name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else None
    return name in ("perf_counter", "monotonic", "time") and (
        isinstance(f, ast.Name) or (isinstance(f.value, ast.Name) and f.value.id == "time")
    )


def _deadlines_built(path: Path) -> list[str]:
    """Where ``path`` builds a deadline: a wall-clock reading plus seconds (``time.perf_counter() + s``, or
    ``t0 + s`` with ``t0`` a wall-clock reading of the module), or an assignment to a name or attribute
    ``deadline``.  A ``t0`` that is no wall-clock reading (a simulated time, a step index) is no deadline."""
    text = path.read_text(encoding="utf-8")
    tree = ast.parse(text)
    readings = {
        t.id
        for node in ast.walk(tree)
        if isinstance(node, ast.Assign) and _wall_clock_call(node.value)
        for t in node.targets
        if isinstance(t, ast.Name)
    }
    # ``a + time.perf_counter() - t0`` adds an elapsed time to ``a``: no deadline
    elapsed = {
        id(node.left)
        for node in ast.walk(tree)
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Sub) and isinstance(node.left, ast.BinOp)
    }
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add) and id(node) not in elapsed:
            for side in (node.left, node.right):
                if _wall_clock_call(side) or (isinstance(side, ast.Name) and side.id in readings):
                    found.append(node.lineno)
                    break
        elif isinstance(node, (ast.Assign, ast.AugAssign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                for leaf in ast.walk(t):
                    name = leaf.attr if isinstance(leaf, ast.Attribute) else getattr(leaf, "id", None)
                    if name == "deadline" and getattr(node, "value", None) is not None:
                        found.append(node.lineno)
    lines = text.splitlines()
    # the plain text forms too, whatever the parse above makes of them
    for no, line in enumerate(lines, 1):
        if re.search(r"(perf_counter|monotonic|time\.time)\(\)\s*\+|\bdeadline\s+=\s", line.split("#", 1)[0]):
            found.append(no)
    return [f"{no}: {lines[no - 1].strip()}" for no in sorted(set(found))]


def test_no_module_but_the_clock_and_the_budget_builds_a_deadline():
    bad = []
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC).as_posix()
        if rel in ALLOWED:
            continue
        bad += [f"{rel}:{hit}" for hit in _deadlines_built(path)]
    assert not bad, "build the deadline with coverplan.clock (Clock.of, part, share) instead:\n" + "\n".join(bad)


def test_the_deadline_check_finds_what_it_looks_for(tmp_path):
    # a test that cannot fail is a defect: each form is found, a simulated time is not
    forms = [
        "import time\nend = time.perf_counter() + 5.0\n",
        "import time\nt0 = time.perf_counter()\nx = t0 + 2.0\n",
        "import time\nwait = time.monotonic() + 1\n",
        "deadline = None\n",
        "class A:\n    def f(self, d):\n        self.deadline = d\n",
        "import time\nlimit = 3.0 + time.perf_counter()\n",
    ]
    for i, text in enumerate(forms):
        f = tmp_path / f"m{i}.py"
        f.write_text(text)
        assert _deadlines_built(f), text
    ok = tmp_path / "ok.py"
    ok.write_text(
        "import time\n"
        "def step(free, spent, t):\n"
        "    t0 = float(free.max())\n"
        "    spent = spent + time.perf_counter() - t\n"
        "    return t0 + 1.0, dict(deadline=None)\n"
    )
    assert _deadlines_built(ok) == []
