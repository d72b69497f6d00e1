"""A cooperative wall-time limit for one run of a campaign.

:func:`deadline` sets the limit for the code run inside it (per thread, so it works in the
threads of a Dask worker); :func:`check` raises :class:`RunTimeout` once the limit has
passed. The closed loop calls its ``progress(j, J)`` callback after every MPC period, so a
campaign passes :func:`progress_check` there and the run stops within one MPC period of
its limit without any change to the loop (the schema bounds a period to
``MAX_STEPS_PER_PERIOD`` plant steps). A solver call that never returns is not
interrupted; the campaign records the run as timed out as soon as the call does return.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Iterator

from scenarios.io import interrupts

__all__ = ["RunTimeout", "check", "deadline", "progress_check"]

_state = threading.local()


class RunTimeout(Exception):  # noqa: N818  (a timeout is not an error of the program)
    """A run passed its wall-time limit.

    Attributes
    ----------
    limit : float
        The limit, seconds.
    elapsed : float
        Wall time when it was noticed, seconds.
    done, total : int or None
        MPC periods completed and planned, when known.
    """

    def __init__(self, limit: float, elapsed: float, done: int | None = None,
                 total: int | None = None) -> None:
        super().__init__(f"run stopped after {elapsed:.1f} s (limit {limit:g} s)"
                         + (f", {done} of {total} MPC periods done" if total else ""))
        self.limit, self.elapsed, self.done, self.total = limit, elapsed, done, total


@contextlib.contextmanager
def deadline(limit: float | None) -> Iterator[None]:
    """Run the enclosed code under a wall-time limit of ``limit`` seconds (None: no limit).

    Parameters
    ----------
    limit : float or None
        Seconds of wall time from entering the block.
    """
    previous = getattr(_state, "limit", None), getattr(_state, "start", None)
    _state.limit, _state.start = limit, time.perf_counter()
    try:
        yield
    finally:
        _state.limit, _state.start = previous


def check(done: int | None = None, total: int | None = None) -> None:
    """Raise :class:`RunTimeout` if the current thread's limit has passed.

    Also raises :class:`KeyboardInterrupt` again if a Ctrl-C came and a library swallowed
    it (:func:`scenarios.io.interrupts.check`): the closed loop's progress callbacks call
    this after every MPC period.

    Parameters
    ----------
    done, total : int, optional
        Progress, reported in the exception.
    """
    interrupts.check()
    limit = getattr(_state, "limit", None)
    if limit is None:
        return
    elapsed = time.perf_counter() - _state.start
    if elapsed > limit:
        raise RunTimeout(limit, elapsed, done, total)


def progress_check(j: int, total: int) -> None:
    """``progress(j, J)`` callback of the closed loop that enforces the current limit."""
    check(j, total)
