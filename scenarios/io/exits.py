"""How the command line ends: errors, OS errors and interrupts as exit codes and one line.

Every ``drmpc`` command is wrapped in :func:`guarded`, which turns what escapes its own
handling into the documented exits (``docs/reliability.md``):

* an error raised on purpose by :mod:`scenarios` (:class:`~scenarios.errors.ScenarioPackageError`,
  e.g. a refused campaign folder): one line ``error: ...``, exit code 2;
* an :class:`OSError` (a full disk, a permission, a folder where a file belongs, a symlink
  loop, a closed stream): one line naming the path and what is wrong
  (:func:`scenarios.io.safe_io.os_error_text`), exit code 2: it is the environment's, not a
  defect of drmpc;
* Ctrl-C: ``interrupted``, exit code 130, also when a library swallowed the
  :class:`KeyboardInterrupt` and the command went on (:mod:`scenarios.io.interrupts`).

:func:`prepare_streams` (called by the console script before the command) makes the standard
streams safe to print to: text that the stream's encoding cannot hold is escaped instead of
raising, a closed stdout is refused with one line before anything runs, and a failed write
to stdout names it.
"""

from __future__ import annotations

import codecs
import errno
import functools
import os
import sys
from collections.abc import Callable
from typing import Any, TypeVar

import typer

from scenarios.errors import ScenarioPackageError, printable
from scenarios.io.interrupts import Latch, latch
from scenarios.io.safe_io import os_error_text

__all__ = ["EXIT_INPUT", "EXIT_INTERRUPTED", "EXIT_PIPE", "StreamError", "guarded",
           "prepare_streams", "say_error"]

EXIT_INPUT = 2
"""Exit code of an input or environment error (a file, an option, the OS)."""
EXIT_INTERRUPTED = 130
"""Exit code after Ctrl-C."""
EXIT_PIPE = 141
"""Exit code when the reader of stdout has gone (``drmpc scenarios | head -1``): 128 + SIGPIPE,
what a shell reports for a program killed by it; nothing more is printed."""

F = TypeVar("F", bound=Callable[..., Any])


def say_error(text: str) -> None:
    """Write ``error: <text>`` lines to stderr (escaped: one line per problem); never raise."""
    for line in str(text).split("\n"):
        try:
            sys.stderr.write(f"error: {printable(line)}\n")
            sys.stderr.flush()
        except (OSError, ValueError, AttributeError):  # no stderr left: the exit code says it
            return


class StreamError(OSError):
    """A write to stdout failed (the stream is named in the message)."""


def guarded(command: F) -> F:
    """Wrap a command: escaped errors, OS errors and Ctrl-C become the documented exits.

    A Ctrl-C that came while the command ran ends it with ``interrupted`` and exit 130
    however the command ended: also when a library swallowed the KeyboardInterrupt and the
    command went on to its end, or turned it into another error
    (:func:`scenarios.io.interrupts.latch`).
    """
    documented = _documented_exits(command)

    @functools.wraps(command)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        state = Latch()
        try:
            with latch() as state:
                return documented(*args, **kwargs)
        except KeyboardInterrupt:   # the latch's: the command ended normally after a Ctrl-C
            _say_interrupted()
            raise typer.Exit(EXIT_INTERRUPTED) from None
        except typer.Exit as stop:
            if state.pending and stop.exit_code != EXIT_INTERRUPTED:
                _say_interrupted()
                raise typer.Exit(EXIT_INTERRUPTED) from None
            raise
        except Exception:
            if not state.pending:
                raise
            _say_interrupted()
            raise typer.Exit(EXIT_INTERRUPTED) from None

    return wrapper  # type: ignore[return-value]


def _documented_exits(command: F) -> F:
    """Turn what escapes ``command`` into the documented exits (:func:`guarded`'s core)."""
    @functools.wraps(command)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return command(*args, **kwargs)
        except typer.Exit:
            raise
        except ScenarioPackageError as err:
            say_error(str(err))
            raise typer.Exit(EXIT_INPUT) from None
        except StreamError as err:
            if err.errno == errno.EPIPE:
                raise typer.Exit(EXIT_PIPE) from None
            say_error(f"stdout: {os_error_text(err)}")
            raise typer.Exit(EXIT_INPUT) from None
        except OSError as err:
            say_error(os_error_text(err))
            raise typer.Exit(EXIT_INPUT) from None
        except KeyboardInterrupt:
            _say_interrupted()
            raise typer.Exit(EXIT_INTERRUPTED) from None

    return wrapper  # type: ignore[return-value]


def _say_interrupted() -> None:
    try:
        sys.stderr.write("interrupted\n")
    except (OSError, ValueError, AttributeError):
        pass


class _Stdout:
    """A proxy of ``sys.stdout`` whose failed writes raise :class:`StreamError`."""

    def __init__(self, stream: Any) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except OSError as err:
            raise StreamError(err.errno, err.strerror) from None

    def flush(self) -> None:
        try:
            self._stream.flush()
        except OSError as err:
            raise StreamError(err.errno, err.strerror) from None

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def _escape(err: UnicodeError) -> tuple[str | bytes, int]:
    """Encode a path's undecodable bytes as they were and escape other characters."""
    if isinstance(err, UnicodeEncodeError):
        chars = err.object[err.start:err.end]
        if all(0xDC80 <= ord(c) <= 0xDCFF for c in chars):  # surrogateescape's
            return bytes(ord(c) - 0xDC00 for c in chars), err.end
        return codecs.backslashreplace_errors(err)
    raise err


ESCAPE = "drmpc.escape"
"""The standard streams' error handler (:func:`_escape`)."""
codecs.register_error(ESCAPE, _escape)


def prepare_streams() -> int | None:
    """Make the standard streams safe to print to; return an exit code if they are not.

    * stderr closed: replaced by ``/dev/null`` (the exit code still tells what happened);
    * stdout closed (``drmpc ... >&-``): one line on stderr and exit code 2, before the
      command runs (its results would be lost);
    * an encoding that cannot hold a character (``LC_ALL=C``, ``PYTHONIOENCODING=ascii``):
      the character is written escaped instead of raising;
    * stdout is wrapped so that a failed write (a full device) names stdout.

    Returns
    -------
    int or None
        An exit code to end with, or None to go on.
    """
    if sys.stderr is None:
        sys.stderr = open(os.devnull, "w")  # noqa: SIM115  (for the process's lifetime)
    for stream in (sys.stdout, sys.stderr):
        if stream is not None and getattr(stream, "errors", None) in ("strict",
                                                                      "surrogateescape"):
            try:  # LC_ALL=C gives surrogateescape, which cannot write a "Δ" either
                stream.reconfigure(errors=ESCAPE)
            except (AttributeError, ValueError, OSError):
                pass
    if sys.stdout is None:
        say_error("stdout is closed: drmpc prints its results there; redirect it to a file "
                  "or to /dev/null")
        return EXIT_INPUT
    sys.stdout = _Stdout(sys.stdout)
    return None
