"""The single-head baseline: one head's tour over the points of each pass, by the same TSP engine.

One implementation for every caller: :class:`SingleHeadBaseline` runs it (on
a thread of its own beside the K-head work, or where it is asked for) and
:func:`with_baseline` gives a plan its single-head order, travel and gain.
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import replace

import numpy as np

from coverplan.metrics import closed_travel, gain, single_robot_order
from coverplan.planner.budget import Budget
from coverplan.planner.run import pass_indices

__all__ = [
    "BASELINE_THREAD_SHARE",
    "SingleHeadBaseline",
    "chain_orders",
    "thread_shares",
    "with_baseline",
]

BASELINE_THREAD_SHARE = 4
"""Beside the K-head work the baseline's TSP gets one thread in this many (at least one)."""


def thread_shares(threads: int, baseline: bool) -> tuple[int, int]:
    """Threads of the K-head ordering's TSP and of the baseline thread (0: no baseline thread).

    The K-head ordering is the long stage (at 2e5 points its TSP, polish and
    partner exchange take 3-4 times the single-head tour), so it gets every
    thread; the baseline runs beside it on a quarter of them (at least one),
    sharing the cores until it is done.
    """
    threads = max(1, int(threads))
    if not baseline or threads < 2:
        return threads, 0
    return threads, max(1, threads // BASELINE_THREAD_SHARE)


class SingleHeadBaseline:
    """The single-head tours of the passes.

    :meth:`start` runs it on a thread of its own, beside the K-head work
    (then its TSP stops at the engine's budget without a limit, which the
    limit only cuts short); without it, :meth:`result` runs it where it is
    asked for.  Each pass gets its share (by points) of what is left of
    ``budget``.

    Parameters
    ----------
    pts
        (N, 2) coordinates.
    passes
        (N,) int64 pass of each point.
    seed, threads, deterministic
        As for :func:`coverplan.metrics.single_robot_order`.
    budget
        The :class:`~coverplan.planner.budget.Budget` it plans within (its stop too).
    """

    def __init__(self, pts, passes, *, seed: int, budget: Budget, threads: int, deterministic: bool) -> None:
        self.pts, self.passes, self.seed, self.budget = pts, passes, seed, budget
        self.threads, self.deterministic = threads, deterministic
        self.seconds = 0.0
        self._future = self._pool = None
        self._cancelled = False

    @classmethod
    def of(cls, run, budget: Budget, threads: int) -> SingleHeadBaseline:
        """The baseline of ``run`` (its points, passes, seed and determinism) within ``budget`` on ``threads``."""
        params = run.params
        return cls(
            run.xy,
            run.passes,
            seed=int(params.seed),
            budget=budget,
            threads=threads,
            deterministic=params.deterministic,
        )

    def start(self) -> SingleHeadBaseline:
        """Run on a thread of its own from now; :meth:`result` then waits for it."""
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="coverplan-baseline")
        self._future = self._pool.submit(self._orders, None, anytime=False)  # extra kicks would take cores
        return self

    def result(self, progress=None) -> list[np.ndarray] | None:
        """The order of each pass's points (input indices), or None when stopped before every pass was planned.

        ``progress(fraction)`` is called when the baseline runs here, not on its thread.
        """
        if self._future is None:
            return self._orders(progress, anytime=True)
        try:
            return self._future.result()
        finally:
            self._pool.shutdown()

    def tour(self):
        """The baseline planned here as one tour: ``(order, closed travel, seconds)``; None in place of the order
        and travel when the budget was stopped before every pass was planned."""
        orders = self.result()
        if orders is None:
            return None, None, self.seconds
        order = chain_orders(self.pts, orders)
        return order, closed_travel(self.pts[order]), self.seconds

    def cancel(self) -> None:
        """Stop it as soon as its TSP polls, and wait for its thread (when the K-head work failed)."""
        self._cancelled = True
        if self._future is not None:
            self._future.exception()
            self._pool.shutdown()

    @contextmanager
    def cancelled_on_error(self):
        """Within this block, an exception (an interruption included) cancels the baseline before it propagates."""
        try:
            yield self
        except BaseException:
            self.cancel()
            raise

    def _should_stop(self) -> bool:
        return self._cancelled or self.budget.stopped()

    def _orders(self, progress, *, anytime: bool) -> list[np.ndarray] | None:
        t0 = time.perf_counter()
        _, indices = pass_indices(self.passes)
        orders, left = [], self.pts.shape[0]
        for i, idx in enumerate(indices):
            if self._should_stop():
                return None
            frac, left = idx.size / left, left - idx.size
            sub = None if progress is None else (lambda s, f, i=i: progress((i + f) / len(indices)))
            clock = self.budget.clock("baseline", weight=frac, keep=self.budget.reserve())
            order = single_robot_order(
                self.pts[idx],
                seed=self.seed,
                progress=sub,
                threads=self.threads,
                deterministic=self.deterministic,
                anytime=anytime,
                clock=clock.with_stop(self._should_stop),
            )
            orders.append(idx[order])
            self.seconds = time.perf_counter() - t0
        return orders


def chain_orders(pts: np.ndarray, orders: list[np.ndarray]) -> np.ndarray:
    """The passes' single-head orders as one, each closed tour started at its point nearest the last one."""
    orders = list(orders)
    for j in range(1, len(orders)):
        o = orders[j]
        orders[j] = np.roll(o, -int(np.argmin(np.abs(pts[o] - pts[orders[j - 1][-1]]).max(axis=1))))
    return np.concatenate(orders)


def with_baseline(p, pts: np.ndarray, baseline: SingleHeadBaseline, weight: float, budget: Budget, progress=None):
    """``p`` with the single-head order, travel and gain of ``baseline`` (waited for, or run here).

    Stopped before the baseline was done, only its seconds are added.
    """
    stage = None if progress is None else (lambda f: progress("baseline", f))
    orders = baseline.result(stage)
    timings = {**p.timings, "baseline": baseline.seconds}
    if orders is None or budget.stopped():
        return replace(p, timings=timings)
    order = chain_orders(pts, orders)  # not serialised: for a K = 1 plan of the baseline
    single = closed_travel(pts[order])
    metrics = replace(
        p.metrics, single_robot_travel=single, weight=weight, gain=gain(p.n_points, p.n_steps, p.travel, single, weight)
    )
    if progress is not None:
        progress("baseline", 1.0)
    return replace(p, timings=timings, single_order=order, metrics=metrics)
