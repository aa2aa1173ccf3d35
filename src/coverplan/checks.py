"""The checks of loose values at a public function's door: numbers, flags and counts, one line each.

Every public entry point (``read_points``, ``SolveParams``, ``Machine``, ``Transform``, ``panelise``,
``combine``, ``ToolMap`` / ``Bit``) converts what it is given once, with these, before any kernel
runs; what fails raises :class:`~coverplan.exceptions.InputError` naming the value.

* :func:`number`: a real number -- an ``int``, a ``float`` or a numpy scalar, never a ``bool`` (a
  bool is not a number) and, unless ``text=True``, never a string; finite unless ``finite=False``;
  within the bounds given.
* :func:`flag`: ``True`` or ``False`` (a numpy bool too), never a string, a number or None.
* :func:`whole`: a whole number (``int`` or numpy integer, never a bool; an integral float only with
  ``integral_float=True``), within the bounds given.
"""

from __future__ import annotations

import math
import numbers

from coverplan.exceptions import InputError

__all__ = ["flag", "number", "whole"]


def _show(v) -> str:
    s = repr(v)
    return s if len(s) <= 60 else s[:57] + "..."


def _is_bool(v) -> bool:
    return isinstance(v, bool) or type(v).__name__ == "bool_"  # numpy's bool without importing numpy


def number(
    name: str,
    v,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    finite: bool = True,
    text: bool = False,
) -> float:
    """``v`` as a float: a real number (a numeric string only with ``text``), finite, in ``[lo, hi]``.

    ``lo_open`` makes the lower bound strict (``> lo``); ``finite=False`` lets ``+inf`` through an
    upper side without a bound (NaN never passes).
    """
    if _is_bool(v) or v is None:
        raise InputError(f"{name} must be a number, got {_show(v)}")
    if isinstance(v, (str, bytes)):
        if not text:
            raise InputError(f"{name} must be a number, not text, got {_show(v)}")
        try:
            f = float(v.strip())
        except (TypeError, ValueError):
            raise InputError(f"{name} must be a number, got {_show(v)}") from None
    elif isinstance(v, numbers.Real):
        try:
            f = float(v)
        except (OverflowError, ValueError):
            raise InputError(f"{name} must be a finite number, got {_show(v)}") from None
    else:
        raise InputError(f"{name} must be a number, got {type(v).__name__} {_show(v)}")
    if math.isnan(f) or (finite and math.isinf(f)):
        raise InputError(f"{name} must be a finite number, got {_show(v)}")
    if lo is not None and (f <= lo if lo_open else f < lo):
        raise InputError(f"{name} must be {'>' if lo_open else '>='} {lo:g}, got {_show(v)}")
    if hi is not None and f > hi:
        raise InputError(f"{name} must be <= {hi:g}, got {_show(v)}")
    return f


def flag(name: str, v) -> bool:
    """``v`` as a bool: ``True`` or ``False`` only (a string such as ``"no"`` is refused, not taken as true)."""
    if not _is_bool(v):
        raise InputError(f"{name} must be True or False, got {_show(v)}")
    return bool(v)


def whole(name: str, v, *, lo: int | None = None, hi: int | None = None, integral_float: bool = False) -> int:
    """``v`` as an int: a whole number (an integral float only with ``integral_float``), in ``[lo, hi]``."""
    want = f"{name} must be a whole number" + (
        f" in {lo}..{hi}" if lo is not None and hi is not None else f" >= {lo}" if lo is not None else ""
    )
    if _is_bool(v) or v is None or isinstance(v, (str, bytes)):
        raise InputError(f"{want}, got {_show(v)}")
    if isinstance(v, numbers.Integral):
        i = int(v)
    elif integral_float and isinstance(v, numbers.Real):
        f = float(v)
        if not math.isfinite(f) or f != math.floor(f):
            raise InputError(f"{want}, got {_show(v)}")
        i = int(f)
    else:
        raise InputError(f"{want}, got {_show(v)}")
    if (lo is not None and i < lo) or (hi is not None and i > hi):
        raise InputError(f"{want}, got {_show(v)}")
    return i
