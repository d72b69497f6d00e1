"""Exceptions raised by the :mod:`learning` package."""

from __future__ import annotations


class LearningError(Exception):
    """Base class of every error raised by :mod:`learning`."""


class ConfigurationError(LearningError, ValueError):
    """A learner or predictor set was built with invalid parameters.

    The message names the parameter and the admissible range.
    """


class ShapeError(LearningError, ValueError):
    """An array passed to the learner does not have the documented shape."""


class NonFiniteError(LearningError, ValueError):
    """An argument that must be finite (a state or an input) holds a NaN or an infinity.

    Raised by :meth:`learning.PLearner.ambiguity_set`; :meth:`learning.PLearner.update`
    never raises it (a non-finite measurement is rejected and counted instead).
    """
