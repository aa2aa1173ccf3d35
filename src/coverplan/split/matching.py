"""Exact two-head splitting: maximum matching with a Tutte-Berge certificate.

For K = 2 the splitting problem is maximum-cardinality matching on the
compatibility graph G (paper, Section IV-A): points ``u, v`` are adjacent iff
``|x_u - x_v| >= s_min - 2*delta`` and ``|y_u - y_v| <= 2*delta``.  G has
Theta(N^2) edges on dense panels (over 10^9 at 200k points on a full-width
panel), so it is never built.

Algorithm
---------
1. **Quantise** once (:func:`coverplan.machine.quantise`, 1e-7 mm).  Every
   comparison below is on int64, with ``g = max(gap_q, 0)``, ``W = window_q``,
   so this module, the greedy and the plan checker agree on the boundary
   cases ``|dx| == s_min - 2*delta`` and ``|dy| == 2*delta``.  (For
   ``s_min <= 2*delta`` the x rule always holds: every pair inside the y
   window is compatible, whatever the order; pairs are then oriented so that
   head 0 gets the smaller x.)  The points are renumbered by (y cell, x) so
   that neighbours in the plane are near in memory.
2. **Candidate graph** G_c, a subgraph of G built in O(N log N): the points
   lie in y cells of height ``W / SUB_BANDS``, each sorted by x.  For every
   point, every cell meeting its y window and each side, binary search
   gives the run of points at or beyond ``x + g`` (at or below ``x - g``);
   take the ``NEAREST`` nearest of the run, ``SPREAD`` hashed pseudo-random
   points of the run and its far end.  O(N) edges (about 40 per point).
3. **Start**: the compatible pairs of ``initial`` (a greedy split), extended
   by a min-degree greedy on G_c (degree-1 vertices first; bucket lists,
   O(|E_c|)).
4. **Edmonds' blossom algorithm** on G_c (numba): phases that grow one
   alternating forest from all exposed vertices at once (BFS, blossoms
   shrunk through a union-find of bases).  Where two trees meet the path is
   augmented and both trees are frozen for the rest of the phase, so a
   phase finds many disjoint augmenting paths in O(|E_c| alpha).  A phase
   that finds none proves the matching maximum on G_c; its odd-labelled
   vertices are the Gallai-Edmonds set A.  Worst case O(N |E_c| alpha)
   (one path a phase), in practice 2-60 phases.  (Single-root searches
   with Hungarian-tree pruning can run first, ``SEARCH_BUDGET``; off by
   default, they did not pay after the min-degree start.)
5. **Certificate** (Tutte-Berge: nu(G) <= (|V| + |U| - odd(G - U)) / 2 for
   every U).  On G_c the bound with U = A equals the matching.  The odd
   components of G - A are counted on the **full** implicit graph: a BFS
   over the y-sorted points with a segment tree holding max and min x of
   the points not yet reached finds every unreached compatible neighbour in
   O(log N) and removes it, so each point is found once: O(N log N).
   When every point is paired (but one, for an odd N) no certificate is
   needed: no matching has more than floor(N/2) pairs (and when the start
   of step 3 does that already, no candidate graph either).
6. **Refinement**: if the full-graph bound exceeds the matching, some full
   components join several odd components of G_c - A.  The BFS tree edges
   joining different components of G_c - A there, and dense candidate edges
   (more nearest and hashed picks, growing each round) from the points of
   all but the largest of those odd components, are added to G_c; steps 4-5
   repeat from the current matching until bound and matching agree
   (``certified``) or ``time_limit`` runs out.  Edges are only ever added,
   so this ends (at worst with G_c = G); in practice after 1-8 rounds.

Every bound computed is valid for G; the smallest is reported.
"""

from __future__ import annotations

import time

import numpy as np

from coverplan.clock import Clock
from coverplan.exceptions import InputError
from coverplan.machine import Machine, as_points, quantise
from coverplan.split import _matching_kernels as _k
from coverplan.split._pool import chunks, run_ordered
from coverplan.split._types import Split

__all__ = ["exact_split", "prepare", "tutte_berge_bound"]

#: candidate graph: y cells per window height, nearest points per cell and
#: side, points spread over the rest of the run (the far end is always taken),
#: points looked at to find one inside the y window
SUB_BANDS = 2
NEAREST = 2
SPREAD = 3
SCAN = 16
#: single-root searches (with Hungarian-tree pruning) before the forest
#: phases, each abandoned past this many labelled vertices; 0 = none.  After
#: the min-degree start they found nothing the phases would not (measured on
#: the benchmark sets), so they are off by default.
SEARCH_BUDGET = 0
#: exposed roots per numba call between time checks
_CHUNK = 4096
#: fewest sources whose candidate edges are found on several threads
_PAR_MIN = 20_000


# ----------------------------------------------------------------------------
# inputs and geometry
# ----------------------------------------------------------------------------
def _check_machine(machine: Machine) -> None:
    if not isinstance(machine, Machine):
        raise InputError("machine must be a coverplan.machine.Machine")
    if machine.heads != 2:
        raise InputError(f"exact splitting is for 2 heads, machine has {machine.heads}")


class _Geometry:
    """Quantised points in working order, their y order and y windows.

    The points are renumbered by (y cell, x) so that neighbours in the plane
    are near in memory; ``perm[i]`` is the caller's index of working point
    ``i`` and ``inv`` the reverse map.
    """

    def __init__(self, p: np.ndarray, machine: Machine, sub: int = SUB_BANDS, threads: int = 1):
        self.threads = max(int(threads), 1)
        q = quantise(p) if len(p) else np.zeros((0, 2), np.int64)
        self.n = n = len(q)
        self.g = max(int(machine.gap_q), 0)
        self.W = int(machine.window_q)
        self.h = max(self.W // sub, 1)  # y cell height
        x0, y0 = q[:, 0], q[:, 1]
        cell0 = (y0 - y0.min()) // self.h if n else np.zeros(0, np.int64)
        self.perm = np.lexsort((x0, cell0)).astype(np.int64)
        self.inv = np.empty(n, np.int64)
        self.inv[self.perm] = np.arange(n)
        self.X = np.ascontiguousarray(x0[self.perm])
        self.Y = np.ascontiguousarray(y0[self.perm])
        self.cell = np.ascontiguousarray(cell0[self.perm])
        self._cells = None
        self.reach = 2 * (-(-self.W // self.h)) + 1  # cells a y window meets
        self.order = np.argsort(self.Y, kind="stable")
        self.pos = np.empty(n, np.int64)  # position of each point in y order
        self.pos[self.order] = np.arange(n)
        ys = self.Y[self.order]
        self.Xs = np.ascontiguousarray(self.X[self.order])
        self.lo, self.hi = run_ordered(  # each point's y window in y order, the two ends side by side
            lambda side: np.searchsorted(ys, ys - self.W if side == "left" else ys + self.W, side=side).astype(
                np.int64
            ),
            ("left", "right"),
            self.threads if n >= _PAR_MIN else 1,
        )

    def components(self, excluded: np.ndarray, slab: np.ndarray | None = None):
        """Components of G - U on the full graph; see :func:`_k.full_components`."""
        ex_s = np.ascontiguousarray(excluded[self.order])
        lab = np.zeros(0, np.int64) if slab is None else np.ascontiguousarray(slab, np.int64)
        return _k.full_components(self.Xs, self.lo, self.hi, self.order, ex_s, np.int64(self.g), lab)

    def bound(self, excluded: np.ndarray) -> int:
        """Tutte-Berge bound (|V| + |U| - odd(G - U)) / 2 for U = ``excluded``."""
        _, csize, _, _ = self.components(excluded)
        odd = int(np.count_nonzero(csize & 1))
        return (self.n + int(excluded.sum()) - odd) // 2

    def compatible(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return (np.abs(self.X[a] - self.X[b]) >= self.g) & (np.abs(self.Y[a] - self.Y[b]) <= self.W) & (a != b)

    def candidates(
        self, k: int | None = None, quant: int | None = None, scan: int | None = None, *, parts: bool = False
    ):
        """Directed candidate edges of step 2 (module settings unless given); ``parts``: as the list of
        (eu, ev) of the chunks of sources, in order (their concatenation is the edges)."""
        return self.candidates_from(
            np.arange(self.n, dtype=np.int64),
            NEAREST if k is None else k,
            SPREAD if quant is None else quant,
            SCAN if scan is None else scan,
            parts=parts,
        )

    def candidates_from(self, sources, k: int, quant: int, scan: int, *, parts: bool = False):
        """Candidate edges from the points ``sources`` to all points (``parts``: see :meth:`candidates`)."""
        sources = np.asarray(sources, dtype=np.int64)
        if self.n < 2 or sources.size == 0:
            none = np.zeros(0, np.int32), np.zeros(0, np.int32)
            return [none] if parts else none
        if self._cells is None:
            ucells, cs = np.unique(self.cell, return_index=True)
            ce = np.append(cs[1:], self.n)
            self._cells = (ucells.astype(np.int64), cs.astype(np.int64), ce.astype(np.int64))
        ucells, cs, ce = self._cells
        m = (self.reach - 1) // 2
        order = np.arange(self.n, dtype=np.int64)

        def part(r):  # the edges of each source do not depend on the others: chunks side by side
            return _k.candidate_edges(
                self.X,
                self.Y,
                self.cell,
                cs,
                ce,
                order,
                ucells,
                sources[r[0] : r[1]],
                np.int64(self.g),
                np.int64(self.W),
                np.int64(m),
                int(k),
                int(quant),
                int(scan),
            )

        done = run_ordered(part, chunks(sources.size, self.threads if sources.size >= _PAR_MIN else 1), self.threads)
        if parts or len(done) == 1:
            return done if parts else done[0]
        return np.concatenate([p[0] for p in done]), np.concatenate([p[1] for p in done])


def tutte_berge_bound(points, machine: Machine, U) -> int:
    """Upper bound on the number of pairs from a set U, on the full graph.

    Parameters
    ----------
    points
        (N, 2) coordinates in mm.
    machine
        A two-head :class:`~coverplan.machine.Machine`.
    U
        Indices of the removed set (repeats are ignored).

    Returns
    -------
    int
        ``(N + |U| - odd(G - U)) // 2`` where ``odd`` counts the components of
        odd size of the compatibility graph without U, found on the implicit
        graph in O(N log N).  By the Tutte-Berge formula no split has more
        pairs; for the right U it equals the optimum.

    Raises
    ------
    InputError
        ``machine`` is not a two-head Machine, or U holds indices out of range.

    Notes
    -----
    O(N log N) time and O(N) memory: the points are quantised and sorted
    once, then one BFS over the implicit graph with a segment tree finds
    each point once (module docstring, step 5); the graph is never built.
    """
    _check_machine(machine)
    p = as_points(points)
    geo = _Geometry(p, machine)
    ex = np.zeros(geo.n, np.bool_)
    U = np.asarray(U, dtype=np.int64).reshape(-1)
    if U.size and (U.min() < 0 or U.max() >= geo.n):
        raise InputError("U holds indices out of range")
    ex[geo.inv[U]] = True
    return geo.bound(ex)


# ----------------------------------------------------------------------------
# solver
# ----------------------------------------------------------------------------
def _initial_mate(geo: _Geometry, initial) -> tuple[np.ndarray, int, int]:
    """Matching from the pairs of a warm-start split; invalid pairs are dropped."""
    mate = np.full(geo.n, -1, np.int64)
    if initial is None:
        return mate, 0, 0
    t = np.asarray(initial, dtype=np.int64)
    if t.size == 0:
        return mate, 0, 0
    if t.ndim != 2 or t.shape[1] != 2:
        raise InputError(f"initial must be a (T, 2) array of indices, got shape {t.shape}")
    if t.max() >= geo.n or t.min() < -1:
        raise InputError("initial holds indices out of range")
    pairs = geo.inv[t[(t[:, 0] >= 0) & (t[:, 1] >= 0)]]
    ok = geo.compatible(pairs[:, 0], pairs[:, 1])
    rejected = int((~ok).sum())
    good = pairs[ok]
    if good.size == 0 or np.bincount(good.ravel(), minlength=geo.n).max() <= 1:  # no point in two pairs
        mate[good[:, 0]] = good[:, 1]
        mate[good[:, 1]] = good[:, 0]
        return mate, int(good.shape[0]), rejected
    taken = 0
    for a, b in pairs[ok]:
        if mate[a] == -1 and mate[b] == -1:
            mate[a] = b
            mate[b] = a
            taken += 1
        else:
            rejected += 1
    return mate, taken, rejected


class _Blossom:
    """Work arrays of the blossom searches, allocated once."""

    def __init__(self, n: int):
        self.typ = np.zeros(n, np.int8)
        self.pre = np.full(n, -1, np.int64)
        self.fa = np.arange(n, dtype=np.int64)
        self.vis = np.zeros(n, np.int64)
        self.stamp = np.zeros(1, np.int64)
        self.queue = np.empty(max(n, 1), np.int64)
        self.touched = np.empty(max(n, 1), np.int64)
        self.root = np.empty(n, np.int64)
        self.phases = 0
        self.single_augmentations = 0

    def maximise(self, indptr, indices, mate, clock: Clock | None) -> tuple[int, bool]:
        """Augment ``mate`` to a maximum matching of the CSR graph.

        First one cheap single-root search per exposed vertex (abandoned past
        ``SEARCH_BUDGET`` labelled vertices), then forest phases until one
        finds nothing; that last forest leaves the Gallai-Edmonds labels in
        ``typ``.  Returns (augmentations, finished); not finished when the
        deadline hit.
        """
        clock = clock if clock is not None else Clock()
        n = mate.size
        total = 0
        self.reset()
        dead = np.zeros(n, np.uint8)
        roots = np.flatnonzero(mate == -1).astype(np.int64)
        if SEARCH_BUDGET <= 0:
            roots = roots[:0]
        for s in range(0, roots.size, _CHUNK):
            if clock.over():
                return total, False
            total += _k.augment_roots(
                indptr,
                indices,
                mate,
                dead,
                roots[s : s + _CHUNK],
                self.typ,
                self.pre,
                self.fa,
                self.vis,
                self.stamp,
                self.queue,
                self.touched,
                SEARCH_BUDGET,
            )
        self.single_augmentations = total
        frozen = np.zeros(n, np.uint8)
        while True:
            if clock.over():
                self.reset()
                return total, False
            self.reset()
            frozen[:] = 0
            a = _k.forest_phase(
                indptr, indices, mate, self.typ, self.pre, self.fa, self.vis, self.stamp, self.queue, self.root, frozen
            )
            self.phases += 1
            if a == 0:
                return total, True
            total += a

    def reset(self) -> None:
        self.typ[:] = 0
        self.pre[:] = -1
        self.fa[:] = np.arange(self.fa.size)


#: most directed edges a refinement round may ask for (memory: 8 bytes each)
_DENSE_EDGES = 20_000_000


def _dense(level: int, sources: int, cells: int) -> tuple[int, int, int]:
    """Candidate parameters (nearest, spread, scan) of refinement round ``level``.

    Denser each round, but never more than ``_DENSE_EDGES`` edges in all for
    ``sources`` points reaching ``cells`` cells each.
    """
    k = min(NEAREST * 8 * level, 64)
    quant = min(SPREAD * 32 * 2 ** (level - 1), 1024)
    per = max(_DENSE_EDGES // max(sources * cells * 2, 1), 3)
    if k + quant + 1 > per:
        k = max(min(k, per // 4), 1)
        quant = max(per - k - 1, 1)
    return k, quant, SCAN * (1 + level)


def _stragglers(slab: np.ndarray, comp_v: np.ndarray, k_odd: np.ndarray) -> np.ndarray:
    """Points of the odd components of G_c - A that lie in a full component with
    two or more of them, except those of the largest one there (increasing)."""
    n = slab.size
    ok = slab >= 0
    size = np.bincount(slab[ok], minlength=n)
    cv = np.where(ok, comp_v, -1)
    cand = ok & (size[np.maximum(slab, 0)] & 1 == 1) & (k_odd[np.maximum(cv, 0)] >= 2) & (cv >= 0)
    if not cand.any():
        return np.zeros(0, np.int64)
    v = np.flatnonzero(cand)
    # largest odd sparse component of each excess full component
    reps = np.unique(slab[v])
    rc = comp_v[reps]
    order = np.lexsort((-size[reps], rc))
    first = np.ones(order.size, bool)
    first[1:] = rc[order][1:] != rc[order][:-1]
    biggest = np.zeros(n, bool)
    biggest[reps[order][first]] = True
    return v[~biggest[slab[v]]]


def _odd_neighbours(indptr, indices, v: np.ndarray, odd_set: np.ndarray) -> np.ndarray:
    """The vertices of ``odd_set`` adjacent in the CSR graph to some vertex of ``v``."""
    if v.size == 0:
        return v
    lens = indptr[v + 1] - indptr[v]
    starts = np.repeat(indptr[v] - np.cumsum(lens) + lens, lens) + np.arange(lens.sum())
    nb = indices[starts].astype(np.int64)
    return np.unique(nb[odd_set[nb]])


def _tuples(geo: _Geometry, mate: np.ndarray) -> np.ndarray:
    """Pairs as [left, right] (left has the smaller x), then singletons by the median rule.

    ``mate`` is in working numbering; the rows hold the caller's indices.
    """
    idx = np.arange(geo.n)
    a = idx[(mate > idx)]
    b = mate[a]
    swap = geo.X[a] > geo.X[b]
    left = np.where(swap, b, a)
    right = np.where(swap, a, b)
    pairs = np.stack([geo.perm[left], geo.perm[right]], axis=1)
    single = idx[mate == -1]
    out = np.full((pairs.shape[0] + single.size, 2), -1, np.int64)
    out[: pairs.shape[0]] = pairs
    if single.size:
        med = np.median(geo.X)
        head = np.where(geo.X[single] < med, 0, 1)
        out[pairs.shape[0] + np.arange(single.size), head] = geo.perm[single]
    return out


def _reporter(progress, t0: float):
    """``report(stage, **figures)``: passes the stage, the seconds since ``t0`` and the figures to ``progress``."""

    def report(stage, **kw):
        if progress is not None:
            progress({"stage": stage, "seconds": time.perf_counter() - t0, **kw})

    return report


def _count_pairs(mate: np.ndarray) -> int:
    return int(np.count_nonzero(mate >= 0) // 2)


def _trivial_split(geo: _Geometry, mate: np.ndarray, info: dict, t0: float, pairs: int = 0) -> Split:
    """The split of fewer than two points (nothing to pair), or of a start ``mate`` of ``pairs`` = floor(N/2)
    pairs: certified by that bound, without a candidate graph."""
    info = {
        **info,
        "rounds": 0,
        "candidate_edges": 0,
        "start_pairs": pairs,
        "augmentations": 0,
        "seconds": time.perf_counter() - t0,
    }
    return Split(_tuples(geo, mate), "exact", upper_bound=pairs, certified=True, info=info)


def _build_csr(n: int, parts: list, threads: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_k.build_csr` of the edges ``parts`` (a list of (eu, ev), taken in order), on ``threads``
    threads: the same graph, neighbours in the same order, without joining the parts into one copy.

    The edges are cut into chunks (each part into pieces, one a thread);
    each counts and then writes its edges at the positions the chunks
    before it leave free, so every vertex lists its neighbours in the
    edges' order as in one pass; the repeats are then dropped by ranges of
    vertices, and the rest packed in place (the indices are the front of
    the array the edges were written to: the repeats' room, about a tenth,
    is not given back).
    """
    total = sum(int(eu.size) for eu, _ in parts)
    if len(parts) == 1 and (threads <= 1 or total < _PAR_MIN):
        return _k.build_csr(n, parts[0][0], parts[0][1])
    pieces = threads if total >= _PAR_MIN else 1
    work = [(eu, ev, r) for eu, ev in parts for r in chunks(eu.size, max(1, round(pieces * eu.size / max(total, 1))))]
    if not work:  # no edge at all
        return _k.build_csr(n, np.zeros(0, np.int32), np.zeros(0, np.int32))
    cnts = run_ordered(lambda w: _count(n, *w), work, threads)
    cnt = np.stack(cnts)  # (chunks, n)
    deg = np.zeros(n + 1, np.int64)
    np.cumsum(cnt.sum(axis=0), out=deg[1:])
    fills = deg[:n] + np.cumsum(cnt, axis=0) - cnt  # each chunk's first position at every vertex
    del cnts, cnt
    raw = np.empty(int(deg[n]), np.int32)

    def fill(c):
        eu, ev, r = work[c]
        _k.csr_fill(eu, ev, r[0], r[1], fills[c], raw)

    run_ordered(fill, range(len(work)), threads)
    vparts = chunks(n, threads if total >= _PAR_MIN else 1)
    kept = np.zeros(n, np.int64)

    def dedup(r):
        _k.csr_dedup(raw, deg, r[0], r[1], np.full(n, -1, np.int64), kept)

    run_ordered(dedup, vparts, threads)
    indptr = np.zeros(n + 1, np.int64)
    np.cumsum(kept, out=indptr[1:])
    _k.csr_pack(raw, deg, indptr)  # in place: a second array as large would be written for the first time
    return indptr, raw[: indptr[n]]


def _count(n: int, eu, ev, r) -> np.ndarray:
    cnt = np.zeros(n, np.int64)
    _k.csr_count(eu, ev, r[0], r[1], cnt)
    return cnt


class Prepared:
    """What :func:`exact_split` builds before it looks at any start: the geometry and the candidate edges
    (step 2), so that it can be built beside the greedy the start comes from (:func:`prepare`)."""

    def __init__(self, geo: _Geometry, edges: tuple[np.ndarray, np.ndarray] | None) -> None:
        self.geo, self.edges = geo, edges

    def with_edges(self) -> Prepared:
        """This, with the candidate edges found (when they are not yet)."""
        if self.edges is None and self.geo.n >= 2:
            self.edges = self.geo.candidates(parts=True)
        return self


def prepare(points, machine: Machine, *, threads: int = 1, edges: bool = True) -> Prepared:
    """The geometry and (``edges``) the candidate edges of ``points`` (pass the result to :func:`exact_split`)."""
    _check_machine(machine)
    prep = Prepared(_Geometry(as_points(points), machine, threads=threads), None)
    return prep.with_edges() if edges else prep


def _candidate_graph(
    geo: _Geometry, mate: np.ndarray, prepared: Prepared | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Steps 2-3: G_c in CSR form (with the warm start's pairs), ``mate`` extended on it by the min-degree greedy.

    The candidate edges of ``prepared`` are used (and dropped from it: a second use finds them again).
    """
    n = geo.n
    parts = None
    if prepared is not None:
        parts, prepared.edges = prepared.edges, None
    if parts is None:
        parts = geo.candidates(parts=True)
    ia = np.flatnonzero(mate > np.arange(n))
    if ia.size:  # the warm start's pairs must be edges of G_c
        parts = [*parts, (ia.astype(np.int32), mate[ia].astype(np.int32))]
    indptr, indices = _build_csr(n, parts, geo.threads)
    del parts
    _k.greedy_extend(indptr, indices, mate)
    return indptr, indices


def _odd_parts_per_component(geo: _Geometry, slab: np.ndarray, comp: np.ndarray, n_comp: int) -> np.ndarray:
    """For each component of G - A (full graph), how many odd components of G_c - A it holds.

    ``slab`` labels the components of G_c - A by a representative point (-1
    on A), ``comp`` the components of G - A in y order.
    """
    n = geo.n
    reps = np.flatnonzero(slab == np.arange(n))
    reps_odd = reps[np.bincount(slab[slab >= 0], minlength=n)[reps] & 1 == 1]
    return np.bincount(comp[geo.pos[reps_odd]], minlength=n_comp)


class _Certifier:
    """Steps 4-6: maximise on G_c, bound on G, add the edges the gap points at; repeat.

    Works on ``mate`` in place and grows the candidate graph (``indptr``,
    ``indices``); ``best_bound`` is the smallest Tutte-Berge bound found.
    """

    def __init__(self, geo: _Geometry, indptr, indices, mate: np.ndarray, clock: Clock, report):
        self.geo, self.indptr, self.indices, self.mate = geo, indptr, indices, mate
        self.clock, self.report = clock, report
        self.blossom = _Blossom(geo.n)
        self.best_bound = geo.n // 2
        self.rounds = 0
        self.augmentations = 0
        self.added_edges = 0
        self.seconds_blossom = 0.0
        self.seconds_certificate = 0.0

    def run(self) -> None:
        """Rounds until the bound meets the matching, the time runs out or no edge is left to add."""
        while True:
            self.rounds += 1
            finished = self._maximise()
            pairs = _count_pairs(self.mate)
            if not finished:
                # out of time: the cheap bound U = {} (odd components of G) still holds
                self.best_bound = min(self.best_bound, self.geo.bound(np.zeros(self.geo.n, np.bool_)))
                self.report("timeout", round=self.rounds, pairs=pairs, upper_bound=self.best_bound)
                return
            if pairs >= self.best_bound:  # every point paired (but one of an odd count): no bound is smaller
                self.report("certificate", round=self.rounds, pairs=pairs, upper_bound=self.best_bound)
                return
            odd_set, slab, comp, csize, ju, jv = self._certificate()
            self.report("certificate", round=self.rounds, pairs=pairs, upper_bound=self.best_bound)
            if self.best_bound <= pairs or not self._refine(odd_set, slab, comp, csize, ju, jv):
                return

    def _out_of_time(self) -> bool:
        return self.clock.over()

    def _maximise(self) -> bool:
        """Step 4 on the current G_c; False when the deadline hit first."""
        ta = time.perf_counter()
        aug, finished = self.blossom.maximise(self.indptr, self.indices, self.mate, self.clock)
        self.augmentations += aug
        self.seconds_blossom += time.perf_counter() - ta
        return finished

    def _certificate(self):
        """Step 5: the bound of U = A (Gallai-Edmonds set of G_c) on the full graph.

        Returns A as a mask, the components of G_c - A (``slab``) and of
        G - A (labels in y order, sizes) and the BFS tree edges of G - A that
        join different components of G_c - A.
        """
        tc = time.perf_counter()
        odd_set = self.blossom.typ == 2  # Gallai-Edmonds A of the candidate graph
        slab = _k.sparse_components(self.indptr, self.indices, odd_set)
        comp, csize, ju, jv = self.geo.components(odd_set, slab)
        odd = int(np.count_nonzero(csize & 1))
        bound = (self.geo.n + int(odd_set.sum()) - odd) // 2
        self.best_bound = min(self.best_bound, bound)
        self.seconds_certificate += time.perf_counter() - tc
        return odd_set, slab, comp, csize, ju, jv

    def _refine(self, odd_set, slab, comp, csize, ju, jv) -> bool:
        """Step 6: add to G_c the joining edges and dense edges of the components that hold several odd ones.

        False (nothing added) when there is no such edge or no time left.
        """
        geo = self.geo
        # full components holding two or more odd components of G_c - A
        k_odd = _odd_parts_per_component(geo, slab, comp, csize.size)
        keep = k_odd[comp[geo.pos[ju]]] >= 2
        ju, jv = ju[keep], jv[keep]
        if ju.size == 0 or self._out_of_time():
            return False  # cannot happen for a correct bound; stay honest and stop
        du, dv = self._dense_edges(odd_set, slab, comp, k_odd)
        ju = np.concatenate([ju, du])
        jv = np.concatenate([jv, dv])
        self.added_edges += int(ju.size)
        self.indptr, self.indices = _k.add_edges(self.indptr, self.indices, ju.astype(np.int32), jv.astype(np.int32))
        return True

    def _dense_edges(self, odd_set, slab, comp, k_odd) -> tuple[np.ndarray, np.ndarray]:
        """Dense candidate edges from the points of the smaller odd components of G_c - A
        inside those full components (all but the largest of each), and their A neighbours."""
        strag = _stragglers(slab, comp[self.geo.pos], k_odd)
        strag = np.union1d(strag, _odd_neighbours(self.indptr, self.indices, strag, odd_set))
        return self.geo.candidates_from(strag, *_dense(self.rounds, strag.size, self.geo.reach))


def exact_split(
    points,
    machine: Machine,
    *,
    initial=None,
    time_limit: float | None = None,
    progress=None,
    stop=None,
    threads: int = 1,
    prepared: Prepared | None = None,
    clock: Clock | None = None,
) -> Split:
    """Maximum number of pairs for two heads, with a proof of optimality.

    Parameters
    ----------
    points
        (N, 2) float coordinates in mm.
    machine
        A :class:`~coverplan.machine.Machine` with ``heads == 2``.
    initial
        Optional (T, 2) tuples of a split (e.g. a greedy one) to start from;
        its compatible pairs form the starting matching (incompatible or
        repeated ones are dropped and counted in ``info["initial_rejected"]``).
    time_limit
        Seconds, checked between forest phases and rounds (building the
        candidate graph, ~1 s at 200k points, is not interrupted).  When it
        runs out the matching so far is returned with the best bound so far
        (if no round finished: the bound of U = {}, i.e. from the odd
        components of G) and ``certified`` True only if they happen to agree.
        None: no limit.
    progress
        Optional callable receiving a dict (``stage``, ``round``, ``pairs``,
        ``upper_bound``, ``seconds``) after each stage.
    stop
        Optional ``stop() -> bool``, polled where the time limit is: once it
        says True the matching so far is returned as at a time limit.
    threads
        The candidate edges are found on this many threads (the split does
        not depend on it).
    prepared
        :func:`prepare` of the same points and machine, made beforehand (the
        same split, without building its first part again).
    clock
        A :class:`~coverplan.clock.Clock` in place of ``time_limit`` and ``stop``.

    Returns
    -------
    Split
        ``tuples`` (T, 2) int64: pairs ``[left, right]`` with
        ``x_left <= x_right``, then singletons ``[i, -1]`` (x below the median
        x of all points) or ``[-1, i]``.  ``method="exact"``, ``upper_bound``
        (Tutte-Berge, on the full graph), ``certified`` (pairs ==
        upper_bound) and ``info`` with ``rounds``, ``candidate_edges``,
        ``start_pairs``, ``augmentations``, ``seconds`` and more.

    Raises
    ------
    InputError
        ``machine`` is not a two-head Machine, or ``initial`` is not a (T, 2) array
        of indices in range.

    Notes
    -----
    See the module docstring for the algorithm.  Typical cost is
    O(N log N): candidate graph O(N log N) with O(N) edges, a few forest
    phases of O(|E_c| alpha) each, one certificate O(N log N) per round, 1-8
    rounds in practice.  Worst case O(N |E_c| alpha) a round for the blossom
    phases (one augmenting path a phase), and the refinement may in the end
    hold all of G (Theta(N²) edges).  Memory O(N + |E_c|).
    """
    t0 = time.perf_counter()
    clock = Clock.of(time_limit, stop, clock=clock)
    _check_machine(machine)
    geo = _Geometry(as_points(points), machine, threads=threads) if prepared is None else prepared.geo
    report = _reporter(progress, t0)
    mate, taken, rejected = _initial_mate(geo, initial)
    info = {"initial_pairs": taken, "initial_rejected": rejected}
    if geo.n < 2:
        return _trivial_split(geo, mate, info, t0)
    if taken >= geo.n // 2:  # the start pairs every point (but one): no matching has more pairs
        if prepared is not None:
            prepared.edges = None
        return _trivial_split(geo, mate, {**info, "forest_phases": 0, "seconds_build": 0.0}, t0, pairs=taken)

    indptr, indices = _candidate_graph(geo, mate, prepared)
    start = _count_pairs(mate)
    report("start", round=0, pairs=start, candidate_edges=int(indices.size // 2))
    t_build = time.perf_counter() - t0

    cert = _Certifier(geo, indptr, indices, mate, clock, report)
    cert.run()
    pairs = _count_pairs(mate)
    info.update(
        {
            "rounds": cert.rounds,
            "candidate_edges": int(cert.indices.size // 2),
            "added_edges": cert.added_edges,
            "start_pairs": start,
            "augmentations": cert.augmentations,
            "single_augmentations": cert.blossom.single_augmentations,
            "forest_phases": cert.blossom.phases,
            "seconds": time.perf_counter() - t0,
            "seconds_build": t_build,
            "seconds_blossom": cert.seconds_blossom,
            "seconds_certificate": cert.seconds_certificate,
        }
    )
    certified = cert.best_bound == pairs
    return Split(_tuples(geo, mate), "exact", upper_bound=int(cert.best_bound), certified=bool(certified), info=info)
