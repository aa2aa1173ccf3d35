"""Package faces that import on first use (PEP 562): a name of the face loads its module only when it is read.

    >>> __getattr__, __dir__ = faces(__name__, {"read_points": "coverplan.io.read.points"})  # doctest: +SKIP

``import coverplan.io`` then costs nothing until ``coverplan.io.read_points``
is used; the face's names stay listed by ``dir()`` and ``__all__``.
"""

from __future__ import annotations

import importlib
import sys

__all__ = ["faces"]


def faces(package: str, names: dict[str, str]):
    """``(__getattr__, __dir__)`` for ``package``: each name of ``names`` is read from its module on first use.

    ``names`` maps a public name to the dotted module that defines it (``"module:attr"`` when the attribute is
    called otherwise there).
    """

    def __getattr__(name: str):
        try:
            target = names[name]
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        module, _, attr = target.partition(":")
        value = getattr(importlib.import_module(module), attr or name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__():
        return sorted(set(vars(sys.modules[package])) | set(names))

    return __getattr__, __dir__
