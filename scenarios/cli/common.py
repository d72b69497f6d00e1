"""What every ``drmpc`` command shares: logging, options, and how a stage's errors end it.

:func:`cli_errors` maps what escapes one stage of a command to the documented exits, adding
what :func:`scenarios.io.exits.guarded` (around the whole command) cannot know: which
``--out`` an OS error was writing, where finished runs are kept after a Ctrl-C, and which
stage an unexpected error (a defect) happened in.
"""

from __future__ import annotations

import contextlib
import json
import logging
import math
import os
import platform
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Any

import typer

from scenarios.errors import ScenarioPackageError, printable
from scenarios.io.exits import EXIT_INPUT, EXIT_INTERRUPTED, StreamError
from scenarios.io.safe_io import os_error_text

__all__ = ["DEFAULT_RUN_TIMEOUT", "EXIT_INPUT", "EXIT_INTERRUPTED", "LIBRARY_LOGGERS",
           "SCENARIO_HELP", "Quiet", "Verbose", "caused_by_interrupt", "cli_errors",
           "command_logging", "configure_logging", "fail", "interrupted", "machine",
           "print_json"]

LIBRARY_LOGGERS = ("scenarios", "learning", "drmpc", "robots")
"""Loggers of the libraries, configured by ``-v/--verbose`` and ``-q/--quiet``."""

SCENARIO_HELP = ("Library scenario name (see `drmpc scenarios`) or path to a scenario .toml "
                 "file.")
DEFAULT_RUN_TIMEOUT = 1800.0
"""Default per-run wall-time limit of ``drmpc run`` and ``drmpc compare``, s."""

Verbose = Annotated[int, typer.Option("--verbose", "-v", count=True,
                                      help="More messages on stderr (-v progress, -vv debug).")]
Quiet = Annotated[bool, typer.Option("--quiet", "-q", help="Errors only.")]


class _StderrHandler(logging.Handler):
    """Write records to the current ``sys.stderr`` (test runners replace it)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            sys.stderr.write(self.format(record) + "\n")
        except Exception:  # noqa: BLE001  (logging must never raise)
            self.handleError(record)


class _Formatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        prefix = "" if record.levelno == logging.INFO else f"{record.levelname.lower()}: "
        return prefix + record.getMessage()


_HANDLER = _StderrHandler()
_HANDLER.setFormatter(_Formatter())


def configure_logging(verbose: int = 0, quiet: bool = False) -> None:
    """Route the libraries' logging to stderr at the level the flags ask for.

    Parameters
    ----------
    verbose : int
        0: warnings; 1: also progress (info); 2 or more: debug.
    quiet : bool
        Errors only (wins over ``verbose``).
    """
    level = logging.ERROR if quiet else max(logging.DEBUG, logging.WARNING - 10 * verbose)
    for name in LIBRARY_LOGGERS:
        logger = logging.getLogger(name)
        logger.setLevel(level)
        if _HANDLER not in logger.handlers:
            logger.addHandler(_HANDLER)


def command_logging(verbose: int, quiet: bool) -> None:
    """Apply a command's own ``-v``/``-q`` (otherwise those given before it hold)."""
    if verbose or quiet:
        configure_logging(verbose, quiet)


def machine() -> str:
    """Describe the machine for the reports: platform, CPUs, Python version."""
    return f"{platform.platform()}, {os.cpu_count()} CPUs, Python {platform.python_version()}"


def fail(exc: BaseException | str, code: int = EXIT_INPUT) -> typer.Exit:
    """Print an error (one plain line per problem, no traceback); return the exit."""
    for line in str(exc).split("\n") or [type(exc).__name__]:
        sys.stderr.write(f"error: {printable(line)}\n")
    return typer.Exit(code=code)


def internal_error(err: BaseException, during: str) -> typer.Exit:
    """Report an unexpected error (a defect of drmpc, not of the input) without a traceback.

    One line names the exception and where it happened; with ``-v`` (before or after the
    command) the traceback is logged too. Exit status 1, like any other failure that is not
    the input's.
    """
    logging.getLogger("scenarios").info("traceback of the internal error", exc_info=err)
    return fail(f"internal error during {during}: {type(err).__name__}: {err} (a defect of "
                f"drmpc, please report it with the scenario file; -v shows the traceback; "
                f"nothing was written)", code=1)


def caused_by_interrupt(err: BaseException | None) -> bool:
    """Whether ``err`` was raised because a Ctrl-C arrived inside a C extension.

    A KeyboardInterrupt delivered while CasADi or numpy runs C code can surface as another
    exception (e.g. ``SystemError: ... returned a result with an exception set``) whose
    cause or context chain holds the KeyboardInterrupt.
    """
    seen = set()
    while err is not None and id(err) not in seen:
        if isinstance(err, KeyboardInterrupt):
            return True
        seen.add(id(err))
        err = err.__cause__ or err.__context__
    return False


def interrupted(out: Path | None) -> typer.Exit:
    """Say ``interrupted`` (and where finished runs are kept); return exit 130."""
    where = f"; finished runs are kept in {out} and the same command resumes" if out else ""
    sys.stderr.write(f"interrupted{where}\n")
    return typer.Exit(code=EXIT_INTERRUPTED)


_NOT_WRITING = Path("\x00")   # no file path can hold NUL


@contextlib.contextmanager
def cli_errors(during: str | None = None, *, out: Path | None = _NOT_WRITING,
               kept: Path | None = None) -> Iterator[None]:
    """End a command's stage the documented way when something escapes it.

    A refused input (:class:`~scenarios.errors.ScenarioPackageError`): its lines, exit 2.
    With ``out``, an OS error: ``--out OUT: cannot write: ...``, exit 2 (without, it goes on
    to :func:`~scenarios.io.exits.guarded`, or is a defect). Ctrl-C, also when it surfaces
    as another error from C code: ``interrupted`` (and, with ``kept``, where the finished
    runs are), exit 130. With ``during``, any other error is a defect: one line naming the
    stage, exit 1; without, it goes on unchanged.

    Parameters
    ----------
    during : str, optional
        The stage, for the defect's line (``"the run"``).
    out : pathlib.Path or None, optional
        The ``--out`` being written (None: the option's default, printed as given).
    kept : pathlib.Path, optional
        The campaign folder whose finished runs a Ctrl-C keeps.
    """
    try:
        yield
    except typer.Exit:
        raise
    except ScenarioPackageError as exc:
        raise fail(exc) from None
    except StreamError:  # stdout failed (a full device): guarded says so, not a defect
        raise
    except OSError as exc:
        if out is _NOT_WRITING:
            if during is None:
                raise
            raise internal_error(exc, during) from None
        raise fail(f"--out {out}: cannot write: {os_error_text(exc)}") from None
    except KeyboardInterrupt:
        raise interrupted(kept) from None
    except Exception as err:
        if during is None:
            raise
        if caused_by_interrupt(err):
            raise interrupted(kept) from None
        raise internal_error(err, during) from None


def _jsonable(value: Any) -> Any:
    """Plain JSON values: NaN and inf become null, numpy scalars Python numbers."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, str):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def print_json(data: Any) -> None:
    """Print ``data`` as JSON on stdout (NaN as null)."""
    sys.stdout.write(json.dumps(_jsonable(data), indent=2) + "\n")
