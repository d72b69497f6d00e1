"""One controller, one thread: concurrent entry into a controller is refused.

A controller carries state from one ``solve`` to the next (the previous plan for the warm
start and the rate limits, the solver's workspace, which Clarabel and CasADi update in
place). Two threads that share one controller would interleave two closed loops in that
state: with a lock each would warm-start from the other's plan, silently; without one the
solver's workspace is entered twice (Clarabel raised ``RuntimeError('Already borrowed')``).
:func:`exclusive` therefore detects the second entry and raises
:class:`~drmpc.errors.ConcurrentUseError`: build one controller per thread (building is
cheap next to a run), or use processes.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterator

from drmpc.errors import ConcurrentUseError

__all__ = ["exclusive"]

_GUARD = threading.Lock()
"""Held only while the owner of a controller is tested and set (never during a solve)."""

_OWNER = "_drmpc_owner_thread"
"""Attribute of a controller that holds the thread inside it (absent when none is)."""


@contextlib.contextmanager
def exclusive(controller: object, what: str = "solve") -> Iterator[None]:
    """Enter ``controller`` for the calling thread; refuse a second thread meanwhile.

    Re-entry from the same thread (a method calling another) is allowed.

    Parameters
    ----------
    controller : object
        The controller (its ``__dict__`` records the thread inside it).
    what : str
        The method entered, for the message.

    Raises
    ------
    ConcurrentUseError
        If another thread is inside ``controller``.
    """
    me = threading.get_ident()
    with _GUARD:
        owner = controller.__dict__.get(_OWNER)
        if owner is not None and owner != me:
            raise ConcurrentUseError(
                f"{type(controller).__name__}.{what}: this controller is in use by another "
                "thread; a controller is not shared between threads (it carries the plan "
                "of its own closed loop): build one controller per thread")
        controller.__dict__[_OWNER] = me
    try:
        yield
    finally:
        if owner is None:   # the outermost entry of this thread leaves
            with _GUARD:
                controller.__dict__.pop(_OWNER, None)
