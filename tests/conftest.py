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


@pytest.fixture
def data_dir() -> Path:
    if not DATA.is_dir():
        pytest.fail(f"{DATA} is missing: tests read real data from ../shared/data")
    return DATA
