"""Parallel improvement of a tour by disjoint tour segments (private).

One round: the tour array is rotated by an offset and cut into ``S``
contiguous position ranges.  The nodes of each range form a path whose two
ends stay fixed; it becomes a sub-instance (those nodes' coordinates and their
candidate lists restricted to the segment, in local ids) closed into a cycle by
the edge between its ends, an edge no move may remove.  The segments are
improved independently, each in a worker thread (the kernels release the GIL):
chained double-bridge kicks, each followed by Lin-Kernighan + Or-opt local
search around its endpoints and undone if the segment got longer,
each segment with its own random stream seeded from ``(seed, round,
segment)``.  The improved paths are written back into their position ranges,
then the whole tour gets a local-search pass started from the seam nodes
(segment ends and the nodes with a candidate in another segment), and the next
round cuts the tour at a new offset drawn from ``(seed, round)``, so the seams
of one round lie inside segments of the next (the tour-segment partitioning of
LKH and POPMUSIC; a fixed shift by half a segment would, for ``S = 2``, repeat
two cuttings in which the first and third quarters of the tour never share a
segment).  A kick in a segment of ``L`` nodes reverses at most ``L / 2``
elements, not ``n / 2``.

Determinism: the rounds, the segments (offsets and ranges) and each segment's
work (its kick count and seed) are functions of ``n``, ``S``, the seed and the
round number only, and the seam pass runs on the main thread, so the thread
count only decides how many segments run at the same time.  Without a time
limit the tour is a function of the input, the seed and ``S``.  With a time
limit the rounds are time slices (each segment kicks until the slice ends) and
the result depends on timing, as with the serial engine.
"""

from __future__ import annotations

import math
import threading
import time
from concurrent.futures import ThreadPoolExecutor, wait
from dataclasses import dataclass

import numpy as np

from coverplan.tsp._engine import KICK_WINDOW, _adapt, _Engine
from coverplan.tsp._kernels import _sub_instance

SEG_MIN = 1000
"""Fewest nodes in a segment; fewer than ``2 * SEG_MIN`` nodes: serial engine."""

SEG_MAX = 25_000
"""Most nodes in a segment (longer tours get more segments than threads)."""

DETERMINISTIC_UNIT = 2
"""In deterministic mode the segment count is a multiple of this (not of the
thread count), so that it depends on ``n`` only."""

ROUND_KICKS_PER_NODE = 0.05
"""Kicks per segment node in one round when the rounds are kick budgets."""

ROUND_SECONDS = (0.25, 1.0)
"""Bounds of one time-sliced round (a twentieth of the remaining time)."""

_POLL = 0.05
_M64 = (1 << 64) - 1


def n_segments(n, threads, deterministic=False):
    """Number of segments for ``n`` nodes (1: use the serial engine)."""
    unit = DETERMINISTIC_UNIT if deterministic else max(1, int(threads))
    s = unit * math.ceil(n / (unit * SEG_MAX))
    if n // s < SEG_MIN:
        s = n // SEG_MIN
        if s >= unit:
            s -= s % unit
    return max(1, s)


def stream_seed(seed, rnd, seg):
    """Seed of segment ``seg``'s random stream in round ``rnd`` (splitmix64)."""
    x = (int(seed) * 0x9E3779B97F4A7C15 + (rnd + 1) * 0xBF58476D1CE4E5B9 + (seg + 1) * 0x94D049BB133111EB) & _M64
    x ^= x >> 30
    x = (x * 0xBF58476D1CE4E5B9) & _M64
    x ^= x >> 27
    x = (x * 0x94D049BB133111EB) & _M64
    x ^= x >> 31
    return x


def _fixed_path(tour, pos, n):
    """The cycle ``tour`` (local ids, containing the edge ``n-1 -- 0``) as the
    path from ``0`` to ``n - 1``."""
    p0 = pos[0]
    steps = np.arange(n, dtype=np.int64)
    if tour[(p0 + 1) % n] == n - 1:
        return tour[(p0 - steps) % n]
    return tour[(p0 + steps) % n]


def _segment_job(c, cand, nodes, sid, k, local, *, eps, seed, kicks, seconds, clock, halt_event):
    """Improve one segment: returns (improved path in global ids, kicks done,
    strictly improving kicks).

    It ends at ``clock``'s deadline, or ``seconds`` after it starts when
    sooner; its stop is not asked here (the calling thread polls it and sets
    ``halt_event``).
    """
    n = nodes.shape[0]
    sc = np.empty((n, c.shape[1]), np.float64)
    scand = np.empty((n, cand.shape[1]), np.int32)
    _sub_instance(c, cand, nodes, sid, k, local, sc, scand)
    eng = _Engine(sc, scand, np.arange(n, dtype=np.int64), seed, eps=eps, fixed=(n - 1, 0))
    end = clock.part(seconds).end

    def halted():
        return halt_event.is_set() or time.perf_counter() >= end

    done = 0
    chunk = 100
    while (kicks is None or done < kicks) and not halted():
        step = chunk if kicks is None else min(chunk, kicks - done)
        ts = time.perf_counter()
        eng.kicks(step, KICK_WINDOW)
        done += step
        chunk = _adapt(chunk, time.perf_counter() - ts, end)
    path = _fixed_path(eng.tour, eng.pos, n)
    return nodes[path], done, int(eng.out[1])


def _seam_pass(c, cand, order, sid, ends, eps, poll):
    """Local search on the whole tour from the seam nodes; returns the tour
    array (the same cycle, possibly read backwards) and whether it improved."""
    cs = sid[np.maximum(cand, 0)]
    cross = ((cs != sid[:, None]) & (cand >= 0)).any(axis=1)
    cross[ends] = True
    seam = order[cross[order]]
    eng = _Engine(c, cand, order, 0, eps=eps)
    eng.queue_nodes(seam)
    gain = 0.0
    chunk = 2000
    while eng.busy() and not poll():
        ts = time.perf_counter()
        gain += eng.ls(chunk)
        chunk = _adapt(chunk, time.perf_counter() - ts, math.inf)
    return eng.tour.copy(), gain > eps


def improve(
    c,
    cand,
    order,
    *,
    seed,
    eps,
    threads,
    segments,
    clock,
    report=None,
    total_kicks=None,
    stall_stop=None,
    time_sliced=False,
):
    """Improve the tour ``order`` by rounds of parallel segment improvement.

    Parameters
    ----------
    c, cand : coordinates and candidate lists of the whole instance.
    order : (n,) int64 permutation, the start tour (a local optimum of the
        whole tour's local search).
    seed : int
    eps : float
        Smallest gain that counts (the same for every segment).
    threads : int
        Worker threads.
    segments : int
        Segments a round (``>= 2``; ``n / segments >= 3``).
    clock : Clock
        When to stop (:class:`~coverplan.clock.Clock`); its stop is polled on
        the calling thread a few dozen times per second.
    report : callable, optional
        ``report(stage, fraction)``.
    total_kicks : int, optional
        Kicks in all (summed over segments); ``None``: until the deadline.
    stall_stop : int, optional
        Stop after this many kicks without a strictly improving round.
    time_sliced : bool
        Rounds are time slices (each segment kicks until its slice ends)
        instead of kick budgets; needs a clock with a deadline.

    Returns
    -------
    (n,) int64 array: the improved tour (array order, not rotated).
    """
    n = order.shape[0]
    S = int(segments)
    order = np.ascontiguousarray(order, dtype=np.int64).copy()
    poll = _Poll(clock)
    seg = _Segmentation.of(n, S)
    workers = max(1, min(int(threads), S))

    def say(stage, frac):
        if report is not None:
            report(stage, frac)

    rnd = 0
    with ThreadPoolExecutor(max_workers=workers) as pool:
        say("kicks", 0.0)
        done_total = 0
        stall = 0
        while not poll():
            if total_kicks is not None and done_total >= total_kicks:
                break
            if stall_stop is not None and stall >= stall_stop:
                break
            if time_sliced:
                kicks, seconds = None, _slice_seconds(clock.end - time.perf_counter(), S, workers)
            else:
                kicks, seconds = _kick_budgets(n, seg.sizes, total_kicks, done_total), None
            order, done, better = _run_round(
                pool,
                c,
                cand,
                order,
                seg,
                rnd,
                kicks=kicks,
                seconds=seconds,
                seed=seed,
                eps=eps,
                clock=clock,
                poll=poll,
            )
            rnd += 1
            done_total += done
            stall = 0 if better else stall + done
            if total_kicks is not None:
                say("kicks", done_total / max(1, total_kicks))
            elif clock.used() is not None:
                say("kicks", clock.used())
        say("kicks", 1.0)
    return order


class _Poll:
    """``poll() -> bool``: whether to stop (the clock is over: its deadline passed or its stop was asked for;
    or a halt).

    Once true it stays true: :attr:`halt` is set, which the segment jobs see.
    """

    def __init__(self, clock):
        self.clock = clock
        self.halt = threading.Event()

    def __call__(self) -> bool:
        if self.halt.is_set():
            return True
        if self.clock.over():
            self.halt.set()
            return True
        return False


@dataclass(frozen=True)
class _Segmentation:
    """``S`` contiguous position ranges of an ``n``-node tour array.

    ``bounds`` (S + 1) are the range limits, ``label`` (n) the range of each
    position, ``rank`` (n) each position's offset in its range, ``ends`` the
    positions of the ranges' ends and ``sizes`` (S) their lengths.
    """

    bounds: np.ndarray
    label: np.ndarray
    rank: np.ndarray
    ends: np.ndarray
    sizes: np.ndarray

    @classmethod
    def of(cls, n: int, S: int) -> _Segmentation:
        bounds = (np.arange(S + 1, dtype=np.int64) * n) // S
        label = np.repeat(np.arange(S, dtype=np.int64), np.diff(bounds))
        rank = np.arange(n, dtype=np.int64) - bounds[label]
        ends = np.unique(np.concatenate([bounds[:-1], bounds[1:] - 1]))
        return cls(bounds, label, rank, ends, np.diff(bounds))

    @property
    def count(self) -> int:
        return self.sizes.shape[0]


def _slice_seconds(rem, S, workers) -> float:
    """Seconds each segment of a time-sliced round kicks: a twentieth of the ``rem`` seconds left (bounded
    by :data:`ROUND_SECONDS`), shared by the segments that run one after another on a worker."""
    sl = min(ROUND_SECONDS[1], max(ROUND_SECONDS[0], rem / 20.0))
    return sl / math.ceil(S / workers)


def _kick_budgets(n, sizes, total_kicks, done_total) -> np.ndarray:
    """Kicks of each segment in a round: :data:`ROUND_KICKS_PER_NODE` a node (at least one a segment,
    at most what is left of ``total_kicks``), shared in proportion to the segments' sizes."""
    S = sizes.shape[0]
    budget = max(S, int(ROUND_KICKS_PER_NODE * n))
    if total_kicks is not None:
        budget = min(budget, total_kicks - done_total)
    kicks = (budget * sizes) // n
    kicks[: budget - int(kicks.sum())] += 1
    return kicks


def _run_round(pool, c, cand, order, seg: _Segmentation, rnd, *, kicks, seconds, seed, eps, clock, poll: _Poll):
    """One round: the tour cut at an offset drawn from ``(seed, rnd)``, its segments improved in
    parallel and written back, then the seam pass.

    Returns
    -------
    (tour array, kicks done, whether a segment or the seam pass improved).
    """
    n = order.shape[0]
    off = stream_seed(seed, rnd, -1) % n
    ro = np.roll(order, -off)
    sid = np.empty(n, np.int64)
    sid[ro] = seg.label
    local = np.empty(n, np.int64)
    local[ro] = seg.rank
    b = seg.bounds
    futs = [
        pool.submit(
            _segment_job,
            c,
            cand,
            ro[b[k] : b[k + 1]],
            sid,
            k,
            local,
            eps=eps,
            seed=stream_seed(seed, rnd, k),
            kicks=None if kicks is None else int(kicks[k]),
            seconds=seconds,
            clock=clock,
            halt_event=poll.halt,
        )
        for k in range(seg.count)
    ]
    res = _results(futs, poll)
    for k, (path, _, _) in enumerate(res):
        ro[b[k] : b[k + 1]] = path
    done = sum(r[1] for r in res)
    better = sum(r[2] for r in res) > 0
    order, seam_better = _seam_pass(c, cand, ro, sid, ro[seg.ends], eps, poll)
    # the seam pass may read the cycle backwards: positions stay meaningful
    # (a range of the array is still a path of the tour)
    return order, done, better or seam_better


def _results(futs, poll: _Poll) -> list:
    """The futures' results, in order, polling for a stop while they run (which halts the jobs);
    on any exception the other jobs are halted too."""
    try:
        pending = set(futs)
        while pending:
            _, pending = wait(pending, timeout=_POLL)
            if pending:
                poll()
        return [f.result() for f in futs]
    except BaseException:
        poll.halt.set()
        raise
