"""The time budget of a run: one :class:`Budget` owns the limit, the stop and the table of time shares.

Every fixed fraction of the planning's time is one entry of :data:`SHARES`,
named once with its reason and the kind of time it is (:class:`Share`); a
stage gets its time as a :class:`~coverplan.clock.Clock` by that name,
:meth:`Budget.clock`, and a part of the run that plans several stages (the
pipeline before the joint search, a candidate order of the time objective)
a budget of its own, :meth:`Budget.part`.  Without a time limit every clock
has no deadline (each stage runs to its end) but the stop, except the
shares in seconds, which cap a stage with or without a limit.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from coverplan.clock import Clock

__all__ = ["GUARD_S_PER_CELL", "MIN_STAGE_S", "RESERVE_S_PER_POINT", "SHARES", "Budget", "Share"]

#: The least time a stage given a part of what is left gets (seconds): a stage that gets a limit always gets
#: to start.
MIN_STAGE_S = 0.01

#: The kinds of share: ``limit`` ends at that part of the limit from the budget's start; ``left`` is that part
#: of the seconds left when it is asked for (at least ``least``); ``seconds`` caps a stage at that many
#: seconds (within a limit, what is left of it, at least ``least``); ``fraction`` is read with
#: :meth:`Budget.share` and applied by the stage that holds the clock or the reserve it scales.
KINDS = ("limit", "left", "seconds", "fraction")


@dataclass(frozen=True)
class Share:
    """A fixed part of the time limit (or a cap in seconds), why it is that, and which kind (:data:`KINDS`)."""

    value: float
    why: str
    of: str = "limit"
    least: float = 0.0


SHARES: dict[str, Share] = {
    "pipeline_before_search": Share(
        0.8,
        "travel and gain: the pipeline (split, order, baseline) takes this part of the limit when the joint "
        "search follows, which then has the rest up to the end less the reserve (share search); what the "
        "search leaves of it (it ends when a sweep finds no move) goes to the polish of its sequence",
    ),
    "search": Share(
        1.0,
        "travel and gain: the joint search, then the polish of its sequence, run to the end of the limit less "
        "what the never-worse guard after them needs (guard_reserve) and the reserve for the plan's assembly",
    ),
    "search_before_optimum": Share(
        0.9,
        "travel on a tiny set: the joint search ends by this part of the limit (less the same reserves as "
        "search), leaving the rest to the optimum search after it",
    ),
    "search_smoothing": Share(
        0.05,
        "the idle heads' smoothing after a joint search that moved points may run this part of the search's "
        "own time past its end: stopping it part way is safe, but it is short and makes the plan shorter",
        of="fraction",
    ),
    "guard_reserve": Share(
        0.3,
        "travel and gain: the never-worse guard after the joint search (the one-head plan's positions and "
        "travel) cannot be cut short; GUARD_S_PER_CELL per point and head of it is kept back from the search, "
        "at most this part of the limit",
        of="fraction",
    ),
    "optimum_seconds": Share(
        10.0,
        "the exact plan of a tiny set takes at most this many seconds (with or without a limit; within a "
        "limit what is left of it, at least a twentieth of a second): past that the LP search seldom improves "
        "on the heuristic",
        of="seconds",
        least=0.05,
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
    "time_search_first": Share(
        0.5,
        "time objective: the joint search from the pipeline's plan takes this part of the time to "
        "time_search_end, the search from the one-head plan after it what is left",
        of="fraction",
    ),
    "split": Share(
        0.15,
        "each pass's split takes this part of what is left (by its share of the points): the ordering is the "
        "long stage",
        of="left",
        least=MIN_STAGE_S,
    ),
    "order": Share(
        1.0,
        "each pass's ordering takes what is left after the splits (by its share of the points still to order), "
        "less the reserve",
        of="left",
        least=MIN_STAGE_S,
    ),
    "order_before_baseline": Share(
        0.7,
        "one thread and a baseline planned after the ordering: the ordering of each pass takes this part of "
        "its time, the single-head tour the rest",
        of="left",
        least=MIN_STAGE_S,
    ),
    "baseline": Share(
        1.0,
        "the single-head tour of each pass takes what is left (by its share of the points still to plan), "
        "less the reserve: beside the K-head work it ends with it, after it it is the last stage",
        of="left",
        least=MIN_STAGE_S,
    ),
    "planning_before_report": Share(
        0.9,
        "with a job report: the planning (every stage before the report) takes this part of the limit; the "
        "report's what-if splits of a narrow board (three times its points, split exactly) have the rest",
    ),
    "report_seconds": Share(
        10.0,
        "the job report's what-if splits (a 2 x 1 panel and another head spacing of a narrow board) take at "
        "most this many seconds, within a limit what is left of it less the reserve; a split that does not "
        "finish in that time leaves the estimate out of the report",
        of="seconds",
    ),
    "slots": Share(
        0.3,
        "with drilled slots: the slot stage after the flow (pairs, insertion, idle heads taking lone points) has "
        "this part of the limit times the slots' share of the points (at least a tenth of it), the flow of the "
        "other points the rest; what is still to do when it is spent goes in by the quick rule",
        of="fraction",
    ),
    "reserve_cap": Share(
        0.25,
        "the reserve for the plan's assembly (RESERVE_S_PER_POINT per point, at the run's pace) is at most this "
        "part of the limit: a slow pace must leave the stages most of it",
        of="fraction",
    ),
}

#: CPU seconds per point and head of the never-worse guard (the one-head plan's positions and travel).
GUARD_S_PER_CELL = 0.35e-6

#: CPU seconds per point of what follows the last stage that polls the budget (the plan's assembly: its
#: metrics, the idle heads' smoothing, the tool record; the command line's contract check and writing),
#: kept back from the stages; measured at 10^6 points, K = 2 (benchmarks/RESULTS.md, "Time limits").
RESERVE_S_PER_POINT = 2.0e-6


class Budget:
    """The time of one run (or one part of it) from now: the limit, the pace, the reserve, the stop; the clocks
    of its stages by share.

    Parameters
    ----------
    time_limit
        Seconds from now, or None (no limit: every clock but those of the shares in seconds has no deadline).
    n_points
        N, which sizes the reserve for the plan's assembly and final check.
    stop
        Optional ``stop() -> bool``, polled by the stages (the CLI sets it on a signal); every clock carries it.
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

    def clock(self, name: str | None = None, *, weight: float = 1.0, keep: float = 0.0) -> Clock:
        """The clock of a stage: the share ``name`` of :data:`SHARES` (None: the whole limit) less ``keep``
        seconds, with the budget's stop.

        ``weight`` scales the share: a pass's part of the points, two candidates side by side.  A ``limit``
        share ends at ``weight`` times its part of the limit from the budget's start; a ``left`` share lasts
        that part of the seconds left now (at least its ``least``); a ``seconds`` share at most its seconds,
        with or without a limit.
        """
        if name is None:
            return self._until(1.0, keep)
        share = SHARES[name]
        value = share.value * weight
        if share.of == "limit":
            return self._until(value, keep)
        if share.of == "left":
            if self.time_limit is None:
                return Clock(None, self.stop)
            left = self.time_limit - (time.perf_counter() - self.start) - keep
            return Clock.of(max(share.least, left * value), self.stop)
        if share.of == "seconds":
            if self.time_limit is None:
                return Clock.of(value, self.stop)
            left = max(0.0, self.time_limit - (time.perf_counter() - self.start) - keep)
            return Clock.of(max(share.least, min(value, left)), self.stop)
        raise ValueError(f"the share {name!r} is a fraction a stage applies itself (Budget.share), not a clock")

    def _until(self, part: float, keep: float) -> Clock:
        """The clock that ends ``keep`` seconds before ``part`` of the limit from the start."""
        if self.time_limit is None:
            return Clock(None, self.stop)
        return Clock(self.start + part * self.time_limit - keep, self.stop)

    def part(self, name: str | None = None, *, weight: float = 1.0) -> Budget:
        """A budget of its own from now: ``weight`` times the ``limit`` share ``name`` of this one's limit (the
        whole with None), same stop and points."""
        if name is not None and SHARES[name].of != "limit":
            raise ValueError(f"a part of the budget is a share of the limit, {name!r} is not")
        value = weight * (1.0 if name is None else SHARES[name].value)
        return Budget(None if self.time_limit is None else value * self.time_limit, self.n_points, self.stop)

    def with_points(self, n_points: int) -> Budget:
        """This budget (same start, limit and stop) for a run of ``n_points`` points (the reserve follows N)."""
        other = Budget(self.time_limit, n_points, self.stop)
        other.start, other.cpu0 = self.start, self.cpu0
        return other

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
