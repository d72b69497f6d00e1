"""Exceptions raised by the :mod:`learning` package."""

from __future__ import annotations

from robots.errors import ConfigurationError, ShapeError

__all__ = ["ConfigurationError", "LearningError", "NonFiniteError", "ShapeError"]


class LearningError(Exception):
    """Base class of the errors specific to :mod:`learning`.

    Argument errors are :class:`robots.errors.ConfigurationError` and
    :class:`robots.errors.ShapeError`.
    """


class NonFiniteError(LearningError, ValueError):
    """An argument that must be finite (a state or an input) holds a NaN or an infinity.

    Raised by :meth:`learning.PLearner.ambiguity_set`; :meth:`learning.PLearner.update`
    never raises it (a non-finite measurement is rejected and counted instead).
    """
