"""Exceptions raised by :mod:`drmpc`.

A small hierarchy: everything derives from :class:`DRMPCError`, so a caller can catch the
package's errors without catching programming errors. Solver failures inside
``Controller.solve`` never raise; they are reported through :class:`~drmpc.MPCSolution`.
"""

from __future__ import annotations

from robots.errors import ConfigurationError, ShapeError

__all__ = ["ConfigurationError", "DRMPCError", "DimensionError", "NotDPPError", "ShapeError"]


class DRMPCError(Exception):
    """Base class of the errors specific to :mod:`drmpc`.

    Argument errors are :class:`robots.errors.ConfigurationError` and
    :class:`robots.errors.ShapeError`.
    """


# One class for one thing: the argument errors are the project's (robots.errors).
DimensionError = ShapeError  # transitional name, to be removed with its uses


class NotDPPError(DRMPCError):
    """The cvxpy problem built by a controller is not DPP, so it cannot be re-solved fast."""
