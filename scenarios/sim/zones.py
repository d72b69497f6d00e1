"""Road zones: polygons of the plane, each with its road parameter e = (e1, e2).

Boundary convention (one for the whole project): a zone is a **closed** polygon. A point on
an edge or a vertex belongs to the zone, where "on an edge" means that the orientation
determinant ``(b - a) x (p - a)`` of the edge ``a -> b`` is exactly ``0.0`` in floating point
and ``p`` lies in the edge's bounding box (so a point that the rounding of its coordinates
moves off a slanted edge is judged by its rounded value). Interior points follow the even-odd
rule. Where zones overlap, the first listed zone wins. :func:`points_in_polygon` is the one
implementation; :meth:`Zone.contains` (the plant's lookup, every plant step) and
:meth:`ZoneMap.index_at` (the zone of every recorded state, for the figures) both use it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from scenarios.errors import ScenarioError

__all__ = ["PAPER_ZONES", "Zone", "ZoneMap", "paper_zone_map", "points_in_polygon"]


def points_in_polygon(vertices: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Which points lie in the closed polygon (boundary included; module docstring).

    Parameters
    ----------
    vertices : numpy.ndarray, shape (V, 2)
        Vertices in order (either orientation), metres, ``V >= 3``.
    points : numpy.ndarray, shape (K, 2) or (2,)
        Points, metres.

    Returns
    -------
    numpy.ndarray of bool, shape (K,)
    """
    v = np.asarray(vertices, dtype=float)
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    ax, ay = v[:, 0], v[:, 1]
    bx, by = np.roll(ax, -1), np.roll(ay, -1)
    x, y = p[:, :1], p[:, 1:]                                  # (K, 1) against (V,) edges
    cross = (bx - ax) * (y - ay) - (by - ay) * (x - ax)
    on_edge = ((cross == 0.0) & (np.minimum(ax, bx) <= x) & (x <= np.maximum(ax, bx))
               & (np.minimum(ay, by) <= y) & (y <= np.maximum(ay, by)))
    # even-odd rule on a ray towards +x; an edge counts when exactly one end is above y
    straddles = (ay > y) != (by > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = ax + (y - ay) * (bx - ax) / (by - ay)
    crossings = np.count_nonzero(straddles & (x < x_cross), axis=1)
    return on_edge.any(axis=1) | (crossings % 2 == 1)


@dataclass(frozen=True, eq=False)
class Zone:
    """A road zone: a simple polygon with a road parameter.

    Parameters
    ----------
    name : str
        Label (e.g. ``"slippery"``).
    e : tuple of float
        Road parameter (e1, e2) of eq. "unicycle", rad/s.
    polygon : numpy.ndarray, shape (V, 2)
        Vertices in metres, in order (either orientation), V >= 3. The zone is closed:
        points on the boundary belong to it (module docstring).
    """

    name: str
    e: tuple[float, float]
    polygon: np.ndarray
    _bbox: tuple[float, float, float, float] = field(init=False, repr=False)
    _is_box: bool = field(init=False, repr=False)

    def __post_init__(self) -> None:
        poly = np.array(self.polygon, dtype=float)
        if poly.ndim != 2 or poly.shape[1] != 2 or poly.shape[0] < 3:
            raise ScenarioError(f"zone {self.name!r}: polygon must have shape (V >= 3, 2), "
                                f"got {poly.shape}")
        if not np.all(np.isfinite(poly)):
            raise ScenarioError(f"zone {self.name!r}: polygon vertices must be finite")
        e = tuple(float(v) for v in self.e)
        if len(e) != 2:
            raise ScenarioError(f"zone {self.name!r}: e must have two entries, got {self.e}")
        poly.setflags(write=False)
        object.__setattr__(self, "polygon", poly)
        object.__setattr__(self, "e", e)
        lo, hi = poly.min(axis=0), poly.max(axis=0)
        object.__setattr__(self, "_bbox", (float(lo[0]), float(hi[0]), float(lo[1]),
                                           float(hi[1])))
        # an axis-aligned rectangle is its own bounding box: the closed box test is then the
        # exact answer of points_in_polygon, without its per-call numpy overhead (~40 us)
        corners = {(a, b) for a in (lo[0].item(), hi[0].item())
                   for b in (lo[1].item(), hi[1].item())}
        box = (len(poly) == 4 and {tuple(v) for v in poly.tolist()} == corners
               and all(np.count_nonzero(poly[i] == poly[i - 1]) == 1 for i in range(4)))
        object.__setattr__(self, "_is_box", bool(box))

    @classmethod
    def rectangle(cls, name: str, e: Sequence[float], xmin: float, xmax: float, ymin: float,
                  ymax: float) -> Zone:
        """Axis-aligned rectangle ``[xmin, xmax] x [ymin, ymax]`` (metres)."""
        if not (xmin < xmax and ymin < ymax):
            raise ScenarioError(f"zone {name!r}: need xmin < xmax and ymin < ymax")
        poly = np.array([[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax]], dtype=float)
        return cls(name, (float(e[0]), float(e[1])), poly)

    def contains(self, p: Sequence[float]) -> bool:
        """Whether the point p = (p_x, p_y) (metres) lies in the closed zone."""
        x, y = float(p[0]), float(p[1])
        x0, x1, y0, y1 = self._bbox
        if x < x0 or x > x1 or y < y0 or y > y1:   # also False for NaN
            return False
        return self._is_box or bool(points_in_polygon(self.polygon, (x, y))[0])

    def contains_points(self, points: np.ndarray) -> np.ndarray:
        """:meth:`contains` for many points at once, shape ``(K, 2)`` -> bool ``(K,)``."""
        return points_in_polygon(self.polygon, points)


@dataclass(frozen=True)
class ZoneMap:
    """An ordered collection of zones; the first zone containing a point wins.

    Parameters
    ----------
    zones : tuple of Zone
    default_e : tuple of float
        Road parameter outside every zone, rad/s (default: smooth road (0, 0)).
    """

    zones: tuple[Zone, ...]
    default_e: tuple[float, float] = (0.0, 0.0)
    _lookup: tuple[tuple[float, float, float, float, bool, Zone], ...] = field(
        init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "zones", tuple(self.zones))
        object.__setattr__(self, "default_e", tuple(float(v) for v in self.default_e))
        object.__setattr__(self, "_lookup", tuple((*z._bbox, z._is_box, z)
                                                  for z in self.zones))

    def zone_at(self, p: Sequence[float]) -> Zone | None:
        """First zone containing p (metres), or None."""
        for z in self.zones:
            if z.contains(p):
                return z
        return None

    def e_at(self, p: Sequence[float]) -> np.ndarray:
        """Road parameter at p, shape (2,), rad/s."""
        return np.array(self.e_xy(float(p[0]), float(p[1])), dtype=float)

    def e_xy(self, x: float, y: float) -> tuple[float, float]:
        """:meth:`e_at` of the point ``(x, y)`` (metres) as two floats, rad/s.

        The plant's lookup at every step: the bounding-box test of :meth:`Zone.contains`
        inlined (the same comparisons in the same order, so the same answer), then the
        polygon test for a zone that is not an axis-aligned rectangle.
        """
        for x0, x1, y0, y1, box, zone in self._lookup:
            if x < x0 or x > x1 or y < y0 or y > y1:
                continue
            if box or zone.contains((x, y)):
                return zone.e
        return self.default_e

    def index_at(self, points: np.ndarray) -> np.ndarray:
        """Index of the first zone containing each point (-1: none), vectorized.

        Parameters
        ----------
        points : numpy.ndarray, shape (K, 2) or (K, n >= 2)
            Positions (only the first two columns are read), metres.

        Returns
        -------
        numpy.ndarray of int, shape (K,)
            ``zones.index(zone_at(p))`` for each point, -1 outside every zone.
        """
        p = np.asarray(points, dtype=float).reshape(len(points), -1)[:, :2]
        out = np.full(len(p), -1, dtype=int)
        for i in reversed(range(len(self.zones))):   # the first listed zone is written last
            out[self.zones[i].contains_points(p)] = i
        return out

    def e_at_many(self, points: np.ndarray) -> np.ndarray:
        """:meth:`e_at` of many points at once, shape ``(K, 2)`` -> ``(K, 2)``, rad/s."""
        table = np.array([*(z.e for z in self.zones), self.default_e], dtype=float)
        return table[self.index_at(points)]   # index -1 (no zone) is the default's row


#: Zone layout of the open-loop reproduction: (name, e, xmin, xmax), all with y in [-2, 2].
#: The paper's wheel plan drives along +x at 1.8 m/s (slippery), 1.05 m/s (sandy) and
#: 1.5 m/s (smooth), so each of the first two zones lasts 6 / 1.8 = 3.5 / 1.05 = 3.33 s
#: and the robot reaches the smooth zone at t = 6.67 s.
PAPER_ZONES: tuple[tuple[str, tuple[float, float], float, float], ...] = (
    ("slippery", (4.0, 0.0), -1.0, 6.0),
    ("sandy", (-6.0, 0.0), 6.0, 9.5),
    ("smooth", (0.0, 0.0), 9.5, 60.0),
)


def paper_zone_map(half_width_y: float = 2.0) -> ZoneMap:
    """Return the three road zones of the reproduction, laid along x (:data:`PAPER_ZONES`).

    Parameters
    ----------
    half_width_y : float, default 2.0
        Zones span ``y in [-half_width_y, half_width_y]`` metres.
    """
    return ZoneMap(tuple(Zone.rectangle(name, e, x0, x1, -half_width_y, half_width_y)
                         for name, e, x0, x1 in PAPER_ZONES))
