"""References for the controllers: a goal, a drawn path, or a path planned on the map.

Three kinds, chosen by :func:`scenario_reference` from the scenario:

* ``goal.path`` given: :class:`ScenarioReference` tracks the points of the drawn path ahead
  of the robot (no planning), and guides the obstacle half-spaces with it;
* no ``goal.path`` (the planner enabled, the default): :class:`PlannerReference` plans a
  path on the scenario's map with :mod:`drmpc.planning`, tracks it, guides the half-spaces
  with it, warm-starts the nonlinear controller after each (re)plan and plans again when
  the robot stalls, strays or finds the path blocked;
* no ``goal.path`` and ``planner.enabled = false``: :class:`ScenarioReference` gives the
  goal itself (a straight line to it), as before the planner.

A reference returns, at each instant, positions or a :class:`Target` (positions plus a guide
path, a warm start and values to record); :class:`scenarios.loop.policies.MPCPolicy` passes them
to the controller.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from drmpc import planning  # its Planner (networkx, 0.16 s CPU) loads on first use
from drmpc.planning import (
    FinishLine,
    Plan,
    PlanStatus,
    ReplanCriteria,
    obstacle_sides,
    reference_states,
)
from scenarios.loop.instant import Instant
from scenarios.schema.planning_map import planning_map

if TYPE_CHECKING:
    from scenarios.schema.config import Scenario

__all__ = ["MAX_STALL_STEPS", "NARROW_FRACTIONS", "PlannerReference", "Reference",
           "ScenarioReference", "Target", "path_reference", "scenario_reference"]


class Reference(Protocol):
    """What an MPC tracks: ``reference(now)`` at each instant (a planner is one).

    A reference may also have ``summary() -> dict``: what the run's result keeps of it
    (merged into ``ClosedLoopResult.info``, e.g. the planned paths).
    """

    def reset(self) -> None:
        """Forget the state of a previous run (a reference is reused across seeds)."""
        ...

    def __call__(self, now: Instant) -> np.ndarray | Target:
        """Return a goal ``(2,)``, stage positions ``(N + 1, 2)`` (m), or a :class:`Target`."""
        ...


@dataclass(frozen=True, eq=False)
class Target:
    """What a reference gives the controller at one instant.

    Attributes
    ----------
    positions : numpy.ndarray
        A goal, shape ``(2,)``, or stage positions, shape ``(N + 1, 2)`` (m; row 0, the
        present, is ignored by the controllers).
    guide : numpy.ndarray, drmpc.planning.Plan or None
        The path whose side of each obstacle the obstacle half-spaces keep to (the
        controllers' ``guide``); ``None``: none.
    poses : numpy.ndarray or None
        Poses ``(p_x, p_y, theta)`` along a path planned at this instant, stages ``1..N``,
        shape ``(N, 3)`` (m, m, rad): the nonlinear controller's warm start. ``None`` when
        the path did not change.
    extra : mapping of str to scalar
        Values recorded at this instant (``ClosedLoopResult.extra``).
    """

    positions: np.ndarray
    guide: Any = None
    poses: np.ndarray | None = None
    extra: Mapping[str, Any] = field(default_factory=dict)


def _drawn_plan(path: np.ndarray, obstacles: list) -> Any:
    """Return a :class:`drmpc.planning.Plan` holding a drawn path (its segments cached)."""
    length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    sides = (obstacle_sides(path, obstacles) if obstacles else np.zeros(0, dtype=int))
    return Plan(status=PlanStatus.OK, path=path, start=path[0], goal=path[-1], length=length,
                cost=length, sides=sides)


@dataclass(frozen=True, eq=False)
class ScenarioReference:
    """The scenario's goal, or the points of its drawn path ahead of the robot.

    Attributes
    ----------
    goal : numpy.ndarray, shape (2,)
        Goal position, metres (tracked when there is no path).
    path : numpy.ndarray or None, shape (W, 2)
        Reference path, metres.
    horizon : int
        Stages ``N`` of the controller.
    spacing : float
        Arc length between stage targets along the path, metres (cruise speed times the MPC
        period).
    guide : drmpc.planning.Plan or None
        The drawn path as a plan, given to the controllers as their guide (``None``: no
        guide).
    """

    goal: np.ndarray
    path: np.ndarray | None
    horizon: int
    spacing: float
    guide: Any = None

    @classmethod
    def for_scenario(cls, scenario: Scenario, cruise_speed: float) -> ScenarioReference:
        """Return the reference of ``scenario`` for a controller at ``cruise_speed`` m/s.

        A drawn path guides the obstacle half-spaces if ``planner.guide`` (the default).
        """
        t = scenario.timing
        path = scenario.goal.path
        path = None if path is None else np.asarray(path, dtype=float)
        guide = None
        if path is not None and scenario.planner.guide:
            guide = _drawn_plan(path, [(o.center, o.radius) for o in scenario.obstacles
                                       if o.velocity is None])
        return cls(goal=np.asarray(scenario.goal.position, dtype=float), path=path,
                   horizon=scenario.controller.horizon,
                   spacing=cruise_speed * t.h * t.steps_per_period, guide=guide)

    def reset(self) -> None:
        """Nothing to forget."""

    def __call__(self, now: Instant) -> np.ndarray | Target:
        """Return the goal, or :func:`path_reference` from the measured position.

        With a guide, a :class:`Target` holding the positions and the guide.
        """
        if self.path is None:
            return self.goal
        positions = path_reference(self.path, now.x[:2], self.horizon, self.spacing)
        return positions if self.guide is None else Target(positions, guide=self.guide)

    def summary(self) -> dict[str, Any]:
        """``{"planner": {"kind": "drawn" or "straight", "plans": []}}``."""
        return {"planner": {"kind": "straight" if self.path is None else "drawn",
                            "plans": []}}


MAX_STALL_STEPS = 4
"""Consecutive stalls after which the clearance of a replan stops growing (see
:class:`PlannerReference`)."""

STALL_RESET = 1.0
"""Arc length (m) the robot must drive along a path planned after a stall before the next
stall counts as a first one again (see :class:`PlannerReference`)."""

NARROW_FRACTIONS = (0.5, 0.25, 0.0)
"""Fractions of the scenario's clearances (obstacles and edges) tried, in this order, when
no path keeps the scenario's own: a passage wider than the body but narrower than the body
plus both clearances is still taken (see :class:`PlannerReference`). Each fraction tried
costs a map (about 1 ms, once per reference) and a plan; a 0.75 step, measured, made the
first plan of ``gap_after_change_goal`` (7.5 cm per side) cost three maps instead of two,
its run's planning share 5.2 % at most instead of 4.1-4.3 %."""


class PlannerReference:
    """A path planned on the map, tracked, and planned again when the robot stalls or strays.

    The first call of a run plans from the robot's position to the goal (a point or a
    :class:`drmpc.planning.FinishLine`); every ``check_every`` calls,
    :meth:`drmpc.planning.Planner.check` looks at the positions since the last plan and, if
    the path is blocked, the robot strays from it or stalls on it, plans again from the
    robot's position. A plan that fails (``Plan.ok`` false) is not used: the previous path
    stays, or, before the first path, the controllers get the goal itself (a straight line)
    and the planner tries again at the next check.

    Planning again from a stalled position on the same map gives the same path, which the
    controller cannot follow (typically a robust controller whose margin is wider than the
    path's clearance). So the ``k``-th consecutive stall plans with the clearance
    ``clearance + (2^k - 1) stall_clearance`` (``k <= MAX_STALL_STEPS``: 1, 3, 7, 15 steps;
    a map of each clearance is built once, on first use); if no path keeps that clearance,
    or its escape segment (the robot or the goal inside the larger margin) is longer than
    the way to the goal, the next smaller one is tried, down to the scenario's; other
    replans keep the clearance reached. Driving ``STALL_RESET`` (1 m) along the path resets
    ``k``.

    If no path keeps even the scenario's clearance (``no_path``: the only passage is wider
    than the body but narrower than the body plus the clearances, or a goal that only a
    smaller clearance lets the path reach), the plan keeps the largest of the fractions
    :data:`NARROW_FRACTIONS` of the scenario's obstacle and edge clearances that has a path
    (down to the body radius alone), rather than leaving the controllers a straight line to
    the goal that runs into the obstacles; first plan or replan alike, each clearance
    tried once. A start in collision is not helped by less clearance and is not retried
    so. The clearance of every plan is in :meth:`summary`; the MPC's own constraints keep
    the body off the obstacles whatever the path's clearance.

    Every call returns a :class:`Target`: stage positions along the path
    (:func:`drmpc.planning.plan_reference`, continued past a finish line), the plan as the
    guide, the poses of the new path after a (re)plan (warm start), and per-instant values:
    ``plan_cpu_time`` (s, CPU time of this call: planning, checking, building a map of more
    clearance and the stage positions) and ``replan`` (1 where a replan was made, 0
    elsewhere; the first plan is not a replan).

    Parameters
    ----------
    planner : drmpc.planning.Planner
        Built once on the scenario's map.
    goal : numpy.ndarray or drmpc.planning.FinishLine
        Goal point (m), shape ``(2,)``, or a finish line.
    horizon : int
        Stages ``N``.
    dt : float
        MPC period (s).
    speed : float
        Cruise speed of the reference point (m/s).
    check_every : int
        Calls (MPC periods) between two replanning checks.
    criteria : drmpc.planning.ReplanCriteria or None
        Thresholds of the checks; ``None``: the defaults.
    guide : bool
        Give the plan to the controllers as their guide (default); ``False``: the obstacle
        half-spaces are the tangents at the previous plan alone.
    stall_clearance : float
        Clearance (m) added at each consecutive stall (0: replan with the same clearance).
    """

    def __init__(self, planner: Any, goal: Any, horizon: int, dt: float, speed: float,
                 check_every: int = 10, criteria: Any = None, guide: bool = True,
                 stall_clearance: float = 0.1) -> None:
        self.planner = planner
        self.goal = goal if isinstance(goal, FinishLine) else np.asarray(goal, dtype=float)
        self.horizon, self.dt, self.speed = int(horizon), float(dt), float(speed)
        self.check_every = int(check_every)
        self.guide = bool(guide)
        self.stall_clearance = float(stall_clearance)
        self.criteria = ReplanCriteria() if criteria is None else criteria
        # positions kept for the checks: at least two (a window shorter than a period held
        # one, and no check ever ran; the schema refuses such a window)
        self._window = max(int(round(self.criteria.window / self.dt)) + 1, 2)
        self._planners = {0: planner}         # by the number of consecutive stalls
        self._build_cpu_time = float(planner.build_cpu_time)
        self._reference_states = reference_states
        self._step = self.dt * self.speed                   # m between stages, as plan_reference
        self.reset()

    @classmethod
    def for_scenario(cls, scenario: Scenario, cruise_speed: float) -> PlannerReference:
        """Build the planner of ``scenario`` (obstacles, edges, zone costs, ``[planner]``)."""
        p = scenario.planner
        world = planning_map(scenario)
        g = scenario.goal
        goal = FinishLine(g.finish_x) if g.finish_x is not None else np.asarray(g.position)
        criteria = ReplanCriteria(window=p.stall_window, min_speed=p.stall_speed,
                                  max_deviation=p.max_deviation, goal_tolerance=g.tolerance)
        return cls(planning.Planner(world), goal, scenario.controller.horizon,
                   scenario.timing.mpc_period, cruise_speed, p.check_every, criteria,
                   guide=p.guide, stall_clearance=p.stall_clearance)

    def reset(self) -> None:
        """Forget the plan and the history of the last run."""
        self.plan: Any = None
        self._history: deque = deque(maxlen=self._window)
        self._calls = 0
        self._stalls = 0
        self._log: list[dict[str, Any]] = []

    def _clearance(self, level: int) -> float:
        """Return the clearance (m) of a plan at ``level``.

        ``level >= 0``: after that many consecutive stalls; ``level < 0``: the narrow
        fractions below the scenario's clearance, ``NARROW_FRACTIONS[-level - 1]`` times it
        (its edge clearance too).
        """
        if level >= 0:
            return self.planner.world.clearance + (2 ** level - 1) * self.stall_clearance
        return self.planner.world.clearance * NARROW_FRACTIONS[-level - 1]

    def _levels(self, top: int) -> list[int]:
        """Levels to try, from ``top`` down to the narrow fractions, each map once."""
        levels, seen = [], set()
        edge = self.planner.world.edge_clearance
        for level in range(top, -len(NARROW_FRACTIONS) - 1, -1):
            key = (self._clearance(level),
                   edge * NARROW_FRACTIONS[-level - 1] if level < 0 else edge)
            if key not in seen:
                seen.add(key)
                levels.append(level)
        return levels

    def _planner(self, level: int) -> Any:
        """Return the planner of the clearance at ``level`` (built on first use)."""
        if level not in self._planners:
            world = self.planner.world
            if level >= 0:
                world = replace(world, clearance=self._clearance(level))
            else:                                # obstacles and road edges alike
                factor = NARROW_FRACTIONS[-level - 1]
                world = replace(world, clearance=world.clearance * factor,
                                edge_clearance=world.edge_clearance * factor)
            planner = type(self.planner)(world)      # the class of the scenario's planner
            self._planners[level] = planner
            self._build_cpu_time += planner.build_cpu_time
        return self._planners[level]

    def _escapes_away(self, plan: Any) -> bool:
        """Whether an escape segment of ``plan`` is longer than the way to the goal.

        With more clearance after a stall the margins can cover the whole road, and the
        nearest point outside them lie farther than the goal (a 2 m road, 100 m of
        ``stall_clearance``: a 100 m escape, keeping the body radius alone, then 100 m
        back); such a plan of more clearance is not taken, the next smaller one is tried.
        """
        path = plan.path
        if isinstance(self.goal, np.ndarray):
            way = float(np.hypot(*(self.goal - path[0])))
        else:
            way = max(self.goal.x - float(path[0, 0]), 0.0)
        ends = [(path[0], path[1])] if plan.escape_start else []
        if plan.escape_goal:
            ends.append((path[-2], path[-1]))
        return any(float(np.hypot(*(b - a))) > way for a, b in ends)

    def _new_plan(self, now: Instant, reason: str) -> bool:
        """Plan from ``now`` (replan if a plan exists); return whether the path changed."""
        c0 = time.thread_time()
        first = self.plan is None
        if not first and "stalled" in reason and self.stall_clearance > 0.0:
            self._stalls = min(self._stalls + 1, MAX_STALL_STEPS)
        # the clearance reached (the scenario's for a first plan), else less, down to the
        # narrow fractions: the clearance is a preference, the body a constraint (a passage
        # the body fits through with less room than the clearance); a plan of more clearance
        # than the scenario's whose escape is longer than the way to the goal is not taken;
        # a start in collision is not helped by less clearance
        plan: Any = None
        used = 0
        for level in self._levels(0 if first else self._stalls):
            if level < 0 and plan.status is PlanStatus.START_IN_COLLISION:
                break
            planner = self._planner(level)
            plan = (planner.plan(now.x, self.goal) if first
                    else planner.replan(self.plan, now.x))
            used = level
            if plan.ok and (level <= 0 or not self._escapes_away(plan)):
                break
        self._log.append({"j": int(now.j), "reason": reason, "status": str(plan.status),
                          "cpu_time": time.thread_time() - c0, "length": plan.length,
                          "clearance": self._clearance(used), "path": plan.path.tolist()})
        if not plan.ok:
            return False
        self.plan = plan
        self._history.clear()
        return True

    def __call__(self, now: Instant) -> Target:
        """Return the stage positions along the path, the guide and the values to record."""
        c0 = time.thread_time()
        self._history.append(now.x[:2].copy())
        changed, replan = False, 0.0
        if self._calls % self.check_every == 0:
            if self.plan is None:
                changed = self._new_plan(now, "initial" if not self._log else "retry")
            elif len(self._history) > 1:
                check = self.planner.check(self.plan, np.asarray(self._history), self.dt,
                                           self.criteria)
                if check.s >= STALL_RESET:
                    self._stalls = 0
                if check.replan and not check.at_goal:
                    changed = self._new_plan(now, "+".join(check.reasons))
                    replan = 1.0
        self._calls += 1
        plan = self.plan
        if plan is None:
            positions, guide, poses = self._straight(now), None, None
        else:
            # row 0 the present, rows 1..N plan_reference(plan, now.x, ...)
            extend = plan.finish_line
            track = plan.track
            x = now.x
            positions = np.array(
                [float(x[0]), float(x[1]),
                 *track.points_at(track.arc(x), self._step, self.horizon, extend)]
            ).reshape(self.horizon + 1, 2)
            guide = plan if self.guide else None
            poses = (self._reference_states(plan, now.x, self.horizon, self.dt, self.speed,
                                            extend=extend) if changed else None)
        extra = {"plan_cpu_time": time.thread_time() - c0, "replan": replan}
        return Target(positions, guide=guide, poses=poses, extra=extra)

    def _straight(self, now: Instant) -> np.ndarray:
        """Return the goal itself, or for a finish line a point beyond it straight ahead (m)."""
        if not isinstance(self.goal, np.ndarray):           # a FinishLine
            reach = self.horizon * self.dt * self.speed
            return np.array([max(self.goal.x, now.x[0]) + reach, now.x[1]])
        return self.goal

    def summary(self) -> dict[str, Any]:
        """Return what the result keeps: every (re)plan of the run and the maps' build time.

        Returns
        -------
        dict
            ``{"planner": {"kind": "planned", "build_cpu_time": s, "plans": [...]}}``, each
            plan a dict with ``j`` (instant), ``reason`` (``"initial"``, ``"retry"`` or the
            check's reasons joined by ``+``), ``status``, ``cpu_time`` (s), ``length`` (m),
            ``clearance`` (m, the clearance it kept) and ``path`` (waypoints, m; empty if
            the plan failed). ``build_cpu_time`` sums the maps built so far (s).
        """
        return {"planner": {"kind": "planned", "build_cpu_time": self._build_cpu_time,
                            "plans": list(self._log)}}


def scenario_reference(scenario: Scenario, cruise_speed: float
                       ) -> ScenarioReference | PlannerReference:
    """Return the reference of ``scenario`` (see the module docstring for which kind).

    Parameters
    ----------
    scenario : Scenario
    cruise_speed : float
        Speed of the reference point (m/s).

    Returns
    -------
    ScenarioReference or PlannerReference
    """
    if scenario.goal.path is None and scenario.planner.enabled:
        return PlannerReference.for_scenario(scenario, cruise_speed)
    return ScenarioReference.for_scenario(scenario, cruise_speed)


def path_reference(path: np.ndarray, position: np.ndarray, horizon: int, spacing: float
                   ) -> np.ndarray:
    """Positions along a polyline ahead of the robot, one per stage.

    The robot's position is projected onto the nearest point of the polyline; stage ``j``
    tracks the point ``j * spacing`` further along it (clipped at the path's end).

    Parameters
    ----------
    path : numpy.ndarray, shape (W, 2)
        Waypoints, metres, ``W >= 2``.
    position : numpy.ndarray, shape (2,)
        Current position of the robot's centre, metres.
    horizon : int
        Number of stages ``N``.
    spacing : float
        Arc length between consecutive stage targets, metres (speed times MPC period).

    Returns
    -------
    numpy.ndarray, shape (N + 1, 2)
        Row 0 is the projection of ``position``, row ``j`` the target of stage ``j``.
    """
    path = np.asarray(path, dtype=float)
    p = np.asarray(position, dtype=float)[:2]
    seg = np.diff(path, axis=0)                       # (W-1, 2)
    seg_len = np.linalg.norm(seg, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])  # arc length at each waypoint
    safe = np.where(seg_len > 0, seg_len, 1.0)
    u = np.clip(np.einsum("ij,ij->i", p - path[:-1], seg) / safe ** 2, 0.0, 1.0)
    foot = path[:-1] + u[:, None] * seg
    i = int(np.argmin(np.linalg.norm(foot - p, axis=1)))
    s0 = cum[i] + u[i] * seg_len[i]
    s = np.minimum(s0 + spacing * np.arange(horizon + 1), cum[-1])
    x = np.interp(s, cum, path[:, 0])
    y = np.interp(s, cum, path[:, 1])
    return np.column_stack([x, y])
