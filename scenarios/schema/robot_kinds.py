"""The robot kinds of the application: ``[robot] kind`` selects one (one line each).

================= ================================== ==========================================
kind              robot                              road parameters of the predictors
================= ================================== ==========================================
unicycle          ``robots.Unicycle(h, r, R)``       ``learning.PAPER_E`` (wheel slip, rad/s)
bicycle           ``robots.Bicycle(h, wheelbase)``   ``robots.BICYCLE_E`` (speed gain, steering
                                                     offset rad)
================= ================================== ==========================================

Every shape of the application (states, inputs, noise, records) is taken from the robot
(``robot.n``, ``robot.n_input``, ``robot.position_components``, ``robot.heading_component``);
the learner's predictors are ``robot.step(., ., e^(i))`` for the kind's road parameters, the
MPC model :class:`drmpc.ParametricModel` of the same. What the application still assumes of a
robot: a state ``(p_x, p_y, heading, ...)`` that ``start.pose`` can set, a road parameter of
two numbers (``zones[].e``, ``road.default_e``) and one bound for every input component
(``robot.wheel_speed_min``/``_max``, the ``MPCConfig`` bounds).

A new kind is a class satisfying :class:`robots.RobotModel` (optionally
:class:`robots.InputsForPath`, for the warm start from a planned path) and one
:class:`RobotKind` line in :data:`ROBOT_KINDS` (its class, the ``[robot]`` fields that are
its parameters, its predictors' road parameters), plus a row of the table above and of
``docs/architecture.md`` ("Registries"); a parameter that the ``[robot]`` table does not
have yet is a schema field (``scenarios.schema.schema_types``, "Adding a field").
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from learning.predictors import PAPER_E
from robots import BICYCLE_E, Bicycle, RobotModel, Unicycle

__all__ = ["ROBOT_KINDS", "RobotKind", "initial_state", "result_positions", "robot_kind",
           "robot_of"]


@dataclass(frozen=True)
class RobotKind:
    """A robot kind of the application.

    Attributes
    ----------
    name : str
        The value of ``[robot] kind``.
    model : type
        The robot's class (a :class:`robots.RobotModel`), built as ``model(h=timing.h,
        **{name: robot_table.name for name in params})``.
    params : tuple of str
        The fields of the ``[robot]`` table that are the model's parameters.
    road : tuple of tuple of float
        Road parameters ``e^(i)`` of the learner's predictors and of the MPC model.
    """

    name: str
    model: type
    params: tuple[str, ...]
    road: tuple[tuple[float, ...], ...]

    def build(self, robot_table: Any, h: float) -> RobotModel:
        """Return the robot of a ``[robot]`` table (``scenarios.schema.config.RobotSpec``)."""
        return self.model(h=h, **{name: getattr(robot_table, name) for name in self.params})


ROBOT_KINDS: Mapping[str, RobotKind] = MappingProxyType({kind.name: kind for kind in (
    RobotKind("unicycle", Unicycle, ("r", "R"), PAPER_E),
    RobotKind("bicycle", Bicycle, ("wheelbase",), BICYCLE_E),
)})
"""Every robot kind by name (read-only; the schema's ``[robot] kind`` takes its choices)."""


def robot_kind(scenario: Any) -> RobotKind:
    """Return the :class:`RobotKind` of a scenario (a ``scenarios.schema.config.Scenario``)."""
    return ROBOT_KINDS[scenario.robot.kind]


def robot_of(scenario: Any) -> RobotModel:
    """Return the robot of a scenario, with the scenario's plant step."""
    return robot_kind(scenario).build(scenario.robot, scenario.timing.h)


def result_positions(result: Any) -> list[int]:
    """Return the position components of the robot of a run (a ``ClosedLoopResult``).

    Read from the scenario stored with the result (``info["scenario"]["robot"]["kind"]``;
    the unicycle for results written before robot kinds existed).
    """
    info = result.info if isinstance(result.info, dict) else {}
    robot = (info.get("scenario") or {}).get("robot") or {}
    kind = ROBOT_KINDS.get(robot.get("kind", "unicycle"), ROBOT_KINDS["unicycle"])
    return list(kind.model.position_components)


def initial_state(robot: RobotModel, pose: Sequence[float]) -> np.ndarray:
    """Return the robot's state at ``start.pose = (p_x, p_y, heading)``, other components 0.

    Parameters
    ----------
    robot : robots.RobotModel
    pose : sequence of float
        ``(p_x, p_y, heading)`` (m, m, rad).

    Returns
    -------
    numpy.ndarray
        Shape ``(robot.n,)``.
    """
    x = np.zeros(robot.n)
    x[list(robot.position_components)] = pose[:2]
    if robot.heading_component is not None:
        x[robot.heading_component] = pose[2]
    return x
