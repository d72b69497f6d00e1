"""References for the controllers: a goal, or positions along a reference path."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from scenarios.instant import Instant

if TYPE_CHECKING:
    from scenarios.config import Scenario

__all__ = ["Reference", "ScenarioReference", "path_reference"]


class Reference(Protocol):
    """What an MPC tracks: ``reference(now)`` at each instant (a planner is one)."""

    def reset(self) -> None:
        """Forget the state of a previous run (a reference is reused across seeds)."""
        ...

    def __call__(self, now: Instant) -> np.ndarray:
        """Return a goal, shape ``(2,)``, or stage positions, shape ``(N + 1, 2)``, metres."""
        ...


@dataclass(frozen=True, eq=False)
class ScenarioReference:
    """The scenario's goal, or the points of its path ahead of the robot.

    Attributes
    ----------
    goal : numpy.ndarray, shape (2,)
        Goal position, metres (tracked when there is no path).
    path : numpy.ndarray or None, shape (W, 2)
        Reference path, metres.
    horizon : int
        Stages ``N`` of the controller.
    spacing : float
        Arc length between stage targets along the path, metres (cruise speed times the MPC
        period).
    """

    goal: np.ndarray
    path: np.ndarray | None
    horizon: int
    spacing: float

    @classmethod
    def for_scenario(cls, scenario: Scenario, cruise_speed: float) -> ScenarioReference:
        """Return the reference of ``scenario`` for a controller at ``cruise_speed`` m/s."""
        t = scenario.timing
        path = scenario.goal.path
        return cls(goal=np.asarray(scenario.goal.position, dtype=float),
                   path=None if path is None else np.asarray(path, dtype=float),
                   horizon=scenario.controller.horizon,
                   spacing=cruise_speed * t.h * t.steps_per_period)

    def reset(self) -> None:
        """Nothing to forget."""

    def __call__(self, now: Instant) -> np.ndarray:
        """Return the goal, or :func:`path_reference` from the measured position."""
        if self.path is None:
            return self.goal
        return path_reference(self.path, now.x[:2], self.horizon, self.spacing)


def path_reference(path: np.ndarray, position: np.ndarray, horizon: int, spacing: float
                   ) -> np.ndarray:
    """Positions along a polyline ahead of the robot, one per stage.

    The robot's position is projected onto the nearest point of the polyline; stage ``j``
    tracks the point ``j * spacing`` further along it (clipped at the path's end).

    Parameters
    ----------
    path : numpy.ndarray, shape (W, 2)
        Waypoints, metres, ``W >= 2``.
    position : numpy.ndarray, shape (2,)
        Current position of the robot's centre, metres.
    horizon : int
        Number of stages ``N``.
    spacing : float
        Arc length between consecutive stage targets, metres (speed times MPC period).

    Returns
    -------
    numpy.ndarray, shape (N + 1, 2)
        Row 0 is the projection of ``position``, row ``j`` the target of stage ``j``.
    """
    path = np.asarray(path, dtype=float)
    p = np.asarray(position, dtype=float)[:2]
    seg = np.diff(path, axis=0)                       # (W-1, 2)
    seg_len = np.linalg.norm(seg, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])  # arc length at each waypoint
    safe = np.where(seg_len > 0, seg_len, 1.0)
    u = np.clip(np.einsum("ij,ij->i", p - path[:-1], seg) / safe ** 2, 0.0, 1.0)
    foot = path[:-1] + u[:, None] * seg
    i = int(np.argmin(np.linalg.norm(foot - p, axis=1)))
    s0 = cum[i] + u[i] * seg_len[i]
    s = np.minimum(s0 + spacing * np.arange(horizon + 1), cum[-1])
    x = np.interp(s, cum, path[:, 0])
    y = np.interp(s, cum, path[:, 1])
    return np.column_stack([x, y])
