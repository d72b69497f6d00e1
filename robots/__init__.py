"""Physical robot models shared by :mod:`learning`, :mod:`drmpc` and :mod:`scenarios`.

A leaf package: it imports neither of the others, and both of them may import it, so that
each physical model and the error types common to the project are written once.
"""

from robots.errors import ConfigurationError, ShapeError

__all__ = ["ConfigurationError", "ShapeError"]
