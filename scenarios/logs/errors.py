"""The error of a log that cannot be learned from (a one-line message, exit code 2)."""

from __future__ import annotations

from scenarios.errors import ScenarioPackageError

__all__ = ["LogError"]


class LogError(ScenarioPackageError, ValueError):
    """A log, a bag, a robot file or a ``drmpc learn`` option is unusable.

    The message names the file, and the topic or the column, and what is wrong with it, on
    one line (the command line prints it after ``error:`` and exits with code 2).
    """
