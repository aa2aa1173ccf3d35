"""Fixtures of the sweep tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest


@pytest.fixture
def boards(tmp_path) -> list[Path]:
    """Two small good inputs and one bad one (the bad one in the middle)."""
    rng = np.random.default_rng(7)
    a = tmp_path / "rand200.csv"
    a.write_text("x,y\n" + "\n".join(f"{x:.3f},{y:.3f}" for x, y in rng.uniform(0, 300, (200, 2))) + "\n")
    bad = tmp_path / "broken.csv"
    bad.write_text("x,y\n1,2\n3,banana\n")
    b = tmp_path / "rand120.csv"
    b.write_text("x,y\n" + "\n".join(f"{x:.3f},{y:.3f}" for x, y in rng.uniform(0, 200, (120, 2))) + "\n")
    return [a, bad, b]
