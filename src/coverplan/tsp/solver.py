"""The typed entry point of the TSP engine: :func:`solve`.

Pipeline (see the kernels for details)::

    duplicates collapsed (np.unique), n <= EXACT_MAX_N solved exactly (Held-Karp)
    candidates (kNN + quadrant rule)   O(n k log n)
    construct (greedy edge | Hilbert)  O(n k log n)
    local search (LK + Or-opt, don't-look queue) until a local optimum
    chained local search: local double-bridge kicks (segment-local or
        candidate-walk), local re-optimisation, undo when worse, until the
        time limit, the kick budget or a long stall; with several threads
        and n >= 2 * SEG_MIN, the same kicks on disjoint tour segments in
        parallel rounds (see :mod:`coverplan.tsp._segments`).

Each kick costs the local search around its six endpoints plus its
reversals (at most ``n / 2`` elements each), independent of ``n`` otherwise;
memory is ``O(n (d + k))``.  All kernel calls are chunked from Python by
work budgets so that the wall-clock limit (and ``should_stop``) is checked a
few dozen times per second; chunking does not change the result.  Under
budgets too short to build the candidate lists the Hilbert tour is returned
(or ``start`` unchanged).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from coverplan.clock import Clock
from coverplan.resources import available_threads
from coverplan.tsp._construct import candidates, construct, hilbert_order
from coverplan.tsp._engine import (  # noqa: F401  (re-exported: the engine's tuning constants)
    BREADTH,
    CAND_K,
    KICK_MODE,
    KICK_WINDOW,
    LOG_CAPACITY,
    MAX_DEPTH,
    _adapt,
    _Engine,
)
from coverplan.tsp._kernels import _held_karp, _tour_length
from coverplan.tsp._segments import improve as _segments_improve
from coverplan.tsp._segments import n_segments

EXACT_MAX_N = 9
"""Instances with at most this many nodes are solved exactly (Held-Karp)."""


# rough costs (2-core Xeon, shared) used to degrade gracefully under tiny budgets
_CAND_SECONDS_PER_NODE = 2.0e-5
_GREEDY_SECONDS_PER_NODE = 1.0e-5


@dataclass(frozen=True)
class Tour:
    """A closed tour.

    Attributes
    ----------
    order : (n,) int64 ndarray
        A permutation of ``range(n)``; the tour returns from ``order[-1]`` to
        ``order[0]``.
    length : float
        Closed length in the Chebyshev metric.
    """

    order: np.ndarray
    length: float

    def __len__(self) -> int:
        return int(self.order.shape[0])


def _validate_coords(coords) -> np.ndarray:
    try:
        c = np.asarray(coords, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"coords must be a numeric (n, d) array: {exc}") from None
    if c.ndim != 2:
        raise ValueError(f"coords must be a 2-D array of shape (n, d), got shape {c.shape}")
    if c.shape[0] > 0 and c.shape[1] < 1:
        raise ValueError("coords must have at least one column (d >= 1)")
    if not np.all(np.isfinite(c)):
        bad = int(np.argwhere(~np.isfinite(c))[0, 0])
        raise ValueError(f"coords must be finite; row {bad} is not")
    return np.ascontiguousarray(c)


def _validate_order(order, n) -> np.ndarray:
    try:
        o = np.asarray(order)
    except (TypeError, ValueError) as exc:  # pragma: no cover
        raise ValueError(f"start must be an integer array: {exc}") from None
    if o.ndim != 1 or o.shape[0] != n:
        raise ValueError(f"start must have shape ({n},), got {o.shape}")
    if n and not np.issubdtype(o.dtype, np.integer):
        if not np.all(np.equal(np.mod(o, 1), 0)):
            raise ValueError("start must contain integers")
    o = o.astype(np.int64)
    if n and (o.min() < 0 or o.max() >= n or np.unique(o).size != n):
        raise ValueError(f"start must be a permutation of range({n})")
    return o


def tour_length(coords, order) -> float:
    """Closed Chebyshev length of ``order`` over ``coords``.

    Parameters
    ----------
    coords : (n, d) array_like of float
    order : (n,) array_like of int
        A sequence of node ids (usually a permutation).

    Returns
    -------
    float
        ``sum_i max_k |c[o[i], k] - c[o[i+1 mod n], k]|``.
    """
    c = _validate_coords(coords)
    o = np.ascontiguousarray(np.asarray(order, dtype=np.int64))
    if o.ndim != 1:
        raise ValueError("order must be one-dimensional")
    if o.size and (o.min() < 0 or o.max() >= c.shape[0]):
        raise ValueError("order contains ids outside range(n)")
    return float(_tour_length(c, o))


def default_kicks(n: int) -> int:
    """Kick budget used when no time limit is given (deterministic)."""
    return int(min(max(1000, n // 2), 50_000))


def segmented(n: int, threads=None, deterministic: bool = False) -> bool:
    """Whether a tour of ``n`` distinct nodes is improved by the segment engine (else by serial kicks)."""
    threads = _validate_threads(threads)
    return (threads > 1 or bool(deterministic)) and n_segments(n, threads, deterministic) > 1


def _validate_kicks(kicks) -> int | None:
    if kicks is None:
        return None
    if isinstance(kicks, bool) or not isinstance(kicks, (int, np.integer)) or kicks < 0:
        raise ValueError(f"kicks must be an integer >= 0 or None, got {kicks!r}")
    return int(kicks)


def _validate_threads(threads) -> int:
    if threads is None:
        return available_threads()
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)):
        raise ValueError(f"threads must be a positive integer or None, got {threads!r}")
    if threads < 1:
        raise ValueError(f"threads must be >= 1, got {threads}")
    return int(threads)


def solve(
    coords,
    *,
    time_limit=None,
    seed=0,
    start=None,
    progress=None,
    should_stop=None,
    threads=None,
    deterministic=False,
    anytime=True,
    kicks=None,
    clock=None,
) -> Tour:
    """Solve a Chebyshev TSP heuristically.

    Parameters
    ----------
    coords : (n, d) array_like of float
        Node coordinates (any dimension ``d >= 1``); must be finite.
    time_limit : float, optional
        Wall-clock seconds for the whole call.  ``None``: local search to a
        local optimum, then :func:`default_kicks` kicks (deterministic).
    seed : int
        Seed of the kick generator.  Same seed, same tour when the time limit
        does not bite.
    start : (n,) array_like of int, optional
        Initial tour (a permutation) to improve instead of constructing one.
    progress : callable, optional
        ``progress(stage, fraction)`` with stage in ``"construct"``,
        ``"local search"``, ``"kicks"`` and fraction in [0, 1].
    should_stop : callable, optional
        ``should_stop() -> bool``, polled between chunks of work (on the
        calling thread); when true the best tour so far is returned (e.g. on
        Ctrl-C).
    threads : int, optional
        Worker threads; ``None``: the CPUs this process may use
        (:func:`available_threads`).  ``1`` (without ``deterministic``) is the
        serial engine.  With more, the candidate lists are built in parallel
        and tours of at least ``2 * SEG_MIN`` nodes are improved by rounds of
        independent tour segments, one a thread (:mod:`coverplan.tsp._segments`).
    deterministic : bool
        Use the segment engine with a segmentation that depends on ``n`` only
        (not on ``threads``): without a time limit the tour is then the same
        for every thread count, which only changes the wall time.  Without it
        and without a time limit the tour depends on ``seed`` and ``threads``.
    anytime : bool
        With a time limit, kick until it (True: the best tour the limit
        allows), or stop at the budget of a call without a limit
        (:func:`default_kicks`), so that the limit only cuts the work short
        (False: a stage of a pipeline that has better use for the time left).
        No effect without a time limit.
    kicks : int, optional
        The kick budget of a call without a time limit (and of one with
        ``anytime=False``); ``None``: :func:`default_kicks`.
    clock : Clock, optional
        A :class:`~coverplan.clock.Clock` in place of ``time_limit`` and
        ``should_stop`` (its deadline is the limit, its stop is polled).

    Notes
    -----
    The numba kernels are compiled on the first call in a fresh environment
    (tens of seconds, which a ``time_limit`` cannot account for) and loaded
    from the on-disk cache afterwards.  ``n <= EXACT_MAX_N`` is solved exactly;
    duplicate points are collapsed and their groups visited consecutively.

    Returns
    -------
    Tour

    Raises
    ------
    ValueError
        On malformed ``coords``, ``start`` or ``time_limit``.
    """
    c = _validate_coords(coords)
    n = c.shape[0]
    clock = Clock.of(_validate_time_limit(time_limit), should_stop, clock=clock)
    seed = _validate_seed(seed)
    order0 = _validate_order(start, n) if start is not None else None
    threads = _validate_threads(threads)
    deterministic = bool(deterministic)
    kicks = _validate_kicks(kicks)
    limited = clock.deadline is not None
    report = _reporter(progress)

    if n <= 3 or n <= EXACT_MAX_N:
        return _solve_small(c, order0)
    uniq, inv = _distinct_rows(c)
    if uniq.shape[0] < n:
        sub = solve(
            uniq,
            seed=seed,
            start=None if order0 is None else _distinct_start(order0, inv),
            progress=progress,
            threads=threads,
            deterministic=deterministic,
            anytime=anytime,
            kicks=kicks,
            clock=clock,
        )
        return _expand_duplicates(c, inv, sub.order)

    report("construct", 0.0)
    if limited and _no_time_for_candidates(c, clock):
        o = order0 if order0 is not None else hilbert_order(c)
        report("construct", 1.0)
        return _tour(c, o)
    cand = candidates(c, k=CAND_K[0] if c.shape[1] <= 2 else CAND_K[1], workers=threads)
    if order0 is None:
        order0 = _constructed(c, cand, clock)
    report("construct", 1.0)

    eng = _Engine(c, cand, order0, seed)
    _local_search(eng, clock, report)

    budgeted = not limited or not anytime
    total = (default_kicks(n) if kicks is None else kicks) if budgeted else None
    segs = n_segments(n, threads, deterministic) if (threads > 1 or deterministic) else 1
    if segs > 1 and not eng.busy():
        o = _segments_improve(
            c,
            cand,
            eng.tour,
            seed=seed,
            eps=eng.eps,
            threads=threads,
            segments=segs,
            clock=clock,
            report=report,
            total_kicks=total,
            stall_stop=max(50_000, 200 * n) if limited else None,
            time_sliced=not budgeted and not deterministic,
        )
        return _tour(c, np.ascontiguousarray(_from_node_zero(o), dtype=np.int64))

    if not eng.busy() and n >= 5:
        _chained_kicks(eng, clock, report, total)
    return _tour(c, eng.order())


def _validate_time_limit(time_limit) -> float | None:
    if time_limit is None:
        return None
    try:
        time_limit = float(time_limit)
    except (TypeError, ValueError):
        raise ValueError(f"time_limit must be a number, got {time_limit!r}") from None
    if not (0.0 <= time_limit < math.inf):
        raise ValueError(f"time_limit must be a finite number >= 0 (or None), got {time_limit}")
    return time_limit


def _validate_seed(seed) -> int:
    try:
        return int(seed)
    except (TypeError, ValueError):
        raise ValueError(f"seed must be an integer, got {seed!r}") from None


def _reporter(progress):
    """``report(stage, fraction)``: ``progress`` with the fraction clipped to [0, 1], or nothing."""

    def report(stage, frac):
        if progress is not None:
            progress(stage, float(min(1.0, max(0.0, frac))))

    return report


def _tour(c, o) -> Tour:
    return Tour(o, float(_tour_length(c, o)))


def _from_node_zero(o: np.ndarray) -> np.ndarray:
    """The cycle ``o`` rotated to start at node 0."""
    return np.roll(o, -int(np.argmax(o == 0)))


def _solve_small(c, order0) -> Tour:
    """Tours of at most 3 nodes as given (every tour is optimal), of at most :data:`EXACT_MAX_N` by Held-Karp."""
    n = c.shape[0]
    if n == 0:
        return Tour(np.zeros(0, np.int64), 0.0)
    if n <= 3:
        return _tour(c, order0 if order0 is not None else np.arange(n, dtype=np.int64))
    return _tour(c, _from_node_zero(_held_karp(c)))


def _distinct_start(order0, inv) -> np.ndarray:
    """A start tour over the distinct points: each group where ``order0`` first visits it."""
    g = inv[order0]
    _, first = np.unique(g, return_index=True)
    return g[np.sort(first)]


def _distinct_rows(c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of ``c`` in lexicographic order and each row's index among them.

    What ``np.unique(c, axis=0, return_inverse=True)`` returns, by one
    lexsort (numpy's row-wise unique sorts a structured view: 12 s for 10^6
    rows of 16 numbers, this takes well under one).
    """
    n = c.shape[0]
    order = np.lexsort(c.T[::-1])
    s = c[order]
    new = np.ones(n, dtype=bool)
    if n > 1:
        new[1:] = (s[1:] != s[:-1]).any(axis=1)
    inv = np.empty(n, dtype=np.int64)
    inv[order] = np.cumsum(new) - 1
    return s[new], inv


def _expand_duplicates(c, inv, sub_order) -> Tour:
    """The tour of the distinct points with each group of duplicates visited in place, in id order.

    Zero-length edges: optimal for any metric, and it keeps the candidate
    lists free of zero-distance clutter.
    """
    n_uniq = sub_order.shape[0]
    rank = np.empty(n_uniq, np.int64)
    rank[sub_order] = np.arange(n_uniq)
    o = np.lexsort((np.arange(c.shape[0]), rank[inv])).astype(np.int64)
    return _tour(c, _from_node_zero(o))


def _no_time_for_candidates(c, clock: Clock) -> bool:
    """Whether the time left is too short to build the candidate lists (space-filling curve only)."""
    n, d = c.shape
    est = _CAND_SECONDS_PER_NODE * n * math.sqrt(max(1.0, d / 2.0))
    return clock.end - time.perf_counter() < 0.5 * est


def _constructed(c, cand, clock: Clock) -> np.ndarray:
    """The start tour: greedy edge, or the Hilbert curve when greedy would not fit in the time left."""
    if clock.end - time.perf_counter() < _GREEDY_SECONDS_PER_NODE * c.shape[0]:
        return hilbert_order(c)
    order, _, _ = construct(c, cand)
    return order


def _local_search(eng, clock: Clock, report) -> None:
    """Local search from every node to a local optimum, in chunks, until the clock is over."""
    n = eng.tour.shape[0]
    eng.queue_all()
    chunk = 2000
    report("local search", 0.0)
    while eng.st[3] > 0 or eng.st[8] >= 0:
        if clock.over():
            break
        ts = time.perf_counter()
        eng.ls(chunk)
        dt = time.perf_counter() - ts
        chunk = _adapt(chunk, dt, clock.end)
        report("local search", 1.0 - eng.st[3] / n)
    report("local search", 1.0)


def _chained_kicks(eng, clock: Clock, report, total) -> None:
    """Serial chained local search: kicks in chunks until the budget, the clock's end or a long stall.

    ``total`` is the kick budget (always set without a time limit; None:
    until the deadline); in any case the run ends after ``max(50_000, 200 n)``
    kicks without strict improvement.
    """
    n = eng.tour.shape[0]
    stall_stop = max(50_000, 200 * n)  # kicks without strict improvement
    done = 0
    chunk = 200
    report("kicks", 0.0)
    while True:
        now = time.perf_counter()
        if clock.over():
            break
        if total is not None and done >= total:
            break
        if eng.out[2] >= stall_stop:
            break
        k = chunk if total is None else min(chunk, total - done)
        eng.kicks(k, KICK_WINDOW)
        done += k
        dt = time.perf_counter() - now
        chunk = _adapt(chunk, dt, clock.end)
        if total is not None:
            report("kicks", done / total)
        elif clock.used() is not None:
            report("kicks", clock.used())
    report("kicks", 1.0)
