"""Field types and bounds of the scenario schema (:mod:`scenarios.schema.config`).

Every number of a scenario file is *strict* (a TOML bool or string is never turned into a
number; an integer field refuses ``20.0``), *finite* (``nan`` and ``inf`` are refused) and
*bounded* below and above. The bounds are not physics: they keep one run within a known
memory and run time, and the numbers within the range where the solvers' relative
tolerances still resolve a millimetre. Each bound is a named constant below whose
docstring gives its reason; ``docs/reliability.md`` tabulates them (a test checks the
table against these constants).

Adding a field to the schema
----------------------------
Use the strict types of this module and give both bounds with ``Field``::

    from scenarios.schema.schema_types import Integer, Real, Point, LIMITS
    d0: tuple[Real, Real] | None = Field(default=None)      # refused: no bounds
    d0: tuple[WheelSpeed, WheelSpeed] | None = None         # accepted
    iterations: Integer = Field(default=1, ge=1, le=MAX_SCP_ITERATIONS)

then add the constant (with its reason) to :data:`LIMITS` if it is new, a row to the table
of ``docs/reliability.md``, and a field to the full example of ``scenarios.schema.config``.
:func:`unbounded_fields` lists every field that breaks these rules; a test requires it to
be empty, and the generated corpus (``tests/corpus``) mutates every numeric field of the
full example into ``nan``, ``inf``, a bool, a string and a huge value and requires each to
be refused with the field's name.
"""

from __future__ import annotations

import re
import types
import typing
from dataclasses import dataclass
from typing import Annotated, Any, Literal, Union

import annotated_types as at
from pydantic import AfterValidator, AllowInfNan, BaseModel, Field, Strict

__all__ = [
    "Angle",
    "Coordinate",
    "Flag",
    "Integer",
    "LIMITS",
    "Limit",
    "Name",
    "Point",
    "Real",
    "Text",
    "WheelSpeed",
    "limits_table",
    "unbounded_fields",
]


@dataclass(frozen=True)
class Limit:
    """A documented bound of the schema.

    Attributes
    ----------
    name : str
        Name of the constant in this module.
    value : float
        The bound.
    unit : str
        Its unit.
    applies_to : str
        The fields it bounds.
    reason : str
        Why it is there (memory, run time, numerics).
    """

    name: str
    value: float
    unit: str
    applies_to: str
    reason: str


MAX_COORDINATE = 1000.0
"""Largest absolute coordinate, m: a 1 mm margin relative to 1 km is 1e-6, well above the
relative tolerance (1e-8) of the QP solver; beyond it the constraints lose the millimetre."""
MAX_ANGLE = 100.0
"""Largest absolute heading, rad (16 turns): a heading is meaningful modulo 2 pi; a larger
value is a typo (degrees, or a missing decimal point)."""
MAX_LENGTH = 100.0
"""Largest radius, tolerance or robot dimension, m: a tenth of the coordinate range."""
MAX_WHEEL_RADIUS = 5.0
"""Largest wheel radius r, m (paper: 0.15)."""
MAX_WHEEL_SPEED = 1000.0
"""Largest absolute wheel speed or road parameter e, rad/s (paper: 20 and 6): keeps a plant
step's displacement within the coordinate range's precision."""
MAX_NOISE = 100.0
"""Largest noise scale (sigma, half width) of w (paper: 0.5 and 0.87): 200 times the paper's."""
MAX_SPEED = 100.0
"""Largest cruise speed, m/s."""
MIN_H = 1e-5
"""Smallest plant step h, s (paper: 1e-3): with the plant-step cap below, smaller steps only
shorten the run; ``h = 1e-9`` would ask for 5e7 plant steps per MPC period."""
MAX_H = 0.1
"""Largest plant step h, s: the Euler step of the unicycle and the learner's predictors
assume a small h (30 cm per step at 3 m/s)."""
MAX_MPC_PERIOD = 10.0
"""Largest MPC period, s."""
MAX_DURATION = 3600.0
"""Largest simulated duration, s; combined with h by :data:`MAX_PLANT_STEPS`."""
MAX_PLANT_STEPS = 1_000_000
"""Largest number of plant steps ``duration / h`` (1000 s at the paper's h). Memory: the run
keeps the state (3 floats) and the clearance to every obstacle and edge (up to 48 floats)
per plant step, about 0.4 GB at this cap; run time: about 100 s of plant and learner."""
MAX_PERIODS = 20_000
"""Largest number of MPC periods ``duration / mpc_period`` (1000 s at 0.05 s). Run time:
one QP per period; memory: the planned trajectories (N + 1 states) of every period."""
MAX_STEPS_PER_PERIOD = 10_000
"""Largest number of plant steps per MPC period ``mpc_period / h``. The per-run wall-time
limit of campaigns is checked once per period, so this bounds how late it can act."""
MAX_HORIZON = 100
"""Largest horizon N, periods (library: 10-20). The QP grows like N times the number of
constraints, and the DR-MPC's stage atoms like N T0."""
MAX_T0 = 5000
"""Largest learning window T0, plant steps (paper: 300). Memory and run time of every
DR-MPC solve grow like N C T0 (the stage atoms of each constraint): 0.2 GB at the caps."""
MAX_OBSTACLES = 32
"""Largest number of obstacles: each is a constraint at every stage of every QP."""
MAX_EDGES = 16
"""Largest number of road edges: each is a constraint at every stage of every QP."""
MAX_ZONES = 32
"""Largest number of zones: the zone lookup runs at every plant step."""
MAX_VERTICES = 256
"""Largest number of vertices of a zone polygon (point-in-polygon test at every step)."""
MAX_WAYPOINTS = 10_000
"""Largest number of waypoints of a reference path (projected onto at every period)."""
MAX_COMPONENTS = 16
"""Largest number of components of a noise mixture."""
MAX_WEIGHT = 1e6
"""Largest cost weight of the MPC: with the slack penalty, the weights' ratios set the QP's
conditioning; beyond about 1e12 the solver cannot see the smaller terms."""
MAX_SLACK_PENALTY = 1e8
"""Largest L1 slack penalty (default 1e4), for the same conditioning reason."""
MAX_RATE = 2 * MAX_WHEEL_SPEED
"""Largest change of a wheel speed between periods, rad/s (the full range of a wheel)."""
MAX_THETA = 10.0
"""Largest margin theta added to gamma (paper: 0.01); gamma bounds a weight error of at
most 2 in the sup norm, so larger values only inflate the radius."""
MAX_SIGMA = 1.0
"""Largest sub-Gaussian parameter of the per-step noise ``h w``, m (paper: 5e-4)."""
MAX_CHECK_EVERY = MAX_PLANT_STEPS
"""Largest interval of the change-detection test, plant steps."""
MAX_ZONE_COST = 100.0
"""Largest planner cost per metre of a zone (``zones[i].plan_cost``, 1 outside zones): a zone
100 times as costly as the open road is all but forbidden; larger ratios only spread the
graph's edge weights over more decades."""
MAX_ZONE_NODES = 500
"""Most nodes the reference planner places on the boundaries of the zones with a
``plan_cost`` other than 1, inside the road (a vertex of each zone and a point every 0.5 m
of its boundary; ``drmpc.planning.visibility.MAX_ZONE_NODES``). Open road hides no node from
another, so the planner's graph joins nearly every pair: 400 nodes took 0.6 s to build and
0.2 s a plan, 1600 nodes 10 s and 3.6 s, and 32 zones of 256 vertices ran out of memory."""
MAX_NAME = 64
"""Longest scenario or zone name, characters: the scenario name is a directory name."""
MAX_TEXT = 500
"""Longest description, characters (one line of ``drmpc scenarios``)."""
MAX_FILE_BYTES = 1_000_000
"""Largest scenario file, bytes (the library's are 1-3 kB; 10,000 waypoints fit)."""

LIMITS: tuple[Limit, ...] = (
    Limit("MAX_COORDINATE", MAX_COORDINATE, "m", "positions, centres, waypoints, zone "
          "vertices, edge offsets", "solver tolerance: 1 mm must stay resolvable"),
    Limit("MAX_ANGLE", MAX_ANGLE, "rad", "start heading", "typo guard (degrees)"),
    Limit("MAX_LENGTH", MAX_LENGTH, "m",
          "obstacle radius and measurement_std, goal tolerance, R, wheelbase, body radius",
          "a tenth of the coordinate range"),
    Limit("MAX_WHEEL_RADIUS", MAX_WHEEL_RADIUS, "m", "robot.r", "typo guard"),
    Limit("MAX_WHEEL_SPEED", MAX_WHEEL_SPEED, "rad/s", "wheel speed limits, zone e, "
          "default e", "plant step stays within the coordinate precision"),
    Limit("MAX_NOISE", MAX_NOISE, "(state units)/s", "noise sigma, half_width",
          "200 times the paper's noise"),
    Limit("MAX_SPEED", MAX_SPEED, "m/s", "controller.cruise_speed, obstacle velocity "
          "components (and accel_std, m/s^2)", "typo guard"),
    Limit("MIN_H", MIN_H, "s", "timing.h", "run time (with MAX_PLANT_STEPS)"),
    Limit("MAX_H", MAX_H, "s", "timing.h", "Euler step of the model"),
    Limit("MAX_MPC_PERIOD", MAX_MPC_PERIOD, "s", "timing.mpc_period", "typo guard"),
    Limit("MAX_DURATION", MAX_DURATION, "s", "timing.duration", "run time"),
    Limit("MAX_PLANT_STEPS", MAX_PLANT_STEPS, "steps", "timing.duration / timing.h",
          "memory (0.4 GB of states and clearances) and run time"),
    Limit("MAX_PERIODS", MAX_PERIODS, "periods", "timing.duration / timing.mpc_period",
          "run time (one QP each) and memory (plans)"),
    Limit("MAX_STEPS_PER_PERIOD", MAX_STEPS_PER_PERIOD, "steps",
          "timing.mpc_period / timing.h", "granularity of the per-run time limit"),
    Limit("MAX_HORIZON", MAX_HORIZON, "periods", "controller.horizon",
          "QP size and solve time"),
    Limit("MAX_T0", MAX_T0, "steps", "learner.T0, learner.change_detection.recent",
          "memory and time of every DR-MPC solve (N C T0)"),
    Limit("MAX_OBSTACLES", MAX_OBSTACLES, "", "obstacles", "QP size"),
    Limit("MAX_EDGES", MAX_EDGES, "", "road.edges", "QP size"),
    Limit("MAX_ZONES", MAX_ZONES, "", "zones", "zone lookup at every plant step"),
    Limit("MAX_VERTICES", MAX_VERTICES, "", "zones[i].polygon", "zone lookup time"),
    Limit("MAX_WAYPOINTS", MAX_WAYPOINTS, "", "goal.path", "projection at every period"),
    Limit("MAX_COMPONENTS", MAX_COMPONENTS, "", "noise.components", "sampling time"),
    Limit("MAX_WEIGHT", MAX_WEIGHT, "", "controller.weights (except slack)",
          "QP conditioning"),
    Limit("MAX_SLACK_PENALTY", MAX_SLACK_PENALTY, "1/m", "controller.weights.slack",
          "QP conditioning"),
    Limit("MAX_RATE", MAX_RATE, "rad/s", "controller.dv_max", "full wheel-speed range"),
    Limit("MAX_THETA", MAX_THETA, "", "learner.theta", "only inflates the radius"),
    Limit("MAX_SIGMA", MAX_SIGMA, "m", "learner.sigma", "typo guard (paper: 5e-4)"),
    Limit("MAX_CHECK_EVERY", MAX_CHECK_EVERY, "steps", "learner.change_detection.every",
          "the longest run"),
    Limit("MAX_ZONE_COST", MAX_ZONE_COST, "", "zones[i].plan_cost",
          "all but forbidden at the bound"),
    Limit("MAX_ZONE_NODES", MAX_ZONE_NODES, "nodes", "boundaries of zones with a plan_cost, "
          "inside the road (one node per vertex and per 0.5 m)", "planner graph: pairs of nodes"),
    Limit("MAX_NAME", MAX_NAME, "characters", "name, zone names", "a directory name"),
    Limit("MAX_TEXT", MAX_TEXT, "characters", "description", "one line of output"),
    Limit("MAX_FILE_BYTES", MAX_FILE_BYTES, "bytes", "the scenario file",
          "parse time and memory"),
)
"""Every bound of the schema, for ``docs/reliability.md`` and the tests."""

# ------------------------------------------------------------------------- strict scalars
Real = Annotated[float, Strict(), AllowInfNan(False)]
"""A finite float; a TOML integer is accepted, a bool or a string is not."""
Integer = Annotated[int, Strict()]
"""An integer; ``20.0``, ``true`` and ``"20"`` are refused."""
Flag = Annotated[bool, Strict()]
"""A TOML boolean; ``1`` and ``"yes"`` are refused."""

_CONTROL = re.compile(r"[\x00-\x1f\x7f]")


def _no_control_characters(text: str) -> str:
    if _CONTROL.search(text):
        raise ValueError("must not contain control characters (newline, tab, NUL, escape)")
    return text


Text = Annotated[str, Strict(), AfterValidator(_no_control_characters)]
"""A single-line string without control characters (give ``max_length`` with ``Field``)."""

NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"
"""Scenario names: letters, digits, ``_ . -``, starting with a letter or digit. The name is
a directory name of campaign outputs, so ``/``, ``..``, spaces and NUL are refused."""
Name = Annotated[str, Strict(), Field(min_length=1, max_length=MAX_NAME, pattern=NAME_PATTERN)]
"""A scenario name (:data:`NAME_PATTERN`), at most :data:`MAX_NAME` characters."""

# ------------------------------------------------------------------------- bounded reals
Coordinate = Annotated[Real, Field(ge=-MAX_COORDINATE, le=MAX_COORDINATE)]
"""A coordinate in metres, ``|x| <= MAX_COORDINATE``."""
Point = tuple[Coordinate, Coordinate]
"""A point ``(x, y)`` of the plane, metres."""
Angle = Annotated[Real, Field(ge=-MAX_ANGLE, le=MAX_ANGLE)]
"""An angle in radians, ``|theta| <= MAX_ANGLE``."""
WheelSpeed = Annotated[Real, Field(ge=-MAX_WHEEL_SPEED, le=MAX_WHEEL_SPEED)]
"""A wheel speed or road parameter in rad/s, ``|v| <= MAX_WHEEL_SPEED``."""


# ------------------------------------------------------------------------- the lint
def _is_bounded_number(metadata: list[Any], kind: type) -> list[str]:
    """Return what a numeric leaf lacks among strict, finite, lower and upper bound."""
    missing = []
    if not any(isinstance(m, Strict) and m.strict for m in metadata):
        missing.append("strict")
    if kind is float and not any(isinstance(m, AllowInfNan) and not m.allow_inf_nan
                                 for m in metadata):
        missing.append("finite")
    if not any(isinstance(m, at.Ge | at.Gt) for m in metadata):
        missing.append("lower bound")
    if not any(isinstance(m, at.Le | at.Lt) for m in metadata):
        missing.append("upper bound")
    return missing


def _flatten(annotation: Any, metadata: list[Any]) -> tuple[Any, list[Any]]:
    """Strip ``Annotated`` layers, collecting their metadata (FieldInfo's too)."""
    while typing.get_origin(annotation) is Annotated:
        args = typing.get_args(annotation)
        annotation = args[0]
        for m in args[1:]:
            if hasattr(m, "metadata") and hasattr(m, "annotation"):  # a FieldInfo
                metadata = [*metadata, *m.metadata]
            else:
                metadata = [*metadata, m]
    return annotation, metadata


def _check(annotation: Any, metadata: list[Any], where: str, out: list[str],
           seen: set[type]) -> None:
    annotation, metadata = _flatten(annotation, metadata)
    origin = typing.get_origin(annotation)
    if annotation is type(None) or origin is Literal:
        return
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        if annotation not in seen:
            seen.add(annotation)
            _walk(annotation, where, out, seen)
        return
    if origin in (Union, types.UnionType):
        for arg in typing.get_args(annotation):
            _check(arg, metadata, where, out, seen)
        return
    if origin is tuple:
        for i, arg in enumerate(typing.get_args(annotation)):
            if arg is not Ellipsis:
                _check(arg, [], f"{where}[{i}]", out, seen)
        return
    if origin is list:
        if not any(isinstance(m, at.MaxLen) for m in metadata):
            out.append(f"{where}: list without max_length")
        (item,) = typing.get_args(annotation)
        _check(item, [], f"{where}[i]", out, seen)
        return
    if annotation is bool:
        if not any(isinstance(m, Strict) and m.strict for m in metadata):
            out.append(f"{where}: bool is not strict (use Flag)")
        return
    if annotation in (int, float):
        missing = _is_bounded_number(metadata, annotation)
        if missing:
            out.append(f"{where}: {annotation.__name__} lacks {', '.join(missing)}")
        return
    if annotation is str:
        if not any(isinstance(m, at.MaxLen) for m in metadata):
            out.append(f"{where}: str without max_length")
        if not any(isinstance(m, Strict) and m.strict for m in metadata):
            out.append(f"{where}: str is not strict (use Text or Name)")
        return
    out.append(f"{where}: unchecked type {annotation!r}")


def _walk(model: type[BaseModel], prefix: str, out: list[str], seen: set[type]) -> None:
    for name, info in model.model_fields.items():
        where = f"{prefix}.{name}" if prefix else name
        _check(info.annotation, list(info.metadata), where, out, seen)


def unbounded_fields(model: type[BaseModel]) -> list[str]:
    """List the fields of ``model`` (recursively) that break the schema's rules.

    Every ``int`` and ``float`` must be strict, finite (floats) and bounded on both sides;
    every ``bool`` strict; every ``str`` strict and of bounded length; every ``list`` of
    bounded length. ``Literal`` and nested models (checked in turn) are fine.

    Parameters
    ----------
    model : type of pydantic.BaseModel

    Returns
    -------
    list of str
        One line per offending field (dotted path), empty if the model follows the rules.
    """
    out: list[str] = []
    _walk(model, "", out, {model})
    return out


def limits_table() -> str:
    """Return :data:`LIMITS` as the markdown table of ``docs/reliability.md``."""
    lines = ["| limit | value | unit | bounds | reason |", "|---|---|---|---|---|"]
    for lim in LIMITS:
        value = f"{lim.value:,}" if isinstance(lim.value, int) else f"{lim.value:g}"
        lines.append(f"| `{lim.name}` | {value} | {lim.unit} | {lim.applies_to} | "
                     f"{lim.reason} |")
    return "\n".join(lines)
