"""The planner's map of a scenario: its static obstacles, edges, zone costs and clearances.

A function of the scenario file alone (as :func:`scenarios.loop.build.mpc_config` is
for the controller's settings), so the schema can check what the planner would build (the
node limit of ``zones``) without importing the closed loop; :mod:`scenarios.loop.reference`
plans on it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from drmpc.planning.world import PlanningMap

if TYPE_CHECKING:
    from scenarios.schema.config import Scenario

__all__ = ["planning_map"]


def planning_map(scenario: Scenario) -> PlanningMap:
    """Return the planner's map of ``scenario`` (obstacles, edges, zone costs, clearances).

    Static obstacles only: the moving ones are the controllers' (:mod:`scenarios.sim.traffic`);
    one standing in the path stalls the robot, and the stall replans.

    Parameters
    ----------
    scenario : Scenario

    Returns
    -------
    drmpc.planning.PlanningMap
    """
    p = scenario.planner
    return PlanningMap(
        obstacles=[(o.center, o.radius) for o in scenario.obstacles if o.velocity is None],
        edges=[(e.normal, e.offset) for e in scenario.road.edges],
        body_radius=scenario.robot.body_radius, clearance=p.clearance,
        edge_clearance=p.edge_clearance,
        zones=[(z.vertices(), z.plan_cost) for z in scenario.zones])
