"""The scenario file format: a validated TOML schema and :func:`load_scenario`.

A scenario describes one closed-loop experiment: the road (edges as half-planes), the road
zones with their parameter ``e = (e1, e2)``, circular obstacles, the start pose and the goal
(or a reference path), the robot, the noise ``w`` of the plant, the timing, and the settings
of the learner and of the controller. Every length is in metres, every angle in radians,
every time in seconds, wheel speeds in rad/s.

Every number is strict (``horizon = true`` or ``T0 = "300"`` is refused), finite (no
``nan`` or ``inf``) and bounded; the bounds and their reasons are in
:mod:`scenarios.schema.schema_types` and ``docs/reliability.md``.

Example (the full set of fields; see ``scenarios/library/*.toml`` for real files)::

    name = "example"
    description = "One line shown by `drmpc scenarios`."

    [road]
    edges = [{normal = [0.0, 1.0], offset = 1.0}, {normal = [0.0, -1.0], offset = 1.0}]
    default_e = [0.0, 0.0]

    [[zones]]
    name = "slippery"
    e = [4.0, 0.0]
    rectangle = [2.0, 4.0, -1.0, 1.0]      # xmin, xmax, ymin, ymax

    [[zones]]
    name = "sandy"
    e = [-6.0, 0.0]
    polygon = [[4.0, -1.0], [6.0, -1.0], [6.0, 1.0], [4.0, 1.0]]   # or a rectangle
    plan_cost = 1.5                        # the planner's cost per metre here (default 1)

    [[obstacles]]
    center = [3.0, 0.2]
    radius = 0.3

    [[obstacles]]                          # a moving one (scenarios.sim.traffic)
    center = [6.0, -1.5]                   # m, position at t = 0
    radius = 0.25
    velocity = [0.0, 0.5]                  # m/s, mean velocity; omitted: static
    accel_std = 0.2                        # m/s^2 per axis, white acceleration noise
    measurement_std = 0.02                 # m per axis, noise of the measured position

    [start]
    pose = [0.0, 0.0, 0.0]                 # p_x, p_y, theta
    d0 = [0.0, 0.0]                        # wheel speeds held before the first solve

    [goal]
    position = [8.0, 0.0]                  # a point, or (and) a finish line:
    finish_x = 8.0                         # reached once p_x >= finish_x (optional)
    tolerance = 0.2
    path = [[0.0, 0.0], [4.0, 0.5], [8.0, 0.0]]   # optional; omitted: planned

    [planner]                              # the reference planner of a goal without path
    enabled = true
    clearance = 0.1                        # m kept by hand (default 0: the margins do it)
    edge_clearance = 0.05                  # m kept from road edges (default: clearance)
    guide = true                           # obstacle half-spaces keep to the path's side
    check_every = 10                       # periods between two replanning checks
    stall_window = 1.0                     # s
    stall_speed = 0.1                      # m/s along the path, slower: replan
    max_deviation = 0.5                    # m from the path, farther: replan
    stall_clearance = 0.1                  # m: 1, 3, 7, 15 steps more after stalls

    [robot]
    r = 0.15
    R = 0.4                                 # distance between the wheels
    kind = "unicycle"                       # or "bicycle" (inputs: speed, steering angle)
    wheelbase = 0.3                         # distance between the axles (bicycle only)
    body_radius = 0.2
    wheel_speed_max = 20.0
    wheel_speed_min = -20.0                 # default -wheel_speed_max; 0 forbids reversing

    [noise]                                 # the paper's w; the plant adds h * w
    kind = "mixture"
    weights = [0.5, 0.5]
    components = [{kind = "gaussian", sigma = 0.5}, {kind = "uniform", half_width = 0.5}]

    [timing]
    h = 0.001
    mpc_period = 0.05
    duration = 10.0
    stop_at_goal = true

    [learner]
    mode = "default"                        # or "paper"
    radius_rule = "theorem"                 # or "data" (no theorem guarantee)
    T0 = 300
    beta = 0.05
    theta = 0.01
    sigma = 5e-4                            # sub-Gaussian parameter of h * w (optional)

    [learner.change_detection]             # optional; omitted: the recommended settings
    enabled = true                          # false: no change detection
    recent = 50
    level = 1e-3
    every = 10
    locate = true
    longer = [150]                          # further recent lengths (recommended)
    bound = "chernoff"                      # or "hkz", "gaussian"

    [controller]
    horizon = 20
    beta = 0.05
    cruise_speed = 1.5
    dv_max = 4.0
    risk = "split"                          # or "subgaussian", "gelbrich", "paper", ...
    risk_share = 0.5                        # share of beta for the model-error set
    stage_margins = "propagated"            # or "period", "feedback", "recovery"
    jump_reserve = false                    # room for the next jump of the road (4.11)
    radius_growth = "constant"              # or "sqrt", "linear" (risk = "paper")
    backend = "cvxpy"                       # or "clarabel"
    run_risk = 0.05                         # P(a run has any violation); omitted: per step
    default = "drmpc"
    [controller.weights]
    track = 10.0
    terminal = 20.0
    effort = 1e-4
    smooth = 1e-2
    trust = 1e-2
    slack = 1e4                             # the margin gives way at this price
    physical = 1e5                          # the physical constraint at this one

A file that does not follow the schema raises :class:`~scenarios.errors.ScenarioError`
whose message names the file, the field and what is wrong, one line per problem.

Adding a field: see :mod:`scenarios.schema.schema_types` (strict bounded types, the lint that a
test runs, and the corpus that mutates every numeric field of the example above).
"""

from __future__ import annotations

import math
import re
import tomllib
import warnings
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import shapely
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from drmpc import planning  # zone_node_count (networkx, 0.16 s CPU) loads on first use
from drmpc.config import STAGE_MARGINS, MPCConfig
from drmpc.risk import RULES
from scenarios.errors import ScenarioError, printable
from scenarios.schema.controller_names import is_controller, unknown_controller
from scenarios.schema.library import library_path, list_scenarios
from scenarios.schema.planning_map import planning_map
from scenarios.schema.robot_kinds import ROBOT_KINDS
from scenarios.schema.schema_types import (
    MAX_CHECK_EVERY,
    MAX_COMPONENTS,
    MAX_COORDINATE,
    MAX_DURATION,
    MAX_EDGES,
    MAX_FILE_BYTES,
    MAX_H,
    MAX_HORIZON,
    MAX_LENGTH,
    MAX_MPC_PERIOD,
    MAX_NAME,
    MAX_NOISE,
    MAX_OBSTACLES,
    MAX_PERIODS,
    MAX_PLANT_STEPS,
    MAX_RATE,
    MAX_SIGMA,
    MAX_SLACK_PENALTY,
    MAX_SPEED,
    MAX_STEPS_PER_PERIOD,
    MAX_T0,
    MAX_TEXT,
    MAX_THETA,
    MAX_VERTICES,
    MAX_WAYPOINTS,
    MAX_WEIGHT,
    MAX_WHEEL_RADIUS,
    MAX_WHEEL_SPEED,
    MAX_ZONE_COST,
    MAX_ZONE_NODES,
    MAX_ZONES,
    NAME_PATTERN,
    Angle,
    Coordinate,
    Flag,
    Integer,
    Name,
    Point,
    Real,
    Text,
    WheelSpeed,
)

__all__ = [
    "ChangeDetectionSettings",
    "ControllerSettings",
    "ControllerWeights",
    "EdgeSpec",
    "FieldError",
    "GaussianNoiseSpec",
    "GoalSpec",
    "LearnerSettings",
    "MixtureNoiseSpec",
    "ObstacleSpec",
    "PlannerSettings",
    "RoadSpec",
    "RobotSpec",
    "Scenario",
    "StartSpec",
    "TimingSpec",
    "UniformNoiseSpec",
    "ZoneSpec",
    "check_scenario",
    "format_validation_error",
    "load_scenario",
    "parse_scenario",
]

Vec2 = Point
"""A point or 2-vector of the plane, metres (bounded coordinates)."""

Speed = Annotated[Real, Field(ge=-MAX_SPEED, le=MAX_SPEED)]
"""A velocity component, m/s (bounded)."""

MAX_ERROR_LINES = 20
"""At most this many problems are listed (the rest are counted)."""


class FieldError(ValueError):
    """A cross-field problem attributed to one field of the model that raises it.

    Parameters
    ----------
    field : str
        Dotted path of the field, relative to the model whose validator raises.
    message : str
        What is wrong.
    """

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


class _Model(BaseModel):
    """Frozen, strict-keyed base of every schema model."""

    model_config = ConfigDict(frozen=True, extra="forbid", use_attribute_docstrings=True)


class EdgeSpec(_Model):
    """A road edge, the half-plane ``normal . p <= offset`` that the robot must stay in."""

    normal: Vec2
    """Outward normal of the edge (any length; stored normalized to unit length)."""
    offset: Coordinate
    """Offset in metres, so that the admissible side is ``normal . p <= offset``."""

    @model_validator(mode="after")
    def _normalize(self) -> EdgeSpec:
        norm = math.hypot(*self.normal)
        if not norm > 1e-9:
            raise FieldError("normal", "must be a non-zero 2-vector")
        if norm != 1.0:
            offset = self.offset / norm
            if abs(offset) > MAX_COORDINATE:
                raise FieldError("offset", f"offset / |normal| = {offset:g} m exceeds the "
                                 f"coordinate bound {MAX_COORDINATE:g} m")
            object.__setattr__(self, "normal", (self.normal[0] / norm, self.normal[1] / norm))
            object.__setattr__(self, "offset", offset)
        return self


class RoadSpec(_Model):
    """The road: its edges and the parameter ``e`` outside every zone."""

    edges: list[EdgeSpec] = Field(default_factory=list, max_length=MAX_EDGES)
    """Road edges as half-planes; the robot's body must stay inside all of them. At most
    ``MAX_EDGES`` (16): each is a constraint at every stage of every QP."""
    default_e: tuple[WheelSpeed, WheelSpeed] = (0.0, 0.0)
    """Road parameter ``e = (e1, e2)`` (rad/s) outside every zone (smooth road: (0, 0))."""


class ZoneSpec(_Model):
    """A road zone: a polygon (or rectangle) with its parameter ``e = (e1, e2)``."""

    name: Text = Field(min_length=1, max_length=MAX_NAME)
    """Name shown in legends (e.g. ``"slippery"``)."""
    e: tuple[WheelSpeed, WheelSpeed]
    """Road parameter ``(e1, e2)`` in rad/s added to the wheel speeds inside the zone."""
    rectangle: tuple[Coordinate, Coordinate, Coordinate, Coordinate] | None = None
    """``(xmin, xmax, ymin, ymax)`` in metres; give this or ``polygon``."""
    polygon: list[Vec2] | None = Field(default=None, max_length=MAX_VERTICES)
    """Vertices ``(V, 2)`` in metres, in order around a simple polygon (edges that do not
    cross); give this or ``rectangle``."""
    plan_cost: Real = Field(default=1.0, gt=0.0, le=MAX_ZONE_COST)
    """Cost per metre of the reference planner inside the zone, relative to 1 outside every
    zone (``[planner]``): above 1 the planned path avoids the zone where a detour is short
    enough, below 1 it seeks it. The controllers' cost is not changed."""

    @model_validator(mode="after")
    def _one_shape(self) -> ZoneSpec:
        if (self.rectangle is None) == (self.polygon is None):
            raise ValueError("give exactly one of 'rectangle' or 'polygon'")
        if self.rectangle is not None:
            xmin, xmax, ymin, ymax = self.rectangle
            if not (xmin < xmax and ymin < ymax):
                raise FieldError("rectangle", "must be (xmin, xmax, ymin, ymax) with "
                                 "xmin < xmax and ymin < ymax")
        if self.polygon is not None:
            if len(self.polygon) < 3:
                raise FieldError("polygon", "needs at least 3 vertices")
            v = np.asarray(self.polygon, dtype=float)
            area = 0.5 * abs(float(np.dot(v[:, 0], np.roll(v[:, 1], -1))
                                   - np.dot(v[:, 1], np.roll(v[:, 0], -1))))
            if not area > 0.0:
                raise FieldError("polygon", "has zero area (its vertices are collinear)")

            shape = shapely.Polygon(v)
            if not shape.is_valid:  # inside and outside would be ambiguous
                raise FieldError("polygon", f"is not a simple polygon: its edges cross "
                                 f"({shapely.is_valid_reason(shape)}); list the vertices "
                                 "in order around the zone")
        return self

    def vertices(self) -> np.ndarray:
        """Return the zone's vertices, shape ``(V, 2)``, metres."""
        if self.rectangle is not None:
            xmin, xmax, ymin, ymax = self.rectangle
            return np.array([[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax]])
        return np.asarray(self.polygon, dtype=float)


class ObstacleSpec(_Model):
    """A circular obstacle."""

    center: Vec2
    """Centre in metres."""
    radius: Real = Field(gt=0.0, le=MAX_LENGTH)
    """Radius in metres (the robot's body radius is added by the controller)."""
    velocity: tuple[Speed, Speed] | None = None
    """Mean velocity ``(v_x, v_y)`` in m/s of a moving obstacle (``center`` is its position
    at ``t = 0``); omitted: a static obstacle (:mod:`scenarios.sim.traffic`)."""
    accel_std: Real = Field(default=0.0, ge=0.0, le=MAX_SPEED)
    """Per-axis intensity of the white acceleration noise, m/s^2: the velocity is a random
    walk whose change over ``t`` seconds has the standard deviation ``accel_std sqrt(t * 1
    s)`` (default 0: constant velocity). Needs ``velocity``."""
    measurement_std: Real = Field(default=0.0, ge=0.0, le=MAX_LENGTH)
    """Per-axis standard deviation (m) of the position the robot measures at every MPC
    instant (default 0: exact). Needs ``velocity``."""

    @model_validator(mode="after")
    def _moving_fields(self) -> ObstacleSpec:
        if self.velocity is None:
            for name in ("accel_std", "measurement_std"):
                if getattr(self, name) != 0.0:
                    raise FieldError(name, "needs a velocity (an obstacle without one is "
                                     "static: give velocity = [0.0, 0.0] for one that "
                                     "starts at rest)")
        return self

    @property
    def moving(self) -> bool:
        """Whether the obstacle moves (it has a ``velocity``)."""
        return self.velocity is not None


class StartSpec(_Model):
    """The initial pose of the robot."""

    pose: tuple[Coordinate, Coordinate, Angle]
    """``(p_x, p_y, theta)`` in metres, metres, radians."""
    d0: tuple[WheelSpeed, WheelSpeed] | None = None
    """Wheel speeds ``(v_l, v_r)`` in rad/s applied before the first MPC solve (during the
    warm-up period) and passed to it as the input held; within the robot's wheel-speed
    limits. Omitted: ``(0, 0)``, the robot starts at rest."""


class GoalSpec(_Model):
    """The goal (a point or a finish line), its tolerance and an optional reference path."""

    position: Vec2 | None = None
    """Goal position in metres; the robot's body must fit there (inside the road, clear of
    every obstacle). Without ``finish_x`` it is required; with ``finish_x`` it is a point of
    the goal set that marks it on the maps (default ``(finish_x, p_y of the start)``; it
    must fit the body too: give one if that point does not)."""
    finish_x: Coordinate | None = None
    """A finish line: the goal is reached once the robot's centre has ``p_x >= finish_x``
    (m); the reference then continues past the line, so the robot crosses it at speed.
    ``tolerance`` is then unused."""
    tolerance: Real = Field(default=0.2, gt=0.0, le=MAX_LENGTH)
    """The goal counts as reached once the robot's centre is within this distance (m) of
    ``position`` (a point goal)."""
    path: list[Vec2] | None = Field(default=None, max_length=MAX_WAYPOINTS)
    """Optional reference path (waypoints, metres) that the controller tracks; it ends within
    ``tolerance`` of ``position`` (or past the finish line); at most ``MAX_WAYPOINTS``
    (10,000, projected onto at every period). Without it the reference planner
    (``[planner]``) plans one from the start to the goal."""

    def reached(self, positions: np.ndarray) -> np.ndarray:
        """Whether each centre is in the goal set.

        Parameters
        ----------
        positions : numpy.ndarray
            Robot centres (m), shape ``(M, 2)``.

        Returns
        -------
        numpy.ndarray
            Booleans, shape ``(M,)``: ``p_x >= finish_x`` for a finish line, else within
            ``tolerance`` of ``position``.
        """
        p = np.asarray(positions, dtype=float).reshape(-1, 2)
        if self.finish_x is not None:
            return p[:, 0] >= self.finish_x
        return np.hypot(*(p - np.asarray(self.position)).T) <= self.tolerance

    @field_validator("path")
    @classmethod
    def _path_length(cls, path: list[Vec2] | None) -> list[Vec2] | None:
        if path is not None and len(path) < 2:
            raise ValueError("path needs at least 2 waypoints")
        return path

    @model_validator(mode="after")
    def _path_ends_at_goal(self) -> GoalSpec:
        if self.position is None and self.finish_x is None:
            raise FieldError("position", "give the goal's position, a finish line "
                             "(finish_x) or both")
        if self.position is not None and self.finish_x is not None and \
                self.position[0] < self.finish_x:
            raise FieldError("position", f"with a finish line the position marks a point of "
                             f"the goal set: p_x = {self.position[0]:g} must be >= finish_x = "
                             f"{self.finish_x:g}")
        if self.path is not None and self.finish_x is not None:
            end = self.path[-1]
            if end[0] < self.finish_x:
                raise FieldError("path", f"path ends at {tuple(end)}, before the finish "
                                 f"line p_x = {self.finish_x}")
        elif self.path is not None:
            end = self.path[-1]
            if math.hypot(end[0] - self.position[0], end[1] - self.position[1]) > self.tolerance:
                raise FieldError("path", f"path ends at {tuple(end)}, farther than tolerance "
                                 f"{self.tolerance} m from position {tuple(self.position)}")
        return self


RobotKindName = Literal[tuple(ROBOT_KINDS)]
"""``[robot] kind``: a name of ``scenarios.schema.robot_kinds.ROBOT_KINDS``."""


class RobotSpec(_Model):
    """The robot: the paper's differential drive (default) or another kind."""

    kind: RobotKindName = "unicycle"
    """Robot kind (``scenarios.schema.robot_kinds.ROBOT_KINDS``): ``"unicycle"``, the paper's
    differential drive (inputs: wheel speeds, rad/s), or ``"bicycle"``, a kinematic bicycle
    (inputs: speed m/s and steering angle rad; ``wheelbase``)."""
    r: Real = Field(default=0.15, gt=0.0, le=MAX_WHEEL_RADIUS)
    """Wheel radius in metres."""
    R: Real = Field(default=0.4, gt=0.0, le=MAX_LENGTH)
    """Distance between the wheels in metres (the paper's R; paper: 0.4)."""
    wheelbase: Real = Field(default=0.3, gt=0.0, le=MAX_LENGTH)
    """Distance between the axles of the bicycle, metres (``kind = "bicycle"`` only)."""
    body_radius: Real = Field(default=0.2, ge=0.0, le=MAX_LENGTH)
    """Radius of the disc that must not touch obstacles or road edges, metres."""
    wheel_speed_max: Real = Field(default=20.0, gt=0.0, le=MAX_WHEEL_SPEED)
    """Upper limit of each input component: each wheel speed (rad/s) of the unicycle; the
    speed (m/s) and the steering angle (rad) of the bicycle (keep it below 1.5 rad)."""
    wheel_speed_min: WheelSpeed | None = None
    """Lower limit of each input component, same units (default ``-wheel_speed_max``)."""

    @model_validator(mode="after")
    def _limits(self) -> RobotSpec:
        if self.wheel_speed_min is None:
            object.__setattr__(self, "wheel_speed_min", -self.wheel_speed_max)
        if not self.wheel_speed_min < self.wheel_speed_max:
            raise FieldError("wheel_speed_min", "must be below wheel_speed_max")
        return self


class GaussianNoiseSpec(_Model):
    """Zero-mean Gaussian ``w`` with independent components of standard deviation sigma."""

    kind: Literal["gaussian"]
    sigma: Real = Field(gt=0.0, le=MAX_NOISE)
    """Standard deviation of each component of ``w`` (m/s, m/s, rad/s)."""


class UniformNoiseSpec(_Model):
    """Zero-mean uniform ``w`` on the cube ``[-half_width, half_width]^3``."""

    kind: Literal["uniform"]
    half_width: Real = Field(gt=0.0, le=MAX_NOISE)
    """Half width of the support of each component of ``w``."""


ComponentSpec = Annotated[GaussianNoiseSpec | UniformNoiseSpec, Field(discriminator="kind")]


class MixtureNoiseSpec(_Model):
    """A mixture of Gaussian and uniform components (the paper's noise)."""

    kind: Literal["mixture"]
    components: list[ComponentSpec] = Field(min_length=1, max_length=MAX_COMPONENTS)
    """The mixture's components."""
    weights: list[Annotated[Real, Field(ge=0.0, le=1.0)]] = Field(max_length=MAX_COMPONENTS)
    """Mixture weights, one per component, non-negative, summing to 1."""

    @model_validator(mode="after")
    def _weights(self) -> MixtureNoiseSpec:
        if len(self.weights) != len(self.components):
            raise FieldError("weights", f"has {len(self.weights)} entries but there are "
                             f"{len(self.components)} components")
        if abs(math.fsum(self.weights) - 1.0) > 1e-9:
            raise FieldError("weights", "must be non-negative and sum to 1")
        return self


NoiseSpec = Annotated[
    GaussianNoiseSpec | UniformNoiseSpec | MixtureNoiseSpec, Field(discriminator="kind")
]


class TimingSpec(_Model):
    """Plant step, MPC period and duration (their ratios are bounded too)."""

    h: Real = Field(default=1e-3, ge=1e-5, le=MAX_H)
    """Plant (and learning) step in seconds (paper: 1e-3), in [1e-5, 0.1]: the Euler step of
    the model must be small, and ``duration / h`` is bounded (memory, run time)."""
    mpc_period: Real = Field(default=0.05, gt=0.0, le=MAX_MPC_PERIOD)
    """Time between two MPC solves in seconds; an integer multiple of ``h``, at most
    ``MAX_STEPS_PER_PERIOD`` plant steps."""
    duration: Real = Field(default=10.0, gt=0.0, le=MAX_DURATION)
    """Simulated time in seconds, at most 3600; an integer multiple of ``mpc_period``, at
    most ``MAX_PERIODS`` (20,000) periods (run time: one QP each) and ``MAX_PLANT_STEPS``
    (1e6) plant steps (memory: the states and clearances of every step, 0.4 GB)."""
    stop_at_goal: Flag = True
    """End the run when the goal is reached (the metrics then cover the drive only)."""

    @model_validator(mode="after")
    def _multiples(self) -> TimingSpec:
        m = self.mpc_period / self.h
        if m > MAX_STEPS_PER_PERIOD:
            raise FieldError("mpc_period", f"mpc_period / h = {m:.4g} plant steps per period "
                             f"exceeds {MAX_STEPS_PER_PERIOD} (the per-run time limit is "
                             "checked once per period)")
        if abs(m - round(m)) > 1e-6 * max(1.0, m) or round(m) < 1:
            raise FieldError("mpc_period", f"mpc_period ({self.mpc_period}) must be an "
                             f"integer multiple of h ({self.h})")
        j = self.duration / self.mpc_period
        if j > MAX_PERIODS:
            raise FieldError("duration", f"duration / mpc_period = {j:.4g} MPC periods "
                             f"exceeds {MAX_PERIODS} (run time: one QP per period)")
        if abs(j - round(j)) > 1e-6 * max(1.0, j) or round(j) < 1:
            raise FieldError("duration", f"duration ({self.duration}) must be an integer "
                             f"multiple of mpc_period ({self.mpc_period})")
        k = round(j) * round(m)
        if k > MAX_PLANT_STEPS:
            raise FieldError("duration", f"duration / h = {k} plant steps exceeds "
                             f"{MAX_PLANT_STEPS} (memory: states and clearances of every "
                             "plant step)")
        return self

    @property
    def steps_per_period(self) -> int:
        """Plant steps per MPC period, ``m``."""
        return int(round(self.mpc_period / self.h))

    @property
    def n_periods(self) -> int:
        """Number of MPC periods in ``duration``."""
        return int(round(self.duration / self.mpc_period))


class ChangeDetectionSettings(_Model):
    """Change detection of the learner (``learning.ChangeDetection``, default mode only).

    A Chow-type test of "the last ``recent`` transitions follow the same alpha as the rest of
    the window"; on detection the window is cut at the located change (``docs/learning.md``).
    Without the table, a default-mode learner detects changes with the settings of
    :data:`scenarios.loop.build.DEFAULT_CHANGE_DETECTION` (recent 10, longer 50 and 150, Chernoff
    bound, a test once per MPC period); ``enabled = false`` turns detection off. A table that is
    given changes only the fields it names: the others keep those same defaults.
    """

    enabled: Flag = True
    """Whether the learner tests for changes at all."""
    recent: Integer = Field(default=10, ge=1, le=MAX_T0)
    """Number of most recent transitions tested against the rest of the window (< T0)."""
    level: Real = Field(default=1e-3, gt=0.0, lt=1.0)
    """False-alarm probability of one test under the paper's noise model."""
    every: Integer | None = Field(default=None, ge=1, le=MAX_CHECK_EVERY)
    """Test every ``every`` plant steps; omitted: once per MPC period (its plant steps, at
    most 50), right before each ambiguity set is read."""
    locate: Flag = True
    """Keep the transitions after the least-squares change point (else the last ``recent``)."""
    longer: list[Annotated[Integer, Field(ge=1, le=MAX_T0)]] | None = Field(
        default=None, max_length=MAX_COMPONENTS)
    """Further lengths of the recent part tested at each test (each > ``recent`` and < T0;
    the level is shared by all lengths); ``[]``: none; omitted: those of 50 and 150 that lie
    between ``recent`` and T0 (``docs/learning.md``)."""
    bound: Literal["hkz", "chernoff", "gaussian"] = "chernoff"
    """Tail bound of the threshold: ``"hkz"`` and ``"chernoff"`` hold the level for every
    sub-Gaussian noise (Chernoff's is smaller, recommended), ``"gaussian"`` only for
    Gaussian noise."""

    @field_validator("longer")
    @classmethod
    def _distinct_lengths(cls, longer: list[int]) -> list[int]:
        if len(set(longer)) != len(longer):
            raise ValueError(f"has repeated lengths {longer} (each length is tested once)")
        return longer


class LearnerSettings(_Model):
    """Settings of the P-Learning algorithm (paper, Algorithm 1)."""

    mode: Literal["default", "paper"] = "default"
    """Estimator of ``learning.PLearner``: ``"paper"`` is the literal recipe of Theorem "proj",
    ``"default"`` the sum-to-one least squares of ``docs/learning.md``."""
    radius_rule: Literal["theorem", "data"] = "theorem"
    """``"theorem"``: eps_hat = eps + gamma H; ``"data"``: the data-driven radius (Remark
    "select_eps"; carries no theorem guarantee)."""
    T0: Integer = Field(default=300, ge=1, le=MAX_T0)
    """Window length T0 (plant steps), at most ``MAX_T0`` (5000): every DR-MPC solve holds
    N C T0 floats (memory and time)."""
    beta: Real = Field(default=0.05, gt=0.0, lt=1.0)
    """Confidence level beta of the ambiguity set."""
    theta: Real = Field(default=0.01, ge=0.0, le=MAX_THETA)
    """Margin theta added to gamma (paper: 0.01)."""
    sigma: Real | None = Field(default=None, gt=0.0, le=MAX_SIGMA)
    """Sub-Gaussian parameter of the per-step noise ``h * w`` in metres; default
    ``h * noise.subgaussian_sigma``."""
    change_detection: ChangeDetectionSettings | None = None
    """Change detection (table ``[learner.change_detection]``); omitted: on in default mode
    with the settings of :data:`scenarios.loop.build.DEFAULT_CHANGE_DETECTION`, off in paper
    mode."""

    @model_validator(mode="after")
    def _change_detection(self) -> LearnerSettings:
        cd = self.change_detection
        if cd is not None and cd.enabled:
            if self.mode != "default":
                raise FieldError("change_detection", "is implemented for mode = \"default\" "
                                 "only (its test uses the default estimator's statistics)")
            if cd.recent >= self.T0:
                raise FieldError("change_detection.recent", f"must be below T0 = {self.T0}, "
                                 f"got {cd.recent}")
            for r in cd.longer or ():
                if not cd.recent < r < self.T0:
                    raise FieldError("change_detection.longer", f"each length must lie "
                                     f"between recent = {cd.recent} and T0 = {self.T0}, "
                                     f"got {r}")
        return self


class PlannerSettings(_Model):
    """The reference planner of a scenario without ``goal.path`` (:mod:`drmpc.planning`).

    It plans a path on the scenario's map (obstacles inflated by the body radius and
    ``clearance``, the road edges, the zones' ``plan_cost``) from the robot's position at the
    first solve to the goal; every MPC controller tracks it at the cruise speed. Every
    ``check_every`` periods it checks the robot's recent progress and plans again from the
    robot's position if the path is blocked, the robot strayed farther than
    ``max_deviation`` from it, or advanced slower than ``stall_speed`` along it over
    ``stall_window`` seconds (then with ``stall_clearance`` more clearance for each
    consecutive stall).
    """

    enabled: Flag = True
    """Plan when ``goal.path`` is omitted; ``false``: the controllers track the straight
    line to the goal (the behaviour before the planner)."""
    clearance: Real = Field(default=0.0, ge=0.0, le=MAX_LENGTH)
    """Distance (m) the planned path keeps from every obstacle beyond the body radius. The
    default, 0, leaves the safety to the controllers' own margins (the DR-MPC's risk
    margins, calibrated; the nominal MPC has none): a clearance set here is a margin set by
    hand, the option that makes "nominal MPC with a clearance" the tuned baseline
    (``drmpc compare --clearances`` runs several; ``docs/formulation.md`` section 4.9). A
    preference: where no path keeps it (a passage the body fits through with less room),
    the plan keeps the largest of 0.5, 0.25 and 0 times it that has a path
    (``scenarios.loop.reference.NARROW_FRACTIONS``; the clearance of each plan is in the run's
    planner log, ``info["planner"]["plans"]``)."""
    edge_clearance: Real | None = Field(default=None, ge=0.0, le=MAX_LENGTH)
    """Distance (m) the planned path keeps from every road edge beyond the body radius;
    omitted: ``clearance``. Narrowed by the same fractions as ``clearance``."""
    guide: Flag = True
    """The obstacle half-spaces of the convex controllers keep to the side of each obstacle
    the reference path takes, planned or given (``drmpc.planning.side_halfspaces``);
    ``false``: tangents at the previous plan alone."""
    check_every: Integer = Field(default=10, ge=1, le=MAX_PERIODS)
    """MPC periods between two replanning checks."""
    stall_window: Real = Field(default=1.0, gt=0.0, le=MAX_DURATION)
    """Window (s) over which the progress along the path is measured."""
    stall_speed: Real = Field(default=0.1, ge=0.0, le=MAX_SPEED)
    """Slowest progress along the path (m/s, averaged over ``stall_window``) that does not
    trigger a new plan."""
    max_deviation: Real = Field(default=0.5, gt=0.0, le=MAX_LENGTH)
    """Largest distance (m) of the robot from the path that does not trigger a new plan."""
    stall_clearance: Real = Field(default=0.1, ge=0.0, le=MAX_LENGTH)
    """Step (m) of the clearance added after consecutive stalls: ``(2^k - 1)`` steps after
    the ``k``-th (``k`` at most 4, ``scenarios.loop.reference.MAX_STALL_STEPS``), since the same
    map gives the same path, which the stalled controller could not follow; 0: replan with
    the same clearance."""


class ControllerWeights(_Model):
    """Weights of the MPC cost (all non-negative; omitted ones take ``drmpc.MPCConfig``'s)."""

    track: Real | None = Field(default=None, ge=0.0, le=MAX_WEIGHT)
    """Weight of the squared position error to the reference at stages 1..N (1/m^2)."""
    terminal: Real | None = Field(default=None, ge=0.0, le=MAX_WEIGHT)
    """Extra weight of the squared position error at stage N (1/m^2)."""
    effort: Real | None = Field(default=None, ge=0.0, le=MAX_WEIGHT)
    """Weight of the squared wheel speeds (1/(rad/s)^2)."""
    smooth: Real | None = Field(default=None, ge=0.0, le=MAX_WEIGHT)
    """Weight of the squared change of wheel speeds between periods (1/(rad/s)^2)."""
    trust: Real | None = Field(default=None, ge=0.0, le=MAX_WEIGHT)
    """Weight of the deviation from the linearization point (1/(rad/s)^2)."""
    slack: Real | None = Field(default=None, gt=0.0, le=MAX_SLACK_PENALTY)
    """Exact L1 penalty of the slacks of the risk-tightened constraints (1/m): the margin
    gives way at this price."""
    physical: Real | None = Field(default=None, gt=0.0, le=MAX_SLACK_PENALTY)
    """Exact L1 penalty of the slacks of the physical (untightened) constraints (1/m); must
    exceed ``slack``; omitted: 10 times it."""

    @model_validator(mode="after")
    def _physical_above_slack(self) -> ControllerWeights:
        if self.physical is not None:
            slack = (self.slack if self.slack is not None
                     else MPCConfig.__dataclass_fields__["slack_penalty"].default)
            if not self.physical > slack:
                raise FieldError("physical", f"must exceed the slack penalty {slack:g} (the "
                                 f"margin gives way before the physical constraint), got "
                                 f"{self.physical:g}")
        return self


RiskName = Literal[tuple(RULES)]
"""``[controller] risk``: a name of ``drmpc.risk.RULES`` (the one list of them)."""
StageMarginsName = Literal[STAGE_MARGINS]
"""``[controller] stage_margins``: one of ``drmpc.config.STAGE_MARGINS``."""


class ControllerSettings(_Model):
    """Settings shared by every MPC controller of a scenario (mapped onto ``MPCConfig``)."""

    horizon: Integer = Field(default=20, ge=1, le=MAX_HORIZON)
    """Horizon N in MPC periods, at most ``MAX_HORIZON`` (100): the QP grows like N times
    the number of constraints (solve time), the DR-MPC's atoms like N T0 (memory)."""
    beta: Real = Field(default=0.05, gt=0.0, lt=1.0)
    """Risk level beta of the CVaR chance constraints (P(violation) <= beta)."""
    weights: ControllerWeights = Field(default_factory=ControllerWeights)
    """Cost weights."""
    cruise_speed: Real | None = Field(default=None, gt=0.0, le=MAX_SPEED)
    """Speed (m/s) of the reference towards the goal or along ``goal.path``."""
    dv_max: Real | None = Field(default=None, gt=0.0, le=MAX_RATE)
    """Largest change of a wheel speed from one period to the next (rad/s)."""
    risk: RiskName | None = None
    """Risk construction of the DR-MPC (``drmpc.MPCConfig.risk``; omitted: ``"split"``)."""
    risk_share: Real | None = Field(default=None, gt=0.0, lt=1.0)
    """Share of beta given to the model-error set, the rest to the noise
    (``drmpc.MPCConfig.risk_share``; omitted: 0.5)."""
    stage_margins: StageMarginsName | None = None
    """Margins of stages 2..N of the calibrated constructions
    (``drmpc.MPCConfig.stage_margins``; omitted: ``"propagated"``)."""
    jump_reserve: Flag | None = None
    """Room at stages 2..N for the next jump of the road, from the learner's detected
    changes (``drmpc.MPCConfig.jump_reserve``; omitted: false)."""
    radius_growth: Literal["constant", "sqrt", "linear"] | None = None
    """How the ambiguity radius of the ``paper`` construction grows over the horizon (see
    ``drmpc.MPCConfig``)."""
    backend: Literal["cvxpy", "clarabel"] | None = None
    """Solver path of the convex controllers (see ``drmpc.MPCConfig``)."""
    run_risk: Real | None = Field(default=None, gt=0.0, lt=1.0)
    """Run budget delta: the admissible probability that a run has any collision or
    road-edge crossing at the MPC instants. Set, the DR-MPC's risk ledger spends it where a
    constraint can bind (``drmpc.risk.ledger``; ``beta`` is then unused by it); omitted:
    the per-step mode, every chance constraint at ``beta``."""
    default: Text = Field(default="drmpc", max_length=MAX_NAME)
    """Controller used by ``drmpc run`` when ``--controller`` is not given."""

    @field_validator("default")
    @classmethod
    def _known_controller(cls, name: str) -> str:
        if not is_controller(name):
            raise ValueError(unknown_controller(name))
        return name


class Scenario(_Model):
    """A complete, validated scenario (see the module docstring for the file format)."""

    name: Name
    """Short name, also a directory name of campaign outputs (``NAME_PATTERN``: letters,
    digits, ``_ . -``); library scenarios use their file stem."""
    description: Text = Field(default="", max_length=MAX_TEXT)
    """One-line description."""
    road: RoadSpec = Field(default_factory=RoadSpec)
    zones: list[ZoneSpec] = Field(default_factory=list, max_length=MAX_ZONES)
    """Road zones, first listed wins; at most ``MAX_ZONES`` (32, looked up every plant step)."""
    obstacles: list[ObstacleSpec] = Field(default_factory=list, max_length=MAX_OBSTACLES)
    """Circular obstacles; at most ``MAX_OBSTACLES`` (32): each is a constraint at every
    stage of every QP."""
    start: StartSpec
    goal: GoalSpec
    robot: RobotSpec = Field(default_factory=RobotSpec)
    noise: NoiseSpec
    timing: TimingSpec = Field(default_factory=TimingSpec)
    learner: LearnerSettings = Field(default_factory=LearnerSettings)
    controller: ControllerSettings = Field(default_factory=ControllerSettings)
    planner: PlannerSettings = Field(default_factory=PlannerSettings)
    """The reference planner (used when ``goal.path`` is omitted)."""

    @model_validator(mode="after")
    def _geometry(self) -> Scenario:
        p0 = np.asarray(self.start.pose[:2])
        body = self.robot.body_radius
        line = self.goal.finish_x
        marker = ""
        if line is not None:
            if p0[0] >= line:
                raise FieldError("goal.finish_x", f"the start (p_x = {p0[0]:g}) is already "
                                 f"past the finish line p_x = {line:g}")
            if self.goal.position is None:
                object.__setattr__(self.goal, "position", (line, float(p0[1])))
                marker = (f" (it defaults to (finish_x, p_y of the start) = ({line:g}, "
                          f"{p0[1]:g}); give a position past the line that the body fits)")
        d0 = self.start.d0
        if d0 is not None and not all(self.robot.wheel_speed_min <= v
                                      <= self.robot.wheel_speed_max for v in d0):
            raise FieldError("start.d0", f"wheel speeds {tuple(d0)} outside the robot's "
                             f"limits [{self.robot.wheel_speed_min:g}, "
                             f"{self.robot.wheel_speed_max:g}] rad/s")
        goal = np.asarray(self.goal.position)
        for i, ob in enumerate(self.obstacles):
            if np.hypot(*(p0 - ob.center)) < ob.radius + body:
                raise FieldError("start.pose", f"the robot's body overlaps obstacles[{i}]")
            if not ob.moving and np.hypot(*(goal - ob.center)) < ob.radius + body:
                raise FieldError("goal.position", f"the robot's body at the goal overlaps "
                                 f"obstacles[{i}] (the goal cannot be reached){marker}")
        for i, edge in enumerate(self.road.edges):
            if float(np.dot(edge.normal, p0)) > edge.offset - body:
                raise FieldError("start.pose", f"the robot's body crosses road.edges[{i}]")
            if float(np.dot(edge.normal, goal)) > edge.offset - body:
                raise FieldError("goal.position", f"lies outside the road: the robot's body "
                                 f"at the goal crosses road.edges[{i}] (the goal cannot be "
                                 f"reached){marker}")
        return self

    @model_validator(mode="after")
    def _planner_fits(self) -> Scenario:
        period = self.timing.mpc_period
        planned = self.goal.path is None and self.planner.enabled   # else no planner runs
        if planned and self.planner.stall_window < period:
            # the history holds one position per period: a shorter window held one, and the
            # replanning checks (blocked, strayed, stalled) never ran
            raise FieldError("planner.stall_window", f"must be at least one MPC period "
                             f"(timing.mpc_period = {period:g} s): progress is measured "
                             f"between MPC instants, got {self.planner.stall_window:g} s")
        if (self.goal.path is None and self.planner.enabled
                and any(z.plan_cost != 1.0 for z in self.zones)):
            nodes = planning.zone_node_count(planning_map(self))
            if nodes > MAX_ZONE_NODES:
                raise FieldError("zones", f"the planner would place {nodes} graph nodes on "
                                 f"the boundaries of the zones with a plan_cost other than 1 "
                                 f"inside the road (one per vertex and per 0.5 m; at most "
                                 f"{MAX_ZONE_NODES}: it joins nearly every pair of them); give "
                                 "fewer or smaller zones a plan_cost, or a plan_cost of 1")
        return self


def _short(value: object, limit: int = 60) -> str:
    """``repr`` of a value, clipped to ``limit`` characters."""
    return _clip(repr(value), limit)


def _clip(text: str, limit: int = 400) -> str:
    """``text`` escaped (:func:`~scenarios.errors.printable`), clipped to ``limit`` characters."""
    text = printable(text)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def format_validation_error(err: ValidationError, origin: str) -> str:
    """Turn a pydantic error into ``"<file>: field '<a.b[1].c>': <what is wrong>"`` lines.

    Parameters
    ----------
    err : pydantic.ValidationError
        The error raised while validating the scenario.
    origin : str
        The file (or library name) the data came from.

    Returns
    -------
    str
        One line per problem (at most :data:`MAX_ERROR_LINES`, then a count of the rest).
        Each line names the file, the field and the problem, and the offending value where
        it is a scalar.
    """
    lines = []
    problems = err.errors()
    for problem in problems[:MAX_ERROR_LINES]:
        loc = ""
        for part in problem["loc"]:
            if isinstance(part, int):
                loc += f"[{part}]"
            elif part in ("gaussian", "uniform", "mixture"):
                continue  # discriminator tag inserted by pydantic, not a field
            else:
                loc += ("." if loc else "") + str(part)
        cause = (problem.get("ctx") or {}).get("error")
        if isinstance(cause, FieldError):
            loc += ("." if loc else "") + cause.field
        msg = problem["msg"].removeprefix("Value error, ")
        if problem["type"] == "extra_forbidden":
            msg = "unknown field (check its spelling against the documented schema)"
        elif problem["type"] == "string_pattern_mismatch":
            msg = ("must consist of letters, digits, '_', '.' and '-' and start with a letter "
                   "or digit (it names an output folder)")
        value = problem.get("input")
        if problem["type"] not in ("missing", "extra_forbidden", "value_error") and \
                isinstance(value, bool | int | float | str):
            msg += f" (got {_short(value)})"
        field = f"field '{loc}'" if loc else "top level"
        lines.append(printable(f"{origin}: {field}: {msg}"))
    if len(problems) > MAX_ERROR_LINES:
        lines.append(f"{origin}: and {len(problems) - MAX_ERROR_LINES} more problems")
    return "\n".join(lines)


def parse_scenario(data: dict, origin: str = "<scenario>") -> Scenario:
    """Validate a scenario given as a dictionary (the parsed TOML).

    Parameters
    ----------
    data : dict
        The parsed TOML document.
    origin : str
        Name used in error messages (the file path).

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        If a field is missing, has the wrong type or an inadmissible value.
    """
    try:
        return Scenario.model_validate(data)
    except ValidationError as err:
        raise ScenarioError(format_validation_error(err, origin)) from None
    except RecursionError:
        raise ScenarioError(f"{origin}: top level: nested too deeply") from None


def check_scenario(scenario: Scenario) -> None:
    """Validate a scenario object again, as if it had been read from a file.

    ``Scenario.model_copy(update=...)`` (the notebooks' way to vary a field) does not run
    the validators, so a copy can hold values no file could (``planner.check_every = 0``,
    ``physical`` below ``slack``, a dict for a table). The scenario itself is not changed.

    Parameters
    ----------
    scenario : Scenario

    Raises
    ------
    ScenarioError
        ``"scenario '<name>': field '<a.b>': <what is wrong>"``, one line per problem.
    """
    with warnings.catch_warnings():   # a wrongly typed copied field: reported below
        warnings.simplefilter("ignore")
        data = scenario.model_dump()
    parse_scenario(data, origin=f"scenario {_short(getattr(scenario, 'name', '?'))}")


def _resolve(text: str) -> Path:
    """Return the file named by ``text``: an existing file, else a library scenario."""
    if "\x00" in text:
        raise ScenarioError(f"{text!r}: a scenario path or name cannot contain NUL")
    path = Path(text)
    try:
        exists, is_file = path.exists(), path.is_file()
    except OSError as err:  # e.g. a name too long for the file system
        raise ScenarioError(f"{_clip(text)}: cannot be read: {err.strerror}") from None
    if is_file:
        return path
    if exists:
        raise ScenarioError(f"{_clip(text)}: not a regular file (a scenario is a .toml file)")
    lib = library_path(text)
    if lib is not None:
        return lib
    if text.endswith(".toml") or "/" in text or "\\" in text or text.startswith("."):
        raise ScenarioError(f"{_clip(text)}: no such file")
    names = ", ".join(s.name for s in list_scenarios())
    raise ScenarioError(f"{_clip(text)}: neither a file nor a library scenario "
                        f"(library: {names})")


def load_scenario(path_or_name: str | Path) -> Scenario:
    """Load and validate a scenario from a TOML file or a library name.

    Parameters
    ----------
    path_or_name : str or pathlib.Path
        Either a path to a ``.toml`` file or the name of a scenario shipped in
        ``scenarios/library`` (see :func:`scenarios.schema.library.list_scenarios`).

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        If the file does not exist, is larger than ``MAX_FILE_BYTES``, is not valid
        UTF-8 TOML or does not follow the schema; the message names the file, the field and
        what is wrong.
    """
    path = _resolve(str(path_or_name))
    where = _clip(str(path))
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ScenarioError(f"{where}: top level: file of {size} bytes exceeds "
                                f"{MAX_FILE_BYTES} (a scenario is a few kB)")
        text = path.read_text(encoding="utf-8")
        if text.startswith("\ufeff"):
            raise ScenarioError(f"{where}: not valid TOML: it starts with a byte-order mark "
                                "(save it as UTF-8 without BOM)")
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{where}: not valid TOML: {err}") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ScenarioError(f"{where}: cannot be read: {err}") from None
    except RecursionError:
        raise ScenarioError(f"{where}: not valid TOML: nested too deeply") from None
    if "name" not in data:
        if not re.fullmatch(NAME_PATTERN, path.stem) or len(path.stem) > MAX_NAME:
            raise ScenarioError(f"{where}: field 'name': missing, and the file stem "
                                f"{_short(path.stem)} is not a valid name (letters, digits, "
                                "_ . -; set name = \"...\")")
        data["name"] = path.stem
    return parse_scenario(data, origin=where)
