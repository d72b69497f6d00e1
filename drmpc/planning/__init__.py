"""A reference planner on the scenario's geometry, and what the MPC needs from its path.

Plain data in (circles, road half-planes, zone polygons with costs), so the planner depends
on nothing else in :mod:`drmpc`:

- :class:`PlanningMap` and :class:`Planner`: collision-free shortest paths on a visibility
  graph of the inflated obstacles (:mod:`drmpc.planning.visibility`), to a point or a
  :class:`FinishLine`; :class:`Plan` is the result, with its CPU and wall time.
- :func:`check_replan`: whether the path is blocked, the robot off it, or its progress stalled
  (:mod:`drmpc.planning.replan`); :meth:`Planner.replan` plans again from the robot.
- :func:`obstacle_sides` and :func:`side_halfspaces`: the side of each obstacle the path takes
  and MPC half-spaces that keep to it (:mod:`drmpc.planning.homotopy`).
- :func:`plan_reference` and :func:`reference_states`: stage targets ``(N, 2)`` and poses
  ``(N, 3)`` along the path at a cruise speed (:mod:`drmpc.planning.reference`).
"""

from drmpc.planning.homotopy import obstacle_sides, project_onto_path, side_halfspaces
from drmpc.planning.plan import Plan, PlanStatus
from drmpc.planning.reference import path_progress, plan_reference, reference_states
from drmpc.planning.replan import ReplanCheck, ReplanCriteria, check_replan
from drmpc.planning.visibility import Planner, plan_path
from drmpc.planning.world import Circles, FinishLine, PlanningMap, as_circles

__all__ = [
    "Circles",
    "FinishLine",
    "Plan",
    "PlanStatus",
    "Planner",
    "PlanningMap",
    "ReplanCheck",
    "ReplanCriteria",
    "as_circles",
    "check_replan",
    "obstacle_sides",
    "path_progress",
    "plan_path",
    "plan_reference",
    "project_onto_path",
    "reference_states",
    "side_halfspaces",
]
