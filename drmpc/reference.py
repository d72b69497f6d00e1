"""What the controllers track: a reference path or a goal."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drmpc.errors import ShapeError
from robots.validation import real


@dataclass(frozen=True)
class Goal:
    """A goal position approached along a straight line at a cruise speed.

    Attributes
    ----------
    position : tuple of float
        Goal ``(x, y)`` (m).
    speed : float or None
        Speed of the reference point (m/s); ``None`` uses ``MPCConfig.cruise_speed``.
    """

    position: tuple[float, float]
    speed: float | None = None

    def __post_init__(self) -> None:
        g = np.asarray(self.position, dtype=float)
        if g.shape != (2,) or not np.all(np.isfinite(g)):
            raise ShapeError(f"Goal.position must be 2 finite numbers, got {self.position!r}")
        if self.speed is not None:
            object.__setattr__(self, "speed",
                               real(self.speed, "Goal.speed (m/s)", low=0.0, low_open=True))
        object.__setattr__(self, "position", (float(g[0]), float(g[1])))


def reference_positions(
    reference: object, p0: np.ndarray, horizon: int, dt: float, cruise_speed: float
) -> np.ndarray:
    """Positions to track at stages 1..N.

    Parameters
    ----------
    reference : Goal or array_like
        A :class:`Goal`, a goal position of shape ``(2,)``, or a path of shape ``(N + 1, 2)``
        whose row ``j`` is the target at stage ``j`` (row 0, the present, is ignored);
        anything else raises :class:`ShapeError`.
    p0 : numpy.ndarray
        Current position (m), shape ``(2,)``.
    horizon : int
        ``N``.
    dt : float
        MPC period (s).
    cruise_speed : float
        Default speed of the reference point for a goal (m/s).

    Returns
    -------
    numpy.ndarray
        Shape ``(N, 2)`` (m). For a goal, the points ``p_0 + min(j v dt, ||g - p_0||) u`` on the
        segment from the current position ``p_0`` to the goal ``g`` (``u`` the unit direction).
    """
    if isinstance(reference, Goal):
        goal = np.asarray(reference.position)
        speed = cruise_speed if reference.speed is None else reference.speed
    else:
        try:
            arr = np.asarray(reference, dtype=float)
        except (TypeError, ValueError):
            raise ShapeError(f"reference must be a Goal, a (2,) goal or an ({horizon + 1}, "
                                 f"2) path, got {reference!r}") from None
        if arr.shape not in ((horizon + 1, 2), (2,)):
            raise ShapeError(
                f"reference must be a Goal, a (2,) goal or an ({horizon + 1}, 2) path, "
                f"got shape {arr.shape}"
            )
        if not np.isfinite(arr).all():
            raise ShapeError(f"reference must be finite, got {arr}")
        if arr.shape == (horizon + 1, 2):
            return arr[1:].copy()
        goal, speed = arr, cruise_speed
    p0 = np.asarray(p0, dtype=float)
    delta = goal - p0
    dist = math.sqrt(delta.dot(delta))   # np.linalg.norm's own computation of a vector
    if dist < 1e-12:
        return np.tile(goal, (horizon, 1))
    along = np.minimum(speed * dt * np.arange(1, horizon + 1), dist)
    return p0 + along[:, None] * (delta / dist)


def reference_headings(positions: np.ndarray, p0: np.ndarray, theta0: float,
                       min_step: float = 0.02) -> np.ndarray:
    """Headings along the reference, unwrapped to the current heading.

    Parameters
    ----------
    positions : numpy.ndarray
        Reference positions at stages 1..N (m), shape ``(N, 2)``.
    p0 : numpy.ndarray
        Current position (m), shape ``(2,)``.
    theta0 : float
        Current heading (rad).
    min_step : float
        Segments shorter than this (m) do not define a heading; they inherit the previous one,
        the current heading for the first stage (so a robot at its goal is not asked to turn).

    Returns
    -------
    numpy.ndarray
        ``theta_ref_j`` (rad), shape ``(N,)``, each within pi of the current heading.
    """
    theta0 = float(theta0)
    pts = np.concatenate((np.asarray(p0, dtype=float).reshape(1, -1), positions))
    seg = np.diff(pts, axis=0)  # segment into stage j from stage j-1
    length = np.sqrt(np.add.reduce(seg * seg, axis=1))   # np.linalg.norm(seg, axis=1)
    theta = np.arctan2(seg[:, 1], seg[:, 0])
    # forward fill: each stage takes the direction of the last segment long enough to define one
    valid = length >= min_step
    last_valid = np.maximum.accumulate(np.where(valid, np.arange(valid.size), -1))
    out = np.where(last_valid >= 0, theta[np.maximum(last_valid, 0)], theta0)
    return theta0 + np.angle(np.exp(1j * (out - theta0)))
