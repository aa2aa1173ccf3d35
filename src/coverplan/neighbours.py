"""Nearest neighbours (Chebyshev) that stay fast on inputs full of equal points.

A k-d tree over many copies of one point cannot split them, and every query
then scans them all: 10^5 copies take minutes.  :func:`knn` builds the tree
over the *distinct* coordinates and queries each distinct coordinate once;
a coordinate held by several data points stands for one of them, chosen by
the querying point, so that copies spread over the candidates.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.spatial import cKDTree


def _distinct(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of (N, 2) ``xy`` (sorted by x, then y) and, for every row, the index of its distinct row.

    When no two rows share an x, the order by x alone is that order (one sort of one key, half the time of
    the two-key sort at 10^6 rows).
    """
    order = np.argsort(xy[:, 0], kind="stable")
    xs = xy[order, 0]
    if xy.shape[0] > 1 and (xs[1:] == xs[:-1]).any():
        order = np.lexsort((xy[:, 1], xy[:, 0]))
    s = xy[order]
    new = np.ones(xy.shape[0], dtype=bool)
    if xy.shape[0] > 1:
        new[1:] = (s[1:] != s[:-1]).any(axis=1)
    group = np.cumsum(new) - 1
    inv = np.empty(xy.shape[0], dtype=np.int64)
    inv[order] = group
    return s[new], inv


def knn(
    data: np.ndarray,
    m: int,
    queries: np.ndarray | None = None,
    ids: np.ndarray | None = None,
    deadline: float | None = None,
    chunk: int = 1 << 16,
    workers: int = 1,
) -> np.ndarray | None:
    """(Q, m) int64: for each query, up to ``m`` data points, nearest distinct coordinates first; -1 padded.

    Parameters
    ----------
    data
        (D, 2) coordinates.
    m
        Candidates per query (at most the number of distinct data coordinates are found).
    queries
        (Q, 2) coordinates; default ``data``.
    ids
        (D,) what to return for each data point (default ``arange(D)``).
    deadline
        ``time.perf_counter()`` value: the queries run in chunks of ``chunk``
        distinct points and None is returned when the deadline passes first.
    workers
        Threads of each chunk's query (the result does not depend on them).
    """
    data = np.asarray(data, dtype=np.float64).reshape(-1, 2)
    queries = data if queries is None else np.asarray(queries, dtype=np.float64).reshape(-1, 2)
    ids = np.arange(data.shape[0], dtype=np.int64) if ids is None else np.asarray(ids, dtype=np.int64)
    nq = queries.shape[0]
    out = np.full((nq, max(int(m), 0)), -1, dtype=np.int64)
    if data.shape[0] == 0 or m <= 0 or nq == 0:
        return out
    coords, inv = _distinct(data)
    members = ids[np.argsort(inv, kind="stable")]
    cnt = np.bincount(inv, minlength=coords.shape[0])
    start = np.concatenate([[0], np.cumsum(cnt)[:-1]])
    mu = min(int(m), coords.shape[0])
    uq, uinv = _distinct(queries)  # query each distinct point once
    tree = cKDTree(coords)
    nb = np.empty((uq.shape[0], mu), dtype=np.int64)
    for lo in range(0, uq.shape[0], chunk):
        if deadline is not None and time.perf_counter() >= deadline:
            return None
        _, got = tree.query(uq[lo : lo + chunk], k=mu, p=np.inf, workers=max(1, int(workers)))
        nb[lo : lo + chunk] = np.asarray(got, dtype=np.int64).reshape(-1, mu)
    nb = nb[uinv]
    rot = (np.arange(nq, dtype=np.int64)[:, None] + np.arange(mu, dtype=np.int64)[None, :]) % cnt[nb]
    out[:, :mu] = members[start[nb] + rot]
    return out
