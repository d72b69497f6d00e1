"""A time-parametrized reference along a planned path, for an MPC of horizon N and period dt."""

from __future__ import annotations

import math

import numpy as np

from drmpc.planning._paths import Track, as_track
from robots.validation import finite_array, integer, real

__all__ = ["path_progress", "plan_reference", "reference_states"]


def path_progress(path: np.ndarray, position: np.ndarray) -> float:
    """Arc length (m) of the point of the path nearest to ``position``.

    Parameters
    ----------
    path : numpy.ndarray or Plan
        Waypoints (m), shape ``(W, 2)``, or the plan.
    position : numpy.ndarray
        Robot position (m), shape ``(2,)``, or a state ``(3,)`` whose first two entries are
        the position.

    Returns
    -------
    float
        In ``[0, length of the path]``.
    """
    p = finite_array(np.asarray(position, dtype=float).reshape(-1)[:2], (2,), "position (m)")
    return as_track(path).arc(p)


def _stage_arc(path: object, position: object, horizon: object, dt: object,
               speed: object) -> tuple[Track, float, float, int]:
    """Return the path's track, the robot's arc length ``s_0`` (m), the step (m) and ``N``."""
    track = as_track(path)
    p = np.asarray(position, dtype=float).reshape(-1)[:2]
    if p.shape != (2,) or not (math.isfinite(p[0]) and math.isfinite(p[1])):
        p = finite_array(p, (2,), "position (m)")           # raises, naming the argument
    # the checks of robots.validation, skipped for plain positive numbers (the hot path)
    n = horizon if type(horizon) is int and horizon >= 1 else integer(horizon, "horizon",
                                                                       low=1)
    if type(dt) is float and type(speed) is float and 0.0 < dt < math.inf and \
            0.0 < speed < math.inf:
        step = dt * speed
    else:
        step = (real(dt, "dt (s)", low=0.0, low_open=True)
                * real(speed, "speed (m/s)", low=0.0, low_open=True))
    return track, track.arc(p), step, n


def plan_reference(path: np.ndarray, position: np.ndarray, horizon: int, dt: float,
                   speed: float, *, extend: bool = False) -> np.ndarray:
    """Positions to track at stages ``1..N`` along the path.

    The robot's position is projected onto the path (arc length ``s_0``); stage ``j`` tracks
    the point of arc length ``s_0 + j * speed * dt``.

    Parameters
    ----------
    path : numpy.ndarray or Plan
        Waypoints (m), shape ``(W, 2)``, or the plan (faster: its segments are cached).
    position : numpy.ndarray
        Robot position (m), shape ``(2,)``, or a state ``(3,)``.
    horizon : int
        Number of stages ``N``.
    dt : float
        MPC period (s).
    speed : float
        Cruise speed of the reference point (m/s).
    extend : bool
        What happens past the path's end: ``False`` holds the end point (a goal point);
        ``True`` continues straight along the last segment (a finish line, which the robot
        should cross at speed rather than stop on; ``Plan.finish_line``).

    Returns
    -------
    numpy.ndarray
        Shape ``(N, 2)`` (m). ``drmpc``'s controllers take a path of shape ``(N + 1, 2)``
        whose row 0 is ignored: ``numpy.vstack([position[:2], reference])``.
    """
    track, s0, step, n = _stage_arc(path, position, horizon, dt, speed)
    return np.array(track.points_at(s0, step, n, extend)).reshape(n, 2)


def reference_states(path: np.ndarray, position: np.ndarray, horizon: int, dt: float,
                     speed: float, *, extend: bool = False, heading: float | None = None
                     ) -> np.ndarray:
    """Poses along the path at stages ``1..N``: positions and the path's direction.

    A warm start or a heading reference: the heading of stage ``j`` is the direction of the
    path segment under its reference point (the last segment past the end), unwrapped to
    within pi of ``heading``.

    Parameters
    ----------
    path, position, horizon, dt, speed, extend
        As in :func:`plan_reference`.
    heading : float or None
        Current heading (rad) the angles are unwrapped to; ``None``: ``position[2]`` if a
        state ``(3,)`` is given, else 0.

    Returns
    -------
    numpy.ndarray
        Shape ``(N, 3)``: ``(p_x, p_y, theta)`` in m, m, rad.
    """
    track, s0, step, n = _stage_arc(path, position, horizon, dt, speed)
    pos = np.array(track.points_at(s0, step, n, extend)).reshape(n, 2)
    s = s0 + step * np.arange(1, n + 1)
    if heading is None:
        flat = np.asarray(position, dtype=float).reshape(-1)
        heading = float(flat[2]) if flat.size >= 3 else 0.0
    heading = real(heading, "heading (rad)")
    if track.path.shape[0] == 1:
        theta = np.full(s.size, heading)
    else:
        seg = np.minimum(np.searchsorted(track.cum, s, side="right") - 1, track.dx.size - 1)
        theta = np.arctan2(track.dy[seg], track.dx[seg])
    theta = heading + np.angle(np.exp(1j * (theta - heading)))
    return np.column_stack([pos, theta])
