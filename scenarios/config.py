"""The scenario file format: a validated TOML schema and :func:`load_scenario`.

A scenario describes one closed-loop experiment: the road (edges as half-planes), the road
zones with their parameter ``e = (e1, e2)``, circular obstacles, the start pose and the goal
(or a reference path), the robot, the noise ``w`` of the plant, the timing, and the settings
of the learner and of the controller. Every length is in metres, every angle in radians,
every time in seconds, wheel speeds in rad/s.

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
    # or: polygon = [[x0, y0], [x1, y1], ...]

    [[obstacles]]
    center = [3.0, 0.2]
    radius = 0.3

    [start]
    pose = [0.0, 0.0, 0.0]                 # p_x, p_y, theta

    [goal]
    position = [8.0, 0.0]
    tolerance = 0.2
    path = [[0.0, 0.0], [4.0, 0.5], [8.0, 0.0]]   # optional reference path

    [robot]
    r = 0.15
    R = 0.4
    body_radius = 0.2
    wheel_speed_max = 20.0

    [noise]                                 # the paper's w; the plant adds h * w
    kind = "mixture"
    weights = [0.5, 0.5]
    components = [{kind = "gaussian", sigma = 0.5}, {kind = "uniform", half_width = 0.5}]

    [timing]
    h = 0.001
    mpc_period = 0.05
    duration = 10.0

    [learner]
    mode = "default"                        # or "paper"
    radius_rule = "theorem"                 # or "data" (no theorem guarantee)
    T0 = 300
    beta = 0.05
    theta = 0.01
    # sigma = 5e-4      sub-Gaussian parameter of h * w; default h * noise.subgaussian_sigma

    [controller]
    horizon = 20
    beta = 0.05
    cruise_speed = 1.5
    [controller.weights]
    track = 10.0
    terminal = 20.0
    effort = 1e-4
    smooth = 1e-2

A file that does not follow the schema raises :class:`~scenarios.errors.ScenarioError`
whose message names the file, the field and what is wrong.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from scenarios.errors import ScenarioError

__all__ = [
    "ControllerSettings",
    "ControllerWeights",
    "EdgeSpec",
    "GaussianNoiseSpec",
    "GoalSpec",
    "LearnerSettings",
    "MixtureNoiseSpec",
    "ObstacleSpec",
    "RoadSpec",
    "RobotSpec",
    "Scenario",
    "StartSpec",
    "TimingSpec",
    "UniformNoiseSpec",
    "ZoneSpec",
    "format_validation_error",
    "load_scenario",
    "parse_scenario",
]

Vec2 = tuple[float, float]


class _Model(BaseModel):
    """Frozen, strict-keyed base of every schema model."""

    model_config = ConfigDict(frozen=True, extra="forbid", use_attribute_docstrings=True)


class EdgeSpec(_Model):
    """A road edge, the half-plane ``normal . p <= offset`` that the robot must stay in."""

    normal: Vec2
    """Outward normal of the edge (any length; stored normalized to unit length)."""
    offset: float
    """Offset in metres, so that the admissible side is ``normal . p <= offset``."""

    @model_validator(mode="after")
    def _normalize(self) -> EdgeSpec:
        norm = math.hypot(*self.normal)
        if not norm > 0.0 or not math.isfinite(norm):
            raise ValueError("normal must be a finite, non-zero 2-vector")
        if norm != 1.0:
            object.__setattr__(self, "normal", (self.normal[0] / norm, self.normal[1] / norm))
            object.__setattr__(self, "offset", self.offset / norm)
        return self


class RoadSpec(_Model):
    """The road: its edges and the parameter ``e`` outside every zone."""

    edges: list[EdgeSpec] = Field(default_factory=list)
    """Road edges as half-planes; the robot's body must stay inside all of them."""
    default_e: Vec2 = (0.0, 0.0)
    """Road parameter ``e = (e1, e2)`` (rad/s) outside every zone (smooth road: (0, 0))."""


class ZoneSpec(_Model):
    """A road zone: a polygon (or rectangle) with its parameter ``e = (e1, e2)``."""

    name: str = Field(min_length=1)
    """Name shown in legends (e.g. ``"slippery"``)."""
    e: Vec2
    """Road parameter ``(e1, e2)`` in rad/s added to the wheel speeds inside the zone."""
    rectangle: tuple[float, float, float, float] | None = None
    """``(xmin, xmax, ymin, ymax)`` in metres; give this or ``polygon``."""
    polygon: list[Vec2] | None = None
    """Vertices ``(V, 2)`` in metres, in order; give this or ``rectangle``."""

    @model_validator(mode="after")
    def _one_shape(self) -> ZoneSpec:
        if (self.rectangle is None) == (self.polygon is None):
            raise ValueError("give exactly one of 'rectangle' or 'polygon'")
        if self.rectangle is not None:
            xmin, xmax, ymin, ymax = self.rectangle
            if not (xmin < xmax and ymin < ymax):
                raise ValueError("rectangle must be (xmin, xmax, ymin, ymax) with xmin < xmax "
                                 "and ymin < ymax")
        if self.polygon is not None and len(self.polygon) < 3:
            raise ValueError("polygon needs at least 3 vertices")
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
    radius: float = Field(gt=0.0)
    """Radius in metres (the robot's body radius is added by the controller)."""


class StartSpec(_Model):
    """The initial pose of the robot."""

    pose: tuple[float, float, float]
    """``(p_x, p_y, theta)`` in metres, metres, radians."""


class GoalSpec(_Model):
    """The goal position, its tolerance and an optional reference path."""

    position: Vec2
    """Goal position in metres."""
    tolerance: float = Field(default=0.2, gt=0.0)
    """The goal counts as reached once the robot's centre is within this distance (m)."""
    path: list[Vec2] | None = None
    """Optional reference path (waypoints, metres) that the controller tracks; it should end
    at ``position``. Without it the controller is given the goal itself."""

    @field_validator("path")
    @classmethod
    def _path_length(cls, path: list[Vec2] | None) -> list[Vec2] | None:
        if path is not None and len(path) < 2:
            raise ValueError("path needs at least 2 waypoints")
        return path

    @model_validator(mode="after")
    def _path_ends_at_goal(self) -> GoalSpec:
        if self.path is not None:
            end = self.path[-1]
            if math.hypot(end[0] - self.position[0], end[1] - self.position[1]) > self.tolerance:
                raise ValueError(f"path ends at {tuple(end)}, farther than tolerance "
                                 f"{self.tolerance} m from position {tuple(self.position)}")
        return self


class RobotSpec(_Model):
    """The differential-drive robot of the paper's Simulations section."""

    r: float = Field(default=0.15, gt=0.0)
    """Wheel radius in metres."""
    R: float = Field(default=0.4, gt=0.0)
    """Half the axle length in metres (the paper's R)."""
    body_radius: float = Field(default=0.2, ge=0.0)
    """Radius of the disc that must not touch obstacles or road edges, metres."""
    wheel_speed_max: float = Field(default=20.0, gt=0.0)
    """Upper limit of each wheel speed, rad/s."""
    wheel_speed_min: float | None = None
    """Lower limit of each wheel speed, rad/s (default ``-wheel_speed_max``)."""

    @model_validator(mode="after")
    def _limits(self) -> RobotSpec:
        if self.wheel_speed_min is None:
            object.__setattr__(self, "wheel_speed_min", -self.wheel_speed_max)
        if not self.wheel_speed_min < self.wheel_speed_max:
            raise ValueError("wheel_speed_min must be below wheel_speed_max")
        return self


class GaussianNoiseSpec(_Model):
    """Zero-mean Gaussian ``w`` with independent components of standard deviation sigma."""

    kind: Literal["gaussian"]
    sigma: float = Field(gt=0.0)
    """Standard deviation of each component of ``w`` (m/s, m/s, rad/s)."""


class UniformNoiseSpec(_Model):
    """Zero-mean uniform ``w`` on the cube ``[-half_width, half_width]^3``."""

    kind: Literal["uniform"]
    half_width: float = Field(gt=0.0)
    """Half width of the support of each component of ``w``."""


ComponentSpec = Annotated[GaussianNoiseSpec | UniformNoiseSpec, Field(discriminator="kind")]


class MixtureNoiseSpec(_Model):
    """A mixture of Gaussian and uniform components (the paper's noise)."""

    kind: Literal["mixture"]
    components: list[ComponentSpec] = Field(min_length=1)
    """The mixture's components."""
    weights: list[float]
    """Mixture weights, one per component, non-negative, summing to 1."""

    @model_validator(mode="after")
    def _weights(self) -> MixtureNoiseSpec:
        if len(self.weights) != len(self.components):
            raise ValueError(f"weights has {len(self.weights)} entries but there are "
                             f"{len(self.components)} components")
        if any(w < 0 for w in self.weights) or abs(sum(self.weights) - 1.0) > 1e-9:
            raise ValueError("weights must be non-negative and sum to 1")
        return self


NoiseSpec = Annotated[
    GaussianNoiseSpec | UniformNoiseSpec | MixtureNoiseSpec, Field(discriminator="kind")
]


class TimingSpec(_Model):
    """Plant step, MPC period and duration."""

    h: float = Field(default=1e-3, gt=0.0)
    """Plant (and learning) step in seconds (paper: 1e-3)."""
    mpc_period: float = Field(default=0.05, gt=0.0)
    """Time between two MPC solves in seconds; an integer multiple of ``h``."""
    duration: float = Field(default=10.0, gt=0.0)
    """Simulated time in seconds; an integer multiple of ``mpc_period``."""
    stop_at_goal: bool = True
    """End the run when the goal is reached (the metrics then cover the drive only)."""

    @model_validator(mode="after")
    def _multiples(self) -> TimingSpec:
        m = self.mpc_period / self.h
        if abs(m - round(m)) > 1e-6 * max(1.0, m) or round(m) < 1:
            raise ValueError(f"mpc_period ({self.mpc_period}) must be an integer multiple of "
                             f"h ({self.h})")
        j = self.duration / self.mpc_period
        if abs(j - round(j)) > 1e-6 * max(1.0, j) or round(j) < 1:
            raise ValueError(f"duration ({self.duration}) must be an integer multiple of "
                             f"mpc_period ({self.mpc_period})")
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
    """Opt-in change detection of the learner (``learning.ChangeDetection``, default mode only).

    A Chow-type test of "the last ``recent`` transitions follow the same alpha as the rest of
    the window"; on detection the window is cut at the located change (``docs/learning.md``).
    """

    recent: int = Field(default=50, ge=1)
    """Number of most recent transitions tested against the rest of the window (< T0)."""
    level: float = Field(default=1e-3, gt=0.0, lt=1.0)
    """False-alarm probability of one test under the paper's noise model."""
    every: int | None = Field(default=None, ge=1)
    """Test every ``every`` plant steps; omitted: ``max(1, recent // 5)``."""
    locate: bool = True
    """Keep the transitions after the least-squares change point (else the last ``recent``)."""


class LearnerSettings(_Model):
    """Settings of the P-Learning algorithm (paper, Algorithm 1)."""

    mode: Literal["default", "paper"] = "default"
    """Estimator of ``learning.PLearner``: ``"paper"`` is the literal recipe of Theorem "proj",
    ``"default"`` the sum-to-one least squares of ``docs/learning.md``."""
    radius_rule: Literal["theorem", "data"] = "theorem"
    """``"theorem"``: eps_hat = eps + gamma H; ``"data"``: the data-driven radius (Remark
    "select_eps"; carries no theorem guarantee)."""
    T0: int = Field(default=300, ge=1)
    """Window length T0 (plant steps)."""
    beta: float = Field(default=0.05, gt=0.0, lt=1.0)
    """Confidence level beta of the ambiguity set."""
    theta: float = Field(default=0.01, ge=0.0)
    """Margin theta added to gamma (paper: 0.01)."""
    sigma: float | None = Field(default=None, gt=0.0)
    """Sub-Gaussian parameter of the per-step noise ``h * w`` in metres; default
    ``h * noise.subgaussian_sigma``."""
    change_detection: ChangeDetectionSettings | None = None
    """Opt-in change detection (table ``[learner.change_detection]``); omitted: off."""


class ControllerWeights(_Model):
    """Weights of the MPC cost (all non-negative; omitted ones take ``drmpc.MPCConfig``'s)."""

    track: float | None = Field(default=None, ge=0.0)
    """Weight of the squared position error to the reference at stages 1..N (1/m^2)."""
    terminal: float | None = Field(default=None, ge=0.0)
    """Extra weight of the squared position error at stage N (1/m^2)."""
    effort: float | None = Field(default=None, ge=0.0)
    """Weight of the squared wheel speeds (1/(rad/s)^2)."""
    smooth: float | None = Field(default=None, ge=0.0)
    """Weight of the squared change of wheel speeds between periods (1/(rad/s)^2)."""
    trust: float | None = Field(default=None, ge=0.0)
    """Weight of the deviation from the linearization point (1/(rad/s)^2)."""
    slack: float | None = Field(default=None, gt=0.0)
    """Exact L1 penalty of constraint slacks (1/m)."""


class ControllerSettings(_Model):
    """Settings shared by every MPC controller of a scenario (mapped onto ``MPCConfig``)."""

    horizon: int = Field(default=20, ge=1)
    """Horizon N in MPC periods."""
    beta: float = Field(default=0.05, gt=0.0, lt=1.0)
    """Risk level beta of the CVaR chance constraints (P(violation) <= beta)."""
    weights: ControllerWeights = Field(default_factory=ControllerWeights)
    """Cost weights."""
    cruise_speed: float | None = Field(default=None, gt=0.0)
    """Speed (m/s) of the reference towards the goal or along ``goal.path``."""
    dv_max: float | None = Field(default=None, gt=0.0)
    """Largest change of a wheel speed from one period to the next (rad/s)."""
    radius_growth: Literal["constant", "sqrt", "linear"] | None = None
    """How the ambiguity radius grows over the horizon (see ``drmpc.MPCConfig``)."""
    backend: Literal["cvxpy", "clarabel"] | None = None
    """Solver path of the convex controllers (see ``drmpc.MPCConfig``)."""
    default: str = "drmpc"
    """Controller used by ``drmpc run`` when ``--controller`` is not given."""


class Scenario(_Model):
    """A complete, validated scenario (see the module docstring for the file format)."""

    name: str = Field(min_length=1)
    """Short name (library scenarios use their file stem)."""
    description: str = ""
    """One-line description."""
    road: RoadSpec = Field(default_factory=RoadSpec)
    zones: list[ZoneSpec] = Field(default_factory=list)
    obstacles: list[ObstacleSpec] = Field(default_factory=list)
    start: StartSpec
    goal: GoalSpec
    robot: RobotSpec = Field(default_factory=RobotSpec)
    noise: NoiseSpec
    timing: TimingSpec = Field(default_factory=TimingSpec)
    learner: LearnerSettings = Field(default_factory=LearnerSettings)
    controller: ControllerSettings = Field(default_factory=ControllerSettings)

    @model_validator(mode="after")
    def _geometry(self) -> Scenario:
        p0 = np.asarray(self.start.pose[:2])
        body = self.robot.body_radius
        for i, ob in enumerate(self.obstacles):
            if np.hypot(*(p0 - ob.center)) < ob.radius + body:
                raise ValueError(f"start.pose: the robot's body overlaps obstacles[{i}]")
            if np.hypot(*(np.asarray(self.goal.position) - ob.center)) < ob.radius:
                raise ValueError(f"goal.position lies inside obstacles[{i}]")
        for i, edge in enumerate(self.road.edges):
            if float(np.dot(edge.normal, p0)) > edge.offset - body:
                raise ValueError(f"start.pose: the robot's body crosses road.edges[{i}]")
        return self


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
        One line per problem.
    """
    lines = []
    for problem in err.errors():
        loc = ""
        for part in problem["loc"]:
            if isinstance(part, int):
                loc += f"[{part}]"
            elif part in ("gaussian", "uniform", "mixture"):
                continue  # discriminator tag inserted by pydantic, not a field
            else:
                loc += ("." if loc else "") + str(part)
        msg = problem["msg"].removeprefix("Value error, ")
        if problem["type"] == "extra_forbidden":
            msg = "unknown field (check its spelling against the documented schema)"
        field = f"field '{loc}'" if loc else "top level"
        lines.append(f"{origin}: {field}: {msg}")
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


def load_scenario(path_or_name: str | Path) -> Scenario:
    """Load and validate a scenario from a TOML file or a library name.

    Parameters
    ----------
    path_or_name : str or pathlib.Path
        Either a path to a ``.toml`` file or the name of a scenario shipped in
        ``scenarios/library`` (see :func:`scenarios.library.list_scenarios`).

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        If the file does not exist, is not valid TOML or does not follow the schema; the
        message names the file, the field and what is wrong.
    """
    from scenarios.library import library_path, list_scenarios

    text = str(path_or_name)
    path = Path(text)
    if not path.is_file():
        lib = library_path(text)
        if lib is None:
            if text.endswith(".toml") or "/" in text:
                raise ScenarioError(f"{text}: no such file")
            names = ", ".join(s.name for s in list_scenarios())
            raise ScenarioError(f"{text}: neither a file nor a library scenario "
                                f"(library: {names})")
        path = lib
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{path}: not valid TOML: {err}") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ScenarioError(f"{path}: cannot be read: {err}") from None
    data.setdefault("name", path.stem)
    return parse_scenario(data, origin=str(path))
