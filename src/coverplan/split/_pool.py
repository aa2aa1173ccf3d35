"""The split's side-by-side runs (private).

Every phase of the split asks its :class:`~coverplan.clock.Clock` whether to
go on; :func:`run_ordered` runs independent pieces of work (the variants of a
greedy, the band offsets, chunks of a kernel's sources) on a pool of
threads and returns their results in the pieces' order, so that what is
made of them does not depend on the thread count.  The pieces' heavy parts
are numba kernels compiled with ``nogil=True`` (and numpy sorts), which run
in parallel beside each other.
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor

from coverplan.clock import Clock


def run_ordered(fn, items, threads: int = 1, clock: Clock | None = None, *, early=()) -> list:
    """``[fn(item) for item in items]``, on up to ``threads`` threads, results in the items' order.

    With a ``clock`` the first item always runs; every later one only when
    the longest piece so far still fits before the deadline (and no stop was
    asked for); the ones left out give None.  Without a deadline or a stop
    every item runs, and the result is the same for every thread count.
    ``early``: items (indices, after the first) started before the others
    on a pool (the long ones: the threads then end together).
    """
    items = list(items)
    out: list = [None] * len(items)
    if not items:
        return out
    longest = [0.0]
    lock = threading.Lock()

    def one(i):
        if i and clock is not None and not clock.fits(longest[0]):
            return None
        t = time.perf_counter()
        r = fn(items[i])
        with lock:
            longest[0] = max(longest[0], time.perf_counter() - t)
        return r

    workers = max(1, min(int(threads), len(items)))
    if workers == 1:
        for i in range(len(items)):
            out[i] = one(i)
        return out
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="coverplan-split") as pool:
        first = [0] + [i for i in early if 0 < i < len(items)]
        order = first + [i for i in range(len(items)) if i not in first]
        futures = {i: pool.submit(one, i) for i in order}
        for i in range(len(items)):
            out[i] = futures[i].result()
    return out


def chunks(n: int, pieces: int) -> list[tuple[int, int]]:
    """``pieces`` contiguous ranges covering ``range(n)`` (fewer when n is small)."""
    pieces = max(1, min(int(pieces), n))
    cuts = [(n * k) // pieces for k in range(pieces + 1)]
    return [(cuts[k], cuts[k + 1]) for k in range(pieces) if cuts[k + 1] > cuts[k]]
