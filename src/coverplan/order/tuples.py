"""The order of a split's tuples: a tour through the full tuples, then the partial ones inserted.

:func:`order_tuples` is the paper's Section V (and VI-B for K heads):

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
from dataclasses import dataclass

import numpy as np

from coverplan.clock import Clock
from coverplan.machine import Machine
from coverplan.metrics import closed_travel
from coverplan.order.idle import smooth_idle, sync_tuples, tuple_positions
from coverplan.order.insert import cheapest_insertion
from coverplan.order.repair import MIN_ROUND_GAIN, exchange_candidates, partner_exchange
from coverplan.resources import available_threads
from coverplan.tsp import default_kicks, segmented, solve

__all__ = ["order_tuples", "polish_sequence", "STRATEGIES", "FIXED_S_PER_STEP", "SETUP_S_PER_STEP"]

STRATEGIES = ("auto", "insert", "tsp")

#: CPU seconds per step of what a time limit cannot cut short in this stage (positions, insertion,
#: smoothing, tour sums), measured at 5 * 10^5 steps; see benchmarks/RESULTS.md, "Time limits".
FIXED_S_PER_STEP = 2.0e-6
#: CPU seconds per point (step) to set up a partner exchange (candidate lists) or a polish (the TSP
#: engine's neighbour lists): started only when that fits in the time left.
SETUP_S_PER_STEP = 2.5e-6
#: CPU seconds of smoothing per partial step, head and placement tried (a lone point tries every head).
SMOOTH_S_PER_SLOT = 0.7e-6
#: The first tour through the tuples, when the TSP engine improves it by segments (two threads or more, or
#: deterministic), gets this many times the engine's kick budget.  The partner exchange re-pairs the
#: points along that tour and what it finds follows the tour's quality (at 5 * 10^5 steps a 0.1 % shorter
#: first tour ends 0.1 % shorter after three rounds); a segment kick reverses at most half a segment, so
#: on two threads four times the budget takes less wall time than the serial engine's one.
FIRST_TOUR_SEGMENT_KICKS = 4
#: ...but at most this many kicks per tuple.  The engine's budget is capped at 50 000 kicks: a tenth of a
#: kick per tuple at 5 * 10^5 steps, where four times it pays, but half a kick at 10^5 steps, where four
#: times it was two kicks per tuple and the longest part of the two-thread ordering (one kick per tuple
#: there: a fourth less CPU time in the ordering, the plan 0.1 % longer; benchmarks/RESULTS.md, "The
#: ordering's kicks per tuple and the exchange in blocks on two threads").
FIRST_TOUR_SEGMENT_KICKS_PER_STEP = 1.0
#: A polish on segments makes at most this many kicks per tuple (at least 1 000, at most the engine's
#: budget, which it is from 2 * 10^5 steps on): at 10^5 steps, half a kick per tuple cost a fourth of the
#: two-thread ordering's CPU time for a plan 0.1 % shorter.
POLISH_SEGMENT_KICKS_PER_STEP = 0.25
#: Rounds of polish and partner exchange without a time limit.  When the TSP engine improves the tour
#: by segments (two threads or more, or deterministic) the polish and the exchange run side by side and
#: the kicks above are capped: the time a round takes there buys one more, which gains about 0.1 %.
ROUNDS = 3
SEGMENT_ROUNDS = 4


def smoothing_seconds(busy: np.ndarray) -> float:
    """CPU seconds the two smoothing passes of the idle heads take on steps with these busy heads."""
    k = busy.shape[1]
    nb = busy.sum(axis=1)
    slots = np.where(nb == 1, k, 1)[nb < k]
    return 2.0 * SMOOTH_S_PER_SLOT * k * float(slots.sum())


@dataclass
class _Ordering:
    """The tuples being ordered, their positions, and the stage's time and TSP settings.

    ``tuples``, ``busy`` and ``pos`` are updated in place (smoothing may move a
    singleton to another head, partner exchange rewrites tuples and positions).
    ``exchange_lists`` are the partner exchange's candidate lists, found for
    the first round and kept for the others (they depend on which points are
    in full steps only, which neither the exchange nor the smoothing changes).
    """

    tuples: np.ndarray
    busy: np.ndarray
    pos: np.ndarray
    sep: np.ndarray
    window: float
    weights: np.ndarray | None
    clock: Clock
    slow: float
    tsp: dict
    exchange_lists: np.ndarray | None = None

    @property
    def fixed(self) -> float:
        """Seconds of the work a time limit cannot cut short (insertion, smoothing, tour sums)."""
        return self.slow * (FIXED_S_PER_STEP * self.tuples.shape[0] + smoothing_seconds(self.busy))

    def metric(self, p: np.ndarray) -> np.ndarray:
        """Positions in the metric the TSP sees (scaled by the axis weights, if any)."""
        return p if self.weights is None else p * self.weights

    def smooth(self, seq: np.ndarray) -> None:
        """Idle heads re-placed between their neighbours; singletons may change head."""
        smooth_idle(seq, self.pos, self.busy, self.sep, self.window, 2, self.clock)
        sync_tuples(self.tuples, self.busy)

    @property
    def limited(self) -> bool:
        """The stage has a time limit."""
        return self.clock.deadline is not None

    def setup_fits(self, seconds: float) -> bool:
        """Whether ``seconds`` of set-up fit in the time left (always without a time limit)."""
        return not self.limited or self.clock.end - time.perf_counter() >= seconds


def _chosen_strategy(strategy: str, n_full: int, n_partial: int) -> str:
    """``strategy``, with ``"auto"`` resolved: insertion unless partial tuples outnumber full ones."""
    if strategy != "auto":
        return strategy
    return "insert" if n_full >= max(1, n_partial) else "tsp"


def _lone_points_on_one_head(tuples: np.ndarray, busy: np.ndarray) -> None:
    """Put every singleton on the head most singletons already use (in place).

    The idle heads then ride along at a fixed offset and a step-to-step move
    is just the busy head's (a singleton may still change head when re-placed
    later).
    """
    lone = np.flatnonzero(busy.sum(axis=1) == 1)
    if lone.size:
        slot = int(np.bincount(np.argmax(busy[lone], axis=1), minlength=tuples.shape[1]).argmax())
        pid = tuples[lone].max(axis=1)
        tuples[lone] = -1
        tuples[lone, slot] = pid


def _insertion_order(partial: np.ndarray, pos: np.ndarray, busy: np.ndarray) -> np.ndarray:
    """The partial tuples in spatial order: by y, then x of the first busy head."""
    first = np.argmax(busy[partial], axis=1)
    px = pos[partial, 2 * first]
    py = pos[partial, 2 * first + 1]
    return partial[np.lexsort((px, py))]


def _first_tour_kicks(n: int, tsp: dict) -> int | None:
    """The kick budget of the first tour through ``n`` tuples (None: the engine's own)."""
    if segmented(n, tsp["threads"], tsp["deterministic"]):
        return min(
            FIRST_TOUR_SEGMENT_KICKS * default_kicks(n),
            max(default_kicks(n), int(FIRST_TOUR_SEGMENT_KICKS_PER_STEP * n)),
        )
    return None


def _polish_kicks(n: int, tsp: dict) -> int | None:
    """The kick budget of a polish of ``n`` tuples (None: the engine's own)."""
    if segmented(n, tsp["threads"], tsp["deterministic"]):
        return min(default_kicks(n), max(1000, int(POLISH_SEGMENT_KICKS_PER_STEP * n)))
    return None


def _tour_then_insert(st: _Ordering, full, partial, clock: Clock, info: dict, t0: float) -> np.ndarray:
    """A TSP tour through the full tuples, then the partial tuples inserted where cheapest."""
    kicks = _first_tour_kicks(full.size, st.tsp)
    tour = solve(st.metric(st.pos[full]), anytime=False, kicks=kicks, clock=clock, **st.tsp)
    seq = full[tour.order]
    info["tour_full"] = closed_travel(st.pos[seq])
    info["seconds_tsp"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    if partial.size:
        seq = cheapest_insertion(st.pos, st.busy, seq, _insertion_order(partial, st.pos, st.busy), st.sep, st.window)
    info["seconds_insert"] = time.perf_counter() - t1
    return seq


def _tour_all(st: _Ordering, clock: Clock, info: dict, t0: float) -> np.ndarray:
    """A TSP tour through all tuples at once."""
    kicks = _first_tour_kicks(st.pos.shape[0], st.tsp)
    tour = solve(st.metric(st.pos), anytime=False, kicks=kicks, clock=clock, **st.tsp)
    info["seconds_tsp"] = time.perf_counter() - t0
    return tour.order.astype(np.int64)


def _polish(st: _Ordering, seq: np.ndarray, info: dict, *, share: float = 0.5, anytime: bool = False) -> np.ndarray:
    """The TSP engine's local search over the whole sequence, kept when it shortens the tour.

    It gets ``share`` of the time left; ``anytime``: it kicks until then, else
    it stops at the engine's budget without a limit.
    """
    t2 = time.perf_counter()
    clock = st.clock.share(share, 0.2 * st.fixed)  # a smoothing may follow
    if not st.limited or clock.end - time.perf_counter() > max(0.05, st.slow * SETUP_S_PER_STEP * seq.size):
        before = closed_travel(st.metric(st.pos[seq]))  # the engine's set-up fits
        kicks = _polish_kicks(seq.size, st.tsp)
        polished = solve(st.metric(st.pos), start=seq, anytime=anytime, kicks=kicks, clock=clock, **st.tsp)
        if polished.length < before:
            seq = polished.order.astype(np.int64)
            st.smooth(seq)
    info["seconds_polish"] = info.get("seconds_polish", 0.0) + time.perf_counter() - t2
    return seq


def _exchange(st: _Ordering, seq: np.ndarray, points, machine: Machine, kc: int | None, info: dict) -> int:
    """One round of partner exchange along ``seq`` (tuples and positions rewritten); returns its moves.

    A round that shortens the tour by less than ``MIN_ROUND_GAIN`` of it is the last one (``info["last"]``).
    """
    t3 = time.perf_counter()
    workers = st.tsp["threads"] or available_threads()
    if st.exchange_lists is None:
        st.exchange_lists = exchange_candidates(points, st.tuples, deadline=st.clock.deadline, workers=workers)
    s_new, p_new, ex = partner_exchange(
        points,
        st.tuples[seq],
        st.pos[seq],
        machine,
        kc=kc,
        deadline=st.clock.deadline,
        candidates=st.exchange_lists,
        threads=workers,
        deterministic=st.tsp["deterministic"],
    )
    st.tuples[seq], st.pos[seq] = s_new, p_new
    info["exchange_moves"] += ex["moves"]
    info["seconds_exchange"] = info.get("seconds_exchange", 0.0) + time.perf_counter() - t3
    info["exchange_last"] = ex["gain"] < MIN_ROUND_GAIN * closed_travel(st.pos[seq])
    return ex["moves"]


def _polish_and_exchange(st: _Ordering, seq, points, machine, *, polish, exchange, kc, rounds, info):
    """Alternate the polish and partner exchange for up to ``rounds`` rounds; returns the sequence.

    Each polish stops at the engine's budget without a limit.  With a limit,
    rounds go on past ``rounds`` while the exchange still moves pairs and
    the time left holds two more as long as the last one; what is left
    then goes to one more polish that kicks until the limit (extra kicks
    pay on the tour's last form: before an exchange they would improve
    pairs it breaks up).
    """
    k = st.tuples.shape[1]
    done = 0
    while True:
        t_round = time.perf_counter()
        if polish and seq.size > 3:
            seq = _polish(st, seq, info)
        if st.clock.stopped() or not exchange or k < 2:
            break
        if not st.setup_fits(st.slow * SETUP_S_PER_STEP * points.shape[0]):
            break  # the exchange's candidate lists would not be ready in time
        if _exchange(st, seq, points, machine, kc, info) == 0:
            break
        st.smooth(seq)
        info.setdefault("tour_exchanged", closed_travel(st.pos[seq]))
        done += 1
        if info.pop("exchange_last"):
            break
        if done >= max(1, rounds) and (not st.limited or not st.setup_fits(2.0 * (time.perf_counter() - t_round))):
            break
    info["rounds"] = done
    if polish and seq.size > 3 and st.limited and not st.clock.stopped():
        seq = _polish(st, seq, info, share=1.0, anytime=True)
    return seq


def _start_near_corner(seq: np.ndarray, pos: np.ndarray, busy: np.ndarray) -> np.ndarray:
    """The closed tour started at the step nearest the plate's lower-left corner."""
    first_busy = np.argmax(busy[seq], axis=1)
    key = pos[seq, 2 * first_busy] + pos[seq, 2 * first_busy + 1]
    return np.roll(seq, -int(np.argmin(key)))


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
    kc: int | None = None,
    rounds: int | None = None,
    progress=None,
    stop=None,
    axis_weights=None,
    pace: float = 1.0,
    threads: int = 1,
    deterministic: bool = False,
    clock: Clock | None = None,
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
        Partner exchange (:mod:`.repair`) within ``kc`` tour positions (None:
        anywhere in the tour), alternated with the polish for ``rounds`` rounds (None: :data:`ROUNDS`,
        or :data:`SEGMENT_ROUNDS` when the TSP engine improves the tour by segments; more while a time
        limit allows).
    pace
        How much slower than on an idle core this run goes (wall / CPU
        seconds so far, >= 1): the stages a limit cannot cut short (insertion,
        smoothing) are kept out of the TSP's share at this pace.
    threads, deterministic
        Passed to the TSP engine (:func:`coverplan.tsp.solve`).
    clock
        A :class:`~coverplan.clock.Clock` in place of ``time_limit`` and ``stop``.

    Returns
    -------
    steps (T, K) int64, positions (T, 2K) float64, info dict with the tour
    length after each stage and the seconds each took.
    """
    if strategy not in STRATEGIES:
        raise ValueError(f"strategy must be one of {STRATEGIES}, got {strategy!r}")
    t0 = time.perf_counter()
    clock = Clock.of(time_limit, stop, clock=clock)
    tuples = np.array(tuples, dtype=np.int64)  # a copy: partner exchange rewrites it
    t, k = tuples.shape
    sep, window = np.ascontiguousarray(machine.sep, dtype=np.float64), float(machine.window)
    info: dict = {}
    if t == 0:
        return tuples.copy(), np.zeros((0, 2 * k)), info
    busy = tuples >= 0
    full = np.flatnonzero(busy.all(axis=1))
    partial = np.flatnonzero(~busy.all(axis=1))
    strategy = _chosen_strategy(strategy, full.size, partial.size)
    info["strategy"] = strategy
    if strategy == "tsp" and k > 1:
        _lone_points_on_one_head(tuples, busy)
        busy = tuples >= 0
    st = _Ordering(
        tuples=tuples,
        busy=busy,
        pos=tuple_positions(points, tuples, sep, window),
        sep=sep,
        window=window,
        weights=None if axis_weights is None else np.tile(np.asarray(axis_weights, dtype=np.float64), k),
        clock=clock,
        slow=max(1.0, float(pace)),
        tsp=dict(seed=seed, threads=threads, deterministic=deterministic, progress=progress),
    )
    if rounds is None:
        rounds = SEGMENT_ROUNDS if segmented(t, threads, deterministic) else ROUNDS
    tsp_clock = clock.share(0.8 if polish else 1.0, st.fixed)
    if strategy == "insert" and full.size:
        seq = _tour_then_insert(st, full, partial, tsp_clock, info, t0)
    else:
        seq = _tour_all(st, tsp_clock, info, t0)
    st.smooth(seq)
    info["tour_inserted"] = closed_travel(st.pos[seq])
    info["exchange_moves"] = 0
    seq = _polish_and_exchange(
        st, seq, points, machine, polish=polish, exchange=exchange, kc=kc, rounds=rounds, info=info
    )
    seq = _start_near_corner(seq, st.pos, st.busy)
    info["tour_final"] = closed_travel(st.pos[seq])
    return st.tuples[seq], st.pos[seq], info


def polish_sequence(
    points: np.ndarray,
    steps: np.ndarray,
    positions: np.ndarray,
    machine: Machine,
    *,
    time_limit: float | None = None,
    seed: int = 0,
    threads: int = 1,
    deterministic: bool = False,
    stop=None,
    pace: float = 1.0,
    clock: Clock | None = None,
) -> tuple[np.ndarray, np.ndarray, dict]:
    """A finished closed sequence of one pass, its tuples fixed, reordered by the TSP engine until ``time_limit``
    (or the end of ``clock``, a :class:`~coverplan.clock.Clock` in place of ``time_limit`` and ``stop``).

    The engine kicks from ``steps`` (the tour as it is) until the limit, less
    the smoothing of the idle heads after it; the new order is kept when it
    is shorter (every step's positions are feasible on their own, so any
    order of them is a valid plan).  Returns the steps, their positions and
    ``info`` (``seconds_polish``; ``polished``: whether the order changed).
    """
    clock = Clock.of(time_limit, stop, clock=clock)
    tuples = np.array(steps, dtype=np.int64)
    pos = np.array(positions, dtype=np.float64)
    info: dict = {"polished": False}
    if tuples.shape[0] <= 3:
        return tuples, pos, info
    st = _Ordering(
        tuples=tuples,
        busy=tuples >= 0,
        pos=pos,
        sep=np.ascontiguousarray(machine.sep, dtype=np.float64),
        window=float(machine.window),
        weights=None,
        clock=clock,
        slow=max(1.0, float(pace)),
        tsp=dict(seed=seed, threads=threads, deterministic=deterministic, progress=None),
    )
    start = np.arange(tuples.shape[0], dtype=np.int64)
    seq = _polish(st, start, info, share=1.0, anytime=True)
    if seq is start:
        return st.tuples, st.pos, info
    info["polished"] = True
    seq = _start_near_corner(seq, st.pos, st.busy)
    return st.tuples[seq], st.pos[seq], info
