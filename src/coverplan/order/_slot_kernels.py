"""The compiled kernels of the slot stage (private; :mod:`coverplan.order.slots` is their face).

Runs
----
A *run* is one slot, or two slots drilled side by side by neighbouring
heads, as rows of hits.  Its lanes are segments of one flat array ``hits`` of
point indices: lane ``a`` (``a_start``, ``a_len``, ``a_rev``: read reversed)
and, for a pair, lane ``b``.  Row ``i`` of a run placed at head ``c`` has
hit ``i`` of lane ``a`` on head ``c`` and hit ``i`` of lane ``b`` on head
``c + 1`` (a lane shorter than the run leaves its head idle at the end);
drilled in direction ``d = 1`` the rows come last to first.

The tour
--------
The plan of the other points is a closed tour of *elements*: its steps
``0 .. T-1`` and the runs ``T + j`` inserted so far, linked in a circle
(``nxt``, ``prv``; ``ends = [head, tail]`` the first and last element of the
plan).  A base step's pose is its row of positions; a run's are its first
and last rows (``run_in``, ``run_out``).  Passes never decrease along the
tour from head to tail.

Where a run goes
----------------
Cheapest insertion on neighbours: a uniform grid per head over the poses of
the elements of the run's pass (a base step once, a run at both ends) gives
the elements nearest to each end of the run on that head (Chebyshev
distance, rings of cells searched outwards and at most :data:`MAX_RINGS`
of them); the gaps before and after each such element are priced exactly
(the first and last rows with the idle heads placed by the machine's routine
from the element before) for every head and both directions, and the run
goes into the cheapest.  A gap beside an element of the run's own pass always
keeps the passes in order.  O(K^2 * neighbours) a run, O(K) to add it to the
grids.
"""

from __future__ import annotations

import numpy as np

from coverplan.jit.compile import njit
from coverplan.machine import row_feasible_q
from coverplan.order.idle import _cheb, _place_idle

#: Rings of grid cells searched around a query point at most (the grid holds about one entry a cell).
MAX_RINGS = 8
#: Rings searched by the quick rule (past them: after the pass's last run).
QUICK_RINGS = 2
#: Entries of the grid kept as a query's nearest at most.
MAX_NEAR = 16


# ---------------------------------------------------------------------------
# side by side
# ---------------------------------------------------------------------------


@njit(cache=True, nogil=True)
def _lane_hit(hits, start, length, rev, i):
    """Point index of hit ``i`` of a lane."""
    return hits[start + (length - 1 - i if rev else i)]


@njit(cache=True, nogil=True)
def _beside(q, hits, a0, alen, arev, b0, blen, brev, sep2, window_q):
    """Hit i of lane a (left head) and hit i of lane b (its right neighbour) form a feasible step, for every i."""
    row = np.empty(2, dtype=np.int64)
    m = min(alen, blen)
    for i in range(m):
        row[0] = _lane_hit(hits, a0, alen, arev, i)
        row[1] = _lane_hit(hits, b0, blen, brev, i)
        if not row_feasible_q(row, q, sep2, window_q, False):
            return False
    return True


@njit(cache=True, nogil=True)
def _pair_greedy(order, lo, hi, cand_ptr, cand, q, hits, start, length, mid_y, sep2, window_q, mate, out):
    """Greedy pairs of slots drilled side by side, for the slots ``order[lo:hi]`` (longest first).

    ``cand_ptr``/``cand``: each slot's candidate partners (CSR).  ``mate[i]``
    is set to the partner of each slot paired (-1: none); ``out[i]`` for the
    slot that records the pair: ``[left slot, right slot, left reversed,
    right reversed]``.  The partner is the feasible candidate of the longest
    common length, then the nearest in y, then the lowest index; for each the
    first of (i left, j left) and of the four directions that is feasible.
    """
    for oi in range(lo, hi):
        i = order[oi]
        if mate[i] >= 0:
            continue
        best_j = -1
        best_len = 0
        best_dy = 0.0
        bl = -1
        br = -1
        blr = False
        brr = False
        for ci in range(cand_ptr[i], cand_ptr[i + 1]):
            j = cand[ci]
            if j == i or mate[j] >= 0:
                continue
            common = min(length[i], length[j])
            dy = abs(mid_y[j] - mid_y[i])
            if best_j >= 0 and (
                common < best_len or (common == best_len and (dy > best_dy or (dy == best_dy and j > best_j)))
            ):
                continue
            found = False
            fl = -1
            fr = -1
            flr = False
            frr = False
            for side in range(2):
                a = i if side == 0 else j
                b = j if side == 0 else i
                for combo in range(4):
                    ra = combo >= 2
                    rb = combo % 2 == 1
                    if _beside(q, hits, start[a], length[a], ra, start[b], length[b], rb, sep2, window_q):
                        found = True
                        fl = a
                        fr = b
                        flr = ra
                        frr = rb
                        break
                if found:
                    break
            if found:
                best_j = j
                best_len = common
                best_dy = dy
                bl = fl
                br = fr
                blr = flr
                brr = frr
        if best_j >= 0:
            mate[i] = best_j
            mate[best_j] = i
            out[i, 0] = bl
            out[i, 1] = br
            out[i, 2] = 1 if blr else 0
            out[i, 3] = 1 if brr else 0


# ---------------------------------------------------------------------------
# rows of a run
# ---------------------------------------------------------------------------


@njit(cache=True, nogil=True)
def _run_row(out, busy, xy, hits, runs, j, c, i):
    """Write row ``i`` (in the run's own order) of run ``j`` placed at head ``c`` into ``out`` / ``busy``.

    ``runs[j] = [lanes, a_start, a_len, a_rev, b_start, b_len, b_rev, n_rows, pass]``.
    Only the busy heads' entries of ``out`` are written.
    """
    k = busy.shape[0]
    for r in range(k):
        busy[r] = False
    if i < runs[j, 2]:
        p = _lane_hit(hits, runs[j, 1], runs[j, 2], runs[j, 3] != 0, i)
        busy[c] = True
        out[2 * c] = xy[p, 0]
        out[2 * c + 1] = xy[p, 1]
    if runs[j, 0] == 2 and i < runs[j, 5]:
        p = _lane_hit(hits, runs[j, 4], runs[j, 5], runs[j, 6] != 0, i)
        busy[c + 1] = True
        out[2 * c + 2] = xy[p, 0]
        out[2 * c + 3] = xy[p, 1]


@njit(cache=True, nogil=True)
def _run_point(hits, runs, j, lane, i):
    """Point index of row ``i`` of lane ``lane`` of run ``j`` (-1 past its end)."""
    if lane == 0:
        return _lane_hit(hits, runs[j, 1], runs[j, 2], runs[j, 3] != 0, i) if i < runs[j, 2] else -1
    if runs[j, 0] == 2 and i < runs[j, 5]:
        return _lane_hit(hits, runs[j, 4], runs[j, 5], runs[j, 6] != 0, i)
    return -1


@njit(cache=True, nogil=True)
def _row_at(out, busy, desired, prev, xy, hits, runs, j, c, i, d, sep, window):
    """Row ``i`` of run ``j`` at head ``c`` drilled in direction ``d`` into ``out``, its idle heads placed from the
    row before, ``prev``; a lane that starts later (drilled reversed, the shorter lane of a pair starts past the
    first rows) has its head wait where that lane starts."""
    out[:] = prev
    desired[:] = prev
    _run_row(out, busy, xy, hits, runs, j, c, i)
    if d == 1:
        for lane in range(runs[j, 0]):
            length = runs[j, 2] if lane == 0 else runs[j, 5]
            if i >= length:
                p = _run_point(hits, runs, j, lane, length - 1)
                desired[2 * (c + lane)] = xy[p, 0]
                desired[2 * (c + lane) + 1] = xy[p, 1]
    _place_idle(out, busy, desired, sep, window)


@njit(cache=True, nogil=True)
def _ends(first, last, busy, desired, xy, hits, runs, j, c, d, before, sep, window):
    """The first and last rows of run ``j`` at head ``c`` in direction ``d``, idle heads placed from ``before``."""
    n = runs[j, 7]
    _row_at(first, busy, desired, before, xy, hits, runs, j, c, n - 1 if d == 1 else 0, d, sep, window)
    _row_at(last, busy, desired, first, xy, hits, runs, j, c, 0 if d == 1 else n - 1, d, sep, window)


# ---------------------------------------------------------------------------
# the grid of the elements' poses, one a head
# ---------------------------------------------------------------------------


@njit(cache=True, nogil=True)
def _pose(e, which, t_base, base, run_in, run_out):
    """The pose (2K,) of element ``e``: a base step's row, or a run's first (which 0) or last (1) row."""
    if e < t_base:
        return base[e]
    return run_in[e - t_base] if which == 0 else run_out[e - t_base]


@njit(cache=True, nogil=True)
def _cell(x, y, geo, gx, gy):
    """The cell index of ``(x, y)`` in a grid of ``geo = [x0, y0, cell side]`` and ``gx`` x ``gy`` cells (clamped)."""
    ix = int((x - geo[0]) / geo[2]) if x > geo[0] else 0
    iy = int((y - geo[1]) / geo[2]) if y > geo[1] else 0
    return min(ix, gx - 1) * gy + min(iy, gy - 1)


@njit(cache=True, nogil=True)
def _grid_put(first, nexts, ex, ey, e, x, y, geo, gx, gy):
    """Entry ``e`` at ``(x, y)`` into one grid (``first`` per cell, ``nexts`` per entry: linked lists)."""
    cell = _cell(x, y, geo, gx, gy)
    ex[e] = x
    ey[e] = y
    nexts[e] = first[cell]
    first[cell] = e


@njit(cache=True, nogil=True)
def _grid_add(first, nexts, ex, ey, codes, n_codes, code, pose, geo, gx, gy):
    """Entry ``code`` (``2 * element + which``) at ``pose`` into every head's grid (head h: its x and y)."""
    e = n_codes[0]
    codes[e] = code
    for h in range(first.shape[0]):
        _grid_put(first[h], nexts[h], ex[h], ey[h], e, pose[2 * h], pose[2 * h + 1], geo[h], gx, gy)
    n_codes[0] = e + 1


@njit(cache=True, nogil=True)
def _grid_base(elems, base, first, nexts, ex, ey, codes, n_codes, geo, gx, gy):
    """The base steps ``elems`` into every head's grid (one entry each: a step's pose is its row)."""
    for t in elems:
        _grid_add(first, nexts, ex, ey, codes, n_codes, 2 * t, base[t], geo, gx, gy)


@njit(cache=True, nogil=True)
def _points_grid(xs, ys, geo, gx, gy):
    """A grid of the points ``(xs, ys)``: ``first`` per cell and ``nexts`` per entry (entry e is point e)."""
    first = np.full(gx * gy, -1, dtype=np.int64)
    nexts = np.empty(xs.shape[0], dtype=np.int64)
    ex = np.empty(xs.shape[0])
    ey = np.empty(xs.shape[0])
    for e in range(xs.shape[0]):
        _grid_put(first, nexts, ex, ey, e, xs[e], ys[e], geo, gx, gy)
    return first, nexts


@njit(cache=True, nogil=True)
def _near(px, py, want, first, nexts, ex, ey, geo, gx, gy, found, dist, rings=MAX_RINGS):
    """Up to ``want`` entries of one grid nearest to ``(px, py)`` (Chebyshev): their count.

    ``found[:count]`` holds the entries, ``dist[:count]`` their distances,
    nearest first.  Rings of cells are searched outwards until the nearest
    ``want`` are certain or ``rings`` rings (:data:`MAX_RINGS`) are done.
    """
    cs = geo[2]
    cell = _cell(px, py, geo, gx, gy)
    cx = cell // gy
    cy = cell - cx * gy
    count = 0
    for ring in range(rings + 1):
        if count >= want and dist[count - 1] <= (ring - 1) * cs:
            break
        if ring > gx and ring > gy:
            break
        for ix in range(cx - ring, cx + ring + 1):
            if ix < 0 or ix >= gx:
                continue
            step = 1 if (ix == cx - ring or ix == cx + ring or ring == 0) else 2 * ring
            iy = cy - ring
            while iy <= cy + ring:
                if 0 <= iy < gy:
                    e = first[ix * gy + iy]
                    while e >= 0:
                        dd = max(abs(ex[e] - px), abs(ey[e] - py))
                        if count < want or dd < dist[count - 1]:
                            at = count if count < want else want - 1
                            while at > 0 and dist[at - 1] > dd:
                                found[at] = found[at - 1]
                                dist[at] = dist[at - 1]
                                at -= 1
                            found[at] = e
                            dist[at] = dd
                            if count < want:
                                count += 1
                        e = nexts[e]
                iy += step
    return count


# ---------------------------------------------------------------------------
# insertion
# ---------------------------------------------------------------------------
#
# The state is passed as tuples: ``run = (xy, hits, runs, sep, window)`` (the
# runs and the machine), ``els = (t_base, base, run_in, run_out)`` (the
# elements' poses), ``tour = (nxt, prv, ends, elem_pass, anchor, placed)``,
# ``grid = (first, nexts, ex, ey, codes, n_codes, geo, gx, gy, near_pairs)``
# (one grid a head; ``near_pairs[j, c]``: the base steps nearest to pair run
# ``j`` at heads ``c, c + 1`` on both heads at once, -1 for none) and
# ``rows = (first, last, busy, desired)`` (scratch rows).


@njit(cache=True, nogil=True)
def _gap_cost(a, b, j, c, d, rows, run, els):
    """Added travel of run ``j`` at head ``c``, direction ``d``, between elements ``a`` and ``b``."""
    first, last, busy, desired = rows
    xy, hits, runs, sep, window = run
    t_base, base, run_in, run_out = els
    pa = _pose(a, 1, t_base, base, run_in, run_out)
    pb = _pose(b, 0, t_base, base, run_in, run_out)
    _ends(first, last, busy, desired, xy, hits, runs, j, c, d, pa, sep, window)
    return _cheb(pa, first) + _cheb(last, pb) - _cheb(pa, pb)


@njit(cache=True, nogil=True)
def _add_gaps(gaps, n, el, prv):
    """The gaps before and after element ``el`` (each by the element it follows) into ``gaps[:n]``, once each."""
    for side in range(2):
        a = prv[el] if side == 0 else el
        seen = False
        for i in range(n):
            if gaps[i] == a:
                seen = True
                break
        if not seen:
            gaps[n] = a
            n += 1
    return n


@njit(cache=True, nogil=True)
def _cheapest(j, quick, run, els, tour, grid, rows, found, dist, gaps):
    """``(cost, a, c, d)``: the cheapest gap after element ``a`` for run ``j`` at head ``c``, direction ``d``, among
    the gaps beside the elements nearest to its ends (``a = -1``: the grids hold none near).

    ``quick``: the one nearest element of the run's first hit, on the first head that can drill it, within
    :data:`QUICK_RINGS` rings of cells.  ``gaps``: scratch, at least ``2 * (near_pairs.shape[2] + 4 * MAX_NEAR)``.
    """
    xy, hits, runs, sep, window = run
    nxt, prv = tour[0], tour[1]
    first, nexts, ex, ey, codes, n_codes, geo, gx, gy, near_pairs = grid
    n_rows = runs[j, 7]
    heads = 1 if quick else sep.shape[0] - runs[j, 0] + 1
    want = 1 if quick else 8
    rings = QUICK_RINGS if quick else MAX_RINGS
    best, ba, bc, bd = np.inf, -1, 0, 0
    for c in range(heads):
        n = 0
        if runs[j, 0] == 2 and not quick:  # a pair: the base steps nearest on both its heads too
            for f in range(near_pairs.shape[2]):
                if near_pairs[j, c, f] >= 0:
                    n = _add_gaps(gaps, n, near_pairs[j, c, f], prv)
        for probe in range(1 if quick else 2 * runs[j, 0]):
            # each lane's hit (on its head) in the run's first row (end 0) and last row (end 1), where it has one
            lane, end = probe // 2, probe % 2
            p = _run_point(hits, runs, j, lane, 0 if end == 0 else n_rows - 1)
            if p < 0:
                continue
            h = c + lane
            cnt = _near(xy[p, 0], xy[p, 1], want, first[h], nexts[h], ex[h], ey[h], geo[h], gx, gy, found, dist, rings)
            for f in range(cnt):
                n = _add_gaps(gaps, n, codes[found[f]] >> 1, prv)
        for g in range(n):
            a = gaps[g]
            for d in range(2):
                cost = _gap_cost(a, nxt[a], j, c, d, rows, run, els)
                if cost < best - 1e-12:
                    best, ba, bc, bd = cost, a, c, d
    return best, ba, bc, bd


@njit(cache=True, nogil=True)
def _at_gap(j, a, run, els, tour, rows):
    """``(c, d)``: the cheapest head and direction of run ``j`` in the gap after element ``a``."""
    runs, sep = run[2], run[3]
    nxt = tour[0]
    best, bc, bd = np.inf, 0, 0
    for c in range(sep.shape[0] - runs[j, 0] + 1):
        for d in range(2):
            cost = _gap_cost(a, nxt[a], j, c, d, rows, run, els)
            if cost < best - 1e-12:
                best, bc, bd = cost, c, d
    return bc, bd


@njit(cache=True, nogil=True)
def _link(a, e, q, tour):
    """Put element ``e`` (pass ``q``) between ``a`` and ``nxt[a]``; the tour's wrap gap opens or ends the plan."""
    nxt, prv, ends, elem_pass = tour[0], tour[1], tour[2], tour[3]
    b = nxt[a]
    nxt[a] = e
    prv[e] = a
    nxt[e] = b
    prv[b] = e
    elem_pass[e] = q
    if a == ends[1]:  # the wrap gap: before the first element when the plan's last pass is later, else at the end
        if q < elem_pass[a]:
            ends[0] = e
        else:
            ends[1] = e


@njit(cache=True, nogil=True)
def _place(j, a, c, d, run, els, tour, grid, rows):
    """Run ``j`` at head ``c``, direction ``d``, into the gap after element ``a`` (``a = -1``: the only element of
    an empty tour, its idle heads packed beside the busy ones); its poses into the grids."""
    xy, hits, runs, sep, window = run
    t_base, run_in, run_out = els[0], els[2], els[3]
    nxt, prv, ends, elem_pass, anchor, placed = tour
    first, last, busy, desired = rows
    k = sep.shape[0]
    e = t_base + j
    if a < 0:
        before = np.zeros(2 * k)
        _run_row(before, busy, xy, hits, runs, j, c, 0)
        for r in range(k):
            if not busy[r]:
                before[2 * r] = before[2 * c] + sep[r - c] if r > c else before[2 * c] - sep[c - r]
                before[2 * r + 1] = before[2 * c + 1]
    else:
        before = _pose(a, 1, t_base, els[1], run_in, run_out)
    _ends(first, last, busy, desired, xy, hits, runs, j, c, d, before, sep, window)
    run_in[j] = first
    run_out[j] = last
    placed[j, 0] = c
    placed[j, 1] = d
    if a < 0:
        nxt[e] = e
        prv[e] = e
        ends[0] = e
        ends[1] = e
        elem_pass[e] = runs[j, 8]
    else:
        _link(a, e, runs[j, 8], tour)
    anchor[0] = e
    gfirst, gnext, ex, ey, codes, n_codes, geo, gx, gy, _ = grid
    _grid_add(gfirst, gnext, ex, ey, codes, n_codes, 2 * e, first, geo, gx, gy)
    _grid_add(gfirst, gnext, ex, ey, codes, n_codes, 2 * e + 1, last, geo, gx, gy)


@njit(cache=True, nogil=True)
def _insert_runs(order, lo, hi, quick, run, els, tour, grid):
    """Insert the runs ``order[lo:hi]`` (all of one pass) at their cheapest gaps found by the grids.

    ``quick``: the quick rule when the time is up (:func:`_cheapest`).  The
    tour's ``anchor[0]`` is the element after which a run goes when the
    grids give no element near (the pass's last run so far, else the pass's
    place in the tour); ``ends[0] = -1`` for an empty tour.  ``placed[j] =
    [head, direction]`` of each run inserted.
    """
    k2 = 2 * run[3].shape[0]
    rows = (np.empty(k2), np.empty(k2), np.empty(run[3].shape[0], dtype=np.bool_), np.empty(k2))
    found = np.empty(MAX_NEAR, dtype=np.int64)
    dist = np.empty(MAX_NEAR)
    gaps = np.empty(2 * (grid[9].shape[2] + 4 * MAX_NEAR), dtype=np.int64)
    ends, anchor = tour[2], tour[4]
    for oi in range(lo, hi):
        j = order[oi]
        if ends[0] < 0:
            _place(j, -1, 0, 0, run, els, tour, grid, rows)
            continue
        _, a, c, d = _cheapest(j, quick, run, els, tour, grid, rows, found, dist, gaps)
        if a < 0:  # no element of the pass near: after the anchor
            a = anchor[0]
            c, d = _at_gap(j, a, run, els, tour, rows)
        _place(j, a, c, d, run, els, tour, grid, rows)


# ---------------------------------------------------------------------------
# the plan of the tour
# ---------------------------------------------------------------------------


@njit(cache=True, nogil=True)
def _assemble(t_base, base_steps, base, xy, hits, runs, placed, run_in, nxt, ends, elem_pass, sep, window, m):
    """The ``m`` steps of the tour from its first element: steps, positions, passes, run of each step (-1: none).

    A run's rows have their idle heads placed from the step before (its first
    row, when it opens the plan, from its own first row).
    """
    k = sep.shape[0]
    steps = np.full((m, k), -1, dtype=np.int64)
    pos = np.empty((m, 2 * k))
    spass = np.empty(m, dtype=np.int64)
    run_of = np.full(m, -1, dtype=np.int64)
    busy = np.empty(k, dtype=np.bool_)
    row = np.empty(2 * k)
    desired = np.empty(2 * k)
    e = ends[0]
    t = 0
    while t < m:
        if e < t_base:
            steps[t] = base_steps[e]
            pos[t] = base[e]
            spass[t] = elem_pass[e]
            t += 1
        else:
            j = e - t_base
            c, d = placed[j, 0], placed[j, 1]
            n = runs[j, 7]
            for ii in range(n):
                i = n - 1 - ii if d == 1 else ii
                prev = pos[t - 1] if t > 0 else run_in[j]
                _row_at(row, busy, desired, prev, xy, hits, runs, j, c, i, d, sep, window)
                pos[t] = row
                for lane in range(runs[j, 0]):
                    steps[t, c + lane] = _run_point(hits, runs, j, lane, i)
                spass[t] = runs[j, 8]
                run_of[t] = j
                t += 1
        e = nxt[e]
    return steps, pos, spass, run_of


# ---------------------------------------------------------------------------
# other heads' points in the steps of a run
# ---------------------------------------------------------------------------


@njit(cache=True, nogil=True)
def _merged(row_idx, steps, r, s, shift):
    """Row ``r``'s points with step ``s``'s moved ``shift`` heads along into ``row_idx``; False when a head of
    ``s`` lands off the gantry or on a busy head of ``r``."""
    k = row_idx.shape[0]
    for g in range(k):
        row_idx[g] = steps[r, g]
    for g in range(k):
        if steps[s, g] >= 0:
            to = g + shift
            if to < 0 or to >= k or row_idx[to] >= 0:
                return False
            row_idx[to] = steps[s, g]
    return True


@njit(cache=True, nogil=True)
def _fill(lo, hi, seq, points, grid, machine, worth):
    """Sparse steps moved into the rows ``lo .. hi - 1`` of runs, where the run's idle heads can work their points.

    ``seq = (steps, pos, run_of, alive, nxt, prv)``: the plan's sequence
    (``run_of >= 0`` for a run's row) as a list; ``points = (xy, xyq)``
    (coordinates, quantised); ``grid = (first, nexts, ex, ey, cand_step,
    cand_head, geo, gx, gy)``: the busy points of the candidate steps (the
    sparse steps of the pass: fewer busy heads than the machine has, none a
    run's), each with its step and head; ``machine = (sep, sep_q, window,
    window_q)``.  For each row of a run and each of its idle heads, the
    candidates nearest to where that head is are tried: their step joins the
    row, moved so that that point is on that head, when the row stays a step
    of the machine (:func:`coverplan.machine.row_feasible_q`), and the step
    goes away.  Of the feasible ones the one that adds the least travel is
    taken, when it adds at most ``worth`` mm (what a step is worth).  Returns
    the number of steps taken away.
    """
    steps, pos, run_of, alive, nxt, prv = seq
    xy, xyq = points
    first, nexts, ex, ey, cand_step, cand_head, geo, gx, gy = grid
    sep, sep_q, window, window_q = machine
    k = sep.shape[0]
    row_idx = np.empty(k, dtype=np.int64)
    best_idx = np.empty(k, dtype=np.int64)
    busy = np.empty(k, dtype=np.bool_)
    cand = np.empty(2 * k)
    best_row = np.empty(2 * k)
    found = np.empty(MAX_NEAR, dtype=np.int64)
    dist = np.empty(MAX_NEAR)
    removed = 0
    for r in range(lo, hi):
        if run_of[r] < 0:
            continue
        for h in range(k):
            if steps[r, h] >= 0:
                continue
            cnt = _near(pos[r, 2 * h], pos[r, 2 * h + 1], 8, first, nexts, ex, ey, geo, gx, gy, found, dist)
            best = np.inf
            bs = -1
            for f in range(cnt):
                s = cand_step[found[f]]
                if not alive[s] or not _merged(row_idx, steps, r, s, h - cand_head[found[f]]):
                    continue
                if not row_feasible_q(row_idx, xyq, sep_q, window_q, False):
                    continue
                cand[:] = pos[r]
                for g in range(k):
                    busy[g] = row_idx[g] >= 0
                    if busy[g]:
                        cand[2 * g] = xy[row_idx[g], 0]
                        cand[2 * g + 1] = xy[row_idx[g], 1]
                _place_idle(cand, busy, pos[r], sep, window)
                a, b = prv[r], nxt[r]
                if b == s:  # the step right after the run's row
                    b = nxt[s]
                    before = _cheb(pos[a], pos[r]) + _cheb(pos[r], pos[s]) + _cheb(pos[s], pos[b])
                    after = _cheb(pos[a], cand) + _cheb(cand, pos[b])
                elif a == s:  # right before it
                    a = prv[s]
                    before = _cheb(pos[a], pos[s]) + _cheb(pos[s], pos[r]) + _cheb(pos[r], pos[b])
                    after = _cheb(pos[a], cand) + _cheb(cand, pos[b])
                else:
                    sa, sb = prv[s], nxt[s]
                    before = (
                        _cheb(pos[a], pos[r]) + _cheb(pos[r], pos[b]) + _cheb(pos[sa], pos[s]) + _cheb(pos[s], pos[sb])
                    )
                    after = _cheb(pos[a], cand) + _cheb(cand, pos[b]) + _cheb(pos[sa], pos[sb])
                if after - before < best:
                    best = after - before
                    bs = s
                    best_row[:] = cand
                    best_idx[:] = row_idx
            if bs >= 0 and best <= worth:
                steps[r] = best_idx
                pos[r] = best_row
                alive[bs] = False
                a, b = prv[bs], nxt[bs]
                nxt[a] = b
                prv[b] = a
                removed += 1
    return removed
