"""Numba kernels of :mod:`coverplan.split.matching` (private).

All coordinates are int64 quanta (see :func:`coverplan.machine.quantise`);
``g = max(gap_q, 0)`` and ``W = window_q``.  Two distinct points ``u, v`` are
adjacent in the compatibility graph iff ``|x_u - x_v| >= g`` and
``|y_u - y_v| <= W`` (for ``gap_q <= 0`` the x rule always holds).

Graphs are in CSR form (``indptr`` int64, ``indices`` int32), symmetric, no
loops, no repeated neighbours.  ``mate[v]`` is the partner of ``v`` or -1.
"""

from __future__ import annotations

import numpy as np

from coverplan.jit.compile import njit

I64_MIN = np.iinfo(np.int64).min
I64_MAX = np.iinfo(np.int64).max


# ----------------------------------------------------------------------------
# candidate graph
# ----------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _mix(z):  # pragma: no cover
    """A well-mixed non-negative int64 from an integer (splitmix64 finaliser)."""
    z = np.uint64(z)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return np.int64(z >> np.uint64(1))


@njit(cache=True, inline="always")
def _take(order, Yc, i, yi, W, p, stop, step, scan, eu, ev, ne):  # pragma: no cover
    """First point from position p towards stop (exclusive) within the y window."""
    looked = 0
    while p != stop and looked < scan:
        j = order[p]
        if j != i and abs(Yc[p] - yi) <= W:
            eu[ne] = i
            ev[ne] = j
            return ne + 1, p
        looked += 1
        p += step
    return ne, -1


@njit(cache=True, nogil=True)
def candidate_edges(X, Y, cell, cs, ce, order, ucells, sources, g, W, m, k, quant, scan):  # pragma: no cover
    """Directed candidate edges ``(i, j)`` from every point ``i`` of ``sources``.

    ``order`` lists the points sorted by (cell, x); ``ucells[c]`` is the c-th
    distinct cell id, its points are ``order[cs[c]:ce[c]]``.  For every cell
    within ``m`` cells of ``i``'s cell and each side, the points at or beyond
    ``x_i + g`` (at or below ``x_i - g``) form a run of the cell; take its
    ``k`` nearest points, ``quant`` points of the rest of the run picked by a
    hash of (i, cell, q) (pseudo-random, reproducible: a random subgraph of
    a dense graph keeps its matchings, and points with equal x do not all
    pick the same partners) and its far end, each the first point within
    the y window scanning at most ``scan`` points from there.
    """
    nc = ucells.size
    Xc = X[order]
    Yc = Y[order]
    cap = sources.size * (2 * m + 1) * 2 * (k + quant + 1)
    eu = np.empty(cap, np.int32)
    ev = np.empty(cap, np.int32)
    ne = 0
    for ii in range(sources.size):
        i = sources[ii]  # best in (cell, x) order: the searches then stay in cache
        xi = X[i]
        yi = Y[i]
        ci = cell[i]
        lo = 0
        hi = nc
        t = ci - m
        while lo < hi:
            mid = (lo + hi) >> 1
            if ucells[mid] < t:
                lo = mid + 1
            else:
                hi = mid
        c = lo
        while c < nc and ucells[c] <= ci + m:
            s = cs[c]
            e = ce[c]
            # run [a, e) with x >= xi + g
            t = xi + g
            a = s
            b = e
            while a < b:
                mid = (a + b) >> 1
                if Xc[mid] < t:
                    a = mid + 1
                else:
                    b = mid
            run0 = a
            if run0 < e:
                p = run0
                for _ in range(k):
                    ne, got = _take(order, Yc, i, yi, W, p, e, 1, scan, eu, ev, ne)
                    if got < 0:
                        break
                    p = got + 1
                    if p >= e:
                        break
                ln = e - run0
                if ln > k + 1:
                    for q in range(quant):
                        h = _mix(i * 1315423911 + c * 2654435761 + q * 40503 + 1)
                        p = run0 + k + h % (ln - k)
                        ne, got = _take(order, Yc, i, yi, W, p, e, 1, scan, eu, ev, ne)
                ne, got = _take(order, Yc, i, yi, W, e - 1, run0 - 1, -1, scan, eu, ev, ne)
            # run [s, a) with x <= xi - g
            t = xi - g
            a = s
            b = e
            while a < b:
                mid = (a + b) >> 1
                if Xc[mid] <= t:
                    a = mid + 1
                else:
                    b = mid
            run1 = a - 1
            if run1 >= s:
                p = run1
                for _ in range(k):
                    ne, got = _take(order, Yc, i, yi, W, p, s - 1, -1, scan, eu, ev, ne)
                    if got < 0:
                        break
                    p = got - 1
                    if p < s:
                        break
                ln = run1 - s + 1
                if ln > k + 1:
                    for q in range(quant):
                        h = _mix(i * 1315423911 + c * 2654435761 + q * 40503 + 7)
                        p = run1 - k - h % (ln - k)
                        ne, got = _take(order, Yc, i, yi, W, p, s - 1, -1, scan, eu, ev, ne)
                ne, got = _take(order, Yc, i, yi, W, s, run1 + 1, 1, scan, eu, ev, ne)
            c += 1
    return eu[:ne].copy(), ev[:ne].copy()


@njit(cache=True, nogil=True)
def build_csr(n, eu, ev):  # pragma: no cover
    """Symmetric CSR of the undirected edges ``{eu[t], ev[t]}``, deduplicated."""
    deg = np.zeros(n + 1, np.int64)
    for t in range(eu.size):
        deg[eu[t] + 1] += 1
        deg[ev[t] + 1] += 1
    for v in range(n):
        deg[v + 1] += deg[v]
    raw = np.empty(deg[n], np.int32)
    csr_fill(eu, ev, np.int64(0), np.int64(eu.size), deg[:n].copy(), raw)
    indptr = np.zeros(n + 1, np.int64)
    mark = np.full(n, -1, np.int64)
    out = 0
    for v in range(n):
        mark[v] = v
        for q in range(deg[v], deg[v + 1]):
            w = raw[q]
            if mark[w] != v:
                mark[w] = v
                raw[out] = w
                out += 1
        indptr[v + 1] = out
    return indptr, raw[:out].copy()


@njit(cache=True, nogil=True)
def csr_count(eu, ev, t0, t1, cnt):  # pragma: no cover
    """``cnt[v]`` += the edges ``t0 <= t < t1`` that touch ``v`` (the first pass of :func:`build_csr` on a chunk)."""
    for t in range(t0, t1):
        cnt[eu[t]] += 1
        cnt[ev[t]] += 1


@njit(cache=True, nogil=True)
def csr_fill(eu, ev, t0, t1, fill, raw):  # pragma: no cover
    """The edges ``t0 <= t < t1`` into ``raw`` from the chunk's own positions ``fill`` (as :func:`build_csr`)."""
    for t in range(t0, t1):
        a = eu[t]
        b = ev[t]
        raw[fill[a]] = b
        fill[a] += 1
        raw[fill[b]] = a
        fill[b] += 1


@njit(cache=True, nogil=True)
def csr_dedup(raw, deg, v0, v1, mark, kept):  # pragma: no cover
    """Vertices ``v0 <= v < v1``: their neighbours ``raw[deg[v]:deg[v+1]]`` without repeats, first ones kept,
    moved to the front of that range; ``kept[v]`` their number.  ``mark`` (n) is -1 or below ``v0``."""
    for v in range(v0, v1):
        mark[v] = v
        o = deg[v]
        for q in range(deg[v], deg[v + 1]):
            w = raw[q]
            if mark[w] != v:
                mark[w] = v
                raw[o] = w
                o += 1
        kept[v] = o - deg[v]


@njit(cache=True, nogil=True)
def csr_pack(raw, deg, indptr):  # pragma: no cover
    """The kept neighbours of every vertex moved down to ``raw[indptr[v]:indptr[v+1]]``, in place (one pass in
    vertex order: ``indptr[v] <= deg[v]``, so nothing is overwritten before it is moved)."""
    for v in range(indptr.size - 1):
        a = deg[v]
        b = indptr[v]
        if a != b:
            for k in range(indptr[v + 1] - b):
                raw[b + k] = raw[a + k]


@njit(cache=True, nogil=True)
def add_edges(indptr, indices, eu, ev):  # pragma: no cover
    """The CSR graph with the undirected edges ``{eu[t], ev[t]}`` added (deduplicated)."""
    n = indptr.size - 1
    extra = np.zeros(n + 1, np.int64)
    for t in range(eu.size):
        if eu[t] != ev[t]:
            extra[eu[t] + 1] += 1
            extra[ev[t] + 1] += 1
    for v in range(n):
        extra[v + 1] += extra[v]
    new = np.empty(extra[n], np.int32)
    fill = extra[:n].copy()
    for t in range(eu.size):
        a = eu[t]
        b = ev[t]
        if a != b:
            new[fill[a]] = b
            fill[a] += 1
            new[fill[b]] = a
            fill[b] += 1
    out_ptr = np.zeros(n + 1, np.int64)
    out = np.empty(indices.size + new.size, np.int32)
    mark = np.full(n, -1, np.int64)
    o = 0
    for v in range(n):
        mark[v] = v
        for q in range(indptr[v], indptr[v + 1]):
            w = indices[q]
            mark[w] = v
            out[o] = w
            o += 1
        for q in range(extra[v], extra[v + 1]):
            w = new[q]
            if mark[w] != v:
                mark[w] = v
                out[o] = w
                o += 1
        out_ptr[v + 1] = o
    return out_ptr, out[:o].copy()


# ----------------------------------------------------------------------------
# greedy start
# ----------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def greedy_extend(indptr, indices, mate):  # pragma: no cover
    """Extend ``mate`` (in place) to a maximal matching by min-degree greedy.

    Repeatedly takes a free vertex of least free degree (degree-1 vertices
    first, which is always safe) and matches it with its free neighbour of
    least free degree.  Free degrees live in bucket lists, so the whole run
    is O(|E| + N).  Returns the number of pairs added.
    """
    n = mate.size
    deg = np.zeros(n, np.int64)
    maxd = 0
    for v in range(n):
        if mate[v] == -1:
            d = 0
            for e in range(indptr[v], indptr[v + 1]):
                if mate[indices[e]] == -1:
                    d += 1
            deg[v] = d
            if d > maxd:
                maxd = d
    head = np.full(maxd + 1, -1, np.int64)
    nxt = np.full(n, -1, np.int64)
    prv = np.full(n, -1, np.int64)
    for v in range(n - 1, -1, -1):
        if mate[v] == -1 and deg[v] > 0:
            d = deg[v]
            nxt[v] = head[d]
            if head[d] != -1:
                prv[head[d]] = v
            head[d] = v
    cur = 1
    added = 0
    while True:
        while cur <= maxd and head[cur] == -1:
            cur += 1
        if cur > maxd:
            break
        v = head[cur]
        best = -1
        bd = I64_MAX
        for e in range(indptr[v], indptr[v + 1]):
            u = indices[e]
            if mate[u] == -1 and deg[u] < bd:
                bd = deg[u]
                best = u
        for z in (v, best):  # unlink both
            d = deg[z]
            if prv[z] != -1:
                nxt[prv[z]] = nxt[z]
            else:
                head[d] = nxt[z]
            if nxt[z] != -1:
                prv[nxt[z]] = prv[z]
            nxt[z] = -1
            prv[z] = -1
        mate[v] = best
        mate[best] = v
        added += 1
        for z in (v, best):
            for e in range(indptr[z], indptr[z + 1]):
                u = indices[e]
                if mate[u] != -1:
                    continue
                d = deg[u]
                # move u from bucket d to d - 1 (bucket 0 is not kept)
                if prv[u] != -1:
                    nxt[prv[u]] = nxt[u]
                else:
                    head[d] = nxt[u]
                if nxt[u] != -1:
                    prv[nxt[u]] = prv[u]
                nxt[u] = -1
                prv[u] = -1
                deg[u] = d - 1
                if d - 1 > 0:
                    nxt[u] = head[d - 1]
                    if head[d - 1] != -1:
                        prv[head[d - 1]] = u
                    head[d - 1] = u
                    if d - 1 < cur:
                        cur = d - 1
    return added


# ----------------------------------------------------------------------------
# Edmonds' blossom algorithm (union-find over blossom bases)
# ----------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _find(fa, x):  # pragma: no cover
    r = x
    while fa[r] != r:
        r = fa[r]
    while fa[x] != r:
        nx = fa[x]
        fa[x] = r
        x = nx
    return r


@njit(cache=True, nogil=True)
def _lca(x, y, mate, pre, fa, vis, stamp):  # pragma: no cover
    """Base of the blossom closed by even-even edge (x, y) of one tree."""
    while x != -1 or y != -1:
        if x != -1:
            x = _find(fa, x)
            if vis[x] == stamp:
                return x
            vis[x] = stamp
            mx = mate[x]
            if mx == -1:
                x = -1
            else:
                x = pre[mx]
        t = x
        x = y
        y = t
    return -1


@njit(cache=True, nogil=True)
def _blossom(x, y, lb, mate, pre, fa, typ, queue, qt):  # pragma: no cover
    """Contract the path from x up to base lb into the blossom of lb.

    Odd vertices on the path become even and are queued; ``pre`` is re-aimed
    across the bridge so that augmenting paths can be read off by
    alternating ``pre`` and ``mate``.
    """
    while _find(fa, x) != lb:
        pre[x] = y
        y = mate[x]
        if typ[y] == 2:
            typ[y] = 1
            queue[qt] = y
            qt += 1
        if fa[x] == x:
            fa[x] = lb
        if fa[y] == y:
            fa[y] = lb
        x = pre[y]
    return qt


@njit(cache=True, nogil=True)
def _flip(u, mate, pre):  # pragma: no cover
    """Augment along u (odd, exposed), pre[u], mate[pre[u]], ... to the root."""
    while u != -1:
        v = pre[u]
        w = mate[v]
        mate[u] = v
        mate[v] = u
        u = w


@njit(cache=True, nogil=True)
def augment_roots(
    indptr, indices, mate, dead, roots, typ, pre, fa, vis, stamp, queue, touched, budget
):  # pragma: no cover
    """One search for an augmenting path from every root still exposed.

    A search is a BFS of the alternating tree from one exposed root with
    blossoms shrunk (bases kept in a union-find ``fa``).  It stops at the first
    exposed vertex reached and augments.  A failed search leaves a Hungarian
    tree: none of its vertices can lie on an augmenting path later, so they are
    marked ``dead`` and skipped from then on (each vertex dies once, so failed
    searches cost O(|E| alpha) in total).  Only touched vertices are reset.
    A search that labels more than ``budget`` vertices is abandoned (neither
    augmented nor dead); the forest phases take such roots.

    Returns the number of augmentations.
    """
    n_aug = 0
    for ri in range(roots.size):
        r = roots[ri]
        if mate[r] != -1 or dead[r]:
            continue
        if indptr[r] == indptr[r + 1]:
            dead[r] = 1
            continue
        nt = 0
        qh = 0
        qt = 0
        typ[r] = 1
        pre[r] = -1
        touched[nt] = r
        nt += 1
        queue[qt] = r
        qt += 1
        found = False
        gave_up = False
        while qh < qt and not found:
            if nt > budget:
                gave_up = True
                break
            x = queue[qh]
            qh += 1
            for e in range(indptr[x], indptr[x + 1]):
                y = indices[e]
                if dead[y] or typ[y] == 2:
                    continue
                if _find(fa, x) == _find(fa, y):
                    continue
                if typ[y] == 0:
                    typ[y] = 2
                    pre[y] = x
                    touched[nt] = y
                    nt += 1
                    if mate[y] == -1:
                        _flip(y, mate, pre)
                        found = True
                        break
                    z = mate[y]
                    typ[z] = 1
                    touched[nt] = z
                    nt += 1
                    queue[qt] = z
                    qt += 1
                else:
                    stamp[0] += 1
                    lb = _lca(x, y, mate, pre, fa, vis, stamp[0])
                    qt = _blossom(np.int64(x), np.int64(y), lb, mate, pre, fa, typ, queue, np.int64(qt))
                    qt = _blossom(np.int64(y), np.int64(x), lb, mate, pre, fa, typ, queue, np.int64(qt))
        for t in range(nt):
            v = touched[t]
            typ[v] = 0
            pre[v] = -1
            fa[v] = v
            if not found and not gave_up:
                dead[v] = 1
        if found:
            n_aug += 1
    return n_aug


@njit(cache=True, nogil=True)
def forest_phase(indptr, indices, mate, typ, pre, fa, vis, stamp, queue, root, frozen):  # pragma: no cover
    """Alternating forest grown from *all* exposed vertices at once.

    BFS over all trees together, blossoms shrunk.  When an edge joins even
    vertices of two different trees the path root - ... - root is augmented
    and both trees are frozen (ignored) for the rest of the phase, so one
    phase finds many vertex-disjoint augmenting paths in O(|E| alpha).

    ``typ`` must be all zero, ``fa[v] == v`` and ``frozen`` all zero on entry.
    Returns the number of augmentations.  When it is 0 the matching is
    maximum and ``typ`` holds its Gallai-Edmonds labels: 1 = even (D),
    2 = odd (A), 0 = unreached (C).
    """
    n = mate.size
    qt = 0
    for v in range(n):
        if mate[v] == -1:
            typ[v] = 1
            pre[v] = -1
            root[v] = v
            queue[qt] = v
            qt += 1
    qh = 0
    n_aug = 0
    while qh < qt:
        x = queue[qh]
        qh += 1
        rx = root[x]
        if frozen[rx]:
            continue
        for e in range(indptr[x], indptr[x + 1]):
            y = indices[e]
            ty = typ[y]
            if ty == 2:
                continue
            if ty == 0:
                typ[y] = 2
                pre[y] = x
                root[y] = rx
                z = mate[y]
                typ[z] = 1
                root[z] = rx
                queue[qt] = z
                qt += 1
                continue
            ry = root[y]
            if frozen[ry]:
                continue
            if ry != rx:
                # two trees meet: augment along root(x)..x - y..root(y)
                wx = mate[x]
                wy = mate[y]
                mate[x] = y
                mate[y] = x
                if wx != -1:
                    _flip(wx, mate, pre)
                if wy != -1:
                    _flip(wy, mate, pre)
                frozen[rx] = 1
                frozen[ry] = 1
                n_aug += 1
                break
            if _find(fa, x) == _find(fa, y):
                continue
            stamp[0] += 1
            lb = _lca(x, y, mate, pre, fa, vis, stamp[0])
            qt = _blossom(np.int64(x), np.int64(y), lb, mate, pre, fa, typ, queue, np.int64(qt))
            qt = _blossom(np.int64(y), np.int64(x), lb, mate, pre, fa, typ, queue, np.int64(qt))
    return n_aug


# ----------------------------------------------------------------------------
# components
# ----------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def sparse_components(indptr, indices, excluded):  # pragma: no cover
    """Component label (a representative vertex) of every vertex of G_c - U.

    ``excluded[v]`` marks U; their label is -1.
    """
    n = excluded.size
    fa = np.arange(n)
    for v in range(n):
        if excluded[v]:
            continue
        for e in range(indptr[v], indptr[v + 1]):
            u = indices[e]
            if u > v and not excluded[u]:
                a = _find(fa, v)
                b = _find(fa, u)
                if a != b:
                    fa[a] = b
    lab = np.empty(n, np.int64)
    for v in range(n):
        lab[v] = -1 if excluded[v] else _find(fa, v)
    return lab


@njit(cache=True, inline="always")
def _seg_remove(mx, mn, size, p):  # pragma: no cover
    i = p + size
    mx[i] = I64_MIN
    mn[i] = I64_MAX
    i >>= 1
    while i >= 1:
        a = mx[2 * i]
        b = mx[2 * i + 1]
        mx[i] = a if a > b else b
        a = mn[2 * i]
        b = mn[2 * i + 1]
        mn[i] = a if a < b else b
        i >>= 1


@njit(cache=True, nogil=True)
def _seg_find_ge(mx, size, lb, r, t):  # pragma: no cover
    """A leaf in [lb, r) whose value is >= t, or -1."""
    lb += size
    r += size
    node = -1
    while lb < r:
        if lb & 1:
            if mx[lb] >= t:
                node = lb
                break
            lb += 1
        if r & 1:
            r -= 1
            if mx[r] >= t:
                node = r
                break
        lb >>= 1
        r >>= 1
    if node == -1:
        return -1
    while node < size:
        node = 2 * node if mx[2 * node] >= t else 2 * node + 1
    return node - size


@njit(cache=True, nogil=True)
def _seg_find_le(mn, size, lb, r, t):  # pragma: no cover
    """A leaf in [lb, r) whose value is <= t, or -1."""
    lb += size
    r += size
    node = -1
    while lb < r:
        if lb & 1:
            if mn[lb] <= t:
                node = lb
                break
            lb += 1
        if r & 1:
            r -= 1
            if mn[r] <= t:
                node = r
                break
        lb >>= 1
        r >>= 1
    if node == -1:
        return -1
    while node < size:
        node = 2 * node if mn[2 * node] <= t else 2 * node + 1
    return node - size


@njit(cache=True, nogil=True)
def full_components(Xs, lo, hi, order, excluded_s, g, slab):  # pragma: no cover
    """Components of G - U on the full implicit compatibility graph.

    Points are given in y order: ``Xs[p]`` is the x of the p-th lowest point,
    ``order[p]`` its index, ``[lo[p], hi[p])`` the positions within the y
    window of it, ``excluded_s[p]`` marks U.  A segment tree over positions
    keeps max and min x of the points not yet reached; a BFS asks it for any
    unreached point in the window with ``x >= x_u + g`` or ``x <= x_u - g``
    and removes it at once, so every point is found once: O(N log N).

    ``slab`` (by point index, may be empty) gives a component label of a
    sparse graph; BFS tree edges whose ends have different labels are
    returned (as point indices) with the component of each.

    Returns (comp by position, component sizes, edges u, edges v).
    """
    n = Xs.size
    size = 1
    while size < max(n, 1):
        size <<= 1
    mx = np.full(2 * size, I64_MIN, np.int64)
    mn = np.full(2 * size, I64_MAX, np.int64)
    for p in range(n):
        if not excluded_s[p]:
            mx[size + p] = Xs[p]
            mn[size + p] = Xs[p]
    for i in range(size - 1, 0, -1):
        a = mx[2 * i]
        b = mx[2 * i + 1]
        mx[i] = a if a > b else b
        a = mn[2 * i]
        b = mn[2 * i + 1]
        mn[i] = a if a < b else b
    comp = np.full(n, -1, np.int64)
    csize = np.zeros(n, np.int64)
    queue = np.empty(n, np.int64)
    track = slab.size > 0
    eu = np.empty(n if track else 0, np.int64)
    ev = np.empty(n if track else 0, np.int64)
    ne = 0
    nc = 0
    for s in range(n):
        if excluded_s[s] or comp[s] != -1:
            continue
        c = nc
        nc += 1
        comp[s] = c
        _seg_remove(mx, mn, size, s)
        qh = 0
        qt = 1
        queue[0] = s
        while qh < qt:
            u = queue[qh]
            qh += 1
            xu = Xs[u]
            for side in range(2):
                while True:
                    if side == 0:
                        v = _seg_find_ge(mx, size, lo[u], hi[u], xu + g)
                    else:
                        v = _seg_find_le(mn, size, lo[u], hi[u], xu - g)
                    if v < 0:
                        break
                    comp[v] = c
                    _seg_remove(mx, mn, size, v)
                    queue[qt] = v
                    qt += 1
                    if track and slab[order[u]] != slab[order[v]]:
                        eu[ne] = order[u]
                        ev[ne] = order[v]
                        ne += 1
        csize[c] = qt
    return comp, csize[:nc].copy(), eu[:ne].copy(), ev[:ne].copy()
