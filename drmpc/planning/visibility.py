"""Shortest paths on a visibility graph of the inflated obstacles (shapely + networkx).

Representation
--------------
Each obstacle, inflated by ``body_radius + clearance`` to radius ``rho``, is replaced by the
regular ``n``-gon that circumscribes the disk (apothem ``rho``; vertices at
``rho / cos(pi / n)``), so a segment that misses the polygon keeps at least ``rho`` from the
centre. The graph's nodes are the vertices of slightly larger copies of these polygons
(``rho + 1e-6`` m), those inside the road strip and outside every other polygon, plus, when
zones have costs, points along the zone boundaries (spacing ``zone_spacing``). Two nodes are
joined when the segment between them misses every polygon (``shapely.STRtree`` query with the
``intersects`` predicate); between obstacle vertices only segments tangent to both polygons
are tested (the others are never on a shortest path). The road is convex (an intersection of
half-planes), so segments between nodes inside it stay inside it. An edge weighs its length
plus ``(cost - 1)`` times the length inside each zone (shapely intersections). The start and
the goal are joined at query time and ``networkx.astar_path`` finds the path.

Without zone costs this is the shortest path around the polygons: between the shortest path
around the disks of radius ``rho`` and the one around the disks of radius
``rho / cos(pi / n)``. With zone costs it is the cheapest path through the graph's nodes, an
approximation of the weighted-region optimum that refines with ``zone_spacing``.

The graph of the map is built once (``Planner(...)``); the connections of a goal are cached,
so a replan from a new position only joins that position (``O(V)`` segment tests).
"""

from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import replace

import networkx as nx
import numpy as np
import shapely
from shapely.ops import nearest_points

from drmpc.planning._paths import Track, dedupe
from drmpc.planning.homotopy import obstacle_sides
from drmpc.planning.plan import Plan, PlanStatus
from drmpc.planning.replan import ReplanCheck, ReplanCriteria, check_replan
from drmpc.planning.search import astar_with_start, path_cost
from drmpc.planning.world import FinishLine, PlanningMap
from robots.errors import ConfigurationError, ShapeError
from robots.validation import finite_array

__all__ = ["MAX_ZONE_NODES", "Planner", "plan_path", "zone_node_count"]

#: Gap (m) between the polygons the path must miss and the polygons that carry the nodes.
_TOL = 1e-6
#: Width (m) within which a segment counts as riding a zone boundary.
_EPS = 1e-7
_START, _GOAL = -1, -2
_GOAL_CACHE = 8
MAX_ZONE_NODES = 500
"""Most graph nodes on the boundaries of zones with a cost (inside the road). Nothing blocks
the view between two points of open road, so these nodes are joined nearly pairwise: 400
of them (a 100 m square zone) took 0.6 s to build and 0.2 s a plan, 1600 (a 400 m square)
10 s and 3.6 s, and 32 zones of 256 vertices ran out of memory."""


def zone_node_count(world: PlanningMap) -> int:
    """Graph nodes the planner of ``world`` places on zone boundaries, without building it.

    Parameters
    ----------
    world : PlanningMap

    Returns
    -------
    int
        Zone-boundary nodes inside the road and outside every inflated obstacle; a
        :class:`Planner` of ``world`` refuses more than :data:`MAX_ZONE_NODES`.
    """
    if not isinstance(world, PlanningMap):
        raise ConfigurationError(f"world must be a PlanningMap, got {type(world).__name__}")
    probe = object.__new__(Planner)
    probe._geometry(world)
    return int(np.isnan(probe._radial[:, 0]).sum())


def _circumscribed(centers: np.ndarray, rho: np.ndarray, n: int) -> np.ndarray:
    """Vertices of the regular n-gons of apothem ``rho`` around ``centers``, (K, n, 2)."""
    ang = 2.0 * np.pi * np.arange(n) / n
    unit = np.column_stack([np.cos(ang), np.sin(ang)])
    return centers[:, None, :] + (rho / np.cos(np.pi / n))[:, None, None] * unit[None]


def _halfplane_polygon(normal: np.ndarray, limit: float, box: shapely.Polygon
                       ) -> shapely.Geometry:
    """``{p : normal . p <= limit}`` clipped to ``box`` (a polygon, possibly empty)."""
    if box.is_empty:  # its bounds are NaN: nothing to clip
        return box
    x0, y0, x1, y1 = box.bounds
    big = 4.0 * (abs(x0) + abs(x1) + abs(y0) + abs(y1) + abs(limit) + 1.0)
    foot = normal * limit
    t = np.array([-normal[1], normal[0]])
    quad = shapely.Polygon([foot + big * t, foot - big * t, foot - big * t - big * normal,
                            foot + big * t - big * normal])
    return shapely.intersection(quad, box)


class Planner:
    """Collision-free paths on one map, built once and queried many times.

    Parameters
    ----------
    world : PlanningMap
        Obstacles, road edges, body radius, clearance and zone costs.

    Attributes
    ----------
    world : PlanningMap
    build_cpu_time : float
        CPU time (s, ``time.thread_time``) spent building the map's graph.
    build_wall_time : float
        Wall time (s) of the same.
    n_nodes : int
        Nodes of the map's graph (without start and goal).
    n_edges : int
        Edges of the map's graph.

    Raises
    ------
    ConfigurationError
        If the zones with a cost would put more than :data:`MAX_ZONE_NODES` nodes in the
        graph (its build time grows with their square).

    Notes
    -----
    Not thread-safe: a query adds the start to a cached graph and removes it afterwards.
    """

    _straight_shortcut = True
    """Return the straight segment when it is free and costs are lengths (tests: off)."""

    def __init__(self, world: PlanningMap) -> None:
        if not isinstance(world, PlanningMap):
            raise ConfigurationError(f"world must be a PlanningMap, got {type(world).__name__}")
        c0, w0 = time.thread_time(), time.perf_counter()
        self._geometry(world)
        zone_nodes = int(np.isnan(self._radial[:, 0]).sum())
        if zone_nodes > MAX_ZONE_NODES:   # every pair of them is a segment to test and weigh
            raise ConfigurationError(
                f"zones: the planner would place {zone_nodes} graph nodes on the boundaries of "
                f"the zones with a cost other than 1 inside the road (at most "
                f"{MAX_ZONE_NODES}: the graph joins nearly every pair of them); give fewer or "
                f"smaller zones a cost, or widen zone_spacing")
        n = world.segments
        self._cos = float(np.cos(np.pi / n))
        self._graph = nx.Graph()
        self._graph.add_nodes_from(range(self._xy.shape[0]))
        i, j = self._tangent_pairs()
        free = ~self._blocked(self._xy[i], self._xy[j])
        i, j = i[free], j[free]
        w = self._costs(self._xy[i], self._xy[j])
        self._graph.add_weighted_edges_from(zip(i.tolist(), j.tolist(), w.tolist(), strict=True))
        self._edges = np.column_stack([i, j]) if i.size else np.zeros((0, 2), dtype=int)
        nx.freeze(self._graph)             # the goal graphs are copies of it, plans read them
        self._goal_cache: OrderedDict = OrderedDict()
        self.build_cpu_time = time.thread_time() - c0
        self.build_wall_time = time.perf_counter() - w0

    @property
    def n_nodes(self) -> int:
        """Nodes of the map's graph (without start and goal)."""
        return int(self._graph.number_of_nodes())

    @property
    def n_edges(self) -> int:
        """Edges of the map's graph."""
        return int(self._graph.number_of_edges())

    # ------------------------------------------------------------------ construction
    def _geometry(self, world: PlanningMap) -> None:
        """Polygons, trees, zone terms and graph nodes of ``world`` (no graph yet; cheap)."""
        self.world = world
        n = world.segments
        rho = world.inflated_radii
        centers = world.centers
        self._hard = shapely.polygons(_circumscribed(centers, rho, n))  # paths must miss these
        self._tree = shapely.STRtree(self._hard)
        self._node_polys = shapely.polygons(_circumscribed(centers, rho + _TOL, n))
        self._zones = self._zone_regions()
        self._cost_geoms, self._cost_weights = self._cost_terms()
        self._zone_tree = (shapely.STRtree(self._cost_geoms) if self._cost_geoms.size
                           else None)
        self._min_cost = float(min(1.0, *world.zone_costs)) if world.zone_costs.size else 1.0
        xy, radial = self._candidate_nodes()
        valid = self._valid_nodes(xy)
        self._xy, self._radial = xy[valid], radial[valid]

    def _zone_regions(self) -> list:
        """Zones made disjoint (the first listed wins), as shapely geometries."""
        regions, covered = [], shapely.Polygon()
        for i, poly in enumerate(self.world.zone_polygons):
            g = shapely.Polygon(poly)
            if not g.is_valid:
                raise ConfigurationError(f"zones[{i}].polygon is not a simple polygon "
                                         f"({shapely.is_valid_reason(g)})")
            regions.append(shapely.difference(g, covered))
            covered = shapely.union(covered, g)
        return regions

    def _cost_terms(self) -> tuple[np.ndarray, np.ndarray]:
        """Geometries ``G_t`` and weights ``w_t`` with ``cost = length + sum_t w_t |s & G_t|``.

        The cost of a point is its zone's cost inside a zone, 1 outside, and on a boundary
        the lower of the two sides (so riding a boundary costs the cheaper side, once). The
        interiors are the zones shrunk by ``_EPS``, the boundaries pieces grown by it, so a
        segment along a boundary counts as on it wherever rounding puts it.
        """
        costs = self.world.zone_costs
        geoms, weights = [], []
        rings = [shapely.boundary(r) for r in self._zones]
        for i, region in enumerate(self._zones):
            geoms.append(shapely.buffer(region, -_EPS, join_style="mitre"))
            weights.append(costs[i] - 1.0)
            others = [rings[j] for j in range(len(rings)) if j != i]
            alone = shapely.difference(rings[i], shapely.union_all(others)) if others \
                else rings[i]
            geoms.append(shapely.buffer(alone, _EPS, cap_style="flat", join_style="mitre"))
            weights.append(min(costs[i], 1.0) - 1.0)
            for j in range(i + 1, len(rings)):
                shared = shapely.intersection(rings[i], rings[j])
                if shapely.length(shared) > 0.0:
                    geoms.append(shapely.buffer(shared, _EPS, cap_style="flat",
                                                join_style="mitre"))
                    weights.append(min(costs[i], costs[j]) - 1.0)
        keep = [k for k, g in enumerate(geoms) if not g.is_empty and weights[k] != 0.0]
        return (np.array([geoms[k] for k in keep], dtype=object),
                np.array([weights[k] for k in keep], dtype=float))

    def _candidate_nodes(self) -> tuple[np.ndarray, np.ndarray]:
        """Polygon vertices, then zone-boundary points; unit radial directions (NaN: zone)."""
        k, n = self.world.n_obstacles, self.world.segments
        verts = shapely.get_coordinates(self._node_polys).reshape(k, n + 1, 2)[:, :n]
        radial = verts - self.world.centers[:, None, :]
        radial /= np.linalg.norm(radial, axis=-1, keepdims=True)
        xy, rad = [verts.reshape(-1, 2)], [radial.reshape(-1, 2)]
        spacing = self.world.zone_spacing
        for region in self._zones:
            for ring in shapely.get_parts(shapely.boundary(region)):
                ring_pts = shapely.get_coordinates(ring)
                length = ring.length
                m = max(int(np.ceil(length / spacing)), 1)
                along = shapely.get_coordinates(
                    shapely.line_interpolate_point(ring, np.linspace(0.0, length, m + 1)))
                pts = np.unique(np.vstack([ring_pts, along]), axis=0)
                xy.append(pts)
                rad.append(np.full_like(pts, np.nan))
        return np.vstack(xy), np.vstack(rad)

    def _in_road(self, pts: np.ndarray, slack: float) -> np.ndarray:
        """Whether points keep ``body_radius + edge_clearance + slack`` from every edge."""
        w = self.world
        if w.edge_normals.shape[0] == 0:
            return np.ones(pts.shape[0], dtype=bool)
        return np.all(pts @ w.edge_normals.T <= w.edge_limits - slack, axis=1)

    def _hits_polygon(self, pts: np.ndarray) -> np.ndarray:
        """Whether points touch or lie inside an inflated obstacle polygon."""
        hit = np.zeros(pts.shape[0], dtype=bool)
        if pts.shape[0] and len(self._hard):
            idx = self._tree.query(shapely.points(pts), predicate="intersects")
            hit[idx[0]] = True
        return hit

    def _valid_nodes(self, pts: np.ndarray) -> np.ndarray:
        return self._in_road(pts, _TOL) & ~self._hits_polygon(pts)

    def _tangent(self, i: np.ndarray, other: np.ndarray) -> np.ndarray:
        """Whether segments from nodes ``i`` towards ``other`` are tangent to their polygons.

        The line through a vertex of a regular n-gon supports the polygon iff its normal is
        within ``pi / n`` of the vertex's radial direction ``u``, i.e. iff
        ``|d x u| >= cos(pi / n)`` for its unit direction ``d`` (the other segments enter
        the polygon or are never on a shortest path). Always true for zone nodes.
        """
        u = self._radial[i]
        d = other - self._xy[i]
        cross = np.abs(d[:, 0] * u[:, 1] - d[:, 1] * u[:, 0])
        norm = np.hypot(d[:, 0], d[:, 1])
        return np.isnan(cross) | (cross >= (self._cos - 1e-9) * norm)

    def _tangent_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """Node pairs ``i < j`` whose segment is tangent at both ends (see :meth:`_tangent`).

        Computed by blocks of rows, so memory stays at about ``2^22`` pairs at a time (200
        obstacles, 5,700 nodes: 0.26 GB per ``(V, V)`` array otherwise).
        """
        xy, u = self._xy, self._radial
        v = xy.shape[0]
        zone = np.isnan(u[:, 0])
        cols = np.arange(v)
        step = max(1, (1 << 22) // max(v, 1))
        rows_out, cols_out = [], []
        for a in range(0, v, step):
            b = min(a + step, v)
            dx = xy[None, :, 0] - xy[a:b, None, 0]       # (B, V): from node i (row) to j
            dy = xy[None, :, 1] - xy[a:b, None, 1]
            bound = (self._cos - 1e-9) * np.hypot(dx, dy)
            ok = (np.abs(dx * u[a:b, None, 1] - dy * u[a:b, None, 0]) >= bound) | zone[a:b, None]
            ok &= (np.abs(dx * u[None, :, 1] - dy * u[None, :, 0]) >= bound) | zone[None, :]
            ok &= cols[None, :] > np.arange(a, b)[:, None]
            r, c = np.nonzero(ok)
            rows_out.append(r + a)
            cols_out.append(c)
        if not rows_out:
            return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
        return np.concatenate(rows_out), np.concatenate(cols_out)

    def _blocked(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Whether the segments ``a -> b`` (shape (M, 2) each) touch an obstacle polygon."""
        hit = np.zeros(a.shape[0], dtype=bool)
        if a.shape[0] and len(self._hard):
            lines = shapely.linestrings(np.stack([a, b], axis=1))
            idx = self._tree.query(lines, predicate="intersects")
            hit[idx[0]] = True
        return hit

    def _costs(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Zone-weighted lengths of the segments ``a -> b`` (m), shape (M,).

        At least the least zone cost times the length: the rounding of the intersections
        must not make a weight negative (a negative edge is a negative cycle of the
        undirected graph, on which the search never ends).
        """
        length = np.linalg.norm(b - a, axis=-1)
        cost = length.copy()
        if self._zone_tree is not None and a.shape[0]:
            lines = shapely.linestrings(np.stack([a, b], axis=1))
            li, gi = self._zone_tree.query(lines, predicate="intersects")
            if li.size:
                inside = shapely.length(shapely.intersection(lines[li], self._cost_geoms[gi]))
                np.add.at(cost, li, self._cost_weights[gi] * inside)
                cost = np.maximum(cost, self._min_cost * length)
        return cost

    # ------------------------------------------------------------------ queries
    def _free_region(self, points: np.ndarray) -> shapely.Geometry:
        """Free space at node level, in a box around the map and ``points``."""
        x0, x1, y0, y1 = self.world.extent()
        lo = np.minimum(points.min(axis=0), [x0, y0])
        hi = np.maximum(points.max(axis=0), [x1, y1])
        pad = 1.0 + float(self.world.inflated_radii.max(initial=0.0))
        region = shapely.box(lo[0] - pad, lo[1] - pad, hi[0] + pad, hi[1] + pad)
        for a, lim in zip(self.world.edge_normals, self.world.edge_limits, strict=True):
            region = shapely.intersection(region, _halfplane_polygon(a, lim - 2 * _TOL,
                                                                     region))
        if len(self._node_polys):
            region = shapely.difference(region, shapely.union_all(self._node_polys))
        return region

    def _collides(self, p: np.ndarray) -> bool:
        """Whether the body at ``p`` overlaps an obstacle or crosses a road edge."""
        w = self.world
        if np.any(np.linalg.norm(w.centers - p, axis=1) < w.radii + w.body_radius):
            return True
        return bool(np.any(w.edge_normals @ p > w.edge_offsets - w.body_radius))

    def _escape(self, p: np.ndarray, other: np.ndarray) -> np.ndarray | None:
        """Return the nearest point outside the clearance margin.

        None if there is none, or if the straight way out collides (body radius alone).
        """
        e = self._edge_escape(p)
        if e is None:
            region = self._free_region(np.vstack([p, other]))
            if region.is_empty:
                return None
            e = np.asarray(nearest_points(region, shapely.Point(p))[0].coords[0])
        w = self.world
        seg = shapely.LineString([p, e])
        if w.n_obstacles and np.any(
                shapely.distance(seg, shapely.points(w.centers)) < w.radii + w.body_radius):
            return None
        if self._hits_polygon(e[None])[0] or not self._in_road(e[None], 0.0)[0]:
            return None
        return e

    def _edge_escape(self, p: np.ndarray) -> np.ndarray | None:
        """Return the nearest point of the free region if one edge's margin alone holds ``p``.

        The free region of :meth:`_free_region` lies in every edge's half-plane; if ``p``
        is outside one of them only, the foot of ``p`` on its boundary is the nearest
        point of that half-plane, and so of the free region when it belongs to it: inside
        every other half-plane and outside every obstacle's node polygon (tested on its
        circumscribed circle, a sufficient test). ``None``: not this case (the shapely
        construction decides). The common case of a start on a road's margin, without the
        polygon operations (about 1 ms).
        """
        w = self.world
        if not w.edge_normals.shape[0]:
            return None
        limits = w.edge_limits - 2 * _TOL
        over = w.edge_normals @ p - limits
        out = np.flatnonzero(over > 0.0)
        if out.size != 1:
            return None
        e = p - over[out[0]] * w.edge_normals[out[0]]
        if np.any(w.edge_normals @ e > limits):                # rounding, or another edge
            return None
        if w.n_obstacles:
            circum = (w.inflated_radii + _TOL) / np.cos(np.pi / w.segments)
            if np.any(np.hypot(*(w.centers - e).T) <= circum * (1.0 + 1e-9)):
                return None
        return e

    def _needs_escape(self, p: np.ndarray) -> bool:
        return bool(self._hits_polygon(p[None])[0] or not self._in_road(p[None], 0.0)[0])

    def _goal_graph(self, goal: np.ndarray | FinishLine) -> tuple[nx.Graph, dict]:
        """Return the map's graph joined to the goal (cached) and the exit point per node."""
        key = ("line", goal.x) if isinstance(goal, FinishLine) else ("point", *goal.tolist())
        if key in self._goal_cache:
            self._goal_cache.move_to_end(key)
            return self._goal_cache[key]
        xy = self._xy
        if isinstance(goal, FinishLine):
            before = np.flatnonzero(xy[:, 0] < goal.x)
            graph = self._graph.subgraph(before.tolist()).copy()
            exits: dict = {}
            to_goal: dict[int, float] = {}
            self._join_line(to_goal, exits, before, goal.x)
            # edges of the map that cross the line end there
            if self._edges.shape[0]:
                e = self._edges
                xi, xj = xy[e[:, 0], 0], xy[e[:, 1], 0]
                for u_col, w_col, mask in ((0, 1, (xi < goal.x) & (xj >= goal.x)),
                                           (1, 0, (xj < goal.x) & (xi >= goal.x))):
                    u, w = e[mask, u_col], e[mask, w_col]
                    self._join_crossings(to_goal, exits, u, xy[u], xy[w], goal.x)
            graph.add_node(_GOAL)
            graph.add_weighted_edges_from((u, _GOAL, c) for u, c in to_goal.items())
        else:
            graph = self._graph.copy()
            exits = {}
            nodes = np.arange(xy.shape[0])
            keep = self._tangent(nodes, np.broadcast_to(goal, xy.shape))
            nodes = nodes[keep]
            g = np.broadcast_to(goal, (nodes.size, 2))
            free = ~self._blocked(xy[nodes], g)
            nodes = nodes[free]
            w = self._costs(xy[nodes], g[free])
            graph.add_node(_GOAL)
            graph.add_weighted_edges_from(
                (int(u), _GOAL, float(c)) for u, c in zip(nodes, w, strict=True))
        nx.freeze(graph)                   # plans read it; their start is their own overlay
        self._goal_cache[key] = (graph, exits)
        if len(self._goal_cache) > _GOAL_CACHE:
            self._goal_cache.popitem(last=False)
        return graph, exits

    def _join_line(self, to_goal: dict[int, float], exits: dict, ids: np.ndarray,
                   x_line: float, pts: np.ndarray | None = None) -> None:
        """Join nodes ``ids`` (coordinates ``pts``) to the goal by horizontal segments."""
        pts = self._xy[ids] if pts is None else pts
        if ids.size == 0:
            return
        ends = np.column_stack([np.full(ids.size, x_line), pts[:, 1]])
        ok = self._in_road(ends, 0.0) & ~self._blocked(pts, ends)
        self._add_exits(to_goal, exits, ids[ok], pts[ok], ends[ok])

    def _join_crossings(self, to_goal: dict[int, float], exits: dict, ids: np.ndarray,
                        a: np.ndarray, b: np.ndarray, x_line: float) -> None:
        """Join ``ids`` (at ``a``) to the goal along free segments ``a -> b`` across the line.

        Each segment is cut where it crosses the line.
        """
        if ids.size == 0:
            return
        t = (x_line - a[:, 0]) / (b[:, 0] - a[:, 0])
        ends = a + t[:, None] * (b - a)
        ends[:, 0] = x_line
        self._add_exits(to_goal, exits, ids, a, ends)

    def _add_exits(self, to_goal: dict[int, float], exits: dict, ids: np.ndarray,
                   a: np.ndarray, ends: np.ndarray) -> None:
        """Record the cheapest exit ``a -> end`` of every node of ``ids`` (weight, point)."""
        if ids.size == 0:
            return
        cost = self._costs(a, ends)
        for u, c, e in zip(ids.tolist(), cost.tolist(), ends, strict=True):
            if u not in to_goal or c < to_goal[u]:
                to_goal[u] = c
                exits[u] = e.copy()

    def _start_edges(self, s: np.ndarray, goal: np.ndarray | FinishLine
                     ) -> tuple[dict[int, float], dict]:
        """Edges of the start ``s`` to the map's nodes and the goal, and its exit point.

        Returns ``(edges, exits)``: ``edges`` maps a node (or ``_GOAL``) to the weight of the
        start's edge to it, in the order of :meth:`_goal_graph`'s own joins; ``exits`` holds
        the start's point on a finish line when it has an edge straight to it. The cached
        graph is not touched (:mod:`drmpc.planning.search`).
        """
        xy = self._xy
        nodes = np.arange(xy.shape[0])
        nodes = nodes[self._tangent(nodes, np.broadcast_to(s, xy.shape))]
        src = np.broadcast_to(s, (nodes.size, 2))
        nodes = nodes[~self._blocked(src, xy[nodes])]
        src = np.broadcast_to(s, (nodes.size, 2))
        edges: dict[int, float] = {}
        exits: dict = {}
        if isinstance(goal, FinishLine):
            before = xy[nodes, 0] < goal.x
            u = nodes[before]
            cost = self._costs(src[: u.size], xy[u])
            edges.update(zip(u.tolist(), cost.tolist(), strict=True))
            past = nodes[~before]
            one = np.array([_START])
            to_goal: dict[int, float] = {}
            self._join_line(to_goal, exits, one, goal.x, s[None])
            self._join_crossings(to_goal, exits, np.full(past.size, _START),
                                 np.broadcast_to(s, (past.size, 2)), xy[past], goal.x)
            if _START in to_goal:
                edges[_GOAL] = to_goal[_START]
        else:
            cost = self._costs(src, xy[nodes])
            edges.update(zip(nodes.tolist(), cost.tolist(), strict=True))
            if not self._blocked(s[None], goal[None])[0]:
                edges[_GOAL] = float(self._costs(s[None], goal[None])[0])
        return edges, exits

    def plan(self, start: np.ndarray, goal: np.ndarray | FinishLine) -> Plan:
        """Plan a collision-free path from ``start`` to ``goal``.

        Parameters
        ----------
        start : numpy.ndarray
            Start position (m), shape ``(2,)``, or a state ``(p_x, p_y, theta)``.
        goal : numpy.ndarray or FinishLine
            Goal point (m), shape ``(2,)``, or a finish line ``p_x >= x``.

        Returns
        -------
        Plan
            ``status`` says whether there is a path; never raises for an unreachable or
            occupied start or goal. Every segment keeps ``radius + body_radius + clearance``
            from every obstacle centre and ``body_radius + edge_clearance`` inside every
            edge, except an escape segment (``Plan.escape_start``/``escape_goal``).

        Raises
        ------
        ShapeError
            If ``start`` or ``goal`` has the wrong shape or is not finite.
        """
        return self._plan(start, goal, replan=False)

    def replan(self, plan: Plan, position: np.ndarray) -> Plan:
        """Plan again from ``position`` to the goal of ``plan``.

        Reuses the map's graph and the goal's connections (built by earlier calls), so only
        the new start is joined.

        Parameters
        ----------
        plan : Plan
            The current plan (its goal is kept).
        position : numpy.ndarray
            Current position (m), shape ``(2,)``, or the state ``(3,)``.

        Returns
        -------
        Plan
            With ``replan=True`` and its own ``cpu_time``/``wall_time``.
        """
        if not isinstance(plan, Plan):
            raise ConfigurationError(f"plan must be a Plan, got {type(plan).__name__}")
        return self._plan(position, plan.goal, replan=True)

    def check(self, plan: Plan, positions: np.ndarray, dt: float,
              criteria: ReplanCriteria | None = None) -> ReplanCheck:
        """:func:`~drmpc.planning.replan.check_replan` against this map's obstacles.

        Parameters
        ----------
        plan : Plan
            The current plan.
        positions : numpy.ndarray
            Recent positions (m), shape ``(M, 2)``, one every ``dt`` seconds.
        dt : float
            Their spacing in time (s).
        criteria : ReplanCriteria or None
            Thresholds; ``None`` takes the defaults.

        Returns
        -------
        ReplanCheck
        """
        w = self.world
        return check_replan(plan, positions, dt, w.circles, w.body_radius,
                            ReplanCriteria() if criteria is None else criteria)

    def _plan(self, start: object, goal: object, replan: bool) -> Plan:
        c0, w0 = time.thread_time(), time.perf_counter()
        given = np.asarray(start, dtype=float)
        flat = given.reshape(-1)
        if flat.size not in (2, 3):
            raise ShapeError(f"start must have shape (2,) or (3,), got {given.shape}")
        s = finite_array(flat[:2], (2,), "start (m)")
        if not isinstance(goal, FinishLine):
            goal = finite_array(goal, (2,), "goal (m)")
        k = self.world.n_obstacles

        def done(status: PlanStatus, path: np.ndarray | None = None, cost: float = np.inf,
                 esc_s: bool = False, esc_g: bool = False, nodes: int = 0, edges: int = 0
                 ) -> Plan:
            track = None
            if path is None:
                path, length, sides = np.zeros((0, 2)), np.inf, np.zeros(k, dtype=int)
            else:
                # the path's segments, once: for its sides, its length and Plan.track
                track = Track(dedupe(path))
                length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
                sides = (obstacle_sides(track, self.world.circles)
                         if k else np.zeros(0, dtype=int))
            path.setflags(write=False)
            return Plan(status=status, path=path, start=s, goal=goal, length=length, cost=cost,
                        sides=sides, escape_start=esc_s, escape_goal=esc_g, replan=replan,
                        cpu_time=time.thread_time() - c0, wall_time=time.perf_counter() - w0,
                        n_nodes=nodes, n_edges=edges, track=track)

        if self._collides(s):
            return done(PlanStatus.START_IN_COLLISION)
        if isinstance(goal, FinishLine) and goal.reached(s):
            return done(PlanStatus.OK, np.vstack([s, s]), 0.0)
        other = np.array([goal.x, s[1]]) if isinstance(goal, FinishLine) else goal
        head = [s]
        if self._needs_escape(s):
            e = self._escape(s, other)
            if e is None:   # free, but boxed in by the margins: not connected
                return done(PlanStatus.NO_PATH)
            head.append(e)
        tail: list = []
        g = goal
        if not isinstance(goal, FinishLine):
            if self._collides(goal):
                return done(PlanStatus.GOAL_IN_COLLISION)
            if self._needs_escape(goal):
                e = self._escape(goal, s)
                if e is None:
                    return done(PlanStatus.NO_PATH)
                tail = [goal]
                g = e
        s_search = head[-1]
        if isinstance(goal, FinishLine) and goal.reached(s_search):
            path = dedupe(np.vstack(head))
            path = np.vstack([path, path[-1:]]) if path.shape[0] == 1 else path
            return done(PlanStatus.OK, path, float(self._path_cost(path)), len(head) > 1)

        if (self._straight_shortcut and self._zone_tree is None
                and not isinstance(g, FinishLine)
                and not self._blocked(s_search[None], g[None])[0]):
            # lengths alone and the straight way free: it is the shortest path (A* on the
            # graph would return it, at the cost of joining the start to every node)
            path = dedupe(np.vstack([*head, g, *tail]))
            path = np.vstack([path, path]) if path.shape[0] == 1 else path
            return done(PlanStatus.OK, path, float(self._path_cost(np.vstack([*head, g, *tail]))),
                        len(head) > 1, bool(tail))
        graph, exits = self._goal_graph(g)
        start_edges, start_exits = self._start_edges(s_search, g)
        if isinstance(g, FinishLine):
            def h(u: int, _t: int) -> float:
                x = s_search[0] if u == _START else (g.x if u == _GOAL else self._xy[u, 0])
                return self._min_cost * max(g.x - x, 0.0)
        else:
            gp = g                                       # a point (the closure keeps the type)

            def h(u: int, _t: int) -> float:
                p = s_search if u == _START else (gp if u == _GOAL else self._xy[u])
                return self._min_cost * float(np.hypot(*(gp - p)))
        nodes = astar_with_start(graph, _START, start_edges, _GOAL, h)
        if nodes is not None:
            cost = path_cost(graph, _START, start_edges, nodes)
        # the searched graph: the cached one and the start with its edges
        n_nodes = graph.number_of_nodes() + 1
        n_edges = graph.number_of_edges() + len(start_edges)
        if nodes is None:
            return done(PlanStatus.NO_PATH, nodes=n_nodes, edges=n_edges)
        pts = [*head]
        for u in nodes[1:-1]:
            pts.append(self._xy[u])
        last = nodes[-2]
        if isinstance(g, FinishLine):
            pts.append(start_exits[last] if last == _START else exits[last])
        else:
            pts.append(g)
        pts.extend(tail)
        path = dedupe(np.vstack(pts))
        if path.shape[0] == 1:
            path = np.vstack([path, path])
        cost += self._path_cost(np.vstack(head))
        if tail and not isinstance(g, FinishLine):   # a tail only after a goal point's escape
            cost += self._path_cost(np.vstack([g, *tail]))
        return done(PlanStatus.OK, path, cost, len(head) > 1, bool(tail), n_nodes, n_edges)

    def _path_cost(self, pts: np.ndarray) -> float:
        if pts.shape[0] < 2:
            return 0.0
        return float(self._costs(pts[:-1], pts[1:]).sum())


def plan_path(start: np.ndarray, goal: np.ndarray | FinishLine, world: PlanningMap) -> Plan:
    """One plan on a map built for it (the build time is included in the plan's times).

    Parameters
    ----------
    start : numpy.ndarray
        Start position (m), shape ``(2,)``, or a state ``(3,)``.
    goal : numpy.ndarray or FinishLine
        Goal point (m), shape ``(2,)``, or a finish line.
    world : PlanningMap
        The map.

    Returns
    -------
    Plan
    """
    c0, w0 = time.thread_time(), time.perf_counter()
    plan = Planner(world).plan(start, goal)
    return replace(plan, cpu_time=time.thread_time() - c0, wall_time=time.perf_counter() - w0)
