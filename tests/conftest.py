"""Shared test helpers: the independent contract checker from ../shared."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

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
    """Problems that ../shared/contract/verify_plan.py finds (it must be there)."""
    if _VERIFIER is None:
        pytest.fail(f"the contract checker {VERIFY_SCRIPT} is missing: tests need ../shared beside the repo")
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
    import time

    end = time.monotonic() + timeout
    while not signals_caught(proc.pid, *signums):
        if proc.poll() is not None or time.monotonic() > end:
            return
        time.sleep(0.002)


@pytest.fixture
def data_dir() -> Path:
    if not DATA.is_dir():
        pytest.fail(f"{DATA} is missing: tests read real data from ../shared/data")
    return DATA
