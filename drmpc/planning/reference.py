"""A time-parametrized reference along a planned path, for an MPC of horizon N and period dt."""

from __future__ import annotations

import numpy as np

from drmpc.planning._paths import as_points, dedupe
from drmpc.planning.homotopy import project_onto_path
from robots.validation import finite_array, integer, real

__all__ = ["path_progress", "plan_reference", "reference_states"]


def path_progress(path: np.ndarray, position: np.ndarray) -> float:
    """Arc length (m) of the point of the path nearest to ``position``.

    Parameters
    ----------
    path : numpy.ndarray
        Waypoints (m), shape ``(W, 2)``.
    position : numpy.ndarray
        Robot position (m), shape ``(2,)``, or a state ``(3,)`` whose first two entries are
        the position.

    Returns
    -------
    float
        In ``[0, length of the path]``.
    """
    p = np.asarray(position, dtype=float).reshape(-1)[:2]
    _, s = project_onto_path(path, finite_array(p, (2,), "position (m)")[None])
    return float(s[0])


def _stage_arc(path: np.ndarray, position: object, horizon: object, dt: object,
               speed: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    path = dedupe(as_points(path, "path"))
    p = finite_array(np.asarray(position, dtype=float).reshape(-1)[:2], (2,), "position (m)")
    n = integer(horizon, "horizon", low=1)
    step = (real(dt, "dt (s)", low=0.0, low_open=True)
            * real(speed, "speed (m/s)", low=0.0, low_open=True))
    seg_len = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    _, s0 = project_onto_path(path, p[None])
    s = s0[0] + step * np.arange(1, n + 1)
    return path, cum, s


def plan_reference(path: np.ndarray, position: np.ndarray, horizon: int, dt: float,
                   speed: float, *, extend: bool = False) -> np.ndarray:
    """Positions to track at stages ``1..N`` along the path.

    The robot's position is projected onto the path (arc length ``s_0``); stage ``j`` tracks
    the point of arc length ``s_0 + j * speed * dt``.

    Parameters
    ----------
    path : numpy.ndarray
        Waypoints (m), shape ``(W, 2)`` (``Plan.path``).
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
    path, cum, s = _stage_arc(path, position, horizon, dt, speed)
    if path.shape[0] == 1:
        return np.tile(path[0], (s.size, 1))
    sc = np.minimum(s, cum[-1])
    out = np.column_stack([np.interp(sc, cum, path[:, 0]), np.interp(sc, cum, path[:, 1])])
    if extend:
        d = path[-1] - path[-2]
        out += (s - sc)[:, None] * (d / np.linalg.norm(d))
    return out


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
    pos = plan_reference(path, position, horizon, dt, speed, extend=extend)
    clean, cum, s = _stage_arc(path, position, horizon, dt, speed)
    if heading is None:
        flat = np.asarray(position, dtype=float).reshape(-1)
        heading = float(flat[2]) if flat.size >= 3 else 0.0
    heading = real(heading, "heading (rad)")
    if clean.shape[0] == 1:
        theta = np.full(s.size, heading)
    else:
        seg = np.diff(clean, axis=0)
        i = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, seg.shape[0] - 1)
        theta = np.arctan2(seg[i, 1], seg[i, 0])
    theta = heading + np.angle(np.exp(1j * (theta - heading)))
    return np.column_stack([pos, theta])
