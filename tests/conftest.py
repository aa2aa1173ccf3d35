"""Shared test helpers: the independent contract checker and the data of ../shared, the planner's clock.

A checkout without ``../shared`` (or the folder ``COVERPLAN_SHARED`` names)
runs every test that does not need it: :func:`pytest_collection_modifyitems`
skips, in one line that says so, the tests that reach the contract checker or
the data (through the names below, their fixtures or their parameters).
"""

from __future__ import annotations

import importlib.util
import inspect
import os
import sys
import time
import types
from pathlib import Path, PurePath

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("COVERPLAN_SHARED", ROOT.parent / "shared")).resolve()
VERIFY_SCRIPT = SHARED / "contract" / "verify_plan.py"
DATA = SHARED / "data"


def _load_verifier():
    if not VERIFY_SCRIPT.exists():
        return None
    spec = importlib.util.spec_from_file_location("shared_verify_plan", VERIFY_SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


_VERIFIER = _load_verifier()


def contract_problems(points, plan_dict) -> list[str]:
    """Problems that ../shared/contract/verify_plan.py finds (skipped where it is missing)."""
    if _VERIFIER is None:
        pytest.skip(_missing_reason({"contract"}) + " (seen while running)")
    problems, _ = _VERIFIER.check(np.asarray(points, dtype=float).reshape(-1, 2), plan_dict)
    return problems


def assert_valid_plan(points, plan) -> None:
    """A plan (Plan or dict) passes both the contract checker and coverplan's own."""
    from coverplan.plan import check_plan

    d = plan if isinstance(plan, dict) else plan.to_dict()
    assert contract_problems(points, d) == []
    assert check_plan(points, d) == []


def signals_caught(pid: int, *signums: int) -> bool:
    """Process ``pid`` has handlers of its own for every one of ``signums`` (Linux: ``SigCgt`` of /proc/PID/status)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    caught = int(next(ln.split()[1] for ln in status.splitlines() if ln.startswith("SigCgt:")), 16)
    return all(caught >> (s - 1) & 1 for s in signums)


def wait_for_signal_handlers(proc, *signums: int, timeout: float = 300.0) -> None:
    """Wait until the child ``proc`` catches ``signums`` itself (its program code runs), however busy the machine.

    A signal sent before that lands in the interpreter's own start-up, which is not the program's to handle; a
    test that means the program's start-up sends its signal after this.  Skips where /proc says nothing.
    """
    if not Path(f"/proc/{proc.pid}/status").exists():
        pytest.skip("needs /proc/PID/status to see when the program's signal handlers are in place")
    end = time.monotonic() + timeout
    while not signals_caught(proc.pid, *signums):
        if proc.poll() is not None or time.monotonic() > end:
            return
        time.sleep(0.002)


@pytest.fixture
def data_dir() -> Path:
    """The shared data folder (a test that asks for it is skipped where it is missing)."""
    if not DATA.is_dir():
        pytest.skip(_missing_reason({"data"}) + " (seen while running)")
    return DATA


@pytest.fixture
def cpu_clock(monkeypatch):
    """``time.perf_counter`` is the process's CPU seconds while the test runs: returns that clock.

    Every deadline of coverplan (a time limit, a stage's share of it, a poll) is read from
    ``time.perf_counter``.  On this clock a time limit is an amount of the process's own work: another job on
    the cores slows the wall clock, not this one, so a test of how a limit is shared and held does not depend
    on the machine's load.  (The wall-clock behaviour is measured by ``benchmarks/bench_limits.py``.)
    """
    monkeypatch.setattr(time, "perf_counter", time.process_time)
    return time.process_time


# ---------------------------------------------------------------- a checkout without ../shared

#: What each name of this module that reaches ../shared needs: the contract checker, the data, or both.
_NEEDS = {
    "assert_valid_plan": {"contract"},
    "contract_problems": {"contract"},
    "_VERIFIER": {"contract"},
    "VERIFY_SCRIPT": {"contract"},
    "DATA": {"data"},
    "data_dir": {"data"},
    "SHARED": {"contract", "data"},
}
_TESTS = Path(__file__).resolve().parent


def _absent() -> set[str]:
    """The parts of ../shared that are not there."""
    return {part for part, there in (("contract", VERIFY_SCRIPT.is_file()), ("data", DATA.is_dir())) if not there}


def _missing_reason(parts: set[str]) -> str:
    what = " and ".join(w for w, part in (("the contract checker", "contract"), ("the data", "data")) if part in parts)
    where = SHARED if len(parts) > 1 else (VERIFY_SCRIPT if "contract" in parts else DATA)
    return f"needs ../shared beside the checkout ({what}) or COVERPLAN_SHARED: not found at {where}"


def _shared_part(value) -> set[str]:
    """The parts of ../shared a value is a path into (a path, a string, or a container of them)."""
    if isinstance(value, (str, PurePath)):
        text = str(value)
        root = str(SHARED)
        if text != root and not text.startswith(root + os.sep):
            return set()
        return {"contract"} if text.startswith(str(SHARED / "contract")) else {"data"}
    if isinstance(value, dict):
        value = list(value.keys()) + list(value.values())
    if isinstance(value, (list, tuple, set, frozenset)):
        return set().union(*(_shared_part(v) for v in value)) if value else set()
    return set()


def _ours(obj) -> bool:
    """``obj`` (a function, class or module) is defined in a file of tests/."""
    module = obj if isinstance(obj, types.ModuleType) else sys.modules.get(getattr(obj, "__module__", "") or "")
    path = getattr(module, "__file__", None)
    return path is not None and Path(path).resolve().is_relative_to(_TESTS)


class _Reach:
    """What a test function, a fixture or a helper reaches of ../shared: names, module constants, callees."""

    def __init__(self):
        self.seen: dict[int, set[str]] = {}

    def function(self, fn) -> set[str]:
        fn = inspect.unwrap(fn)
        inner = getattr(getattr(fn, "hypothesis", None), "inner_test", None)  # a hypothesis test's own body
        if inner is not None:
            fn = inspect.unwrap(inner)
        code = getattr(fn, "__code__", None)
        if code is None:
            return set()
        if id(code) in self.seen:
            return self.seen[id(code)]
        self.seen[id(code)] = set()  # a cycle of helpers adds nothing
        found = self.code(code, fn.__globals__)
        for default in (fn.__defaults__ or ()) + tuple((fn.__kwdefaults__ or {}).values()):
            found |= _shared_part(default)
        self.seen[id(code)] = found
        return found

    def code(self, code, globs: dict) -> set[str]:
        found: set[str] = set()
        names = set(code.co_names)
        local_import = "conftest" in names  # ``from conftest import X`` in the body: X by its name
        for name in names:
            if name in _NEEDS and (local_import or (name in globs and globs[name] is globals()[name])):
                found |= _NEEDS[name]
            elif name in globs:
                found |= self.value(globs[name], names)
        for const in code.co_consts:
            if isinstance(const, types.CodeType):  # nested functions, lambdas, comprehensions
                found |= self.code(const, globs)
        return found

    def value(self, value, names: set[str]) -> set[str]:
        """A module global a body names: a path into ../shared, or a helper of tests/ (followed)."""
        found = _shared_part(value)
        if value is assert_valid_plan or value is contract_problems:
            found |= {"contract"}  # imported under another name
        elif isinstance(value, types.FunctionType) and _ours(value):
            found |= self.function(value)
        elif isinstance(value, type) and _ours(value):
            for member in vars(value).values():
                if isinstance(member, (staticmethod, classmethod)):
                    member = member.__func__
                if isinstance(member, types.FunctionType):
                    found |= self.function(member)
        elif isinstance(value, types.ModuleType) and _ours(value) and value is not sys.modules[__name__]:
            for name in names:  # helper.attr: the attributes the body names
                if name in vars(value):
                    found |= self.value(vars(value)[name], set())
        return found

    def item(self, item) -> set[str]:
        found = self.function(item.function)
        info = getattr(item, "_fixtureinfo", None)
        for name in getattr(item, "fixturenames", ()):
            if name in _NEEDS:
                found |= _NEEDS[name]
            for fixturedef in info.name2fixturedefs.get(name, ()) if info is not None else ():
                if _ours(fixturedef.func):
                    found |= self.function(fixturedef.func)
                found |= _shared_part(list(fixturedef.params or ()))
        callspec = getattr(item, "callspec", None)
        if callspec is not None:
            found |= _shared_part(list(callspec.params.values()))
        return found


def pytest_collection_modifyitems(config, items):
    """Where ../shared (or a part of it) is missing, skip exactly the tests that need it, saying so."""
    absent = _absent()
    if not absent:
        return
    reach = _Reach()
    for item in items:
        if not isinstance(item, pytest.Function):
            continue
        needed = reach.item(item) & absent
        if needed:
            # first of the item's skip marks: this line is the one the summary shows
            item.add_marker(pytest.mark.skipif(True, reason=_missing_reason(needed)), append=False)
