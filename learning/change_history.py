"""The learner's record of the changes it detected: when, and how far the weights jumped.

A risk layer that plans ahead (``drmpc.risk.jumps``) reads it to keep room for the next jump
of the road: how often changes come (the times) and how large they are (the jumps of the
weights, ``alpha`` re-estimated on the window the detector kept less ``alpha`` on the window
before the cut). Nothing here knows the map: it is what the detector has seen.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

__all__ = ["CHANGE_RECORD", "ChangeHistory", "ChangeRecorder"]

CHANGE_RECORD = 32
"""Most recent detected changes kept (older ones are forgotten; ``n_changes`` counts all)."""


@dataclass(frozen=True, eq=False)
class ChangeHistory:
    """What the learner's change detector has seen so far (read-only arrays).

    Attributes
    ----------
    t : int
        The learner's time index (updates so far, plant steps in the closed loop).
    times : numpy.ndarray
        ``t`` right after each kept detection, shape ``(k,)``, ascending, ``k <=``
        :data:`CHANGE_RECORD`.
    jumps : numpy.ndarray
        ``alpha_after - alpha_before`` of each kept detection, shape ``(k, p)`` (the
        weights' units).
    n_changes : int
        Detections since the start (or the last reset), ``>= k``.
    """

    t: int
    times: np.ndarray
    jumps: np.ndarray
    n_changes: int


class ChangeRecorder:
    """A bounded record of detections, turned into a :class:`ChangeHistory` on demand.

    Parameters
    ----------
    p : int
        Number of weights.
    keep : int
        Detections kept (:data:`CHANGE_RECORD`).
    """

    def __init__(self, p: int, keep: int = CHANGE_RECORD) -> None:
        self.p = int(p)
        self._times: deque[int] = deque(maxlen=keep)
        self._jumps: deque[np.ndarray] = deque(maxlen=keep)
        self.n_changes = 0
        self._frozen: tuple[np.ndarray, np.ndarray] | None = None

    def record(self, t: int, alpha_before: np.ndarray, alpha_after: np.ndarray) -> None:
        """Add a detection at time ``t`` with the weights before and after the cut."""
        self._times.append(int(t))
        self._jumps.append(np.asarray(alpha_after, dtype=float)
                           - np.asarray(alpha_before, dtype=float))
        self.n_changes += 1
        self._frozen = None

    def clear(self) -> None:
        """Forget every detection."""
        self._times.clear()
        self._jumps.clear()
        self.n_changes = 0
        self._frozen = None

    def history(self, t: int) -> ChangeHistory:
        """Return the record at the learner's time ``t``."""
        if self._frozen is None:
            times = np.array(self._times, dtype=np.int64)
            jumps = (np.array(self._jumps, dtype=float) if self._jumps
                     else np.zeros((0, self.p)))
            times.setflags(write=False)
            jumps.setflags(write=False)
            self._frozen = (times, jumps)
        times, jumps = self._frozen
        return ChangeHistory(t=int(t), times=times, jumps=jumps, n_changes=self.n_changes)
