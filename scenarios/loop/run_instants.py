"""The instants a run budget's ledger spreads over, estimated before the run.

``[controller] run_risk = delta`` asks for at most ``delta`` of the runs with any violation of
the constraints at the period ends; the DR-MPC's ledger (:mod:`drmpc.risk.ledger`) spreads it
over the instants at which a stage-1 constraint is within reach. How many such instants a run
has is estimated here, once per scenario, from its reference path (:func:`expected_instants`),
and passed on as ``drmpc.MPCConfig.run_instants`` (:func:`scenarios.loop.build.mpc_config`).
The campaigns' run-budget variants are :mod:`scenarios.campaigns.run_budget`.
"""

from __future__ import annotations

import math

import numpy as np

from drmpc import MPCConfig, planning  # planning.Planner (networkx) loads on first use
from drmpc.risk.ledger import DEFAULT_REACH
from scenarios.schema.config import Scenario
from scenarios.schema.planning_map import planning_map

__all__ = ["MIN_INSTANTS", "SLOWDOWN", "expected_instants", "reference_path"]

SLOWDOWN = 1.5
"""Factor on the instants counted along the path at the cruise speed: near a constraint the
robot drives slower than the reference (a margin, a turn), so it spends more instants there."""

MIN_INSTANTS = 10
"""Fewest instants the ledger assumes (a map whose path never comes within reach)."""


def reference_path(scenario: Scenario) -> np.ndarray:
    """Return the path the run is expected to follow (m), shape ``(W, 2)``.

    The drawn ``goal.path``; for a goal alone, the planner's first path from the start (at
    the scenario's ``[planner]`` clearance), or the straight line when the planner is off or
    finds none.
    """
    start = np.asarray(scenario.start.pose[:2], dtype=float)
    goal = np.asarray(scenario.goal.position, dtype=float)
    if scenario.goal.path is not None:
        return np.asarray(scenario.goal.path, dtype=float)
    if scenario.planner.enabled:
        plan = planning.Planner(planning_map(scenario)).plan(start, goal)
        if plan.ok:
            return np.asarray(plan.path, dtype=float)
    return np.vstack([start, goal])


def expected_instants(scenario: Scenario, reach: float | None = None,
                      cruise_speed: float | None = None) -> int:
    """Estimate the MPC instants of a run at which a stage-1 constraint is within reach.

    The reference path (:func:`reference_path`) is sampled every ``cruise_speed x
    mpc_period`` metres (one sample per instant); a sample counts when the robot's body
    there is within ``reach`` of an obstacle or a road edge (a moving obstacle at its mean
    position at that sample's instant, ``center + velocity t``). The count times
    :data:`SLOWDOWN`, at least :data:`MIN_INSTANTS`, at most the run's periods.

    Parameters
    ----------
    scenario : Scenario
    reach : float, optional
        Gap (m); default :data:`drmpc.risk.ledger.DEFAULT_REACH`.
    cruise_speed : float, optional
        m/s; default the scenario's ``controller.cruise_speed`` (or ``drmpc.MPCConfig``'s).

    Returns
    -------
    int
    """
    reach = DEFAULT_REACH if reach is None else float(reach)
    speed = cruise_speed or scenario.controller.cruise_speed or MPCConfig.cruise_speed
    step = float(speed) * scenario.timing.mpc_period
    path = reference_path(scenario)
    seg = np.diff(path, axis=0)
    length = np.concatenate([[0.0], np.cumsum(np.hypot(*seg.T))])
    if length[-1] <= 0.0:
        s = np.zeros(1)
        samples = path[:1]
    else:
        s = np.arange(0.0, length[-1] + 1e-9, step)
        samples = np.column_stack([np.interp(s, length, path[:, 0]),
                                   np.interp(s, length, path[:, 1])])
    body = scenario.robot.body_radius
    gaps = [np.full(len(samples), np.inf)]
    t = s / float(speed)
    for o in scenario.obstacles:
        center = np.asarray(o.center, dtype=float)
        if o.velocity is not None:
            center = center + t[:, None] * np.asarray(o.velocity, dtype=float)
        gaps.append(np.hypot(*(samples - center).T) - o.radius - body)
    for e in scenario.road.edges:
        n = np.asarray(e.normal, dtype=float)
        gaps.append((e.offset - samples @ n) / np.hypot(*n) - body)
    near = int(np.count_nonzero(np.min(gaps, axis=0) <= reach))
    periods = scenario.timing.n_periods
    return int(min(max(math.ceil(SLOWDOWN * near), MIN_INSTANTS), max(periods, 1)))
