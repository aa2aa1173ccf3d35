"""The mutable local-search state shared with the kernels, and the engine's
tuning constants (private)."""

from __future__ import annotations

import math
import time

import numpy as np

from coverplan.tsp._kernels import _kick_run, _ls_run

MAX_DEPTH = 10
"""Depth limit of the Lin-Kernighan move (levels of 2-opt flips)."""

KICK_WINDOW = 50
"""Maximum length in tour positions of each of the two swapped segments."""

CAND_K = (8, 10)
"""Nearest neighbours per node in the candidate lists (plus quadrant ones),
for d <= 2 and for d > 2."""

KICK_MODE = 2
"""0: segment-local double bridge (both segments within ``KICK_WINDOW``
positions), 1: neighbour double bridge (three cut nodes from a walk on the
candidate lists: close in space, anywhere in the tour), 2: alternate randomly."""

BREADTH = (5, 3)
"""Lin-Kernighan breadth (alternatives tried) at levels 1 and 2; 1 below."""

LOG_CAPACITY = 1 << 16


def gain_eps(coords):
    """Smallest gain that counts: ``1e-9`` times the coordinate span."""
    n = coords.shape[0]
    span = float(np.max(coords.max(axis=0) - coords.min(axis=0))) if n else 0.0
    return 1e-9 * span if span > 0 else 1e-12


class _Engine:
    """Mutable state of one local-search run (arrays shared with the kernels).

    ``eps`` (default: ``1e-9`` times the coordinate span) is the smallest gain
    that counts; ``fixed = (u, v)`` names a tour edge that no move removes
    (a path with fixed ends ``u``, ``v`` closed into a cycle).
    """

    def __init__(self, coords, cand, order, seed, eps=None, fixed=(-1, -1)):
        n = coords.shape[0]
        self.c = coords
        self.cand = cand
        self.tour = np.ascontiguousarray(order, dtype=np.int64).copy()
        self.pos = np.empty(n, np.int64)
        self.pos[self.tour] = np.arange(n, dtype=np.int64)
        self.st = np.zeros(10, np.int64)
        self.st[8] = -1
        self.st[6] = BREADTH[0]
        self.st[7] = BREADTH[1]
        self.lg = np.zeros((LOG_CAPACITY, 3), np.int64)
        self.q = np.zeros(n, np.int64)
        self.inq = np.zeros(n, np.uint8)
        self.tt = np.zeros(2 * MAX_DEPTH + 8, np.int64)
        self.gk = np.zeros(MAX_DEPTH + 2, np.float64)
        self.wk = np.zeros((4, MAX_DEPTH + 2), np.int64)
        s = np.uint64((int(seed) * 0x9E3779B97F4A7C15 + 0x2545F4914F6CDD1D) % (1 << 64))
        self.rng = np.array([s if s != 0 else np.uint64(88172645463325252)], np.uint64)
        self.out = np.zeros(3, np.float64)
        self.fx = np.array(fixed, np.int64)
        self.eps = gain_eps(coords) if eps is None else float(eps)

    def queue_all(self):
        # queue in tour order (deterministic)
        self.st[2] = 0
        self.st[3] = 0
        self.q[:] = self.tour
        self.inq[:] = 1
        self.st[3] = self.tour.shape[0]

    def queue_nodes(self, nodes):
        """Queue ``nodes`` (distinct ids) in the given order; the queue must be empty."""
        k = len(nodes)
        self.st[2] = 0
        self.st[3] = k
        self.q[:k] = nodes
        self.inq[nodes] = 1

    def busy(self):
        """Local search not finished (queued or interrupted nodes)."""
        return self.st[3] > 0 or self.st[8] >= 0

    def ls(self, budget):
        return _ls_run(
            self.c,
            self.cand,
            self.tour,
            self.pos,
            self.st,
            self.lg,
            self.q,
            self.inq,
            int(budget),
            False,
            MAX_DEPTH,
            self.eps,
            self.tt,
            self.gk,
            self.wk,
            self.fx,
        )

    def kicks(self, nkicks, window, mode=None):
        _kick_run(
            self.c,
            self.cand,
            self.tour,
            self.pos,
            self.st,
            self.lg,
            self.q,
            self.inq,
            int(nkicks),
            int(window),
            KICK_MODE if mode is None else int(mode),
            MAX_DEPTH,
            self.eps,
            self.tt,
            self.gk,
            self.wk,
            self.rng,
            self.out,
            self.fx,
        )

    def order(self):
        """Current tour as an int64 permutation, in the current orientation,
        starting from node 0's position."""
        t = self.tour
        if self.st[0]:
            t = t[::-1]
        k = int(np.argmax(t == 0)) if t.size else 0
        return np.ascontiguousarray(np.roll(t, -k), dtype=np.int64)


def _adapt(chunk, dt, deadline, target=0.04):
    """Next chunk size aiming at ``target`` seconds per kernel call."""
    if dt <= 0:
        new = chunk * 2
    else:
        new = int(chunk * min(4.0, max(0.25, target / dt)))
    rem = deadline - time.perf_counter()
    if rem < math.inf and dt > 0 and rem < 2 * target:
        new = max(1, int(new * max(rem, 0.0) / max(target, 1e-9)))
    return max(1, min(new, 1_000_000))
