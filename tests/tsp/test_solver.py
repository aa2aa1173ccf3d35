"""Tests of coverplan.tsp: exactness on tiny instances, validity, determinism,
degenerate inputs, time limit, threads."""

from __future__ import annotations

import numpy as np
import pytest
from naive_tsp import brute_force_tsp, cheb_length

from coverplan.tsp import Tour, solve, tour_length
from coverplan.tsp import solver as tsp_solver


def _is_perm(order, n):
    return order.dtype == np.int64 and order.shape == (n,) and np.array_equal(np.sort(order), np.arange(n))


@pytest.mark.parametrize("d", [2, 4, 8])
@pytest.mark.parametrize("exact", [True, False])
def test_tiny_optimum(d, exact, monkeypatch):
    if not exact:  # force the heuristic path (LK + Or-opt + kicks)
        monkeypatch.setattr(tsp_solver, "EXACT_MAX_N", 0)
    rng = np.random.default_rng(100 + d)
    for n in (4, 5, 6, 7, 8, 9):
        for rep in range(3):
            c = rng.integers(0, 20, size=(n, d)).astype(float) if rep == 2 else rng.random((n, d))
            opt, _ = brute_force_tsp(c)
            t = solve(c, seed=rep)
            assert _is_perm(t.order, n)
            assert abs(t.length - cheb_length(c, t.order)) <= 1e-9
            assert t.length <= opt + 1e-9, (n, d, rep, t.length, opt)


@pytest.mark.parametrize("d", [2, 4, 8])
def test_valid_and_length(d):
    rng = np.random.default_rng(d)
    c = rng.random((1500, d)) * 1000.0
    t = solve(c, seed=3)  # no time limit: the deterministic budget of kicks, whatever the machine's load
    assert isinstance(t, Tour)
    assert _is_perm(t.order, len(c))
    assert t.length == pytest.approx(cheb_length(c, t.order), rel=1e-12)
    assert tour_length(c, t.order) == pytest.approx(t.length, rel=1e-12)
    # much better than a random tour and than the identity order
    assert t.length < 0.5 * cheb_length(c, rng.permutation(len(c)))


def test_grid_optimal():
    # 12 x 10 unit grid: a Hamiltonian cycle of unit steps exists, optimum = n
    xs, ys = np.meshgrid(np.arange(12.0), np.arange(10.0))
    c = np.c_[xs.ravel(), ys.ravel()]
    t = solve(c, seed=1)
    assert _is_perm(t.order, len(c))
    assert t.length == pytest.approx(len(c))


@pytest.mark.parametrize("n", [0, 1, 2, 3])
def test_small_n(n):
    c = np.arange(2 * n, dtype=float).reshape(n, 2)
    t = solve(c)
    assert _is_perm(t.order, n)
    assert t.length == pytest.approx(cheb_length(c, t.order))
    if n == 0:
        assert t.length == 0.0


def test_empty_any_width():
    t = solve(np.zeros((0, 3)))
    assert t.order.shape == (0,) and t.length == 0.0


def test_degenerate_inputs():
    rng = np.random.default_rng(7)
    # all points identical
    c = np.zeros((40, 3))
    t = solve(c)
    assert _is_perm(t.order, 40) and t.length == 0.0
    # heavy duplicates: 30 distinct points, each 6 times
    base = rng.random((30, 2))
    c = np.repeat(base, 6, axis=0)
    t = solve(c, seed=2)
    assert _is_perm(t.order, len(c))
    assert t.length == pytest.approx(solve(np.unique(c, axis=0), seed=2).length, rel=1e-12)
    pos = np.empty(len(c), int)
    pos[t.order] = np.arange(len(c))
    for g in range(30):  # each group of duplicates is visited consecutively
        p = np.sort(pos[6 * g : 6 * g + 6])
        assert p[-1] - p[0] == 5 or (p[0] == 0 and p[-1] == len(c) - 1)
    # all collinear: optimum is twice the Chebyshev extent
    x = rng.random(300)
    c = np.c_[x, 2 * x, -x]
    t = solve(c)
    assert t.length == pytest.approx(2 * 2 * (x.max() - x.min()))
    # one dimension
    c = rng.random((100, 1))
    t = solve(c)
    assert t.length == pytest.approx(2 * (c.max() - c.min()))


def test_deterministic_same_seed():
    c = np.random.default_rng(11).random((600, 4))
    a = solve(c, seed=5)
    b = solve(c, seed=5)
    assert np.array_equal(a.order, b.order)
    assert a.length == b.length


def test_start_is_improved():
    rng = np.random.default_rng(4)
    c = rng.random((400, 2))
    start = rng.permutation(400)
    t = solve(c, start=start)  # the deterministic budget: the tour found does not depend on the machine's speed
    assert _is_perm(t.order, 400)
    assert t.length < cheb_length(c, start)
    with pytest.raises(ValueError, match="permutation"):
        solve(c, start=np.zeros(400, int))
    with pytest.raises(ValueError, match="shape"):
        solve(c, start=np.arange(10))


def test_bad_input():
    with pytest.raises(ValueError, match="2-D"):
        solve(np.zeros(5))
    with pytest.raises(ValueError, match="finite"):
        solve(np.array([[0.0, 1.0], [np.nan, 2.0]]))
    with pytest.raises(ValueError, match="time_limit"):
        solve(np.zeros((5, 2)), time_limit=-1)
    with pytest.raises(ValueError):
        solve([["a", "b"]])


def test_time_limit_and_progress(cpu_clock):
    # the limit on the engine's clock, here the process's CPU seconds (the machine's load does not move it)
    c = np.random.default_rng(9).random((20000, 2))
    solve(c[:2000], time_limit=0.2)  # compile / warm caches
    calls = []
    t0 = cpu_clock()
    t = solve(c, time_limit=0.5, progress=lambda s, f: calls.append((s, f)))
    dt = cpu_clock() - t0
    assert dt < 3.0
    assert _is_perm(t.order, len(c))
    assert calls and calls[0][0] == "construct"
    assert all(0.0 <= f <= 1.0 for _, f in calls)


def test_time_limit_zero_still_valid():
    c = np.random.default_rng(12).random((3000, 4))
    t = solve(c, time_limit=0)
    assert _is_perm(t.order, len(c))
    assert t.length == pytest.approx(cheb_length(c, t.order))


@pytest.mark.parametrize("n", [10, 17, 40, 123])
def test_random_sizes_valid_and_locally_optimal(n):
    rng = np.random.default_rng(n)
    c = np.round(rng.random((n, 2)) * 50)  # many ties and duplicates
    t = solve(c, seed=n)
    assert _is_perm(t.order, n)
    assert t.length == pytest.approx(cheb_length(c, t.order))
    # 2-opt optimal (every pair of edges checked directly)
    o = t.order
    p = c[o]
    q = np.roll(p, -1, axis=0)
    dm = lambda a, b: np.abs(a - b).max(axis=-1)  # noqa: E731
    e = dm(p, q)
    for i in range(n):
        gains = e[i] + e - dm(p[i], p) - dm(q[i], q)
        gains[max(0, i - 1) : i + 2] = 0
        assert gains.max() <= 1e-9, (i, gains.max())


def test_should_stop_returns_valid_tour():
    c = np.random.default_rng(13).random((5000, 2))
    calls = []

    def stop():
        calls.append(1)
        return len(calls) > 2

    t = solve(c, should_stop=stop)
    assert _is_perm(t.order, len(c))
    assert len(calls) >= 3


@pytest.mark.parametrize("d,mode", [(2, 0), (2, 1), (4, 2)])
def test_kick_accounting_and_undo(d, mode):
    """The kernels' own bookkeeping: the length change reported by the kicks
    equals the recomputed change (so undo restores rejected kicks exactly),
    the tour never gets longer, and pos stays the inverse of tour."""
    from coverplan.tsp._construct import candidates, construct

    rng = np.random.default_rng(21 + d)
    c = np.round(rng.random((3000, d)) * 1e4)
    cand = candidates(c)
    order, _, _ = construct(c, cand)
    eng = tsp_solver._Engine(c, cand, order, seed=1)
    eng.queue_all()
    while eng.st[3] > 0 or eng.st[8] >= 0:
        eng.ls(10_000)
    l0 = cheb_length(c, eng.tour)
    assert l0 <= cheb_length(c, order) + 1e-6
    for _ in range(3):
        eng.kicks(500, 50, mode)
        assert np.array_equal(eng.pos[eng.tour], np.arange(len(c)))
        assert cheb_length(c, eng.tour) == pytest.approx(l0 + eng.out[0], abs=1e-6)
    assert eng.out[0] < 0  # some kick helped
    assert eng.out[1] >= 1


def test_local_search_independent_of_chunking():
    """Work budgets only cut the run into kernel calls; the moves are the same."""
    from coverplan.tsp._construct import candidates, hilbert_order

    c = np.random.default_rng(5).random((2000, 4))
    cand = candidates(c)
    start = hilbert_order(c)
    tours = []
    for budget in (1, 7, 10**9):
        eng = tsp_solver._Engine(c, cand, start, seed=0)
        eng.queue_all()
        calls = 0
        while eng.st[3] > 0 or eng.st[8] >= 0:
            eng.ls(budget)
            calls += 1
        tours.append(eng.order())
        if budget == 1:
            assert calls > 2000
    assert np.array_equal(tours[0], tours[2]) and np.array_equal(tours[1], tours[2])


# sha256 (first 16 hex digits) of ``order.tobytes()`` and the length of
# ``solve(c, seed=seed)`` with ``c = round(default_rng(1000 + g).random((n, d)) * 1e5)``,
# recorded from the single-threaded engine; one thread must keep giving exactly these.
SERIAL_TOURS = [
    ((600, 2, 0, 0), "d26ccee0508799fb", 1603059.0),
    ((600, 4, 1, 5), "7ce6c6b6cca7bd3c", 7176019.0),
    ((2500, 2, 2, 1), "309dc2a12820520a", 3219986.0),
    ((1800, 4, 3, 7), "1d1e2549c7550e85", 16062001.0),
    ((3000, 6, 4, 2), "51f89a329859b19c", 46555921.0),
]


@pytest.mark.parametrize("case,digest,length", SERIAL_TOURS)
def test_serial_tours_unchanged(case, digest, length):
    import hashlib

    n, d, g, seed = case
    c = np.round(np.random.default_rng(1000 + g).random((n, d)) * 1e5)
    t = solve(c, seed=seed, threads=1)
    assert t.length == length
    assert hashlib.sha256(t.order.tobytes()).hexdigest()[:16] == digest


# ------------------------------------------------------------------ threads


def _random(n, d, g):
    return np.round(np.random.default_rng(g).random((n, d)) * 1e5)


@pytest.mark.parametrize("threads", [1, 2, 3])
@pytest.mark.parametrize("n,d", [(300, 2), (300, 4), (4500, 2), (3000, 4)])
def test_threads_give_a_permutation(threads, n, d):
    c = _random(n, d, 10 * n + d)
    t = solve(c, seed=threads, threads=threads)
    assert _is_perm(t.order, n)
    assert t.length == pytest.approx(cheb_length(c, t.order), rel=1e-12)
    assert t.order[0] == 0


@pytest.mark.parametrize("threads", [2, 3])
def test_many_small_segments(threads, monkeypatch, cpu_clock):
    """Segments of a few dozen nodes (many more than threads), with time slices (a limit: on the process's CPU
    seconds here, so the tour it allows does not depend on the machine's load)."""
    from coverplan.tsp import _segments

    monkeypatch.setattr(_segments, "SEG_MIN", 40)
    monkeypatch.setattr(_segments, "SEG_MAX", 60)
    c = _random(700, 2, 3)
    ref = solve(c, seed=1, threads=1).length
    for tl in (None, 0.4):
        t = solve(c, seed=1, threads=threads, time_limit=tl)
        assert _is_perm(t.order, len(c))
        assert t.length == pytest.approx(cheb_length(c, t.order), rel=1e-12)
        assert t.length <= 1.03 * ref


@pytest.mark.parametrize("n,d,seg_max", [(4200, 2, None), (2600, 4, None), (2000, 2, 250)])
def test_deterministic_mode_same_tour_for_any_thread_count(n, d, seg_max, monkeypatch):
    from coverplan.tsp import _segments

    if seg_max is not None:  # 8 segments: more than threads, unevenly shared
        monkeypatch.setattr(_segments, "SEG_MIN", 100)
        monkeypatch.setattr(_segments, "SEG_MAX", seg_max)
        assert _segments.n_segments(n, 1, deterministic=True) == 8
    c = _random(n, d, 77)
    tours = [solve(c, seed=4, threads=th, deterministic=True) for th in (1, 2, 3)]
    for t in tours[1:]:
        assert np.array_equal(t.order, tours[0].order)
        assert t.length == tours[0].length
    again = solve(c, seed=4, threads=2, deterministic=True)
    assert np.array_equal(again.order, tours[0].order)
    other = solve(c, seed=5, threads=2, deterministic=True)
    assert not np.array_equal(other.order, tours[0].order)


def test_threads_same_seed_same_tour():
    c = _random(5000, 2, 8)
    a = solve(c, seed=2, threads=2)
    b = solve(c, seed=2, threads=2)
    assert np.array_equal(a.order, b.order)


def test_threads_time_limit_honoured(cpu_clock):
    # on the engine's clock, here the process's CPU seconds of both threads (the machine's load does not move it)
    c = np.random.default_rng(19).random((30000, 2))
    solve(c[:3000], time_limit=0.2, threads=2)  # compile / warm caches
    for tl in (0.0, 0.3, 1.5):
        t0 = cpu_clock()
        t = solve(c, time_limit=tl, threads=2)
        dt = cpu_clock() - t0
        assert _is_perm(t.order, len(c))
        assert dt < tl + 1.0, (tl, dt)


def test_threads_should_stop_honoured():
    # polled again and again while the workers kick (a 60 s limit is far off), and obeyed at the first yes:
    # the stop is not asked again, the best tour so far comes back. How often it is polled per second is
    # benchmarks/bench_speed.py's
    c = np.random.default_rng(23).random((30000, 4))
    solve(c[:3000], time_limit=0.2, threads=2)
    stages, asked = [], []

    def stop():
        asked.append(stages[-1] if stages else None)
        return stages.count("kicks") >= 1 and asked.count("kicks") >= 10  # the tenth poll while kicking

    t = solve(c, time_limit=60, threads=2, should_stop=stop, progress=lambda s, f: stages.append(s))
    assert _is_perm(t.order, len(c))
    assert asked.count("kicks") == 10, asked[-15:]
    assert t.length < tour_length(c, np.arange(len(c)))


def test_threads_no_quality_loss_at_equal_kick_budget():
    """Without a time limit both engines make default_kicks(n) kicks; the
    segment engine's tour is not worse than the serial one beyond 0.5 %."""
    serial, par = [], []
    for g in range(3):
        c = _random(3500, 2 + 2 * (g % 2), 200 + g)
        serial.append(solve(c, seed=g, threads=1).length)
        par.append(solve(c, seed=g, threads=2).length)
    ratio = np.array(par) / np.array(serial)
    assert ratio.max() < 1.005, ratio
    assert ratio.mean() < 1.002, ratio


def test_threads_bad_values():
    c = np.random.default_rng(1).random((50, 2))
    for bad in (0, -1, 1.5, "2", True):
        with pytest.raises(ValueError, match="threads"):
            solve(c, threads=bad)
    assert _is_perm(solve(c, threads=None).order, 50)
    assert _is_perm(solve(c, threads=np.int64(2)).order, 50)


def test_segment_counts():
    from coverplan.tsp._segments import SEG_MIN, n_segments

    assert n_segments(2 * SEG_MIN - 1, 2) == 1
    assert n_segments(10**5, 1) >= 1
    for n in (2500, 9000, 40_000, 85_900, 300_000):
        det = {n_segments(n, th, deterministic=True) for th in (1, 2, 3, 8)}
        assert len(det) == 1
        for th in (2, 3, 4):
            s = n_segments(n, th)
            assert s >= 1 and (s == 1 or n // s >= SEG_MIN)


def test_fixed_edge_is_kept():
    """A path with fixed ends: the closing edge survives local search and kicks,
    and the kicks' length accounting stays exact."""
    from coverplan.tsp._construct import candidates, hilbert_order

    c = np.round(np.random.default_rng(31).random((1500, 2)) * 1e4)
    order = hilbert_order(c)
    cand = candidates(c)
    a, b = int(order[-1]), int(order[0])
    eng = tsp_solver._Engine(c, cand, order, seed=3, fixed=(a, b))
    eng.queue_all()
    while eng.busy():
        eng.ls(5000)

    def adjacent():
        p = eng.pos[a] - eng.pos[b]
        return abs(p) == 1 or abs(p) == len(c) - 1

    assert adjacent()
    l0 = cheb_length(c, eng.tour)
    eng.kicks(3000, 50)
    assert adjacent()
    assert np.array_equal(eng.pos[eng.tour], np.arange(len(c)))
    assert cheb_length(c, eng.tour) == pytest.approx(l0 + eng.out[0], abs=1e-6)
    assert eng.out[1] >= 1


@pytest.mark.parametrize("d", [2, 4])
def test_candidates_independent_of_workers(d):
    from coverplan.tsp._construct import candidates

    c = np.round(np.random.default_rng(40 + d).random((9000, d)) * 1e4)
    ref = candidates(c, k=8, workers=1)
    for w in (2, 3):
        assert np.array_equal(candidates(c, k=8, workers=w), ref)


@pytest.mark.parametrize("threads", [1, 2])
def test_kick_budget_is_the_one_given(threads, monkeypatch):
    """``kicks`` replaces default_kicks(n) on both engines: none leaves the local optimum of the
    local search, more never give a longer tour, and a bad budget is refused."""
    calls = []
    kick_run = tsp_solver._Engine.kicks

    def counted(self, nkicks, *a, **k):
        calls.append(int(nkicks))
        return kick_run(self, nkicks, *a, **k)

    monkeypatch.setattr(tsp_solver._Engine, "kicks", counted)
    c = _random(4000, 2, 31)
    none = solve(c, seed=3, threads=threads, kicks=0)
    assert _is_perm(none.order, len(c)) and sum(calls) == 0
    few = solve(c, seed=3, threads=threads, kicks=2000)
    assert sum(calls) == 2000
    calls.clear()
    more = solve(c, seed=3, threads=threads, kicks=8000)
    assert sum(calls) == 8000
    assert more.length <= few.length < none.length
    for bad in (-1, 1.5, True, "10"):
        with pytest.raises(ValueError, match="kicks"):
            solve(c, kicks=bad)
