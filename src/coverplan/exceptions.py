"""The errors coverplan raises on purpose (below everything: any module may import this one)."""

from __future__ import annotations

__all__ = ["InputError"]


class InputError(ValueError):
    """Bad input or parameters: the message is meant for the user as it is."""
