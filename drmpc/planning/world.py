"""The planner's map: circles, road edges and zone costs as plain, validated data.

Nothing here depends on the rest of :mod:`drmpc`: obstacles are ``(center, radius)`` pairs,
road edges ``(normal, offset)`` pairs meaning ``normal . p <= offset`` for the robot centre
``p`` (m), zones ``(polygon, cost)`` pairs. Objects with ``center``/``radius`` or
``normal``/``offset`` attributes (e.g. :class:`drmpc.Obstacle`, :class:`drmpc.HalfSpace`)
are accepted as well.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import shapely

from robots.errors import ConfigurationError, ShapeError
from robots.validation import finite_array, integer, point_array, real

__all__ = ["Circles", "FinishLine", "MAX_SEGMENTS", "PlanningMap", "as_circles"]

MAX_SEGMENTS = 1024
"""Most sides of the polygon around an inflated circle (0.0005 % longer paths than the
circle's): every side is a graph node, so one obstacle of 2048 sides took 0.4 s to build
and one of 10^6 did not finish in 5 minutes."""


@dataclass(frozen=True)
class FinishLine:
    """A goal set ``p_x >= x``: any point past the vertical line ``p_x = x`` (m).

    Attributes
    ----------
    x : float
        Abscissa of the line (m).
    """

    x: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", real(self.x, "FinishLine.x (m)"))

    def reached(self, p: np.ndarray) -> bool:
        """Whether the point ``p`` (m, shape ``(2,)``) lies in the goal set."""
        return bool(np.asarray(p, dtype=float)[0] >= self.x)


@dataclass(frozen=True, eq=False)
class Circles:
    """Circular obstacles as two arrays, validated once (a fast input of the free functions).

    Iterating yields ``(center, radius)`` pairs, so a ``Circles`` goes wherever a sequence
    of pairs does.

    Parameters
    ----------
    centers : numpy.ndarray
        Shape ``(K, 2)`` (m).
    radii : numpy.ndarray
        Shape ``(K,)`` (m), each ``> 0``.
    """

    centers: np.ndarray
    radii: np.ndarray

    def __post_init__(self) -> None:
        c = np.array(self.centers, dtype=float).reshape(-1, 2) if np.size(self.centers) else \
            np.zeros((0, 2))
        r = np.array(self.radii, dtype=float).reshape(-1)
        if c.shape[0] != r.shape[0]:
            raise ShapeError(f"Circles: {c.shape[0]} centres but {r.shape[0]} radii")
        if not (np.isfinite(c).all() and np.isfinite(r).all()) or np.any(r <= 0.0):
            raise ConfigurationError("Circles: centres must be finite and radii finite, > 0")
        c.setflags(write=False)
        r.setflags(write=False)
        object.__setattr__(self, "centers", c)
        object.__setattr__(self, "radii", r)

    def __len__(self) -> int:
        return int(self.radii.size)

    @cached_property
    def points(self) -> np.ndarray:
        """The centres as shapely points, shape ``(K,)``.

        Built once: every replanning check's distance query takes them.
        """
        return shapely.points(self.centers)

    def __iter__(self):
        """Yield ``(center, radius)`` pairs."""
        return iter([(c, float(r)) for c, r in zip(self.centers, self.radii, strict=True)])


def _pairs(items: object, name: str, first: str, second: str) -> tuple[np.ndarray, np.ndarray]:
    """Split ``[(vec2, scalar), ...]`` or objects with the two attributes into arrays."""
    if items is None:
        items = ()
    if not isinstance(items, Sequence) and not isinstance(items, np.ndarray):
        raise ConfigurationError(f"{name} must be a sequence of ({first}, {second}) pairs, "
                                 f"got {items!r}")
    vecs, vals = [], []
    for i, item in enumerate(items):
        if hasattr(item, first) and hasattr(item, second):
            v, s = getattr(item, first), getattr(item, second)
        else:
            try:
                v, s = item
            except (TypeError, ValueError):
                raise ConfigurationError(
                    f"{name}[{i}] must be a ({first}, {second}) pair, got {item!r}") from None
        vecs.append(finite_array(v, (2,), f"{name}[{i}].{first}"))
        vals.append(real(s, f"{name}[{i}].{second}"))
    return (np.array(vecs, dtype=float).reshape(-1, 2), np.array(vals, dtype=float))


def as_circles(obstacles: object, name: str = "obstacles") -> tuple[np.ndarray, np.ndarray]:
    """Centres and radii of circular obstacles given as plain data.

    Parameters
    ----------
    obstacles : sequence
        ``((c_x, c_y), radius)`` pairs, or objects with ``center`` and ``radius`` (m).
    name : str
        Argument name for the error messages.

    Returns
    -------
    centers : numpy.ndarray
        Shape ``(K, 2)`` (m).
    radii : numpy.ndarray
        Shape ``(K,)`` (m), each ``> 0``.

    Raises
    ------
    ConfigurationError
        If an entry is not such a pair or a radius is not positive.
    ShapeError
        If a centre is not two finite numbers.
    """
    if isinstance(obstacles, Circles):
        return obstacles.centers, obstacles.radii
    centers, radii = _pairs(obstacles, name, "center", "radius")
    if np.any(radii <= 0.0):
        raise ConfigurationError(f"{name}: every radius must be > 0 (m), got {radii}")
    return centers, radii


@dataclass(frozen=True, eq=False)
class PlanningMap:
    """Geometry the planner works on (metres throughout).

    Parameters
    ----------
    obstacles : sequence
        ``K`` circles, each ``((c_x, c_y), radius)`` or an object with ``center`` and
        ``radius``; radius ``> 0`` (m), without the robot's body.
    edges : sequence
        ``E`` road edges, each ``((n_x, n_y), offset)`` or an object with ``normal`` and
        ``offset``: the robot centre must satisfy ``n . p <= offset`` before the body radius
        is taken off. The normal is normalized (the offset scaled with it). No edges: an
        unbounded plane.
    body_radius : float
        Robot radius (m), ``>= 0``.
    clearance : float
        Extra distance (m) the path keeps from every obstacle beyond the body radius.
    edge_clearance : float or None
        Extra distance (m) the path keeps from every road edge beyond the body radius;
        ``None`` takes ``clearance``.
    zones : sequence
        ``(polygon, cost)`` pairs: ``polygon`` has shape ``(V >= 3, 2)`` (m, a simple polygon,
        either orientation), ``cost > 0`` multiplies the length travelled inside it (1 outside
        every zone). Where zones overlap the first one listed counts (as in
        ``scenarios.sim.zones.ZoneMap``). Zones of cost 1 change nothing and are dropped.
    segments : int
        Sides of the polygon that circumscribes each inflated circle (8 to
        :data:`MAX_SEGMENTS`); the path is
        at most ``1/cos(pi/segments) - 1`` longer than around the true circle (0.5 % for 32).
    zone_spacing : float
        Spacing (m) of the extra graph nodes placed along zone boundaries, where a path of
        least cost may bend.

    Attributes
    ----------
    centers : numpy.ndarray
        Shape ``(K, 2)`` (m).
    radii : numpy.ndarray
        Shape ``(K,)`` (m).
    edge_normals : numpy.ndarray
        Unit normals, shape ``(E, 2)``.
    edge_offsets : numpy.ndarray
        Shape ``(E,)`` (m).
    zone_polygons : tuple of numpy.ndarray
        Each of shape ``(V, 2)`` (m), costs different from 1 only.
    zone_costs : numpy.ndarray
        Shape ``(Z,)``.
    """

    obstacles: Sequence = ()
    edges: Sequence = ()
    body_radius: float = 0.0
    clearance: float = 0.1
    edge_clearance: float | None = None
    zones: Sequence = ()
    segments: int = 32
    zone_spacing: float = 0.5
    # derived in __post_init__ (not arguments; declared for the type checker and readers)
    centers: np.ndarray = field(init=False, repr=False)
    radii: np.ndarray = field(init=False, repr=False)
    edge_normals: np.ndarray = field(init=False, repr=False)
    edge_offsets: np.ndarray = field(init=False, repr=False)
    zone_polygons: tuple[np.ndarray, ...] = field(init=False, repr=False)
    zone_costs: np.ndarray = field(init=False, repr=False)
    _circles: Circles = field(init=False, repr=False)

    def __post_init__(self) -> None:
        centers, radii = as_circles(self.obstacles)
        normals, offsets = _pairs(self.edges, "edges", "normal", "offset")
        norm = np.linalg.norm(normals, axis=1)
        if np.any(norm == 0.0):
            raise ConfigurationError("edges: every normal must be non-zero")
        body = real(self.body_radius, "body_radius (m)", low=0.0)
        clearance = real(self.clearance, "clearance (m)", low=0.0)
        edge_clearance = (clearance if self.edge_clearance is None
                          else real(self.edge_clearance, "edge_clearance (m)", low=0.0))
        polys, costs = [], []
        for i, zone in enumerate(() if self.zones is None else self.zones):
            try:
                poly, cost = zone
            except (TypeError, ValueError):
                raise ConfigurationError(
                    f"zones[{i}] must be a (polygon, cost) pair, got {zone!r}") from None
            poly = point_array(poly, f"zones[{i}].polygon", min_rows=3)
            cost = real(cost, f"zones[{i}].cost", low=0.0, low_open=True)
            if cost != 1.0:
                polys.append(poly.copy())
                costs.append(cost)
        set_ = object.__setattr__
        set_(self, "_circles", Circles(centers, radii))
        set_(self, "centers", centers)
        set_(self, "radii", radii)
        set_(self, "edge_normals", normals / norm[:, None] if normals.size else normals)
        set_(self, "edge_offsets", offsets / norm if offsets.size else offsets)
        set_(self, "body_radius", body)
        set_(self, "clearance", clearance)
        set_(self, "edge_clearance", edge_clearance)
        set_(self, "zone_polygons", tuple(polys))
        set_(self, "zone_costs", np.array(costs, dtype=float))
        segments = integer(self.segments, "segments", low=8)
        if segments > MAX_SEGMENTS:   # K * segments graph nodes, compared pairwise
            raise ConfigurationError(f"segments must be at most {MAX_SEGMENTS}, got {segments}")
        set_(self, "segments", segments)
        set_(self, "zone_spacing", real(self.zone_spacing, "zone_spacing (m)", low=0.0,
                                        low_open=True))
        for arr in (centers, radii, self.edge_normals, self.edge_offsets, self.zone_costs):
            arr.setflags(write=False)

    @property
    def n_obstacles(self) -> int:
        """Number of obstacles ``K``."""
        return int(self.radii.size)

    @property
    def circles(self) -> Circles:
        """The obstacles (m), in the form the free functions take fastest."""
        return self._circles

    @property
    def inflated_radii(self) -> np.ndarray:
        """Radii the path keeps from each centre: ``radius + body_radius + clearance`` (m)."""
        return self.radii + self.body_radius + self.clearance

    @property
    def edge_limits(self) -> np.ndarray:
        """Offsets (m) the path keeps on each edge: ``offset - body_radius - edge_clearance``."""
        return self.edge_offsets - self.body_radius - self.edge_clearance

    def extent(self) -> tuple[float, float, float, float]:
        """Bounding box ``(xmin, xmax, ymin, ymax)`` (m) of the inflated obstacles and zones.

        ``(0, 0, 0, 0)`` for a map with neither.
        """
        pts = [self.centers - self.inflated_radii[:, None],
               self.centers + self.inflated_radii[:, None], *self.zone_polygons]
        allp = np.vstack([np.zeros((0, 2)), *pts])
        if allp.size == 0:
            return (0.0, 0.0, 0.0, 0.0)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        return (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))
