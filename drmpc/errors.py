"""Exceptions raised by :mod:`drmpc`.

A small hierarchy: everything derives from :class:`DRMPCError`, so a caller can catch the
package's errors without catching programming errors. Solver failures inside
``Controller.solve`` never raise; they are reported through :class:`~drmpc.MPCSolution`.
"""

from __future__ import annotations


class DRMPCError(Exception):
    """Base class of every exception raised by :mod:`drmpc`."""


class ConfigurationError(DRMPCError, ValueError):
    """A configuration value or a constructor argument is invalid; the message says which."""


class DimensionError(DRMPCError, ValueError):
    """An array passed to the library has the wrong shape; the message gives the expected one."""


class NotDPPError(DRMPCError):
    """The cvxpy problem built by a controller is not DPP, so it cannot be re-solved fast."""
