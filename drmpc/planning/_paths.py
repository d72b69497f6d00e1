"""Private helpers: polylines given as arrays, checked, projected onto, as LineStrings."""

from __future__ import annotations

import numpy as np
import shapely

from robots.errors import ShapeError


def as_points(value: object, name: str) -> np.ndarray:
    """Return ``value`` as a finite float array of shape ``(W >= 1, 2)`` (m).

    Raises
    ------
    ShapeError
        Naming ``name`` if the value is not numeric, has another shape or is not finite.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError(f"{name} must be numeric with shape (W >= 1, 2), got {value!r}"
                         ) from None
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 1:
        raise ShapeError(f"{name} must have shape (W >= 1, 2), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ShapeError(f"{name} must be finite")
    return arr


def dedupe(path: np.ndarray) -> np.ndarray:
    """Drop repeated consecutive waypoints (at least one row remains)."""
    if path.shape[0] < 2:
        return path
    keep = np.empty(path.shape[0], dtype=bool)
    keep[0] = True
    keep[1:] = (path[1:] != path[:-1]).any(axis=1)
    return path[keep]


def path_line(path: np.ndarray) -> shapely.LineString | None:
    """Return the path as a LineString, or None if it has zero length."""
    pts = dedupe(path)
    if pts.shape[0] < 2:
        return None
    return shapely.LineString(pts)


def project(path: np.ndarray, points: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Nearest points of a deduplicated polyline (numpy, all points at once).

    Parameters
    ----------
    path : numpy.ndarray
        Waypoints without repeats (m), shape ``(W, 2)``.
    points : numpy.ndarray
        Query points (m), shape ``(M, 2)``.

    Returns
    -------
    feet : numpy.ndarray
        Shape ``(M, 2)`` (m).
    s : numpy.ndarray
        Arc length of each foot (m), shape ``(M,)``; the first segment wins a tie.
    seg : numpy.ndarray
        Index of the segment holding each foot, shape ``(M,)``.
    cum : numpy.ndarray
        Arc length at each waypoint (m), shape ``(W,)``.
    """
    if path.shape[0] < 2:
        m = points.shape[0]
        return np.tile(path[0], (m, 1)), np.zeros(m), np.zeros(m, dtype=int), np.zeros(1)
    ax, ay = path[:-1, 0], path[:-1, 1]
    dx, dy = path[1:, 0] - ax, path[1:, 1] - ay
    len2 = dx * dx + dy * dy
    seg_len = np.sqrt(len2)
    cum = np.empty(path.shape[0])
    cum[0] = 0.0
    np.cumsum(seg_len, out=cum[1:])
    wx = points[:, 0, None] - ax
    wy = points[:, 1, None] - ay
    t = np.minimum(np.maximum((wx * dx + wy * dy) / len2, 0.0), 1.0)
    ox, oy = wx - t * dx, wy - t * dy
    i = (ox * ox + oy * oy).argmin(axis=1)
    ti = t[np.arange(points.shape[0]), i]
    feet = np.column_stack([ax[i] + ti * dx[i], ay[i] + ti * dy[i]])
    return feet, cum[i] + ti * seg_len[i], i, cum
