"""The result of a split: tuples of point indices, one column a head."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Split:
    """Points grouped into steps that can be processed together.

    Attributes
    ----------
    tuples
        (T, K) int64; row t holds the points processed together, column r the
        point of head r (heads left to right), -1 where head r is idle.
        Every point appears exactly once.
    method
        The strategy that produced it (``"greedy"``, ``"exact"``, ...).
    upper_bound
        For K = 2: an upper bound on the number of pairs of any split (from a
        certificate), or None when none was computed.
    certified
        True only when ``pairs == upper_bound`` (the split is provably optimal).
    info
        Extra figures of the method (band offset used, iterations, ...).
    """

    tuples: np.ndarray
    method: str
    upper_bound: int | None = None
    certified: bool | None = None
    info: dict = field(default_factory=dict)

    @property
    def heads(self) -> int:
        """K, the number of heads (the tuples' width)."""
        return int(self.tuples.shape[1])

    @property
    def sizes(self) -> np.ndarray:
        return (self.tuples >= 0).sum(axis=1)

    @property
    def full(self) -> int:
        """Number of tuples with every head busy."""
        t = self.tuples
        return int(np.count_nonzero(t.min(axis=1) >= 0)) if t.shape[0] and t.shape[1] else 0

    @property
    def pairs(self) -> int:
        """For K = 2 the number of pairs; in general the number of full tuples."""
        return self.full

    @property
    def singletons(self) -> int:
        return int((self.sizes == 1).sum())

    def counts(self) -> dict[int, int]:
        """Number of tuples by size, {size: count} for sizes 1..K."""
        s = self.sizes
        return {k: int((s == k).sum()) for k in range(1, self.heads + 1)}

    def to_dict(self) -> dict:
        d = {
            "method": self.method,
            "pairs" if self.heads == 2 else "full": self.full,
            "singletons": self.singletons,
            "tuples": int(self.tuples.shape[0]),
            "by_size": {str(k): v for k, v in self.counts().items()},
        }
        if self.upper_bound is not None:
            d["upper_bound"] = int(self.upper_bound)
        if self.certified is not None:
            d["certified"] = bool(self.certified)
        d.update(self.info)
        return d
