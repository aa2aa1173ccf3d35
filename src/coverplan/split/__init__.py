"""Splitting: group the points into tuples that the K heads process together.

:func:`split` is the façade; the strategies are also callable directly:

* K = 1: every point is its own 1-tuple (``method="single"``).
* K = 2: ``"greedy"`` — Algorithm 1 (:func:`coverplan.split.greedy.band_greedy`);
  ``"exact"`` — maximum matching (:mod:`coverplan.split.matching`);
  ``"best"`` (default) — the best greedy variant, then the exact matching
  started from it within the time limit, never fewer pairs than the greedy
  (without a limit, a step-and-repeat panel whose shift pairs every point
  is split by those pairs alone: a maximum matching as it stands).
* K > 2: ``"greedy"`` — :func:`coverplan.split.ktuple.ktuple_greedy`;
  ``"best"`` (default) — the fewer steps of :func:`coverplan.split.ktuple.ktuple_best`
  and :func:`coverplan.split.bands.band_rr_best` (band-exact round-robin),
  each with :func:`coverplan.split.merge.merge_partials` (the greedy variants
  are skipped when the band split meets the lower bound), and never more
  than the best two-head split embedded in heads 0-1.  ``info`` carries a
  lower bound on the steps of any plan (:mod:`coverplan.split.bounds`):
  ``lower_bound``, ``steps_over_bound`` and the parts in ``bound``.

``threads``: the independent pieces (the greedy variants, the band offsets,
the matching's candidate edges and CSR; without a limit the matching's
geometry beside the shift search and its candidate edges beside the greedy)
run side by side, gathered in a fixed order, so the split is the same at
every thread count.  ``time_limit``
and ``stop``: polled between and inside the phases; a phase that does not
fit is left out and the cheaper split kept (the paper's greedy at least).
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from coverplan.choices import SPLIT_METHODS
from coverplan.clock import Clock
from coverplan.exceptions import InputError
from coverplan.machine import Machine, as_points
from coverplan.split._types import Split
from coverplan.split.bands import band_rr_best
from coverplan.split.bounds import pair_bound, step_lower_bound
from coverplan.split.greedy import band_greedy, best_greedy, point_greedy
from coverplan.split.ktuple import ktuple_best, ktuple_greedy
from coverplan.split.matching import exact_split, prepare
from coverplan.split.merge import merge_partials
from coverplan.split.translation import dominant_shift, walk_chains

__all__ = ["split", "Split", "band_greedy", "point_greedy", "best_greedy", "ktuple_greedy", "ktuple_best"]

#: the split methods: the registry :data:`coverplan.choices.SPLIT_METHODS`
METHODS = tuple(SPLIT_METHODS)

#: Seconds per point the exact split needs to build its candidate graph (measured at 10^6 points:
#: 15.5 s, see benchmarks/RESULTS.md, "Time limits"), with some slack.
EXACT_BUILD_S_PER_POINT = 2.0e-5
#: The share of a dominant shift's pairs that must survive in the maximum matching grown from them.
KEEP_SHARE = 0.9
#: Fewest points whose matching's candidate graph is built beside the greedy (on 2 or more threads).
BESIDE_MIN_POINTS = 20_000


def _key(s: Split) -> tuple[int, int]:
    return (int(s.tuples.shape[0]), -s.full)


#: Seconds of a phase of the K > 2 split, as a multiple of the first K-tuple greedy variant's (measured at
#: 10^6 random points, K = 4 and 8: 1.1-1.6, 1.7-2.4, 0.8-0.9 and 0-3.3, with some slack): the step lower
#: bound, one band offset, one more K-tuple greedy variant and one merge of partial tuples.
PHASE_COST = {"bound": 2.5, "bands": 3.5, "ktuple": 1.5, "merge": 4.0}


def _best_k(pts: np.ndarray, machine: Machine, *, seed: int, clock: Clock, threads: int) -> Split:
    """K > 2 ``"best"``: greedy variants and band-exact round-robin, merged; the two-head split when it
    can win; and the lower bound of :func:`coverplan.split.bounds.step_lower_bound`.

    Under a time limit (or a stop) the paper's K-tuple greedy comes first, then each phase only when
    its expected duration (:data:`PHASE_COST` times that greedy's) still fits: whatever is left out, the
    split is valid, and ``info["phases_skipped"]`` names what was.
    """
    K = machine.heads
    n = pts.shape[0]
    skipped: list[str] = []
    base = None
    unit = 0.0
    if clock.timed():  # a valid split first, cheap: the paper's variant alone
        t = time.perf_counter()
        base = ktuple_greedy(pts, machine)
        unit = time.perf_counter() - t

    def fits(phase: str) -> bool:
        if not clock.timed() or clock.fits(PHASE_COST[phase] * unit):
            return True
        skipped.append(phase)
        return False

    bound = step_lower_bound(pts, machine) if fits("bound") else None
    lb = None if bound is None else bound["lower_bound"]
    b = band_rr_best(pts, machine, threads=threads, clock=clock) if fits("bands") else None
    band_steps = greedy_steps = None
    if b is not None:
        if fits("merge"):
            b = merge_partials(pts, b, machine, clock=clock)
        band_steps = int(b.tuples.shape[0])
    if b is None or lb is None or band_steps > lb:  # else the band split is optimal
        s = base
        if base is None or fits("ktuple"):
            s = ktuple_best(pts, machine, threads=threads, clock=clock)
        if fits("merge"):
            s = merge_partials(pts, s, machine, clock=clock)
        greedy_steps = int(s.tuples.shape[0])
        if b is not None and _key(b) <= _key(s):  # ties: the band split (its steps move the heads alike)
            s = b
    else:
        s = b
    steps = int(s.tuples.shape[0])
    sizes = s.sizes
    nu_lo = int((sizes // 2).sum())  # disjoint compatible pairs the split already has
    kmax = machine.max_busy(float(np.ptp(pts[:, 0])))
    # the exact two-head matching pays when it may win (K heads can always work as two, the others
    # parked to the right; a two-head split has at least ceil(N/2) steps) or raise the bound
    want_two = steps > -(-n // 2)
    want_nu = lb is not None and steps > lb and pair_bound(n, nu_lo, kmax) > lb
    two_steps = None
    # under a limit the bound is raised only when the exact matching has the time to start
    left = clock.left()
    want_nu = want_nu and (left is None or left >= EXACT_BUILD_S_PER_POINT * n / threads)
    if (want_two or want_nu) and not clock.over():
        two = split(
            pts,
            Machine(2, machine.delta, machine.s_min, machine.y_rule),
            "best",
            seed=seed,
            threads=threads,
            clock=clock,
        )
        two_steps = int(two.tuples.shape[0])
        if two.upper_bound is not None and not clock.over():
            bound = step_lower_bound(pts, machine, matching=two)
            lb = bound["lower_bound"]
        if two_steps < steps:
            emb = np.full((two_steps, K), -1, dtype=np.int64)
            emb[:, :2] = two.tuples
            s = Split(emb, "two-head", None, None, {"from": two.method, "ktuple_tuples": steps})
    steps = int(s.tuples.shape[0])
    s.info = dict(
        s.info,
        greedy_tuples=greedy_steps,
        bands_tuples=band_steps,
        two_head_tuples=two_steps,
        lower_bound=None if lb is None else int(lb),
        steps_over_bound=(steps / lb) if lb else None,
        bound=None if bound is None else {k: v for k, v in bound.items() if k != "lower_bound"},
    )
    if skipped:
        s.info["phases_skipped"] = skipped
    return s


def _translation_start(pts, machine, g: Split, *, seed: int, clock: Clock, threads: int, found=False):
    """The exact stage's start: the pairs of a dominant step-and-repeat shift, a maximum matching of the rest.

    Returns the start tuples (the greedy's own when no shift is dominant) and
    a record of the shift (or None).  ``found``: :func:`dominant_shift` of the
    points, found beforehand (False: not yet).
    """
    if found is False:
        found = dominant_shift(pts, machine, seed=seed)
    if found is None or clock.over():
        return g.tuples, None
    shift, succ = found
    partners = int((succ >= 0).sum())
    pairs = walk_chains(succ)
    rest = np.ones(pts.shape[0], dtype=bool)
    rest[pairs.ravel()] = False
    idx = np.flatnonzero(rest)
    tail = np.zeros((0, 2), np.int64)
    if idx.size >= 2:
        g_rest = best_greedy(pts[idx], machine, threads=threads, clock=clock)
        tail = exact_split(pts[idx], machine, initial=g_rest.tuples, threads=threads, clock=clock).tuples
        tail = tail[(tail >= 0).all(axis=1)]
    start = np.vstack([pairs, idx[tail]])
    return start, {"shift_mm": shift, "partners": partners, "pairs_start": pairs}


def _exact_from_translation(
    pts, machine, g: Split, *, seed, clock: Clock, progress, threads: int, prep=None, found=False
):
    """The maximum matching grown from a dominant shift's pairs when most of them survive (else None), and
    the record of the shift (None when no shift is dominant).

    Completing the shift's pairs to a maximum matching re-pairs along
    augmenting paths; where the rest cannot pair among itself (boards
    narrower than twice the pair spacing) the paths cut through the parallel
    pairs and what is left of them no longer makes parallel tours: below
    :data:`KEEP_SHARE` of them kept, the greedy's start is used instead.
    """
    initial, shift = _translation_start(pts, machine, g, seed=seed, clock=clock, threads=threads, found=found)
    if shift is None:
        return None, None
    e = _exact(pts, machine, initial, clock, progress, threads, prep)
    start = shift.pop("pairs_start")
    shift.update(parallel_pairs=int(start.shape[0]), kept=_kept_pairs(e.tuples, start))
    shift["used"] = shift["kept"] >= KEEP_SHARE * shift["parallel_pairs"]
    return (e if shift["used"] else None), shift


def _exact(pts, machine, initial, clock: Clock, progress, threads: int, prep=None) -> Split:
    """:func:`exact_split` from ``initial`` until the clock's deadline or stop (``prep``: its first part, built)."""
    return exact_split(pts, machine, initial=initial, progress=progress, threads=threads, prepared=prep, clock=clock)


def _kept_pairs(tuples: np.ndarray, pairs: np.ndarray) -> int:
    """How many of ``pairs`` are tuples of the final split."""
    if pairs.size == 0:
        return 0
    n = int(max(tuples.max(), pairs.max())) + 1
    key = lambda a, b: a.astype(np.int64) * n + b  # noqa: E731
    full = tuples[(tuples >= 0).all(axis=1)]
    return int(np.isin(key(pairs[:, 0], pairs[:, 1]), key(full[:, 0], full[:, 1])).sum())


def split(
    points,
    machine: Machine,
    method: str = "best",
    *,
    seed: int = 0,
    time_limit: float | None = None,
    progress=None,
    stop=None,
    threads: int = 1,
    clock: Clock | None = None,
) -> Split:
    """Split points into tuples of at most K points, one per head.

    Parameters
    ----------
    points
        (N, 2) coordinates in mm, finite.
    machine
        The machine (K = ``machine.heads``).
    method
        ``"greedy"``, ``"exact"`` (K = 2 only) or ``"best"``.
    seed
        Passed to randomised strategies (the greedy ones are deterministic).
    time_limit
        Seconds for the whole split (``"best"``: the exact stage gets what is
        left after the greedy; K > 2: the phases that fit, see
        :func:`_best_k`); None for no limit.
    progress
        Optional callback passed on to the exact stage.
    stop
        Optional ``stop() -> bool``, polled between and inside the phases:
        once it says True the split ends as at its time limit, with a valid
        split (at least the paper's greedy).
    threads
        Independent pieces (greedy variants, band offsets, the candidate
        edges of the matching) run side by side on this many threads.  The
        split does not depend on it (with a time limit, which pieces fit may).
    clock
        A :class:`~coverplan.clock.Clock` in place of ``time_limit`` and
        ``stop`` (a stage's part of the planning's time).

    Returns
    -------
    Split
        (T, K) int64 tuples, -1 for an idle head, heads left to right, every
        point exactly once.

    Raises
    ------
    InputError
        Bad points, unknown method, or ``"exact"`` with K != 2.
    NotImplementedError
        ``"exact"`` when the matching module is not available.
    """
    t0 = time.perf_counter()
    if method not in METHODS:
        raise InputError(f"split method must be one of {METHODS}, got {method!r}")
    pts = as_points(points)
    K = machine.heads
    n = pts.shape[0]
    threads = max(int(threads), 1)
    if K != 2 and method == "exact":
        raise InputError(f"exact splitting is for K = 2 only (machine has K = {K})")
    if n == 0:
        return Split(np.zeros((0, K), np.int64), "single" if K == 1 else method)
    if K == 1:
        return Split(np.arange(n, dtype=np.int64).reshape(n, 1), "single")
    clock = Clock.of(time_limit, stop, clock=clock)

    if K > 2:
        if method == "greedy":
            s = ktuple_greedy(pts, machine)
        else:
            s = _best_k(pts, machine, seed=seed, clock=clock, threads=threads)
        s.info = dict(s.info, seconds=time.perf_counter() - t0)
        return s
    # K == 2
    if method == "greedy":
        s = band_greedy(pts, machine)
        s.info = dict(s.info, seconds=time.perf_counter() - t0)
        return s
    if method == "exact":
        return exact_split(pts, machine, progress=progress, threads=threads, clock=clock)
    # best
    if clock.deadline is None:
        return _best_two_unlimited(pts, machine, seed=seed, clock=clock, progress=progress, threads=threads)
    tg = time.perf_counter()
    g = best_greedy(pts, machine, threads=threads, clock=clock)
    greedy_s = time.perf_counter() - tg
    rest = clock.left()
    # the exact stage builds its candidate graph before it can look at the clock: start it only when
    # that fits (about EXACT_BUILD_S_PER_POINT per point, or a few times the greedy's duration)
    if rest is not None and rest < max(EXACT_BUILD_S_PER_POINT * n / threads, 3.0 * greedy_s):
        g.info = dict(g.info, exact="no time left", seconds=time.perf_counter() - t0)
        return g
    return _exact_or_greedy(pts, machine, g, seed=seed, clock=clock, progress=progress, threads=threads)


def _exact_or_greedy(pts, machine, g: Split, *, seed, clock: Clock, progress, threads, prep=None, found=False):
    """The maximum matching from the step-and-repeat pairs or from the greedy ``g``; ``g`` if it has more pairs
    (the matching cut short by the clock)."""
    e, shift = _exact_from_translation(
        pts, machine, g, seed=seed, clock=clock, progress=progress, threads=threads, prep=prep, found=found
    )
    if e is None:
        e = _exact(pts, machine, g.tuples, clock, progress, threads, prep)
    if shift is not None:
        e.info = dict(e.info, translation=shift)
    if e.pairs >= g.pairs:
        e.info = dict(e.info, greedy_pairs=g.pairs)
        return e
    g.info = dict(g.info, exact_pairs=e.pairs)
    return g


def _best_two_unlimited(pts, machine, *, seed, clock: Clock, progress, threads: int) -> Split:
    """K = 2 ``"best"`` without a time limit: the step-and-repeat shift first; when its pairs take every point
    (but one) they are the split (a maximum matching: floor(N/2) pairs), without the greedy and without a
    candidate graph.  Else the greedy and the exact matching from it, as under a limit.

    On two or more threads the matching's geometry is built beside the shift, and its candidate graph
    beside the greedy the start comes from.
    """
    n = pts.shape[0]
    pool = None
    if threads >= 2 and n >= BESIDE_MIN_POINTS:
        pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="coverplan-split")
    try:
        ahead = None if pool is None else pool.submit(prepare, pts, machine, threads=threads, edges=False)
        found = None if clock.stopped() else dominant_shift(pts, machine, seed=seed)
        pairs = None if found is None else walk_chains(found[1])
        if pairs is not None and 2 * pairs.shape[0] >= n - 1:
            prep = None if ahead is None or clock.stopped() else ahead.result()  # stopped: not waited for
            e = _exact(pts, machine, pairs, clock, progress, threads, prep)
            parallel = int(pairs.shape[0])
            kept = _kept_pairs(e.tuples, pairs)
            shift = dict(shift_mm=found[0], partners=int((found[1] >= 0).sum()), parallel_pairs=parallel, kept=kept)
            e.info = dict(e.info, translation=dict(shift, used=kept >= KEEP_SHARE * parallel))
            return e
        if ahead is not None:
            geometry = ahead
            ahead = pool.submit(lambda: geometry.result().with_edges())
        g = best_greedy(pts, machine, threads=threads, clock=clock)
        if clock.stopped():  # as at a limit: the greedy (ahead is not waited for)
            g.info = dict(g.info, exact="no time left")
            return g
        prep = None if ahead is None else ahead.result()
    finally:
        if pool is not None:
            pool.shutdown(wait=False)
    return _exact_or_greedy(
        pts, machine, g, seed=seed, clock=clock, progress=progress, threads=threads, prep=prep, found=found
    )
