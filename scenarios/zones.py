"""Road zones: polygons of the plane, each with its road parameter e = (e1, e2)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from scenarios.errors import ScenarioError

__all__ = ["Zone", "ZoneMap", "paper_zone_map", "PAPER_ZONES"]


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
        Vertices in metres, in order (either orientation), V >= 3. Points on the boundary
        belong to the zone.
    """

    name: str
    e: tuple[float, float]
    polygon: np.ndarray
    _bbox: tuple[float, float, float, float] = field(init=False, repr=False)
    _edges: tuple[tuple[float, float, float, float], ...] = field(init=False, repr=False)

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
        pts = poly.tolist()
        edges = tuple((pts[i][0], pts[i][1], pts[(i + 1) % len(pts)][0],
                       pts[(i + 1) % len(pts)][1]) for i in range(len(pts)))
        object.__setattr__(self, "_edges", edges)

    @classmethod
    def rectangle(cls, name: str, e: Sequence[float], xmin: float, xmax: float, ymin: float,
                  ymax: float) -> Zone:
        """Axis-aligned rectangle ``[xmin, xmax] x [ymin, ymax]`` (metres)."""
        if not (xmin < xmax and ymin < ymax):
            raise ScenarioError(f"zone {name!r}: need xmin < xmax and ymin < ymax")
        poly = np.array([[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax]], dtype=float)
        return cls(name, (float(e[0]), float(e[1])), poly)

    def contains(self, p: Sequence[float]) -> bool:
        """Whether the point p = (p_x, p_y) (metres) lies in the zone (boundary included)."""
        x, y = float(p[0]), float(p[1])
        x0, x1, y0, y1 = self._bbox
        if x < x0 or x > x1 or y < y0 or y > y1:
            return False
        inside = False
        for ax, ay, bx, by in self._edges:
            # on-boundary test
            cross = (bx - ax) * (y - ay) - (by - ay) * (x - ax)
            if (cross == 0.0 and min(ax, bx) <= x <= max(ax, bx)
                    and min(ay, by) <= y <= max(ay, by)):
                return True
            if (ay > y) != (by > y):
                xi = ax + (y - ay) * (bx - ax) / (by - ay)
                if x < xi:
                    inside = not inside
        return inside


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

    def __post_init__(self) -> None:
        object.__setattr__(self, "zones", tuple(self.zones))
        object.__setattr__(self, "default_e", tuple(float(v) for v in self.default_e))

    def zone_at(self, p: Sequence[float]) -> Zone | None:
        """First zone containing p (metres), or None."""
        for z in self.zones:
            if z.contains(p):
                return z
        return None

    def e_at(self, p: Sequence[float]) -> np.ndarray:
        """Road parameter at p, shape (2,), rad/s."""
        z = self.zone_at(p)
        return np.array(z.e if z is not None else self.default_e, dtype=float)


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
