"""Small value helpers of the plan file: JSON-ready values, whole numbers, short excerpts, lenient reads."""

from __future__ import annotations

import numpy as np


def _known(v, kinds):
    """``v`` when it is of ``kinds`` (a bool is no number), else None: what a reader does not understand is ignored."""
    if isinstance(v, (bool, np.bool_)) and bool not in kinds:
        return None
    return v if isinstance(v, kinds) else None


def _float_or_none(v) -> float | None:
    """A number read back (None, e.g. a non-finite figure written as null, stays None)."""
    v = _known(v, (int, float))
    return None if v is None else float(v)


def _int_or_none(v) -> int | None:
    v = _known(v, (int,))
    return None if v is None else int(v)


def _block(v) -> dict:
    """A nested object of the plan file, or an empty one when it is absent or not an object."""
    return v if isinstance(v, dict) else {}


def _plain(v):
    """JSON-ready value: numpy scalars and arrays to Python, non-finite floats to None."""
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, np.ndarray):
        return _plain(v.tolist())
    if isinstance(v, (np.bool_, bool)):
        return bool(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return v if np.isfinite(v) else None
    return v


def _whole(v) -> bool:
    """A whole number: a Python or numpy integer, never a bool or a float."""
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))


def _number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def _rows_of_whole(raw) -> bool:
    """``steps`` as written: an integer array, or a list of rows (lists) of whole numbers."""
    if isinstance(raw, np.ndarray):
        return raw.dtype.kind in "iu"
    return isinstance(raw, list) and all(
        isinstance(row, (list, np.ndarray)) and all(_whole(v) for v in row) for row in raw
    )


def _short(v, n: int = 60) -> str:
    """``repr(v)`` cut to ``n`` characters (a problem line never echoes a huge value)."""
    s = repr(v)
    return s if len(s) <= n else s[:n] + "…"
