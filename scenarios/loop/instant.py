"""What the closed loop knows at one MPC instant: the argument of every feed and policy."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Instant"]


@dataclass(frozen=True, eq=False)
class Instant:
    """The measured state and the loop's clock at MPC instant ``j``.

    Attributes
    ----------
    j : int
        Index of the MPC instant (``0, 1, ...``; one every ``m`` plant steps).
    k : int
        Plant step of the instant, ``k = j m`` (the predictors' time argument).
    x : numpy.ndarray, shape (3,)
        Measured state ``(p_x, p_y, theta)``, metres and radians.
    d_held : numpy.ndarray, shape (2,)
        Wheel speeds held over the period that just ended, rad/s (zeros at ``j = 0``). The
        controller chooses the input of the coming period only after it has been fed, so
        this is the newest input a feed can build an ambiguity set for
        (:class:`scenarios.loop.feeds.LearnedSetFeed`).
    alpha_star : numpy.ndarray, shape (p,)
        The true weights ``alpha*`` of the zone at ``x`` (known in simulation only; the
        oracle is fed them, every result records them).
    obstacles : drmpc.ObstacleForecast or None
        The moving obstacles as the robot learned them from their measured positions, over
        the horizon (:mod:`scenarios.sim.traffic`); ``None`` when none moves.
    """

    j: int
    k: int
    x: np.ndarray
    d_held: np.ndarray
    alpha_star: np.ndarray
    obstacles: Any = None
