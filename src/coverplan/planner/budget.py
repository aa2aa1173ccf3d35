"""The time budget of a run: one :class:`Budget` owns the limit, the clock, the stop and the table of time shares.

Every fixed fraction of the planning's time is one entry of :data:`SHARES`,
named once with its reason; the stages ask the budget for seconds by that
name.  Without a time limit every budget is None (each stage runs to its end).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

__all__ = ["GUARD_S_PER_CELL", "RESERVE_S_PER_POINT", "SHARES", "Budget", "Share"]


@dataclass(frozen=True)
class Share:
    """A fixed part of the time limit (or, with ``seconds``, a cap in seconds) and why it is that."""

    value: float
    why: str


SHARES: dict[str, Share] = {
    "pipeline_before_search": Share(
        0.8,
        "travel and gain: the pipeline (split, order, baseline) takes this part of the limit when the joint "
        "search follows, which then has the rest up to the end less the reserve (see Budget.search_left); what "
        "the search leaves of it (it ends when a sweep finds no move) goes to the polish of its sequence",
    ),
    "optimum_after_search": Share(
        0.1,
        "travel on a tiny set: the joint search leaves this part of the limit to the optimum search after it",
    ),
    "guard_reserve": Share(
        0.3,
        "travel and gain: the never-worse guard after the joint search (the one-head plan's positions and "
        "travel) cannot be cut short; GUARD_S_PER_CELL per point and head of it is kept back from the search, "
        "at most this part of the limit",
    ),
    "optimum_seconds": Share(
        10.0,
        "the exact plan of a tiny set takes at most this many seconds (with or without a limit): past that the "
        "LP search seldom improves on the heuristic",
    ),
    "time_candidates_search": Share(
        0.2,
        "time objective: each of the two candidate orders takes this part of the limit when the joint search "
        "on time follows (both side by side: twice it)",
    ),
    "time_candidates_alone": Share(
        0.5,
        "time objective without the joint search: the two candidate orders take half of the limit each",
    ),
    "time_search_end": Share(
        0.85,
        "time objective: the joint searches end by this part of the limit, leaving time for the checks, the "
        "timings and the guarantee after them",
    ),
    "order_before_baseline": Share(
        0.7,
        "one thread and a baseline planned after the ordering: the ordering of each pass takes this part of "
        "its time, the single-head tour the rest",
    ),
    "split": Share(
        0.15,
        "each pass's split takes this part of what is left (by its share of the points): the ordering is the "
        "long stage",
    ),
    "reserve_cap": Share(
        0.25,
        "the reserve for the plan's assembly (RESERVE_S_PER_POINT per point, at the run's pace) is at most this "
        "part of the limit: a slow pace must leave the stages most of it",
    ),
}

#: CPU seconds per point and head of the never-worse guard (the one-head plan's positions and travel).
GUARD_S_PER_CELL = 0.35e-6

#: CPU seconds per point of what follows the last stage that polls the budget (the plan's assembly: its
#: metrics, the idle heads' smoothing, the tool record; the command line's contract check and writing),
#: kept back from the stages; measured at 10^6 points, K = 2 (benchmarks/RESULTS.md, "Time limits").
RESERVE_S_PER_POINT = 2.0e-6
#: The least budget a stage is given (seconds): a stage that gets a limit always gets to start.
MIN_STAGE_S = 0.01


class Budget:
    """The time of one run (or one part of it) from now: the seconds left, the pace, the reserve, the stop.

    Parameters
    ----------
    time_limit
        Seconds from now, or None (every budget is then None: no limit).
    n_points
        N, which sizes the reserve for the plan's assembly and final check.
    stop
        Optional ``stop() -> bool``, polled by the stages (the CLI sets it on a signal).
    """

    def __init__(self, time_limit: float | None, n_points: int, stop=None) -> None:
        self.time_limit = None if time_limit is None else float(time_limit)
        self.n_points = n_points
        self.stop = stop
        self.start = time.perf_counter()
        self.cpu0 = time.process_time()

    @staticmethod
    def share(name: str) -> float:
        """The fixed fraction (or seconds) of :data:`SHARES` called ``name``."""
        return SHARES[name].value

    def stopped(self) -> bool:
        """The stop was asked for."""
        return self.stop is not None and bool(self.stop())

    def limit(self, name: str | None = None) -> float | None:
        """The whole limit, or the part ``name`` of it (None without a limit)."""
        if self.time_limit is None:
            return None
        return self.time_limit if name is None else self.share(name) * self.time_limit

    def part(self, name: str | None = None) -> Budget:
        """A budget of its own from now: the part ``name`` of this one's limit (the whole with None), same stop."""
        return Budget(self.limit(name), self.n_points, self.stop)

    def left(self, name: str | None = None, keep: float = 0.0) -> float | None:
        """Seconds left until the part ``name`` of the limit (the whole with None), less ``keep``, is spent since
        the start."""
        end = self.limit(name)
        if end is None:
            return None
        return max(0.0, end - keep - (time.perf_counter() - self.start))

    def guard_reserve(self, n_points: int, heads: int, *, quick: bool = False) -> float:
        """Seconds kept back from the joint search for the never-worse guard after it (it cannot be cut short):
        ``GUARD_S_PER_CELL`` per point and head at the run's pace, at most the ``guard_reserve`` share; 0 without a limit, with
        one head or when the guard returns at once (``quick``)."""
        if self.time_limit is None or heads == 1 or quick:
            return 0.0
        return min(self.share("guard_reserve") * self.time_limit, GUARD_S_PER_CELL * n_points * heads * self.pace())

    def pace(self) -> float:
        """Wall / CPU seconds of this run so far (>= 1): how much slower than on an idle core it goes."""
        wall, cpu = time.perf_counter() - self.start, time.process_time() - self.cpu0
        return 1.0 if wall < 0.05 or cpu <= 0 else min(8.0, max(1.0, wall / cpu))

    def reserve(self) -> float:
        """The assembly and final check after the last stage, at this run's pace."""
        if self.time_limit is None:
            return 0.0
        cap = self.share("reserve_cap") * self.time_limit
        return min(cap, RESERVE_S_PER_POINT * self.n_points * self.pace())

    def search_left(self, keep: float = 0.0, *, optimum_follows: bool = False) -> float | None:
        """Seconds for the joint search: up to the end of the limit less ``keep`` (the guard after it) and the
        reserve; less the ``optimum_after_search`` share too when the optimum search of a tiny set follows."""
        if self.time_limit is None:
            return None
        if optimum_follows:
            keep += self.limit("optimum_after_search")
        return self.left(None, keep + self.reserve())

    def budget(self, fraction: float, keep: float = 0.0) -> float | None:
        """``fraction`` of the seconds left once ``keep`` is set aside (at least MIN_STAGE_S), or None without a limit."""
        if self.time_limit is None:
            return None
        return max(MIN_STAGE_S, (self.time_limit - (time.perf_counter() - self.start) - keep) * fraction)

    def optimum_seconds(self) -> float:
        """Seconds for the exact plan of a tiny set: what is left, within [0.05, optimum_seconds]."""
        cap = self.share("optimum_seconds")
        left = self.left()
        return cap if left is None else max(0.05, min(cap, left))
