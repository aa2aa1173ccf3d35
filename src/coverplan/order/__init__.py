"""Ordering: a tour through the tuples, then the partial tuples inserted.

``order_tuples`` is the paper's Section V (and VI-B for K heads):

1. a TSP over the full tuples in the 2K-dimensional Chebyshev metric
   (Eq. 4 / Eq. 7), solved by :func:`coverplan.tsp.solve`;
2. cheapest insertion of the partial tuples (singletons for K = 2), with
   their idle heads at the nearest feasible position (:mod:`.insert`);
3. the idle heads re-placed given both neighbours (:func:`.idle._smooth_idle`)
   and, with ``polish``, the TSP engine's local search over the whole
   sequence (every tuple's positions are feasible on their own, so any order
   of them is a valid plan).

When partial tuples outnumber full ones (narrow boards where most points
have no partner) inserting them one by one into a short tour is the wrong
tool: then all tuples go into the TSP at once, idle heads packed beside
their busy ones, and step 3 places them.  ``strategy`` forces either.
"""

from __future__ import annotations

import time

import numpy as np

from ..machine import Machine
from ..plan import closed_travel
from ..tsp import solve
from .idle import _smooth_idle, sync_tuples, tuple_positions
from .insert import cheapest_insertion
from .repair import partner_exchange

STRATEGIES = ("auto", "insert", "tsp")

#: CPU seconds per step of what a time limit cannot cut short in this stage (positions, insertion,
#: smoothing, tour sums), measured at 5 * 10^5 steps; see benchmarks/RESULTS.md, "Time limits".
FIXED_S_PER_STEP = 2.0e-6
#: CPU seconds per point (step) to set up a partner exchange (candidate lists) or a polish (the TSP
#: engine's neighbour lists): started only when that fits in the time left.
SETUP_S_PER_STEP = 2.5e-6


def order_tuples(
    points: np.ndarray,
    tuples: np.ndarray,
    machine: Machine,
    *,
    seed: int = 0,
    time_limit: float | None = None,
    strategy: str = "auto",
    polish: bool = True,
    exchange: bool = True,
    kc: int = 5000,
    rounds: int = 3,
    progress=None,
    stop=None,
    axis_weights=None,
    pace: float = 1.0,
    threads: int = 1,
    deterministic: bool = False,
) -> tuple[np.ndarray, np.ndarray, dict]:
    """Order the tuples of a split into a closed tour.

    Parameters
    ----------
    points
        (N, 2) float64 mm.
    tuples
        (T, K) int64 from a split, -1 for an idle head.
    machine
        The machine (its constraints bound idle heads and partner exchange).
    seed, time_limit
        Passed to the TSP engine; ``time_limit`` (s) bounds this whole stage.
    strategy
        ``"auto"``, ``"insert"`` (TSP over full tuples + cheapest insertion)
        or ``"tsp"`` (all tuples in one TSP).
    polish
        Run the TSP engine's local search over the final sequence.
    exchange, kc, rounds
        Partner exchange (:mod:`.repair`) within ``kc`` tour positions,
        alternated with the polish for up to ``rounds`` rounds.
    pace
        How much slower than on an idle core this run goes (wall / CPU
        seconds so far, >= 1): the stages a limit cannot cut short (insertion,
        smoothing) are kept out of the TSP's share at this pace.
    threads, deterministic
        Passed to the TSP engine (:func:`coverplan.tsp.solve`).

    Returns
    -------
    steps (T, K) int64, positions (T, 2K) float64, info dict with the tour
    length after each stage and the seconds each took.
    """
    if strategy not in STRATEGIES:
        raise ValueError(f"strategy must be one of {STRATEGIES}, got {strategy!r}")
    t0 = time.perf_counter()
    deadline = None if time_limit is None else t0 + time_limit
    tuples = np.array(tuples, dtype=np.int64)  # a copy: partner exchange rewrites it
    t, k = tuples.shape
    sep, window = np.ascontiguousarray(machine.sep, dtype=np.float64), float(machine.window)
    info: dict = {}
    if t == 0:
        return tuples.copy(), np.zeros((0, 2 * k)), info
    busy = tuples >= 0
    pos = tuple_positions(points, tuples, sep, window)
    full = np.flatnonzero(busy.all(axis=1))
    partial = np.flatnonzero(~busy.all(axis=1))
    if strategy == "auto":
        strategy = "insert" if full.size >= max(1, partial.size) else "tsp"
    info["strategy"] = strategy
    if strategy == "tsp" and k > 1:
        # mostly lone points: put them all on one head, so the idle heads ride along at a fixed offset and a
        # step-to-step move is just the busy head's (a singleton may still change head when re-placed below)
        lone = np.flatnonzero(busy.sum(axis=1) == 1)
        if lone.size:
            slot = int(np.bincount(np.argmax(busy[lone], axis=1), minlength=k).argmax())
            pid = tuples[lone].max(axis=1)
            tuples[lone] = -1
            tuples[lone, slot] = pid
            busy = tuples >= 0
            pos = tuple_positions(points, tuples, sep, window)

    w = None if axis_weights is None else np.tile(np.asarray(axis_weights, dtype=np.float64), k)

    def metric(p):
        return p if w is None else p * w

    def smooth(seq):
        """Idle heads re-placed between their neighbours; singletons may change head."""
        _smooth_idle(seq, pos, busy, sep, window, 2)
        sync_tuples(tuples, busy)

    slow = max(1.0, float(pace))
    fixed = slow * FIXED_S_PER_STEP * t  # insertion, smoothing, tour sums

    def remaining(share: float, keep: float = 0.0) -> float | None:
        if deadline is None:
            return None
        return max(0.0, (deadline - time.perf_counter() - keep) * share)

    if strategy == "insert" and full.size:
        tour = solve(
            metric(pos[full]),
            time_limit=remaining(0.8 if polish else 1.0, fixed),
            seed=seed,
            threads=threads,
            deterministic=deterministic,
            progress=progress,
            should_stop=stop,
        )
        seq = full[tour.order]
        info["tour_full"] = closed_travel(pos[seq])
        info["seconds_tsp"] = time.perf_counter() - t0
        t1 = time.perf_counter()
        if partial.size:
            # spatial order of insertion: by y, then x of the first busy head
            first = np.argmax(busy[partial], axis=1)
            px = pos[partial, 2 * first]
            py = pos[partial, 2 * first + 1]
            partial = partial[np.lexsort((px, py))]
            seq = cheapest_insertion(pos, busy, seq, partial, sep, window)
        info["seconds_insert"] = time.perf_counter() - t1
    else:
        tour = solve(
            metric(pos),
            time_limit=remaining(0.8 if polish else 1.0, fixed),
            seed=seed,
            progress=progress,
            threads=threads,
            deterministic=deterministic,
            should_stop=stop,
        )
        seq = tour.order.astype(np.int64)
        info["seconds_tsp"] = time.perf_counter() - t0
    smooth(seq)
    info["tour_inserted"] = closed_travel(pos[seq])
    info["exchange_moves"] = 0
    for _ in range(max(1, rounds)):
        if polish and seq.size > 3:
            t2 = time.perf_counter()
            tl = remaining(0.5, 0.2 * fixed)  # a smoothing may follow
            if tl is None or tl > max(0.05, slow * SETUP_S_PER_STEP * seq.size):  # the engine's set-up must fit
                before = closed_travel(metric(pos[seq]))
                polished = solve(
                    metric(pos),
                    time_limit=tl,
                    seed=seed,
                    start=seq,
                    progress=progress,
                    threads=threads,
                    deterministic=deterministic,
                    should_stop=stop,
                )
                if polished.length < before:
                    seq = polished.order.astype(np.int64)
                    smooth(seq)
            info["seconds_polish"] = info.get("seconds_polish", 0.0) + time.perf_counter() - t2
        stopped = stop is not None and stop()
        if stopped or not exchange or k < 2:
            break
        if deadline is not None and remaining(1.0) < slow * SETUP_S_PER_STEP * points.shape[0]:
            break  # the exchange's candidate lists would not be ready in time
        t3 = time.perf_counter()
        s_new, p_new, ex = partner_exchange(points, tuples[seq], pos[seq], machine, kc=kc, deadline=deadline)
        tuples[seq], pos[seq] = s_new, p_new
        info["exchange_moves"] += ex["moves"]
        info["seconds_exchange"] = info.get("seconds_exchange", 0.0) + time.perf_counter() - t3
        if ex["moves"] == 0:
            break
        smooth(seq)
        info.setdefault("tour_exchanged", closed_travel(pos[seq]))
    # start the closed tour at the step nearest the plate's lower-left corner
    first_busy = np.argmax(busy[seq], axis=1)
    key = pos[seq, 2 * first_busy] + pos[seq, 2 * first_busy + 1]
    seq = np.roll(seq, -int(np.argmin(key)))
    info["tour_final"] = closed_travel(pos[seq])
    return tuples[seq], pos[seq], info
