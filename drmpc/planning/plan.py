"""The planner's result: a path, a status saying whether there is one, and its cost in time."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from drmpc.planning._paths import Track, dedupe
from drmpc.planning.world import FinishLine

__all__ = ["Plan", "PlanStatus"]


class PlanStatus(StrEnum):
    """Outcome of a (re)plan."""

    OK = "ok"
    """A path was found (it may start or end with an escape segment, see :class:`Plan`)."""
    NO_PATH = "no_path"
    """Start and goal are not connected in the free space (e.g. the road is blocked), or a
    start or goal point that is free by the body radius lies inside the clearance margin
    and no point outside the margin can be reached straight from it (e.g. a clearance wider
    than the road)."""
    START_IN_COLLISION = "start_in_collision"
    """The start overlaps an obstacle or a road edge by the body radius alone."""
    GOAL_IN_COLLISION = "goal_in_collision"
    """The goal point overlaps an obstacle or a road edge by the body radius alone, or no
    point past the finish line is free."""


@dataclass(frozen=True, eq=False)
class Plan:
    """A planned path and how it was obtained.

    Attributes
    ----------
    status : PlanStatus
        ``OK`` or why there is no path.
    path : numpy.ndarray
        Waypoints (m), shape ``(W, 2)``, ``W >= 2`` when ``status`` is ``OK`` (a start that is
        already in the goal gives two equal rows), shape ``(0, 2)`` otherwise. Row 0 is the
        start; the last row is the goal point, or a point on the finish line.
    start : numpy.ndarray
        Start position (m), shape ``(2,)``.
    goal : numpy.ndarray or FinishLine
        Goal point (m), shape ``(2,)``, or the finish line.
    length : float
        Euclidean length of ``path`` (m); ``inf`` without a path.
    cost : float
        Length weighted by the zone costs (m); equals ``length`` without zones.
    sides : numpy.ndarray
        Per obstacle, shape ``(K,)``: ``+1`` if the path leaves the obstacle on its left,
        ``-1`` on its right, ``0`` if the path does not pass it (see
        :func:`~drmpc.planning.homotopy.obstacle_sides`); zeros without a path.
    escape_start : bool
        The start was inside the clearance margin (closer than ``radius + body_radius +
        clearance`` to an obstacle, or than ``body_radius + edge_clearance`` to an edge, but
        not in collision): the first segment leads straight to the nearest point outside the
        margin and keeps only the body radius. Every other segment keeps the full margin.
    escape_goal : bool
        The same for the goal point and the last segment.
    replan : bool
        Whether this plan was computed by :meth:`~drmpc.planning.Planner.replan`.
    cpu_time : float
        CPU time of the call (s, ``time.thread_time``).
    wall_time : float
        Wall time of the call (s, ``time.perf_counter``).
    n_nodes : int
        Nodes of the graph searched (diagnostics).
    n_edges : int
        Edges of the graph searched (diagnostics).
    track : Track or None
        The path's segment arrays (``Track(dedupe(path))``), which the free functions that
        take a path reuse when given the plan. A constructor argument for a caller that has
        them already (the planner); built at construction otherwise. ``None`` without a
        path. A ``dataclasses.replace`` that changes ``path`` must pass ``track=None``.
    """

    status: PlanStatus
    path: np.ndarray
    start: np.ndarray
    goal: np.ndarray | FinishLine
    length: float
    cost: float
    sides: np.ndarray
    escape_start: bool = False
    escape_goal: bool = False
    replan: bool = False
    cpu_time: float = 0.0
    wall_time: float = 0.0
    n_nodes: int = 0
    n_edges: int = 0
    track: Track | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if not self.ok:
            object.__setattr__(self, "track", None)
        elif self.track is None:
            object.__setattr__(self, "track", Track(dedupe(self.path)))

    @property
    def ok(self) -> bool:
        """Whether a path was found."""
        return self.status is PlanStatus.OK

    @property
    def finish_line(self) -> bool:
        """Whether the goal is a finish line (the reference may continue past the path end)."""
        return isinstance(self.goal, FinishLine)
