"""Private helpers: polylines given as arrays, checked, and projected onto."""

from __future__ import annotations

import math

import numpy as np

from robots.validation import point_array


def as_points(value: object, name: str) -> np.ndarray:
    """Return ``value`` as a finite float array of shape ``(W >= 1, 2)`` (m).

    Raises
    ------
    ShapeError
        Naming ``name`` if the value is not numeric, has another shape or is not finite.
    """
    return point_array(value, name, min_rows=1)


def dedupe(path: np.ndarray) -> np.ndarray:
    """Drop repeated consecutive waypoints (at least one row remains)."""
    if path.shape[0] < 2:
        return path
    keep = np.empty(path.shape[0], dtype=bool)
    keep[0] = True
    keep[1:] = (path[1:] != path[:-1]).any(axis=1)
    return path[keep]


class Track:
    """A deduplicated polyline with its segment arrays, for repeated projections.

    Parameters
    ----------
    path : numpy.ndarray
        Waypoints without repeats (m), shape ``(W >= 1, 2)``.
    """

    __slots__ = ("path", "ax", "ay", "dx", "dy", "len2", "inv_len2", "seg_len", "cum",
                 "total", "_segments", "_knots", "_rows")

    def __init__(self, path: np.ndarray) -> None:
        self.path = path
        self.ax, self.ay = path[:-1, 0], path[:-1, 1]
        self.dx, self.dy = path[1:, 0] - self.ax, path[1:, 1] - self.ay
        self.len2 = self.dx * self.dx + self.dy * self.dy
        self.inv_len2 = 1.0 / self.len2   # no repeated waypoints: every segment has a length
        self.seg_len = np.sqrt(self.len2)
        self.cum = np.concatenate(([0.0], np.cumsum(self.seg_len)))
        self.total = float(self.cum[-1])
        # the same segments as Python floats, for one point at a time (see arc)
        self._segments = list(zip(self.ax.tolist(), self.ay.tolist(), self.dx.tolist(),
                                  self.dy.tolist(), self.inv_len2.tolist(),
                                  self.cum[:-1].tolist(), self.seg_len.tolist(),
                                  strict=True))
        self._rows: dict[int, np.ndarray] = {}   # flat offsets of the rows of (M, S), by M
        # numpy.interp's knots and slopes on the arc length, as Python floats (see points_at)
        xs, ys, cum = path[:, 0].tolist(), path[:, 1].tolist(), self.cum.tolist()
        self._knots = [(cum[i], cum[i + 1], xs[i], ys[i],
                        (xs[i + 1] - xs[i]) / (cum[i + 1] - cum[i]),
                        (ys[i + 1] - ys[i]) / (cum[i + 1] - cum[i]))
                       for i in range(len(cum) - 1)]

    @property
    def length(self) -> float:
        """Total arc length (m)."""
        return self.total

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Nearest points of the polyline (numpy, all points at once).

        Parameters
        ----------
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
        """
        m = points.shape[0]
        if self.path.shape[0] < 2:
            return np.tile(self.path[0], (m, 1)), np.zeros(m), np.zeros(m, dtype=int)
        dx, dy = self.dx, self.dy
        wx = points[:, 0, None] - self.ax
        wy = points[:, 1, None] - self.ay
        t = (wx * dx + wy * dy) * self.inv_len2
        np.clip(t, 0.0, 1.0, out=t)
        wx -= t * dx
        wy -= t * dy
        i = (wx * wx + wy * wy).argmin(axis=1)
        ti = t[np.arange(m), i]
        feet = np.empty((m, 2))
        feet[:, 0] = self.ax[i] + ti * dx[i]
        feet[:, 1] = self.ay[i] + ti * dy[i]
        return feet, self.cum[i] + ti * self.seg_len[i], i

    def feet(self, points: np.ndarray) -> np.ndarray:
        """Return the ``feet`` of :meth:`project` alone, in fewer array operations (a hot path).

        The same formulas as :meth:`project`, in the same order (so the same values): the
        clip as ``maximum`` then ``minimum`` (what :func:`numpy.clip` computes), the foot of
        every segment computed before the nearest is picked by a flat index.

        Parameters
        ----------
        points : numpy.ndarray
            Query points (m), shape ``(M, 2)``.

        Returns
        -------
        numpy.ndarray
            Shape ``(M, 2)`` (m).
        """
        m = points.shape[0]
        if self.path.shape[0] < 2:
            return np.tile(self.path[0], (m, 1))
        dx, dy = self.dx, self.dy
        wx = points[:, 0, None] - self.ax
        wy = points[:, 1, None] - self.ay
        t = (wx * dx + wy * dy) * self.inv_len2
        np.maximum(t, 0.0, out=t)
        np.minimum(t, 1.0, out=t)
        tx, ty = t * dx, t * dy
        wx -= tx
        wy -= ty
        wx *= wx
        wy *= wy
        wx += wy                                             # squared distances (M, S)
        rows = self._rows.get(m)
        if rows is None:
            rows = self._rows[m] = np.arange(m) * dx.size
        i = wx.argmin(axis=1) + rows
        tx += self.ax                                        # ax + t dx, every segment
        ty += self.ay
        feet = np.empty((m, 2))
        feet[:, 0] = tx.take(i)
        feet[:, 1] = ty.take(i)
        return feet

    def locate(self, p: np.ndarray) -> tuple[float, float, float, int]:
        """Foot, arc length and segment of one point ``p`` (shape ``(2,)``, m).

        :meth:`project` for one point, on Python floats segment by segment as in :meth:`arc`
        (the same formulas, so the same values and the same tie rule).

        Returns
        -------
        foot_x, foot_y, s : float
            The foot (m) and its arc length (m).
        seg : int
            Index of the segment holding the foot.
        """
        px, py = float(p[0]), float(p[1])
        if self.path.shape[0] < 2:
            return float(self.path[0, 0]), float(self.path[0, 1]), 0.0, 0
        best, out = math.inf, (0.0, 0.0, 0.0, 0)
        for i, (ax, ay, dx, dy, inv, cum, length) in enumerate(self._segments):
            wx, wy = px - ax, py - ay
            t = (wx * dx + wy * dy) * inv
            t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
            tx, ty = t * dx, t * dy
            ox, oy = wx - tx, wy - ty
            d2 = ox * ox + oy * oy
            if d2 < best:
                best, out = d2, (ax + tx, ay + ty, cum + t * length, i)
        return out

    def arc(self, p: np.ndarray) -> float:
        """Arc length (m) of the foot of one point ``p`` (shape ``(2,)``) on the polyline.

        The same foot as :meth:`project` (the first segment wins a tie), computed on
        Python floats, segment by segment: for the few segments of a planned path this is
        several times faster than array operations (the per-period hot path of a planner's
        reference).
        """
        px, py = float(p[0]), float(p[1])
        best, s = math.inf, 0.0
        for ax, ay, dx, dy, inv, cum, length in self._segments:
            wx, wy = px - ax, py - ay
            t = (wx * dx + wy * dy) * inv
            t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
            ox, oy = wx - t * dx, wy - t * dy
            d2 = ox * ox + oy * oy
            if d2 < best:
                best, s = d2, cum + t * length
        return s


    def points_at(self, s0: float, step: float, n: int, extend: bool) -> list[float]:
        """Points at arc lengths ``s0 + j * step``, ``j = 1..n``, flat ``[x_1, y_1, ...]`` (m).

        :func:`numpy.interp` on the arc length (its search and formula, ``slope * (s -
        s_i) + p_i``, on Python floats: the same values), then, with ``extend``, straight on
        past the end along the last segment; without, the end point. For the few stages of
        an MPC this is several times faster than the array form (a hot path).

        Parameters
        ----------
        s0 : float
            Arc length of the start (m), ``>= 0``.
        step : float
            Arc length between two points (m), ``> 0``.
        n : int
            Number of points.
        extend : bool
            Continue past the path's end (a finish line) instead of holding the end point.
        """
        knots, total = self._knots, self.total
        end_x, end_y = float(self.path[-1, 0]), float(self.path[-1, 1])
        if not knots:
            return [end_x, end_y] * n
        out: list[float] = []
        i, last = 0, len(knots) - 1
        for j in range(1, n + 1):
            s = s0 + step * j
            if s >= total:
                x, y = end_x, end_y
                if extend and s > total:
                    beyond = (s - total) / self._segments[-1][6]
                    x, y = x + beyond * float(self.dx[-1]), y + beyond * float(self.dy[-1])
            else:
                while i < last and s >= knots[i][1]:
                    i += 1
                c0, _, px, py, sx, sy = knots[i]
                if s == c0:
                    x, y = px, py
                else:
                    x, y = sx * (s - c0) + px, sy * (s - c0) + py
            out.append(x)
            out.append(y)
        return out


def as_track(path: object, name: str = "path") -> Track:
    """Return the :class:`Track` of a path array, of a ``Plan`` (cached) or of a Track.

    Raises
    ------
    ShapeError
        If an array is given and it is not a finite ``(W >= 1, 2)`` array.
    """
    if isinstance(path, Track):
        return path
    cached = getattr(path, "track", None)
    if isinstance(cached, Track):
        return cached
    return Track(dedupe(as_points(path, name)))
