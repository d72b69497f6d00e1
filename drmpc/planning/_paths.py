"""Private helpers: polylines given as arrays, checked, and as shapely LineStrings."""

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
    if not np.all(np.isfinite(arr)):
        raise ShapeError(f"{name} must be finite")
    return arr


def dedupe(path: np.ndarray) -> np.ndarray:
    """Drop repeated consecutive waypoints (at least one row)."""
    keep = np.concatenate([[True], np.any(np.diff(path, axis=0) != 0.0, axis=1)])
    return path[keep]


def path_line(path: np.ndarray) -> shapely.LineString | None:
    """Return the path as a LineString, or None if it has zero length."""
    pts = dedupe(path)
    if pts.shape[0] < 2:
        return None
    return shapely.LineString(pts)
