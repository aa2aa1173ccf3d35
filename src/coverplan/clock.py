"""The one time type of the planner: :class:`Clock`, a deadline and a stop signal.

A clock is a deadline on :func:`time.perf_counter` (None: no deadline) and
an optional ``stop() -> bool`` callback (set by the command line on a
signal).  Every routine that can be cut short takes one and asks it whether
to go on; nothing else in the package computes a deadline.  A routine that
also takes ``time_limit=`` and ``stop=`` builds its clock from them at its
door with :meth:`Clock.of`; a stage hands a part of its time to the next
with :meth:`Clock.part` or :meth:`Clock.share`, which never end later than
the clock they come from.  Numba kernels get plain numbers computed from a
clock at the call (:attr:`Clock.end`, :meth:`Clock.left`).

>>> c = Clock.of(2.0)
>>> c.over(), c.fits(1.0), c.fits(5.0)
(False, True, False)
>>> Clock().left() is None and not Clock().timed()
True
"""

from __future__ import annotations

import math
import time

__all__ = ["Clock"]


class Clock:
    """When a piece of work must end: ``deadline`` (a ``time.perf_counter()`` value, None: never) and
    ``stop() -> bool`` (None: never asked).

    ``start`` is when the clock was made (its share of the time is measured from it).
    """

    __slots__ = ("deadline", "start", "stop")

    def __init__(self, deadline: float | None = None, stop=None) -> None:
        self.deadline = None if deadline is None else float(deadline)
        self.stop = stop
        self.start = time.perf_counter()

    @classmethod
    def of(cls, time_limit: float | None = None, stop=None, *, clock: Clock | None = None) -> Clock:
        """The clock of a call: ``clock`` itself when one is given, else ``time_limit`` seconds from now
        (None: no deadline) with ``stop``.

        The door of every routine that takes ``time_limit=`` and ``stop=`` as well as ``clock=``: with a
        clock, the other two are not read.
        """
        if clock is not None:
            return clock
        return cls(None if time_limit is None else time.perf_counter() + float(time_limit), stop)

    @property
    def end(self) -> float:
        """The deadline as a number for arithmetic and kernels: ``math.inf`` without one."""
        return math.inf if self.deadline is None else self.deadline

    def stopped(self) -> bool:
        """The stop was asked for."""
        return self.stop is not None and bool(self.stop())

    def over(self) -> bool:
        """The deadline passed or the stop was asked for."""
        return (self.deadline is not None and time.perf_counter() >= self.deadline) or self.stopped()

    def fits(self, seconds: float) -> bool:
        """Work of about ``seconds`` ends before the deadline (and no stop was asked for)."""
        if self.stopped():
            return False
        return self.deadline is None or time.perf_counter() + seconds <= self.deadline

    def left(self) -> float | None:
        """Seconds to the deadline (None: no deadline); 0 once stopped."""
        if self.stopped():
            return 0.0
        return None if self.deadline is None else max(0.0, self.deadline - time.perf_counter())

    def timed(self) -> bool:
        """A deadline or a stop can end the work early."""
        return self.deadline is not None or self.stop is not None

    def used(self) -> float | None:
        """The part of this clock's time spent since its start, in [0, 1] (None: no deadline)."""
        if self.deadline is None:
            return None
        span = self.deadline - self.start
        return 1.0 if span <= 0 else min(1.0, max(0.0, (time.perf_counter() - self.start) / span))

    def part(self, seconds: float | None, *, least: float = 0.0) -> Clock:
        """A clock of ``seconds`` from now (None: this clock's deadline), ending no later than this one,
        with the same stop; ``least``: yet at least that many seconds from now (a stage given a limit
        always gets to start)."""
        if seconds is None:
            return Clock(self.deadline, self.stop)
        now = time.perf_counter()
        end = now + max(float(seconds), least)
        if self.deadline is not None:
            end = min(end, max(self.deadline, now + least))
        return Clock(end, self.stop)

    def share(self, fraction: float, keep: float = 0.0) -> Clock:
        """A clock of ``fraction`` of the seconds left once ``keep`` is set aside (the deadline itself
        without one), with the same stop."""
        if self.deadline is None:
            return Clock(None, self.stop)
        now = time.perf_counter()
        return Clock(now + max(0.0, (self.deadline - now - keep) * fraction), self.stop)

    def later(self, seconds: float) -> Clock:
        """This clock with its deadline ``seconds`` later (none: still none), same stop: for a pause that is not
        counted in the work's time, or a grace past its end for work that is safe to cut short."""
        return Clock(None if self.deadline is None else self.deadline + seconds, self.stop)

    def with_stop(self, stop) -> Clock:
        """The same deadline with ``stop`` in place of this clock's stop."""
        return Clock(self.deadline, stop)

    def __repr__(self) -> str:
        left = "no deadline" if self.deadline is None else f"{self.deadline - time.perf_counter():.3f} s left"
        return f"Clock({left}{', stop' if self.stop is not None else ''})"
