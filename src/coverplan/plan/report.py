"""The job report's records: :class:`JobReport` and one :class:`PassReport` a pass.

What a plan costs per pass, bit and head, and why its gain is what it is.
The planner makes them (:func:`coverplan.planner.report.job_report`, the
report stage of :func:`coverplan.solve`); the writers render them
(:mod:`coverplan.io.write.report`: Markdown, CSV, JSON, the page's table).
They are not written to the plan file.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

__all__ = ["JobReport", "PassReport"]


@dataclass
class PassReport:
    """One pass of the job (one bit)."""

    pass_id: int
    bit: str
    size: float | None
    tools: list[str]
    sizes: list[float | None]
    holes: int
    steps: int
    hits_per_head: list[int]
    bit_changes: int
    stops: int
    travel: float
    seconds: dict | None = None


@dataclass
class JobReport:
    """The job: passes, totals, what was guessed or mapped, and why the gain is what it is."""

    robots: int
    passes: list[PassReport]
    totals: dict
    hits_per_bit: list[list[int]]
    bits: dict
    notes: list[str] = field(default_factory=list)
    why: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return _plain(asdict(self))


def _plain(v):
    """JSON-ready value: numpy numbers to Python, non-finite floats to None."""
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating, float)):
        return float(v) if math.isfinite(float(v)) else None
    return v
