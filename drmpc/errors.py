"""Exceptions raised by :mod:`drmpc`.

A small hierarchy: everything specific to the package derives from :class:`DRMPCError`, so a
caller can catch the package's errors without catching programming errors. Bad arguments
raise the project's :class:`robots.errors.ConfigurationError` (a setting) or
:class:`robots.errors.ShapeError` (an array), re-exported here. Solver failures inside
``solve`` never raise; they are reported through :class:`~drmpc.MPCSolution`.
"""

from __future__ import annotations

from robots.errors import ConfigurationError, ShapeError

__all__ = ["ConcurrentUseError", "ConfigurationError", "DRMPCError", "NotDPPError",
           "ShapeError"]


class DRMPCError(Exception):
    """Base class of the errors specific to :mod:`drmpc`."""


class NotDPPError(DRMPCError):
    """The cvxpy problem built by a controller is not DPP, so it cannot be re-solved fast."""


class ConcurrentUseError(DRMPCError):
    """A controller was entered by a second thread while one was inside it.

    A controller is not shared between threads: build one per thread (see
    :mod:`drmpc.concurrency`).
    """
