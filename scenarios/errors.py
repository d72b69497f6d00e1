"""Exceptions raised by the application layer.

A small hierarchy: every error the ``scenarios`` package raises on purpose derives from
:class:`ScenarioPackageError`, so the command line can turn it into a one-line message and
exit code 2 instead of a traceback.
"""

from __future__ import annotations

__all__ = ["CampaignError", "ResultFormatError", "ScenarioError", "ScenarioPackageError",
           "printable"]


class ScenarioPackageError(Exception):
    """Base class of the errors raised on purpose by :mod:`scenarios`."""


class ScenarioError(ScenarioPackageError, ValueError):
    """A scenario file or name is invalid.

    The message names the file, the field (dotted path, e.g. ``zones[1].e``) and what is
    wrong with it.
    """


class ResultFormatError(ScenarioPackageError, ValueError):
    """A saved closed-loop result cannot be read back (missing file, wrong version)."""


class CampaignError(ScenarioPackageError, RuntimeError):
    """A campaign cannot be run as asked (unknown controller, bad seed list, bad output)."""


def printable(text: str) -> str:
    """Escape every non-printable character (newline, NUL, escape, ...) of ``text``.

    Messages hold names and values from files and the command line; escaped, each problem
    stays on one line and cannot drive the terminal.
    """
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii")
                   for c in text)
