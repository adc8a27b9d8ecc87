"""Errors of the bag layer: an unreadable bag, and a message type without a definition."""

from __future__ import annotations

__all__ = ["BagError", "UnknownTypeError"]


class BagError(ValueError):
    """Not a bag, or not readable (the message says why)."""


class UnknownTypeError(KeyError):
    """A message type is not in the typestore and no definition was given."""
