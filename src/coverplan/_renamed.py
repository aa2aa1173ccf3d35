"""Old spellings of renamed keyword arguments and attributes, still accepted with a DeprecationWarning.

Ground floor (imports nothing of coverplan).  :func:`renamed_fields` wraps a
dataclass so that ``Cls(old=...)`` means ``Cls(new=...)`` and ``obj.old``
reads ``obj.new``, each with a :class:`DeprecationWarning` naming the new
spelling.
"""

from __future__ import annotations

import functools
import warnings

__all__ = ["renamed_fields", "renamed_kwargs", "take_renamed", "warn_renamed"]


def warn_renamed(where: str, old: str, new: str, *, stacklevel: int = 3) -> None:
    """Warn that ``old`` is the deprecated spelling of ``new`` in ``where``."""
    warnings.warn(f"{where}: {old!r} is deprecated, use {new!r}", DeprecationWarning, stacklevel=stacklevel)


def take_renamed(where: str, kwargs: dict, renames: dict[str, str], *, stacklevel: int = 4) -> dict:
    """``kwargs`` with every old name of ``renames`` (old -> new) replaced by its new one (warned)."""
    for old, new in renames.items():
        if old in kwargs:
            warn_renamed(where, old, new, stacklevel=stacklevel)
            if new in kwargs:
                raise TypeError(f"{where} got both {old!r} and {new!r} (the same parameter)")
            kwargs[new] = kwargs.pop(old)
    return kwargs


def renamed_fields(renames: dict[str, str]):
    """Class decorator of a dataclass: old keyword names (old -> new) and attributes still work, warned."""

    def deco(cls):
        init = cls.__init__

        @functools.wraps(init)
        def __init__(self, *args, **kwargs):
            init(self, *args, **take_renamed(f"{cls.__name__}()", kwargs, renames))

        cls.__init__ = __init__
        for old, new in renames.items():

            def getter(self, old=old, new=new):
                warn_renamed(f"{cls.__name__}.{old}", old, new, stacklevel=3)
                return getattr(self, new)

            setattr(cls, old, property(getter, doc=f"Deprecated spelling of :attr:`{new}`."))
        return cls

    return deco


def renamed_kwargs(where: str, renames: dict[str, str]):
    """Function decorator: old keyword names (old -> new) still work, warned."""

    def deco(f):
        @functools.wraps(f)
        def wrapper(*args, **kwargs):
            return f(*args, **take_renamed(where, kwargs, renames))

        return wrapper

    return deco
