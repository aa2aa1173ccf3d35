"""Numba kernels of the Chebyshev TSP engine (private).

Tour representation
-------------------
``tour[p]`` is the node at array position ``p`` and ``pos[v]`` the position of
node ``v``.  ``st[0]`` is an orientation bit: when it is 0 the successor of a
node is the next array element, when it is 1 the previous one.  Every change
of the tour is a *path reversal* (``_reverse_path``): the shorter of the path
and its complement is reversed physically (cost ``O(min(L, n - L))``), and if
the complement was reversed the orientation bit is toggled.  Each physical
reversal is appended to an operation log ``lg`` (``i, j, toggled``); replaying
the log backwards restores the array exactly, which is how rejected kicks are
undone.

State array ``st`` (int64): ``[0]`` orientation, ``[1]`` log length,
``[2]`` queue head, ``[3]`` queue count, ``[4]`` elements reversed and
``[5]`` reversals so far (statistics), ``[6]``, ``[7]`` LK breadth at
levels 1 and 2, ``[8]`` node whose improvement was interrupted (-1: none).

Local search
------------
Nodes wait in a FIFO queue (the "don't-look bits" are the complement of the
queue membership flags ``inq``).  For a node ``t1`` and both tour orientations
the engine tries

* a Lin-Kernighan move built from sequential 2-opt flips: ``t2 = succ(t1)``;
  at each level a neighbour ``t3`` of the current ``t2`` with positive partial
  gain is chosen, ``t4 = pred(t3)``, and the path ``t2 .. t4`` is reversed, so
  that ``succ(t1)`` becomes ``t4``.  Breadth ``st[6]`` / ``st[7]`` (default 5 / 3) at the first two levels
  (with backtracking), greedy after, depth at most ``maxdepth``; edges added
  are never removed again; the best closing prefix is kept.  Depth 1 is plain
  2-opt, depth 2-3 are the sequential 3-opt moves.
* an Or-opt move: segments of 1 to 3 nodes starting at ``t1`` are moved
  between two neighbouring tour nodes, in either orientation (the
  "or-2opt / or-3opt" segment insertion).

Improved nodes' endpoints are queued again.  A full run is ``O(n)`` queue
pops times ``O(m)`` candidates, each move costing one to three reversals.

Kicks
-----
``_kick_run`` performs double bridges ``A B C D -> A C B D`` that are local:
either segment-local (``|B|, |C| <= W`` positions next to a random node) or
neighbour-local (the three cut nodes are close in space: a random node and a
short random walk on the candidate lists).  Only the six endpoints are
queued, the tour is re-optimised around them with logging on, and the whole
log is undone if the tour got longer (equal is accepted).  A kick costs the
local search it triggers plus at most ``O(n / 2)`` for its reversals.
"""

from __future__ import annotations

import numpy as np

from coverplan.jit.compile import njit

# ---------------------------------------------------------------- basics


@njit(cache=True, nogil=True, inline="always")
def _dist(c, i, j):
    m = 0.0
    for k in range(c.shape[1]):
        v = abs(c[i, k] - c[j, k])
        if v > m:
            m = v
    return m


@njit(cache=True, nogil=True)
def _tour_length(c, order):
    n = order.shape[0]
    if n < 2:
        return 0.0
    s = 0.0
    for i in range(n - 1):
        s += _dist(c, order[i], order[i + 1])
    s += _dist(c, order[n - 1], order[0])
    return s


@njit(cache=True, nogil=True, inline="always")
def _succ(tour, pos, st, a):
    n = tour.shape[0]
    p = pos[a]
    if st[0] == 0:
        p += 1
        if p == n:
            p = 0
    else:
        p -= 1
        if p < 0:
            p = n - 1
    return tour[p]


@njit(cache=True, nogil=True, inline="always")
def _pred(tour, pos, st, a):
    n = tour.shape[0]
    p = pos[a]
    if st[0] == 0:
        p -= 1
        if p < 0:
            p = n - 1
    else:
        p += 1
        if p == n:
            p = 0
    return tour[p]


@njit(cache=True, nogil=True, inline="always")
def _between(tour, pos, st, a, b, c):
    """True if ``b`` lies on the path ``a -> c`` (following succ), ends included."""
    n = tour.shape[0]
    pa = pos[a]
    pb = pos[b]
    pc = pos[c]
    if st[0] == 0:
        x = pb - pa
        y = pc - pa
    else:
        x = pa - pb
        y = pa - pc
    if x < 0:
        x += n
    if y < 0:
        y += n
    return x <= y


@njit(cache=True, nogil=True)
def _reverse_phys(tour, pos, i, j):
    """Reverse array positions ``i, i+1, ..., j`` (cyclically)."""
    n = tour.shape[0]
    ln = j - i
    if ln < 0:
        ln += n
    ln += 1
    for _ in range(ln // 2):
        a = tour[i]
        b = tour[j]
        tour[i] = b
        pos[b] = i
        tour[j] = a
        pos[a] = j
        i += 1
        if i == n:
            i = 0
        j -= 1
        if j < 0:
            j = n - 1


@njit(cache=True, nogil=True)
def _reverse_path(tour, pos, st, lg, a, b):
    """Reverse the path ``a -> b`` (following succ) and log the physical operation."""
    n = tour.shape[0]
    pa = pos[a]
    pb = pos[b]
    if st[0] == 0:
        i = pa
        j = pb
    else:
        i = pb
        j = pa
    ln = j - i
    if ln < 0:
        ln += n
    ln += 1
    tog = 0
    if 2 * ln > n:
        # reverse the complement (positions j+1 .. i-1) and flip the orientation
        tog = 1
        i2 = j + 1
        if i2 == n:
            i2 = 0
        j2 = i - 1
        if j2 < 0:
            j2 = n - 1
        i = i2
        j = j2
        ln = n - ln
        st[0] ^= 1
    if ln > 1:
        _reverse_phys(tour, pos, i, j)
    st[4] += ln
    st[5] += 1
    k = st[1]
    if k < lg.shape[0]:
        lg[k, 0] = i
        lg[k, 1] = j
        lg[k, 2] = ln * 2 + tog
        st[1] = k + 1


@njit(cache=True, nogil=True)
def _undo_to(tour, pos, st, lg, mark):
    """Undo logged operations until the log has length ``mark``."""
    k = st[1]
    while k > mark:
        k -= 1
        ln = lg[k, 2] >> 1
        if ln > 1:
            _reverse_phys(tour, pos, lg[k, 0], lg[k, 1])
        if lg[k, 2] & 1:
            st[0] ^= 1
    st[1] = k


@njit(cache=True, nogil=True, inline="always")
def _push(q, inq, st, x):
    if inq[x] == 0:
        n = q.shape[0]
        p = st[2] + st[3]
        if p >= n:
            p -= n
        q[p] = x
        st[3] += 1
        inq[x] = 1


@njit(cache=True, nogil=True, inline="always")
def _pop(q, inq, st):
    n = q.shape[0]
    x = q[st[2]]
    st[2] += 1
    if st[2] == n:
        st[2] = 0
    st[3] -= 1
    inq[x] = 0
    return x


@njit(cache=True, nogil=True, inline="always")
def _rand(rng):
    """xorshift64*; returns a uint64."""
    x = rng[0]
    x ^= x >> np.uint64(12)
    x ^= x << np.uint64(25)
    x ^= x >> np.uint64(27)
    rng[0] = x
    return x * np.uint64(2685821657736338717)


@njit(cache=True, nogil=True, inline="always")
def _randint(rng, m):
    return np.int64((_rand(rng) >> np.uint64(11)) % np.uint64(m))


# ---------------------------------------------------------------- moves


@njit(cache=True, nogil=True)
def _is_added(tt, k, u, v):
    """Is {u, v} one of the edges added at levels < k: (tt[2i+1], tt[2i+2])."""
    for i in range(k):
        a = tt[2 * i + 1]
        b = tt[2 * i + 2]
        if (a == u and b == v) or (a == v and b == u):
            return True
    return False


@njit(cache=True, nogil=True, inline="always")
def _fixed(fx, u, v):
    """Is {u, v} the edge ``fx[0], fx[1]`` that no move may remove (-1: none)."""
    return (u == fx[0] and v == fx[1]) or (u == fx[1] and v == fx[0])


@njit(cache=True, nogil=True, inline="always")
def _vmap(q, fi, fl, k, n):
    """Map a position through the virtual reversals ``0 .. k-1`` (forward)."""
    for t in range(k):
        o = q - fi[t]
        if o < 0:
            o += n
        if o < fl[t]:
            q = fi[t] + fl[t] - 1 - o
            if q >= n:
                q -= n
    return q


@njit(cache=True, nogil=True, inline="always")
def _vunmap(q, fi, fl, k, n):
    """Inverse of :func:`_vmap` (each reversal is an involution)."""
    for t in range(k - 1, -1, -1):
        o = q - fi[t]
        if o < 0:
            o += n
        if o < fl[t]:
            q = fi[t] + fl[t] - 1 - o
            if q >= n:
                q -= n
    return q


@njit(cache=True, nogil=True, inline="always")
def _vpos(tour, pos, st, fi, fl, k, x):
    n = tour.shape[0]
    q = pos[x] if st[0] == 0 else n - 1 - pos[x]
    return _vmap(q, fi, fl, k, n)


@njit(cache=True, nogil=True, inline="always")
def _vnode(tour, pos, st, fi, fl, k, q):
    n = tour.shape[0]
    if q >= n:
        q -= n
    elif q < 0:
        q += n
    q0 = _vunmap(q, fi, fl, k, n)
    return tour[q0] if st[0] == 0 else tour[n - 1 - q0]


@njit(cache=True, nogil=True)
def _lk_node(c, cand, tour, pos, st, lg, t1, maxdepth, eps, tt, gk, wk, fx):
    """Lin-Kernighan move from ``t1`` with ``t2 = succ(t1)``.

    The search runs on a *virtual* tour: the reversals of the levels explored
    are kept as position intervals (``wk[2]`` starts, ``wk[3]`` lengths) and
    successor queries are mapped through them in ``O(depth)``, so nothing is
    moved in memory until an improving prefix is committed.

    Returns the gain (> eps) if an improving move was applied, else 0.0 with
    the tour unchanged.  On success ``tt[0 : 2 * depth + 2]`` holds the
    touched nodes and the number of levels is returned in ``wk[1, maxdepth]``.
    """
    n = tour.shape[0]
    m = cand.shape[1]
    ci = wk[0]
    nt = wk[1]
    fi = wk[2]
    fl = wk[3]
    t2 = _succ(tour, pos, st, t1)
    if _fixed(fx, t1, t2):
        return 0.0
    tt[0] = t1
    tt[1] = t2
    gk[0] = _dist(c, t1, t2)
    ci[0] = 0
    nt[0] = 0
    k = np.int64(0)
    best_gain = eps
    best_k = -1
    while True:
        t2k = tt[2 * k + 1]
        q2k = _vpos(tour, pos, st, fi, fl, k, t2k)
        s2k = _vnode(tour, pos, st, fi, fl, k, q2k + 1)
        breadth = st[6] if k == 0 else (st[7] if k == 1 else 1)
        if best_k >= 0:
            breadth = 1
        sel3 = -1
        sel4 = -1
        selg = 0.0
        if breadth == 1:
            # greedy: the candidate maximising d(t3, t4) - d(t2k, t3)
            if nt[k] == 0:
                bestv = -1e300
                for ii in range(m):
                    t3 = cand[t2k, ii]
                    if t3 < 0:
                        break
                    g1 = gk[k] - _dist(c, t2k, t3)
                    if g1 <= eps:
                        break
                    if t3 == t1 or t3 == s2k:
                        continue
                    t4 = _vnode(tour, pos, st, fi, fl, k, _vpos(tour, pos, st, fi, fl, k, t3) - 1)
                    if _is_added(tt, k, t3, t4) or _fixed(fx, t3, t4):
                        continue
                    v = g1 + _dist(c, t3, t4)
                    if v > bestv:
                        bestv = v
                        sel3 = t3
                        sel4 = t4
                        selg = v
                nt[k] = 1
        else:
            while ci[k] < m and nt[k] < breadth:
                t3 = cand[t2k, ci[k]]
                ci[k] += 1
                if t3 < 0:
                    ci[k] = m
                    break
                g1 = gk[k] - _dist(c, t2k, t3)
                if g1 <= eps:
                    ci[k] = m
                    break
                if t3 == t1 or t3 == s2k:
                    continue
                t4 = _vnode(tour, pos, st, fi, fl, k, _vpos(tour, pos, st, fi, fl, k, t3) - 1)
                if _is_added(tt, k, t3, t4) or _fixed(fx, t3, t4):
                    continue
                nt[k] += 1
                sel3 = t3
                sel4 = t4
                selg = g1 + _dist(c, t3, t4)
                break
        if sel3 >= 0:
            t3 = sel3
            t4 = sel4
            close = selg - _dist(c, t4, t1)
            # virtual reversal of the path t2k .. t4
            q4 = _vpos(tour, pos, st, fi, fl, k, t4)
            ln = q4 - q2k
            if ln < 0:
                ln += n
            fi[k] = q2k
            fl[k] = ln + 1
            tt[2 * k + 2] = t3
            tt[2 * k + 3] = t4
            gk[k + 1] = selg
            k += 1
            if close > best_gain:
                best_gain = close
                best_k = k
            if k < maxdepth:
                ci[k] = 0
                nt[k] = 0
                continue
        # path terminated at level k (or depth limit reached)
        if best_k >= 0:
            for lv in range(best_k):
                _reverse_path(tour, pos, st, lg, tt[2 * lv + 1], tt[2 * lv + 3])
            nt[maxdepth] = best_k
            return best_gain
        if k == 0:
            return 0.0
        k -= 1


@njit(cache=True, nogil=True)
def _or_node(c, cand, tour, pos, st, lg, a, eps, tt, fx):
    """Or-opt from ``a``: move segment ``a .. e`` (1-3 nodes, following succ).

    Returns the gain if a move was applied (touched nodes in ``tt[0:6]``),
    else 0.0.
    """
    n = tour.shape[0]
    m = cand.shape[1]
    e = a
    for ln in range(1, 4):
        if ln > 1:
            e = _succ(tour, pos, st, e)
        p = _pred(tour, pos, st, a)
        nx = _succ(tour, pos, st, e)
        if ln + 3 > n or nx == p or e == p:
            break
        if _fixed(fx, p, a) or _fixed(fx, e, nx):
            continue
        grem = _dist(c, p, a) + _dist(c, e, nx) - _dist(c, p, nx)
        if grem <= eps:
            continue
        for side in range(2):
            end = a if side == 0 else e
            other = e if side == 0 else a
            for ii in range(m):
                u = cand[end, ii]
                if u < 0:
                    break
                du = _dist(c, end, u)
                if du >= grem - eps:
                    break
                if _between(tour, pos, st, a, u, e):
                    continue
                for w in range(2):
                    if w == 0:
                        v = _succ(tour, pos, st, u)
                    else:
                        v = _pred(tour, pos, st, u)
                    if _between(tour, pos, st, a, v, e) or _fixed(fx, u, v):
                        continue
                    g = grem + _dist(c, u, v) - du - _dist(c, other, v)
                    if g > eps:
                        # oriented edge U -> V, and which segment end goes next to U
                        if w == 0:
                            uu = u
                            vv = v
                            at_u = end
                        else:
                            uu = v
                            vv = u
                            at_u = other
                        tt[0] = p
                        tt[1] = nx
                        tt[2] = a
                        tt[3] = e
                        tt[4] = uu
                        tt[5] = vv
                        _reverse_path(tour, pos, st, lg, a, uu)
                        _reverse_path(tour, pos, st, lg, uu, nx)
                        # now uu -> e .. a -> vv
                        if at_u == a and a != e:
                            _reverse_path(tour, pos, st, lg, e, a)
                        return g
    return 0.0


@njit(cache=True, nogil=True)
def _ls_run(c, cand, tour, pos, st, lg, q, inq, budget, keep_log, maxdepth, eps, tt, gk, wk, fx):
    """Process queued nodes until the queue is empty or ``budget`` work units
    are spent (one unit per queue pop, per improving move and per 1024
    elements moved by reversals; a node interrupted while still improving is
    kept in ``st[8]`` and resumed first by the next call, so the sequence of
    moves does not depend on how the work is chunked).  Returns the total gain."""
    total = 0.0
    limit = lg.shape[0] - 4 * (maxdepth + 8)
    while budget > 0:
        if st[8] >= 0:  # resume the node interrupted by the previous call
            a = st[8]
            st[8] = -1
        else:
            if st[3] == 0 or (keep_log and st[1] > limit):
                break
            a = _pop(q, inq, st)
            budget -= 1
        improved = True
        while improved:
            if budget <= 0:
                st[8] = a  # resumed first next time: chunking does not change the result
                break
            improved = False
            w0 = st[4]
            for _o in range(2):
                g = _lk_node(c, cand, tour, pos, st, lg, a, maxdepth, eps, tt, gk, wk, fx)
                if g > 0.0:
                    total += g
                    for i in range(2 * wk[1, maxdepth] + 2):
                        _push(q, inq, st, tt[i])
                    improved = True
                    break
                g = _or_node(c, cand, tour, pos, st, lg, a, eps, tt, fx)
                if g > 0.0:
                    total += g
                    for i in range(6):
                        _push(q, inq, st, tt[i])
                    improved = True
                    break
                st[0] ^= 1  # try the other orientation
            if improved:
                budget -= 1 + (st[4] - w0) // 1024
            if not keep_log:
                st[1] = 0
    return total


@njit(cache=True, nogil=True)
def _clear_queue(q, inq, st):
    while st[3] > 0:
        _pop(q, inq, st)


@njit(cache=True, nogil=True)
def _kick_run(c, cand, tour, pos, st, lg, q, inq, nkicks, window, mode, maxdepth, eps, tt, gk, wk, rng, out, fx):
    """Perform ``nkicks`` double-bridge kicks (``A B C D -> A C B D``).

    ``mode`` 0: segment-local (``|B|, |C| <= window`` positions after a random
    node); 1: neighbour kick (the three cut nodes are a random node and two
    steps of a random walk on the candidate lists, so the new edges are short
    while the segments may be long); 2: either, at random.  Each kick queues
    its six endpoints, re-optimises locally with the log on and is undone if
    the tour got longer.

    ``out[0]`` accumulates the tour length change (<= 0), ``out[1]`` the
    number of strictly improving kicks, ``out[2]`` the number of kicks since
    the last strict improvement.
    """
    n = tour.shape[0]
    fl = wk[3]
    w = window
    if 2 * w + 3 > n:
        w = (n - 3) // 2
    if w < 1:
        return
    m = cand.shape[1]
    for _ in range(nkicks):
        st[1] = 0
        a2 = tour[_randint(rng, n)]
        if mode == 1 or (mode == 2 and _randint(rng, 2) == 1):
            # neighbour kick: three cut nodes close in space (candidate walk)
            x2 = cand[a2, _randint(rng, min(m, 5))]
            x3 = cand[x2, _randint(rng, min(m, 5))]
            if x2 < 0 or x3 < 0 or x3 == a2 or x2 == a2 or x2 == x3:
                continue
            o2 = _vpos(tour, pos, st, fl, fl, 0, x2) - _vpos(tour, pos, st, fl, fl, 0, a2)
            o3 = _vpos(tour, pos, st, fl, fl, 0, x3) - _vpos(tour, pos, st, fl, fl, 0, a2)
            if o2 < 0:
                o2 += n
            if o3 < 0:
                o3 += n
            if o2 > o3:
                tmp = x2
                x2 = x3
                x3 = tmp
                tmp = o2
                o2 = o3
                o3 = tmp
            if o3 >= n - 1:
                continue
            b1 = _succ(tour, pos, st, a2)
            b2 = x2
            c1 = _succ(tour, pos, st, x2)
            c2 = x3
            d1 = _succ(tour, pos, st, x3)
        else:
            l1 = 1 + _randint(rng, w)
            l2 = 1 + _randint(rng, w)
            b1 = _succ(tour, pos, st, a2)
            b2 = b1
            for _i in range(l1 - 1):
                b2 = _succ(tour, pos, st, b2)
            c1 = _succ(tour, pos, st, b2)
            c2 = c1
            for _i in range(l2 - 1):
                c2 = _succ(tour, pos, st, c2)
            d1 = _succ(tour, pos, st, c2)
        if _fixed(fx, a2, b1) or _fixed(fx, b2, c1) or _fixed(fx, c2, d1):
            continue
        delta = (
            _dist(c, a2, c1)
            + _dist(c, c2, b1)
            + _dist(c, b2, d1)
            - _dist(c, a2, b1)
            - _dist(c, b2, c1)
            - _dist(c, c2, d1)
        )
        _reverse_path(tour, pos, st, lg, b1, c2)
        _reverse_path(tour, pos, st, lg, c2, c1)
        _reverse_path(tour, pos, st, lg, b2, b1)
        _push(q, inq, st, a2)
        _push(q, inq, st, b1)
        _push(q, inq, st, b2)
        _push(q, inq, st, c1)
        _push(q, inq, st, c2)
        _push(q, inq, st, d1)
        g = _ls_run(
            c, cand, tour, pos, st, lg, q, inq, np.int64(1 << 40), np.bool_(True), maxdepth, eps, tt, gk, wk, fx
        )
        _clear_queue(q, inq, st)
        tot = delta - g
        if tot > eps:
            _undo_to(tour, pos, st, lg, 0)
            out[2] += 1.0
        else:
            out[0] += tot
            if tot < -eps:
                out[1] += 1.0
                out[2] = 0.0
            else:
                out[2] += 1.0
    st[1] = 0


# ---------------------------------------------------------------- construction


@njit(cache=True, nogil=True)
def _find(parent, x):
    r = x
    while parent[r] != r:
        r = parent[r]
    while parent[x] != r:
        nx = parent[x]
        parent[x] = r
        x = nx
    return r


@njit(cache=True, nogil=True)
def _greedy_add(ei, ej, order, deg, adj, parent):
    """Greedy matching step: add edges ``(ei[k], ej[k])`` for ``k`` in ``order``
    when both ends have degree < 2 and lie in different fragments.
    Returns the number of edges added."""
    added = 0
    for t in range(order.shape[0]):
        k = order[t]
        i = ei[k]
        j = ej[k]
        if i == j or deg[i] >= 2 or deg[j] >= 2:
            continue
        ri = _find(parent, i)
        rj = _find(parent, j)
        if ri == rj:
            continue
        parent[ri] = rj
        adj[i, deg[i]] = j
        deg[i] += 1
        adj[j, deg[j]] = i
        deg[j] += 1
        added += 1
    return added


@njit(cache=True, nogil=True)
def _adj_to_tour(adj, deg):
    """Walk a Hamiltonian cycle given as adjacency (every degree 2)."""
    n = adj.shape[0]
    order = np.empty(n, np.int64)
    prev = -1
    cur = 0
    for i in range(n):
        order[i] = cur
        a = adj[cur, 0]
        b = adj[cur, 1]
        nxt = a if a != prev else b
        if a == b:  # n == 2 style double edge
            nxt = a
        prev = cur
        cur = nxt
    return order


@njit(cache=True, nogil=True)
def _held_karp(c):
    """Exact closed tour for tiny n (<= 15) by dynamic programming over subsets."""
    n = c.shape[0]
    m = n - 1
    full = 1 << m
    dp = np.full((full, m), np.inf)
    par = np.full((full, m), -1, np.int64)
    for j in range(m):
        dp[1 << j, j] = _dist(c, n - 1, j)
    for s in range(1, full):
        for j in range(m):
            if not (s >> j) & 1:
                continue
            v = dp[s, j]
            if v == np.inf:
                continue
            for k in range(m):
                if (s >> k) & 1:
                    continue
                t = s | (1 << k)
                w = v + _dist(c, j, k)
                if w < dp[t, k]:
                    dp[t, k] = w
                    par[t, k] = j
    best = np.inf
    bj = 0
    for j in range(m):
        w = dp[full - 1, j] + _dist(c, j, n - 1)
        if w < best:
            best = w
            bj = j
    order = np.empty(n, np.int64)
    order[0] = n - 1
    s = full - 1
    j = bj
    for i in range(n - 1, 0, -1):
        order[i] = j
        pj = par[s, j]
        s ^= 1 << j
        j = pj
    return order


@njit(cache=True, nogil=True)
def _cand_pick(c, rows, idx, k, pairs, near, quad):
    """Scan kNN pools ``idx[r]`` (sorted by distance; may contain the row's
    own id and the out-of-range id ``n``) of nodes ``rows[r]``: the first ``k``
    others go to ``near``, and each empty quadrant slot ``quad[i, 4*p + q]``
    (quadrant ``q`` of coordinate pair ``p``) takes the first pool member in
    it.  Slots already filled are kept, so a second pass with a larger pool
    only completes them."""
    n = c.shape[0]
    kp = idx.shape[1]
    npairs = pairs.shape[0]
    for r in range(rows.shape[0]):
        i = rows[r]
        cnt = 0
        for t in range(kp):
            j = idx[r, t]
            if j == i or j >= n or j < 0:
                continue
            if cnt < k:
                near[i, cnt] = j
                cnt += 1
            for p in range(npairs):
                dx = c[j, pairs[p, 0]] - c[i, pairs[p, 0]]
                dy = c[j, pairs[p, 1]] - c[i, pairs[p, 1]]
                if dx >= 0 and dy > 0:
                    qd = 0
                elif dx < 0 and dy >= 0:
                    qd = 1
                elif dx <= 0 and dy < 0:
                    qd = 2
                elif dx > 0 and dy <= 0:
                    qd = 3
                else:
                    qd = 0  # equal in this plane
                sl = p * 4 + qd
                if quad[i, sl] < 0:
                    quad[i, sl] = j


@njit(cache=True, nogil=True)
def _cand_merge(c, near, quad, out, r0, r1):
    """Union of ``near`` and ``quad`` rows ``r0 .. r1 - 1``, deduplicated,
    sorted by (distance, id), written to ``out`` (padded with -1).  Returns the
    largest row size."""
    w = near.shape[1] + quad.shape[1]
    buf = np.empty(w, np.int64)
    bd = np.empty(w, np.float64)
    mx = 0
    for i in range(r0, r1):
        cnt = 0
        for s in range(w):
            j = near[i, s] if s < near.shape[1] else quad[i, s - near.shape[1]]
            if j < 0:
                continue
            dup = False
            for t in range(cnt):
                if buf[t] == j:
                    dup = True
                    break
            if dup:
                continue
            dj = _dist(c, i, j)
            # insertion into sorted position
            t = cnt
            while t > 0 and (bd[t - 1] > dj or (bd[t - 1] == dj and buf[t - 1] > j)):
                buf[t] = buf[t - 1]
                bd[t] = bd[t - 1]
                t -= 1
            buf[t] = j
            bd[t] = dj
            cnt += 1
        for t in range(out.shape[1]):
            out[i, t] = buf[t] if t < cnt else -1
        if cnt > mx:
            mx = cnt
    return mx


# ---------------------------------------------------------------- tour segments


@njit(cache=True, nogil=True)
def _sub_instance(c, cand, nodes, seg_id, k, local, sc, scand):
    """The sub-instance of segment ``k`` with nodes ``nodes`` (global ids in
    path order): coordinates ``sc[i] = c[nodes[i]]`` and candidate lists
    ``scand`` in local ids, keeping of each list (in its order) the members of
    the same segment (``seg_id[v] == k``, local id ``local[v]``); padded with -1."""
    m = cand.shape[1]
    d = c.shape[1]
    for i in range(nodes.shape[0]):
        g = nodes[i]
        for t in range(d):
            sc[i, t] = c[g, t]
        cnt = 0
        for t in range(m):
            j = cand[g, t]
            if j < 0:
                break
            if seg_id[j] == k:
                scand[i, cnt] = local[j]
                cnt += 1
        for t in range(cnt, m):
            scand[i, t] = -1
