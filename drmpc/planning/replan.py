"""When to plan again: the path is blocked, the robot is off it, or its progress stalled."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import shapely

from drmpc.planning._paths import as_points, dedupe
from drmpc.planning.plan import Plan
from drmpc.planning.world import Circles, FinishLine, as_circles
from robots.errors import ConfigurationError
from robots.validation import real

__all__ = ["ReplanCheck", "ReplanCriteria", "check_replan"]


@dataclass(frozen=True)
class ReplanCriteria:
    """Thresholds of :func:`check_replan`, validated once.

    Attributes
    ----------
    window : float
        Length of the stall window (s).
    min_speed : float
        Slowest progress along the path that is not a stall (m/s): the robot stalls if it
        advances less than ``min_speed * window`` metres over ``window`` seconds.
    max_deviation : float
        Largest distance to the path that is not off the path (m).
    goal_tolerance : float
        Distance to the path's end within which the robot is at the goal and cannot stall
        (m).
    """

    window: float = 1.0
    min_speed: float = 0.1
    max_deviation: float = 0.5
    goal_tolerance: float = 0.2

    def __post_init__(self) -> None:
        object.__setattr__(self, "window", real(self.window, "ReplanCriteria.window (s)",
                                                low=0.0, low_open=True))
        object.__setattr__(self, "min_speed", real(self.min_speed,
                                                   "ReplanCriteria.min_speed (m/s)", low=0.0))
        object.__setattr__(self, "max_deviation", real(
            self.max_deviation, "ReplanCriteria.max_deviation (m)", low=0.0))
        object.__setattr__(self, "goal_tolerance", real(
            self.goal_tolerance, "ReplanCriteria.goal_tolerance (m)", low=0.0))


_DEFAULT = ReplanCriteria()


@dataclass(frozen=True)
class ReplanCheck:
    """Verdict of :func:`check_replan` and the figures behind it.

    Attributes
    ----------
    blocked : bool
        The rest of the path (from the robot's foot on it to its end) comes closer than
        ``radius + body_radius`` to an obstacle centre, or the straight segment from the
        robot to its foot does (the robot is on the other side of an obstacle).
    stalled : bool
        Over the last ``window`` seconds the foot advanced less than ``min_speed * window``
        metres along the path, the robot not being at the goal.
    off_path : bool
        The robot is farther than ``max_deviation`` metres from the path.
    progress : float
        Arc length gained over the window (m); ``nan`` if the history is shorter.
    deviation : float
        Distance from the robot to the path (m).
    s : float
        Arc length of the robot's foot on the path (m).
    at_goal : bool
        Within ``goal_tolerance`` of the path's end, or past the finish line.
    cpu_time : float
        CPU time of the check (s, ``time.thread_time``).
    wall_time : float
        Wall time of the check (s).
    """

    blocked: bool
    stalled: bool
    off_path: bool
    progress: float
    deviation: float
    s: float
    at_goal: bool
    cpu_time: float
    wall_time: float

    @property
    def replan(self) -> bool:
        """Whether any criterion asks for a new plan."""
        return self.blocked or self.stalled or self.off_path

    @property
    def reasons(self) -> tuple[str, ...]:
        """Names of the criteria that hold (``"blocked"``, ``"stalled"``, ``"off_path"``)."""
        return tuple(name for name in ("blocked", "stalled", "off_path") if getattr(self, name))


def check_replan(
    plan: Plan,
    positions: np.ndarray,
    dt: float,
    obstacles: object = (),
    body_radius: float = 0.0,
    criteria: ReplanCriteria = _DEFAULT,
) -> ReplanCheck:
    """Whether the robot should plan again, from its recent positions.

    Parameters
    ----------
    plan : Plan
        The current plan (with a path).
    positions : numpy.ndarray
        Robot positions (m) since the plan was made (or at least the last ``window``
        seconds of them), oldest first, one every ``dt`` seconds, shape ``(M, 2)`` (states
        ``(M, 3)`` are accepted; the last row is the present).
    dt : float
        Time between two rows of ``positions`` (s), e.g. the MPC period.
    obstacles : sequence
        The obstacles now: ``((c_x, c_y), radius)`` pairs or objects with ``center`` and
        ``radius`` (m), e.g. the map's, or a map that changed since the plan.
    body_radius : float
        Robot radius (m).
    criteria : ReplanCriteria
        The thresholds (default: 1 s window, 0.1 m/s, 0.5 m, 0.2 m).

    Returns
    -------
    ReplanCheck
    """
    c0, w0 = time.thread_time(), time.perf_counter()
    if not isinstance(plan, Plan) or not plan.ok or plan.track is None:   # None iff not OK
        raise ConfigurationError("plan must be a Plan with a path (status OK)")
    pos = np.asarray(positions, dtype=float)
    if pos.ndim == 2 and pos.shape[1] == 3:
        pos = pos[:, :2]
    pos = as_points(pos, "positions")
    dt = real(dt, "dt (s)", low=0.0, low_open=True)
    if not isinstance(criteria, ReplanCriteria):
        raise ConfigurationError(f"criteria must be a ReplanCriteria, got "
                                 f"{type(criteria).__name__}")
    window, min_speed = criteria.window, criteria.min_speed
    max_deviation, goal_tolerance = criteria.max_deviation, criteria.goal_tolerance
    centers, radii = as_circles(obstacles)
    body = real(body_radius, "body_radius (m)", low=0.0)
    track = plan.track
    path = track.path
    n_back = int(round(window / dt))
    full = pos.shape[0] >= n_back + 1
    p = pos[-1]
    fx, fy, s, seg = track.locate(p)                       # the robot's foot on the path
    foot = np.array([fx, fy])
    deviation = float(np.hypot(float(p[0]) - fx, float(p[1]) - fy))
    total = track.length
    if isinstance(plan.goal, FinishLine):
        at_goal = plan.goal.reached(p) or total - s <= goal_tolerance
    else:
        at_goal = bool(np.hypot(*(p - path[-1])) <= goal_tolerance)
    progress = s - track.arc(pos[-(n_back + 1)]) if full else float("nan")
    stalled = bool(np.isfinite(progress) and progress < min_speed * window and not at_goal)
    blocked = False
    if centers.shape[0]:
        # robot -> foot -> rest of the path, as one polyline
        rest = dedupe(np.concatenate(((p, foot), path[seg + 1:])))
        geom = shapely.linestrings(rest) if rest.shape[0] > 1 else shapely.points(rest[0])
        points = (obstacles.points if isinstance(obstacles, Circles)
                  else shapely.points(centers))
        blocked = bool(np.any(shapely.distance(geom, points) < radii + body))
    return ReplanCheck(blocked=blocked, stalled=stalled, off_path=deviation > max_deviation,
                       progress=progress, deviation=deviation, s=s, at_goal=bool(at_goal),
                       cpu_time=time.thread_time() - c0, wall_time=time.perf_counter() - w0)
