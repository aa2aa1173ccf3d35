"""Tests of the exact two-head splitter (coverplan.split.matching).

Oracles: networkx ``max_weight_matching(maxcardinality=True)`` on the full
compatibility graph built brute force (small n), scipy's Hopcroft-Karp on
bipartite (narrow) sets of a few thousand points, and networkx connected
components for the Tutte-Berge bound of arbitrary sets U.
"""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coverplan.exceptions import InputError
from coverplan.machine import Machine, quantise
from coverplan.split.matching import exact_split, tutte_berge_bound

SETTINGS = settings(
    max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large]
)

MACHINES = [
    Machine(),
    Machine(delta=4.0, s_min=96.0),
    Machine(delta=20.0, s_min=96.0),
    Machine(delta=8.0, s_min=40.0),
    Machine(delta=8.0, s_min=16.0),  # gap 0
    Machine(delta=8.0, s_min=10.0),
    Machine(delta=8.0, s_min=0.0),
]  # gap < 0


# --- brute force ------------------------------------------------------------
def adjacency(pts, m: Machine) -> np.ndarray:
    """Dense boolean compatibility matrix, from the quantised coordinates."""
    q = quantise(np.asarray(pts, dtype=float).reshape(-1, 2))
    dx = np.abs(q[:, None, 0] - q[None, :, 0])
    dy = np.abs(q[:, None, 1] - q[None, :, 1])
    a = (dx >= m.gap_q) & (dy <= m.window_q)
    np.fill_diagonal(a, False)
    return a


def full_graph(pts, m: Machine) -> nx.Graph:
    a = adjacency(pts, m)
    G = nx.Graph()
    G.add_nodes_from(range(len(a)))
    G.add_edges_from(zip(*np.nonzero(np.triu(a)), strict=True))
    return G


def nu(pts, m: Machine) -> int:
    return len(nx.max_weight_matching(full_graph(pts, m), maxcardinality=True))


def brute_bound(pts, m: Machine, U) -> int:
    G = full_graph(pts, m)
    U = set(int(u) for u in U)
    G.remove_nodes_from(U)
    odd = sum(len(c) % 2 for c in nx.connected_components(G))
    return (len(pts) + len(U) - odd) // 2


def check_split(s, pts, m: Machine):
    """A valid split: pairs compatible and oriented, each point once, singletons by median."""
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    n = len(pts)
    t = s.tuples
    assert s.method == "exact"
    assert t.dtype == np.int64 and t.ndim == 2 and t.shape[1] == 2
    assert not np.any((t[:, 0] < 0) & (t[:, 1] < 0))
    used = t[t >= 0]
    assert np.array_equal(np.sort(used), np.arange(n)), "every point exactly once"
    xq = quantise(pts)[:, 0] if n else np.zeros(0, np.int64)
    med = np.median(xq) if n else 0.0
    for a, b in t:
        if a >= 0 and b >= 0:
            assert m.compatible(pts[a], pts[b]), (a, b, pts[a], pts[b])
            assert pts[a, 0] <= pts[b, 0]
        elif a >= 0:
            assert xq[a] < med
        else:
            assert xq[b] >= med
    assert s.upper_bound is not None and s.upper_bound >= s.pairs
    assert s.certified == (s.pairs == s.upper_bound)


def check_exact(pts, m: Machine, **kw):
    s = exact_split(pts, m, **kw)
    check_split(s, pts, m)
    want = nu(pts, m)
    assert s.pairs == want
    assert s.upper_bound == want and s.certified
    return s


# --- point sets -------------------------------------------------------------
def random_set(rng, n, width, height):
    return np.column_stack([rng.random(n) * width, rng.random(n) * height])


def straddle_set(rng, n_rows=6):
    """Pairs straddling band edges: rows at y = 16k +- small, left at x=0.., right at x=80.."""
    pts = []
    for k in range(1, n_rows + 1):
        e = 16.0 * k
        pts.append((rng.random() * 4, e - 0.5 - rng.random()))
        pts.append((80 + 4 + rng.random() * 4, e + 0.5 + rng.random()))
    return np.array(pts)


@st.composite
def grid_sets(draw, max_n=32):
    """Points on a coarse grid so that |dx| = 80 and |dy| = 16 happen often."""
    n = draw(st.integers(0, max_n))
    xs = draw(st.lists(st.integers(0, 30), min_size=n, max_size=n))
    ys = draw(st.lists(st.integers(0, 12), min_size=n, max_size=n))
    sx = draw(st.sampled_from([8.0, 10.0, 20.0, 40.0]))
    sy = draw(st.sampled_from([4.0, 8.0, 16.0]))
    pts = np.column_stack([np.array(xs, float) * sx, np.array(ys, float) * sy]).reshape(-1, 2)
    eps = draw(st.sampled_from([0.0, 1e-7, -1e-7]))
    if n:
        pts[0] += eps
    return pts


@given(grid_sets(), st.sampled_from(MACHINES))
@SETTINGS
def test_hypothesis_grid_matches_oracle(pts, m):
    check_exact(pts, m)


@given(
    st.integers(0, 2**32 - 1),
    st.integers(0, 45),
    st.sampled_from(MACHINES),
    st.sampled_from([(100, 20), (130, 60), (300, 40), (450, 100), (20, 100)]),
)
@SETTINGS
def test_hypothesis_random_matches_oracle(seed, n, m, box):
    rng = np.random.default_rng(seed)
    check_exact(random_set(rng, n, *box), m)


@pytest.mark.parametrize("seed", range(150))
def test_seeded_random_matches_oracle(seed):
    rng = np.random.default_rng(1000 + seed)
    m = MACHINES[seed % len(MACHINES)]
    n = int(rng.integers(2, 70))
    w = float(rng.choice([90.0, 120.0, 200.0, 450.0]))
    h = float(rng.choice([10.0, 40.0, 120.0]))
    pts = random_set(rng, n, w, h)
    if seed % 5 == 0:  # clustered: many near-duplicates
        pts = np.round(pts / 16.0) * 16.0 + rng.normal(0, 0.01, pts.shape)
    check_exact(pts, m)


@pytest.mark.parametrize("seed", range(20))
def test_straddling_band_edges(seed):
    rng = np.random.default_rng(seed)
    pts = straddle_set(rng)
    s = check_exact(pts, Machine())
    assert s.pairs == len(pts) // 2  # every left point has its right partner across the edge
    try:
        from coverplan.split.greedy import band_greedy
    except ImportError:  # pragma: no cover - greedy module not there yet
        return
    g = band_greedy(pts, Machine())
    assert g.pairs < s.pairs


def test_adversarial_odd_cycles_and_blossoms():
    # triangles of mutual compatibility (gap <= 0) chained in y: blossoms needed
    m = Machine(delta=8.0, s_min=10.0)
    rng = np.random.default_rng(7)
    for _ in range(30):
        k = int(rng.integers(1, 8))
        ys = np.cumsum(rng.choice([10.0, 16.0, 17.0, 30.0], size=k))
        pts = np.concatenate([np.column_stack([rng.random(3) * 50, np.full(3, y)]) for y in ys])
        check_exact(pts, m)


@pytest.mark.parametrize("seed", range(25))
def test_narrow_sets_match_oracle(seed):
    rng = np.random.default_rng(500 + seed)
    n = int(rng.integers(10, 80))
    pts = random_set(rng, n, 120.0, float(rng.choice([30.0, 100.0])))
    s = check_exact(pts, Machine())
    assert s.singletons >= n // 3  # the middle 40 mm has no partner at all


def test_narrow_large_against_hopcroft_karp():
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import maximum_bipartite_matching

    rng = np.random.default_rng(3)
    m = Machine()
    pts = random_set(rng, 3000, 120.0, 300.0)
    q = quantise(pts)
    left = np.flatnonzero(q[:, 0] < q[:, 0].min() + m.gap_q)  # two left points never pair
    right = np.setdiff1d(np.arange(len(pts)), left)
    dx = q[right][None, :, 0] - q[left][:, None, 0]
    dy = np.abs(q[right][None, :, 1] - q[left][:, None, 1])
    a = csr_matrix((dx >= m.gap_q) & (dy <= m.window_q))
    want = int((maximum_bipartite_matching(a, perm_type="column") >= 0).sum())
    s = exact_split(pts, m)
    check_split(s, pts, m)
    assert s.pairs == want and s.certified


def test_exact_boundary_coordinates():
    m = Machine()
    eps = 1e-7
    cases = [  # (point a, point b, compatible?)
        ((0.0, 0.0), (80.0, 16.0), True),
        ((0.0, 0.0), (80.0, -16.0), True),
        ((10.0, 5.0), (90.0, 5.0), True),
        ((0.0, 0.0), (80.0 - eps, 0.0), False),
        ((0.0, 0.0), (80.0, 16.0 + eps), False),
        ((0.0, 0.0), (80.0 - eps, 16.0 + eps), False),
        ((100.0, 100.0), (20.0, 116.0), True),
        ((100.0, 100.0), (20.0 + eps, 100.0), False),
    ]
    for a, b, ok in cases:
        assert m.compatible(min(a, b), max(a, b)) == ok
        pts = np.array([a, b])
        s = check_exact(pts, m)
        assert s.pairs == int(ok)
    # a row of points exactly 80 apart, and exactly 16 apart in y
    pts = np.array([[80.0 * i, 16.0 * (i % 2)] for i in range(9)])
    check_exact(pts, m)
    pts2 = pts.copy()
    pts2[1::2, 1] += eps
    check_exact(pts2, m)
    pts3 = pts.copy()
    pts3[1::2, 0] -= eps
    check_exact(pts3, m)


def test_degenerate_inputs():
    m = Machine()
    s = exact_split(np.zeros((0, 2)), m)
    assert s.tuples.shape == (0, 2) and s.pairs == 0 and s.upper_bound == 0 and s.certified
    s = exact_split(np.array([[1.0, 2.0]]), m)
    check_split(s, [[1.0, 2.0]], m)
    assert s.pairs == 0 and s.upper_bound == 0 and s.certified
    check_exact(np.array([[0.0, 0.0], [100.0, 3.0]]), m)
    check_exact(np.array([[0.0, 0.0], [50.0, 3.0]]), m)
    # duplicates
    dup = np.array([[0.0, 0.0]] * 5 + [[90.0, 0.0]] * 3)
    s = check_exact(dup, m)
    assert s.pairs == 3
    check_exact(np.array([[3.0, 3.0]] * 7), Machine(delta=8.0, s_min=10.0))  # gap < 0: 3 pairs
    # one column: no pairs, bound 0
    col = np.column_stack([np.full(200, 12.5), np.linspace(0, 300, 200)])
    s = exact_split(col, m)
    check_split(s, col, m)
    assert s.pairs == 0 and s.upper_bound == 0 and s.certified
    # s_min == 2 delta (gap 0) and < 2 delta: any two points within the window pair
    line = np.column_stack([np.random.default_rng(1).random(41) * 300, np.zeros(41)])
    for mm in (Machine(delta=8.0, s_min=16.0), Machine(delta=8.0, s_min=4.0)):
        s = check_exact(line, mm)
        assert s.pairs == 20


def test_bad_inputs():
    with pytest.raises(InputError):
        exact_split(np.zeros((3, 2)), Machine(heads=3))
    with pytest.raises(InputError):
        exact_split(np.zeros((3, 3)), Machine())
    with pytest.raises(InputError):
        exact_split(np.array([[0.0, np.nan]]), Machine())
    with pytest.raises(InputError):
        exact_split(np.zeros((3, 2)), Machine(), initial=np.array([[0, 7]]))


@pytest.mark.parametrize("seed", range(10))
def test_tutte_berge_bound_equals_brute_force(seed):
    rng = np.random.default_rng(seed)
    m = MACHINES[seed % len(MACHINES)]
    pts = random_set(rng, int(rng.integers(1, 60)), 200.0, 60.0)
    want = nu(pts, m)
    for _ in range(10):
        U = rng.choice(len(pts), size=int(rng.integers(0, len(pts) + 1)), replace=False)
        b = tutte_berge_bound(pts, m, U)
        assert b == brute_bound(pts, m, U)
        assert b >= want
    assert tutte_berge_bound(pts, m, np.array([], int)) >= want


def test_warm_start_and_time_limit():
    rng = np.random.default_rng(11)
    m = Machine()
    pts = random_set(rng, 60, 300.0, 50.0)
    s0 = check_exact(pts, m)
    # warm start from the optimum itself, from a partial one, and from garbage
    s1 = check_exact(pts, m, initial=s0.tuples)
    assert s1.info["initial_pairs"] == s0.pairs and s1.info["augmentations"] == 0
    half = s0.tuples[: s0.pairs // 2]
    check_exact(pts, m, initial=half)
    bad = np.array([[0, 1], [1, 2], [0, -1]])
    s3 = check_exact(pts, m, initial=bad)
    assert s3.info["initial_rejected"] + s3.info["initial_pairs"] == 2
    try:
        from coverplan.split.greedy import band_greedy
    except ImportError:  # pragma: no cover
        pass
    else:
        check_exact(pts, m, initial=band_greedy(pts, m).tuples)
    # an exhausted budget still returns a valid split with a valid bound
    seen = []
    s4 = exact_split(pts, m, time_limit=0.0, progress=seen.append)
    check_split(s4, pts, m)
    assert s4.upper_bound >= s0.pairs
    assert seen and all("stage" in d for d in seen)


@pytest.mark.parametrize("shape", ["full", "narrow", "clustered"])
def test_medium_sets_certified(shape):
    rng = np.random.default_rng(hash(shape) % 2**32)
    m = Machine()
    if shape == "full":
        pts = random_set(rng, 20000, 450.0, 300.0)
    elif shape == "narrow":
        pts = random_set(rng, 20000, 120.0, 300.0)
    else:  # drilled rows with gaps: many small odd clusters
        c = random_set(rng, 600, 450.0, 300.0)
        pts = c[rng.integers(0, 600, 20000)] + rng.normal(0, 1.5, (20000, 2))
    s = exact_split(pts, m)
    check_split(s, pts, m)
    assert s.certified and s.pairs == s.upper_bound
    # the bound is a true bound: any U gives at least as much
    U = rng.choice(len(pts), 500, replace=False)
    assert tutte_berge_bound(pts, m, U) >= s.pairs


# --- the blossom kernels on general graphs ------------------------------------
def _solve_graph(n, edges, start_greedy, single_only=False):
    from coverplan.split import _matching_kernels as K
    from coverplan.split.matching import _Blossom

    e = np.asarray(edges, dtype=np.int32).reshape(-1, 2)
    indptr, indices = K.build_csr(n, e[:, 0].copy(), e[:, 1].copy())
    mate = np.full(n, -1, np.int64)
    if start_greedy:
        K.greedy_extend(indptr, indices, mate)
    bl = _Blossom(n)
    _, finished = bl.maximise(indptr, indices, mate, None)
    assert finished
    if single_only:  # single-root searches with Hungarian-tree pruning did it all
        assert bl.phases == 1
    return mate, bl.typ.copy()


@pytest.mark.parametrize("budget", [0, 10**9])
@pytest.mark.parametrize("seed", range(6))
def test_blossom_kernels_on_random_graphs(seed, budget, monkeypatch):
    """Maximum on G_c itself (the geometric tests alone would hide a weak blossom
    search behind the refinement loop), and Gallai-Edmonds labels that make
    the Tutte-Berge bound tight; with forest phases only (budget 0) and with
    unbounded single-root searches first."""
    import coverplan.split.matching as mm

    monkeypatch.setattr(mm, "SEARCH_BUDGET", budget)
    rng = np.random.default_rng(seed)
    for t in range(120):
        n = int(rng.integers(1, 36))
        G = nx.gnp_random_graph(n, float(rng.random()) * 0.35, seed=int(rng.integers(1 << 30)))
        mate, typ = _solve_graph(n, list(G.edges()), start_greedy=bool(t % 2), single_only=budget > 0)
        m = [(a, b) for a, b in enumerate(mate) if b > a]
        assert all(G.has_edge(a, b) for a, b in m)
        assert all(mate[b] == a for a, b in enumerate(mate) if b >= 0)
        want = len(nx.max_weight_matching(G, maxcardinality=True))
        assert len(m) == want
        A = [v for v in range(n) if typ[v] == 2]
        H = G.copy()
        H.remove_nodes_from(A)
        odd = sum(len(c) % 2 for c in nx.connected_components(H))
        assert (n + len(A) - odd) // 2 == want
        assert all(typ[v] == 1 for v in range(n) if mate[v] == -1)  # exposed vertices are even


def test_blossom_nested_blossoms():
    # a flower: odd cycles sharing stems, and a cycle of triangles
    edges = [
        (0, 1),
        (1, 2),
        (2, 0),
        (2, 3),
        (3, 4),
        (4, 5),
        (5, 3),
        (5, 6),
        (6, 7),
        (7, 8),
        (8, 6),
        (8, 9),
        (9, 0),
        (1, 10),
        (4, 11),
        (7, 12),
    ]
    G = nx.Graph(edges)
    mate, _ = _solve_graph(13, edges, start_greedy=False)
    assert (mate >= 0).sum() // 2 == len(nx.max_weight_matching(G, maxcardinality=True))


@pytest.mark.parametrize("seed", range(40))
def test_refinement_rounds_with_a_poor_candidate_graph(seed, monkeypatch):
    """With one nearest pick per cell and side (and the far end) the candidate
    graph misses pairs, so the certificate loop has to find and add them."""
    import coverplan.split.matching as mm

    monkeypatch.setattr(mm, "NEAREST", 1)
    monkeypatch.setattr(mm, "SPREAD", 0)
    rng = np.random.default_rng(77 + seed)
    m = MACHINES[seed % 4]
    n = int(rng.integers(20, 120))
    pts = random_set(rng, n, float(rng.choice([200.0, 450.0])), float(rng.choice([20.0, 40.0])))
    if seed % 2:
        pts = np.round(pts / 8.0) * 8.0  # repeated x and y: ties everywhere
    check_exact(pts, m)


def test_refinement_is_exercised(monkeypatch):
    import coverplan.split.matching as mm

    monkeypatch.setattr(mm, "NEAREST", 1)
    monkeypatch.setattr(mm, "SPREAD", 0)
    many = 0
    for seed in range(40):
        rng = np.random.default_rng(77 + seed)
        pts = np.round(random_set(rng, 100, 200.0, 20.0) / 8.0) * 8.0
        s = check_exact(pts, Machine())
        many += s.info["rounds"] > 1
    assert many >= 20, f"the poor candidate graph should need refinement often, got {many}"


def test_csr_on_two_threads_is_the_one_thread_csr():
    from coverplan.split import _matching_kernels as kern
    from coverplan.split.matching import _build_csr

    rng = np.random.default_rng(21)
    n = 3000
    eu = rng.integers(0, n, 60_000).astype(np.int32)
    ev = rng.integers(0, n, 60_000).astype(np.int32)
    keep = eu != ev
    eu, ev = eu[keep], ev[keep]
    eu = np.concatenate([eu, eu[:5000]])  # repeated edges, both ways
    ev = np.concatenate([ev, ev[:5000]])
    eu, ev = np.concatenate([eu, ev[:3000]]), np.concatenate([ev, eu[:3000]])
    want = kern.build_csr(n, eu, ev)
    for threads in (2, 3):
        got = _build_csr(n, [(eu, ev)], threads)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
    cuts = [0, 7, 20_000, 20_000, 41_000, eu.size]  # the edges in parts (one empty): the CSR of all of them
    parts = [(eu[a:b], ev[a:b]) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]
    for threads in (1, 2, 3):
        got = _build_csr(n, parts, threads)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
    none = np.zeros(0, np.int32)
    got = _build_csr(n, [(none, none), (none, none)], 2)
    assert got[0].shape == (n + 1,) and not got[0].any() and got[1].size == 0


@pytest.mark.parametrize("n", [40, 41])
def test_a_matching_of_every_point_needs_no_component_search(n):
    """floor(N/2) pairs is a bound of every matching: met, the split is certified without the components of
    the full graph (step 5), and the bound is the optimum."""
    rng = np.random.default_rng(n)
    pts = random_set(rng, n, 400.0, 10.0)  # one y window, wide: every point has many partners
    s = check_exact(pts, Machine())
    assert s.pairs == s.upper_bound == n // 2
    assert s.info["seconds_certificate"] == 0.0
    again = exact_split(pts, Machine(), initial=s.tuples)  # a start of floor(N/2) pairs: no candidate graph
    check_split(again, pts, Machine())
    assert again.certified and again.pairs == again.upper_bound == n // 2 and again.info["candidate_edges"] == 0
    np.testing.assert_array_equal(again.tuples, s.tuples)
