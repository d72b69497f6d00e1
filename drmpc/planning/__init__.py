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

In a closed loop (one planner per run; times in ``Plan.cpu_time``/``wall_time``)::

    planner = Planner(PlanningMap(obstacles, edges, body_radius=0.2, clearance=0.1))
    plan = planner.plan(x0, goal)                    # goal: (2,) or FinishLine(x)
    every period, state x, linearization points q (N, 2) (the shifted previous plan):
        ref = plan_reference(plan, x, N, dt, speed, extend=plan.finish_line)   # (N, 2)
        normals, offsets = side_halfspaces(q, plan, planner.world.circles, body_radius)
        ... MPC with reference vstack([x[:2], ref]) and these obstacle half-spaces ...
    every few periods, with the positions since the last (re)plan:
        if planner.check(plan, positions, dt).replan:
            plan = planner.replan(plan, x)
"""

import importlib

# The names are imported on first use (PEP 562): the controllers import
# drmpc.planning.homotopy, and importing networkx for the planner costs about
# 0.2-0.3 s of CPU in every process that never plans (a campaign's workers on drawn paths).
_MODULE_OF = {
    "obstacle_sides": "homotopy", "project_onto_path": "homotopy",
    "side_halfspaces": "homotopy", "Plan": "plan", "PlanStatus": "plan",
    "path_progress": "reference", "plan_reference": "reference",
    "reference_states": "reference", "ReplanCheck": "replan", "ReplanCriteria": "replan",
    "check_replan": "replan", "Planner": "visibility", "plan_path": "visibility",
    "zone_node_count": "visibility",
    "Circles": "world", "FinishLine": "world", "PlanningMap": "world", "as_circles": "world",
}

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
    "zone_node_count",
]


def __getattr__(name: str):
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    # on demand (PEP 562): networkx and shapely, see above
    value = getattr(importlib.import_module(f"drmpc.planning.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
