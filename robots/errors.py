"""The two error types every package of the project raises for bad arguments.

One class for one thing: :mod:`learning`, :mod:`drmpc` and :mod:`scenarios` re-export these
rather than defining their own, so ``except ConfigurationError`` means the same everywhere.
"""

from __future__ import annotations

__all__ = ["ConfigurationError", "ShapeError"]


class ConfigurationError(ValueError):
    """A setting or a constructor argument is invalid; the message names it and its range."""


class ShapeError(ValueError):
    """An array argument has the wrong shape or type, or a non-finite entry.

    The message gives the expected shape.
    """
