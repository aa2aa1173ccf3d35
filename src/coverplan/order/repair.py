"""Partner exchange: change which points are processed together (paper Section V-B).

Even an optimal tour over fixed tuples is optimal only for that pairing.  The
paper removes self-crossings of one head's induced tour by swapping that
head's points between two tuples at most ``k_c`` positions apart.  Here the
swap is a local-search move in tuple space for any K:

    swap the points of head r between the tuples at positions i and j

when both tuples stay feasible (decided on quantised coordinates, like the
split) and the closed tour gets shorter — the exact change of the (up to)
four edges around i and j is the judge.  Candidate j for (i, r): tuples whose
head-r point is among the nearest points (Chebyshev) of head r's point at
step i - 1 or i + 1, so that the swap can shorten head r's edge there; this
contains the paper's self-crossing case, in which the swapped point is the
crossing segment's end.  Don't-look bits over positions; O(T K m) per sweep.
Only steps in which every head is busy take part (idle heads stay put).

The paper bounds ``|i - j|`` by a window ``k_c`` (5000) because its scan
tries every j in the window; here the candidate lists bound the work and the
window only forbids swaps.  A tour through a plane passes every region more
than once, on strips that lie far apart in tour positions, so on long tours
the neighbours of a point are often further than 5000 steps away: on random
points the first exchange with no window ends 3.6 % shorter than with it at
10^5 steps, and at 5 * 10^5 it gains 103 000 mm where the window let it gain
70 000-73 000 (benchmarks/RESULTS.md, "The two-thread ordering at 10^6
points").  The default is no window; ``kc`` sets one.
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from coverplan.jit.compile import njit
from coverplan.machine import Machine, quantise, row_feasible_q
from coverplan.neighbours import knn
from coverplan.order.idle import _cheb

#: a round of exchanges that shortens the tour by less than this part of it is the last: the rounds after
#: the first few gain little and each costs as much as the first
MIN_ROUND_GAIN = 1e-4
#: Candidate points per point of the exchange.  The exchange re-pairs far more than the TSP shortens (at 10^6
#: random points it takes the first tour from 384 576 to 281 000 mm), and more candidates find more swaps:
#: 16 against 10 ends the two-thread ordering of 10^6 random points 0.32 % shorter for 6 s more (of 61 s) and
#: that of 2 * 10^5 0.09 % shorter for 1.2-1.7 s more on 1 or 2 threads; 24 gains 0.04 % more for as much
#: again (benchmarks/RESULTS.md, "More candidates for the partner exchange").
EXCHANGE_NEIGHBOURS = 16

#: Blocks of steps whose sweeps run side by side with ``deterministic`` (on any thread count); without
#: it, one block a thread.
EXCHANGE_BLOCKS = 2
#: Fewest steps a block: shorter plans sweep in one piece.
MIN_BLOCK_STEPS = 1000


@njit(cache=True, nogil=True)
def _local_cost(P, i, j, n):
    """Sum of the distinct edges touching positions i and j of the closed tour."""
    c = 0.0
    a0 = (i - 1) % n
    b0 = (j - 1) % n
    # edges (a0,i), (i,i+1), (b0,j), (j,j+1) without counting one twice
    e0 = (a0, i)
    e1 = (i, (i + 1) % n)
    e2 = (b0, j)
    e3 = (j, (j + 1) % n)
    c += _cheb(P[e0[0]], P[e0[1]])
    c += _cheb(P[e1[0]], P[e1[1]])
    if e2[0] != e1[0] or e2[1] != e1[1]:
        if e2[0] != e0[0] or e2[1] != e0[1]:
            c += _cheb(P[e2[0]], P[e2[1]])
    if (e3[0] != e0[0] or e3[1] != e0[1]) and (e3[0] != e1[0] or e3[1] != e1[1]):
        c += _cheb(P[e3[0]], P[e3[1]])
    return c


@njit(cache=True, nogil=True)
def _assign(S, P, pts, r, i, a, j, b):
    """Head r processes point a at step i and point b at step j."""
    S[i, r] = a
    S[j, r] = b
    P[i, 2 * r] = pts[a, 0]
    P[i, 2 * r + 1] = pts[a, 1]
    P[j, 2 * r] = pts[b, 0]
    P[j, 2 * r + 1] = pts[b, 1]


@njit(cache=True, nogil=True)
def _row_dwell(S, i, dwell):
    """A step lasts as long as its longest dwell."""
    m = 0.0
    for z in range(S.shape[1]):
        if S[i, z] >= 0 and dwell[S[i, z]] > m:
            m = dwell[S[i, z]]
    return m


@njit(cache=True, nogil=True)
def _in_block(block, b, x, n):
    """Whether position ``x`` (and its two neighbours) lie in block ``b``; always without blocks."""
    if block.shape[0] == 0:
        return True
    return block[(x - 1) % n] == b and block[x] == b and block[(x + 1) % n] == b


@njit(cache=True, nogil=True)
def _improve_step(
    S, P, pts, q, where, nbr, full, sep_q, window_q, mean_rule, kc, active, i, dwell, row, block, b, deferred
):
    """For each head of step ``i``, its first improving swap applied; returns (swaps, gain).

    With blocks (``block`` not empty) only swaps whose steps and their
    neighbours lie in block ``b`` are tried, and a step that had a candidate
    outside is marked in ``deferred``.
    """
    n, k = S.shape
    moves = 0
    gain = 0.0
    for r in range(k):
        done = False
        for side in range(2):
            ref = S[(i - 1) % n, r] if side == 0 else S[(i + 1) % n, r]
            if ref < 0:
                continue
            for c in range(nbr.shape[1]):
                cand = nbr[ref, c]
                if cand < 0:
                    continue
                j = where[cand]
                if j < 0 or j == i:
                    continue
                if not _in_block(block, b, j, n):
                    deferred[i] = True
                    continue
                if not full[j] or S[j, r] != cand:
                    continue
                dist = abs(j - i)
                if min(dist, n - dist) > kc:
                    continue
                p = S[i, r]
                for z in range(k):
                    row[z] = S[i, z]
                row[r] = cand
                if not row_feasible_q(row, q, sep_q, window_q, mean_rule):
                    continue
                for z in range(k):
                    row[z] = S[j, z]
                row[r] = p
                if not row_feasible_q(row, q, sep_q, window_q, mean_rule):
                    continue
                before = _local_cost(P, i, j, n) + _row_dwell(S, i, dwell) + _row_dwell(S, j, dwell)
                _assign(S, P, pts, r, i, cand, j, p)
                after = _local_cost(P, i, j, n) + _row_dwell(S, i, dwell) + _row_dwell(S, j, dwell)
                if after < before - 1e-9:
                    where[cand] = i
                    where[p] = j
                    moves += 1
                    gain += before - after
                    for d in (-1, 0, 1):
                        active[(i + d) % n] = True
                        active[(j + d) % n] = True
                    done = True
                    break
                _assign(S, P, pts, r, i, p, j, cand)  # undo
            if done:
                break
    return moves, gain


@njit(cache=True, nogil=True)
def _exchange(S, P, pts, q, where, nbr, full, sep_q, window_q, mean_rule, kc, active, lo, hi, dwell):
    """One stretch ``lo <= i < hi`` of a sweep of improving head-wise swaps; returns (moves, gain).

    The caller runs the sweeps in stretches and checks its deadline between
    them; ``active`` (don't-look bits) carries over.  The cost of a swap is
    the change of the touched edges of the closed tour over ``P`` plus the
    change of the two steps' longest ``dwell`` (all zero when only travel
    counts).
    """
    k = S.shape[1]
    moves = 0
    gain = 0.0
    row = np.empty(k, dtype=np.int64)
    none = np.empty(0, dtype=np.int64)
    unused = np.empty(0, dtype=np.bool_)
    for i in range(lo, hi):
        if not active[i] or not full[i]:
            continue
        active[i] = False
        m, g = _improve_step(
            S, P, pts, q, where, nbr, full, sep_q, window_q, mean_rule, kc, active, i, dwell, row, none, 0, unused
        )
        moves += m
        gain += g
    return moves, gain


@njit(cache=True, nogil=True)
def _exchange_block(
    S, P, pts, q, where, nbr, full, sep_q, window_q, mean_rule, kc, active, steps, dwell, block, b, deferred
):
    """A sweep of :func:`_exchange` over ``steps`` (the positions of block ``b``, ascending), swaps kept inside it.

    Every row it reads or writes lies in the block, so blocks run side by side
    without locks (``where`` of another block's point may be read mid-update:
    either value is a position of that block, and the swap is not tried).
    """
    k = S.shape[1]
    moves = 0
    gain = 0.0
    row = np.empty(k, dtype=np.int64)
    for t in range(steps.shape[0]):
        i = steps[t]
        if not active[i] or not full[i]:
            continue
        active[i] = False
        m, g = _improve_step(
            S, P, pts, q, where, nbr, full, sep_q, window_q, mean_rule, kc, active, i, dwell, row, block, b, deferred
        )
        moves += m
        gain += g
    return moves, gain


def partner_exchange(
    points: np.ndarray,
    steps: np.ndarray,
    positions: np.ndarray,
    machine: Machine,
    *,
    kc: int | None = None,
    neighbours: int = EXCHANGE_NEIGHBOURS,
    max_sweeps: int = 50,
    axis_scale=None,
    dwell=None,
    deadline: float | None = None,
    min_round_gain: float = MIN_ROUND_GAIN,
    candidates: np.ndarray | None = None,
    threads: int = 1,
    deterministic: bool = False,
) -> tuple[np.ndarray, np.ndarray, dict]:
    """Improve a plan's travel by swapping one head's points between its steps.

    Parameters
    ----------
    points
        (N, 2) mm.
    steps, positions
        The ordered plan (T, K) and (T, 2K); not modified.
    machine
        Constraints the swapped tuples must keep.
    kc
        Largest distance in tour positions between the two tuples (the paper's
        window; it used 5000); None: any two tuples of the tour.
    neighbours
        Candidate points per reference point.
    axis_scale, dwell
        For a time objective: ``(1 / vmax_x, 1 / vmax_y)`` turns travel into
        cruise seconds, and ``dwell`` (N,) seconds per point adds each step's
        longest dwell to the cost, so partners of similar dwell are preferred.
        Feasibility is always decided on the real coordinates.
    deadline
        ``time.perf_counter()`` value to stop at (None: run to the end); the
        sweeps run in stretches of a few milliseconds, checked against it.
    min_round_gain
        The sweeps (rounds) end after one that shortened the tour by less
        than this part of its cost (0: until a round finds no swap).
    candidates
        The candidate lists, :func:`exchange_candidates` of these points and
        steps (the same ``neighbours`` and ``axis_scale``); None: found here.
        They depend only on which points are in full steps, which a swap
        keeps: rounds of exchange on the same steps can share them.
    threads, deterministic
        With two threads or more (one block a thread), or ``deterministic``
        (:data:`EXCHANGE_BLOCKS` blocks, run on as many threads as given), the
        steps are cut into blocks by their first head's x and the sweeps
        first run in every block side by side, each swap inside one block
        (see :class:`_Blocks`); then serial sweeps take the steps left
        between blocks and those the blocks' last swaps woke.  The blocks
        depend on the steps only: with ``deterministic`` the result is the
        same for every thread count.  One thread without it: serial sweeps
        only.

    Returns
    -------
    New steps, positions, and ``{"moves", "gain", "rounds"}``.  The number of steps is
    unchanged; the travel never increases.
    """
    S = np.ascontiguousarray(steps, dtype=np.int64).copy()
    P = np.ascontiguousarray(positions, dtype=np.float64).copy()
    n, k = S.shape
    if k < 2 or n < 3:
        return S, P, {"moves": 0, "gain": 0.0}
    real = np.ascontiguousarray(points, dtype=np.float64)
    q = quantise(real)
    scale = np.ones(2) if axis_scale is None else np.asarray(axis_scale, dtype=np.float64)
    pts = np.ascontiguousarray(real * scale)
    P = np.ascontiguousarray(P * np.tile(scale, k))
    dw = np.zeros(real.shape[0]) if dwell is None else np.ascontiguousarray(dwell, dtype=np.float64)
    full = (S >= 0).all(axis=1)
    if full.sum() < 2 or (deadline is not None and time.perf_counter() >= deadline):
        return S, np.ascontiguousarray(positions, dtype=np.float64).copy(), {"moves": 0, "gain": 0.0}
    where = np.full(pts.shape[0], -1, dtype=np.int64)
    for r in range(k):
        sel = S[:, r] >= 0
        where[S[sel, r]] = np.flatnonzero(sel)
    nbr = candidates
    if nbr is None:
        nbr = exchange_candidates(real, S, neighbours=neighbours, axis_scale=axis_scale, deadline=deadline)
    if nbr is None:  # out of time before the candidates were found: nothing changed
        return S, np.ascontiguousarray(positions, dtype=np.float64).copy(), {"moves": 0, "gain": 0.0}
    active = np.ones(n, dtype=np.bool_)
    sep_q = np.ascontiguousarray(machine.sep_q)
    stretch = max(256, 200_000 // max(1, k * nbr.shape[1]))  # positions per call: a few ms each
    args = (q, where, nbr, full, sep_q, machine.window_q, machine.y_rule == "mean", n if kc is None else int(kc))
    cost = float(np.abs(np.diff(np.vstack([P, P[:1]]), axis=0)).max(axis=1).sum()) + float(_row_dwells(S, dw).sum())
    moves, gain, rounds, out_of_time = 0, 0.0, 0, False
    blocks = EXCHANGE_BLOCKS if deterministic else max(1, int(threads))
    if blocks > 1 and n >= blocks * MIN_BLOCK_STEPS:
        with _Blocks(
            S, P, pts, args, active, dw, blocks=blocks, threads=max(1, int(threads)), stretch=stretch
        ) as side_by_side:
            moves, gain, rounds, out_of_time = _sweeps(side_by_side.sweep, max_sweeps, deadline, min_round_gain, cost)
        active |= side_by_side.deferred
    if not out_of_time:

        def serial(deadline):
            mv, g = 0, 0.0
            for lo in range(0, n, stretch):
                if deadline is not None and time.perf_counter() >= deadline:
                    return mv, g, True
                m1, g1 = _exchange(S, P, pts, *args, active, lo, min(n, lo + stretch), dw)
                mv, g = mv + m1, g + g1
            return mv, g, False

        m2, g2, r2, _ = _sweeps(serial, max_sweeps, deadline, min_round_gain, cost - gain)
        moves, gain, rounds = moves + m2, gain + g2, rounds + r2
    if axis_scale is not None:
        P = np.ascontiguousarray(positions, dtype=np.float64).copy()  # only full steps swap: all heads at points
        sel = full[:, None] & (S >= 0)
        for r in range(k):
            rows = np.flatnonzero(sel[:, r])
            P[rows, 2 * r : 2 * r + 2] = real[S[rows, r]]
    return S, P, {"moves": int(moves), "gain": float(gain), "rounds": rounds}


def _sweeps(sweep, max_sweeps: int, deadline, min_round_gain: float, cost: float) -> tuple[int, float, int, bool]:
    """Sweeps (``sweep(deadline) -> (moves, gain, out_of_time)``) until one gains less than ``min_round_gain``
    of the cost left, finds nothing, runs out of time, or ``max_sweeps`` are done; (moves, gain, sweeps, out
    of time)."""
    moves, gain, sweeps = 0, 0.0, 0
    for _ in range(int(max_sweeps)):
        mv, g, out_of_time = sweep(deadline)
        moves, gain, sweeps = moves + mv, gain + g, sweeps + 1
        if out_of_time:
            return moves, gain, sweeps, True
        if mv == 0 or g < min_round_gain * (cost - gain):
            break
    return moves, gain, sweeps, False


class _Blocks:
    """Sweeps of :func:`partner_exchange` in blocks of steps, side by side on threads.

    A step belongs to the block of its first head's x (the ``blocks``
    quantiles of the steps' first heads, so the layout depends on the
    steps only); a swap is tried in a block when both of its steps and
    their neighbours lie in it.  The steps with a neighbour in another
    block, and those whose candidates lie in another block, are left
    ``deferred`` for the serial sweeps that follow.
    """

    def __init__(self, S, P, pts, args, active, dwell, *, blocks: int, threads: int, stretch: int) -> None:
        self.S, self.P, self.pts, self.args, self.active, self.dwell = S, P, pts, args, active, dwell
        n = S.shape[0]
        x = P[:, 0]
        cuts = np.quantile(x, np.arange(1, blocks) / blocks)
        self.block = np.searchsorted(cuts, x, side="right").astype(np.int64)
        inner = (self.block == np.roll(self.block, 1)) & (self.block == np.roll(self.block, -1))
        self.deferred = ~inner
        self.steps = [np.flatnonzero(inner & (self.block == b)) for b in range(blocks)]
        self.stretch = stretch
        self.pool = (
            ThreadPoolExecutor(min(threads, blocks), thread_name_prefix="coverplan-exchange") if threads > 1 else None
        )
        self.n = n

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        if self.pool is not None:
            self.pool.shutdown()

    def _block(self, b: int, deadline) -> tuple[int, float, bool]:
        steps, mv, g = self.steps[b], 0, 0.0
        for lo in range(0, steps.shape[0], self.stretch):
            if deadline is not None and time.perf_counter() >= deadline:
                return mv, g, True
            m1, g1 = _exchange_block(
                self.S,
                self.P,
                self.pts,
                *self.args,
                self.active,
                steps[lo : lo + self.stretch],
                self.dwell,
                self.block,
                b,
                self.deferred,
            )
            mv, g = mv + m1, g + g1
        return mv, g, False

    def sweep(self, deadline) -> tuple[int, float, bool]:
        """One sweep of every block: (moves, gain, out of time)."""
        blocks = range(len(self.steps))
        if self.pool is None:
            done = [self._block(b, deadline) for b in blocks]
        else:
            done = [job.result() for job in [self.pool.submit(self._block, b, deadline) for b in blocks]]
        return sum(d[0] for d in done), float(sum(d[1] for d in done)), any(d[2] for d in done)


def exchange_candidates(
    points: np.ndarray,
    steps: np.ndarray,
    *,
    neighbours: int = EXCHANGE_NEIGHBOURS,
    axis_scale=None,
    deadline: float | None = None,
    workers: int = 1,
) -> np.ndarray | None:
    """The candidate lists of :func:`partner_exchange`: for every point its ``neighbours`` nearest points
    (Chebyshev, after ``axis_scale``) among those of the full steps of ``steps``; None when ``deadline``
    passes first.  ``workers``: threads of the k-d tree queries (the lists do not depend on them)."""
    real = np.ascontiguousarray(points, dtype=np.float64)
    scale = np.ones(2) if axis_scale is None else np.asarray(axis_scale, dtype=np.float64)
    pts = real * scale
    S = np.asarray(steps)
    among = np.unique(S[(S >= 0).all(axis=1)].reshape(-1))  # only points of full steps can swap
    m = min(neighbours + 1, pts.shape[0])
    return knn(pts[among], m, queries=pts, ids=among, deadline=deadline, workers=workers)


def _row_dwells(S: np.ndarray, dwell: np.ndarray) -> np.ndarray:
    """Each step's longest dwell (T,)."""
    d = np.where(S >= 0, dwell[np.maximum(S, 0)], 0.0)
    return d.max(axis=1) if d.size else np.zeros(S.shape[0])
