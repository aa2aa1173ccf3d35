"""What one run may use: memory (the planner's peak-memory model), cores and the coordinate range.

Ground floor: imports nothing of coverplan but :mod:`coverplan.exceptions`, so
readers, the planner and the sweep all take their limits from here.
"""

from __future__ import annotations

import os

from coverplan.exceptions import InputError

__all__ = [
    "MAX_COORD",
    "MAX_SLOT_HITS",
    "MIN_SLOT_CUSP",
    "MEMORY_BASE_MB",
    "MEMORY_PER_POINT_BYTES",
    "available_memory_mb",
    "available_threads",
    "check_memory",
    "estimate_memory_mb",
]

MAX_COORD = 1.0e9  # mm; |coordinate| above this is refused at the door

#: The finest cusp height (mm) of a drilled slot's hits: below it the hits are closer than a drill is placed
#: (a 0.05 mm drill at 1e-6 mm steps 0.45 µm, a 1 mm drill 2 µm), and the count of hits grows past any use.
MIN_SLOT_CUSP = 1e-6
#: The most hits of one slot (a 1 mm drill at the floor cusp: a 200 mm slot; at the default 0.01 mm: 20 m).
MAX_SLOT_HITS = 100_000

# Peak memory model, calibrated on benchmarks/bench_scale.py runs (see RESULTS.md): a fixed part
# (interpreter, numpy, numba and the compiled kernels) and bytes per point, growing with K
# (positions of 2K coordinates, candidate lists of the TSP engine, the plan itself).
MEMORY_BASE_MB = 200.0
MEMORY_PER_POINT_BYTES = 1200.0


def estimate_memory_mb(n_points: int, heads: int) -> float:
    """A conservative estimate of the planner's peak memory in MB for ``n_points`` and K heads."""
    return MEMORY_BASE_MB + n_points * MEMORY_PER_POINT_BYTES * (1.0 + heads / 4.0) / 2**20


def available_memory_mb() -> float | None:
    """MemAvailable of /proc/meminfo in MB, or None where it cannot be read."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        return None
    return None


def check_memory(n_points: int, heads: int, limit_mb: float | None = None) -> float:
    """Refuse, before any work, an input whose estimated peak memory exceeds ``limit_mb``.

    ``limit_mb`` None means the memory available on this machine now.  Returns the estimate.
    """
    need = estimate_memory_mb(n_points, heads)
    limit = available_memory_mb() if limit_mb is None else float(limit_mb)
    if limit is not None and need > limit:
        what = "--max-memory" if limit_mb is not None else "the memory available now"
        raise InputError(
            f"{n_points} points with K = {heads} need about {need:.0f} MB (estimate), more than "
            f"{what} ({limit:.0f} MB); raise --max-memory or plan a smaller set"
        )
    return need


def available_threads() -> int:
    """The number of CPUs this process may run on (its affinity mask)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - platforms without affinity
        return max(1, os.cpu_count() or 1)
