"""A Ctrl-C is remembered, so that a library that swallows it cannot make a command go on.

Python's SIGINT handler raises :class:`KeyboardInterrupt` in the main thread at whatever
line of Python it is running, and library code does not always let it through. CasADi's
Python layer converts a numpy argument of a ``casadi.Function`` call with
``casadi.casadi.DM_from_array``, which wraps ``m.astype(float)`` in a bare ``except:``
(casadi 3.8.2): a Ctrl-C that lands on that line is caught there, the conversion is tried
again and succeeds, and the call returns as if nothing had happened. ``drmpc run`` then
drove its scenario to the end and exited 0 (issue 21, about 1 Ctrl-C in 45 in
``tests/corpus/test_interrupts.py``; ``benchmarks/interrupt_hunt.py`` finds the place).

:func:`latch`, around every command (:func:`scenarios.io.exits.guarded`), installs a handler
that also sets a flag before raising; :func:`check`, called after every MPC period (through
:func:`scenarios.io.timeout.check`), raises :class:`KeyboardInterrupt` again while the flag
is set; and a command body that ends normally with the flag set raises it at the end of
the block. So a swallowed Ctrl-C costs at most one MPC period (or the rest of the command's
work outside the loop), never the run.

A process that starts with SIGINT ignored (a background job of a non-interactive shell) or
with another handler keeps it: :func:`latch` only replaces Python's default handler.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from dataclasses import dataclass

__all__ = ["Latch", "check", "latch", "pending"]

_state = {"pending": False}
"""Set by the handler (a plain assignment: a lock here could deadlock a handler that runs
while the main thread holds it)."""


@dataclass
class Latch:
    """What :func:`latch` saw: ``pending`` is true if a Ctrl-C came while it was active."""

    installed: bool = False
    pending: bool = False


def _on_sigint(signum: int, frame: object) -> None:
    """SIGINT: remember it, then do what Python's default handler does."""
    _state["pending"] = True
    raise KeyboardInterrupt


def pending() -> bool:
    """Whether a Ctrl-C has come inside the active :func:`latch` (and it has not ended)."""
    return _state["pending"]


def check() -> None:
    """Raise :class:`KeyboardInterrupt` if a Ctrl-C came inside the active :func:`latch`.

    Only in the main thread (where the handler runs and the command waits); elsewhere it
    does nothing. The flag stays set until the latch ends, so a second swallow is caught by
    the next check.
    """
    if _state["pending"] and threading.current_thread() is threading.main_thread():
        raise KeyboardInterrupt


@contextlib.contextmanager
def latch() -> Iterator[Latch]:
    """Remember a Ctrl-C inside the block; re-raise it if the block ends normally.

    Installs the remembering handler only in the main thread and only over Python's
    default handler (:func:`signal.default_int_handler`); otherwise (SIGINT ignored,
    another handler, a nested latch) the block runs unchanged. On leaving, the previous
    handler is restored and the flag cleared; the returned :class:`Latch` keeps whether a
    Ctrl-C came, for a caller that sees the block end by another exception (an exit code).

    Yields
    ------
    Latch
        ``installed``: the handler was installed; ``pending``: set on leaving.
    """
    state = Latch()
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield state
        return
    _state["pending"] = False
    previous = signal.signal(signal.SIGINT, _on_sigint)
    state.installed = True
    try:
        yield state
    finally:
        signal.signal(signal.SIGINT, previous)
        state.pending = _state["pending"]
        _state["pending"] = False
    if state.pending:
        raise KeyboardInterrupt
