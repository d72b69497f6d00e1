"""An initial guess that a caller (e.g. a path planner) gives a controller for one solve."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from drmpc.errors import ConfigurationError
from robots.model import InputsForPath
from robots.validation import finite_array

__all__ = ["WarmStart", "path_warm_start"]


@dataclass(frozen=True)
class WarmStart:
    """A guess of the plan: states, positions only, and/or inputs; every part optional.

    What each controller does with it:

    * ``inputs``: every controller linearizes (convex) or starts (nonlinear) around these
      inputs instead of its previous plan shifted by one period;
    * ``states`` or ``positions``: the nonlinear controller starts IPOPT from them (missing
      state components come from the roll-out of the nominal inputs; with ``positions`` only,
      the heading of a robot that has one is taken along the path); the convex controllers,
      whose plan is always the roll-out of its inputs, do not use them.

    Attributes
    ----------
    states : numpy.ndarray or None
        States ``x_0..x_N``, shape ``(N + 1, n)``.
    positions : numpy.ndarray or None
        Positions ``p_0..p_N`` (m), shape ``(N + 1, 2)`` (e.g. a planner's path); ignored
        when ``states`` is given.
    inputs : numpy.ndarray or None
        Inputs ``d_0..d_{N-1}``, shape ``(N, n_input)``.
    """

    states: np.ndarray | None = None
    positions: np.ndarray | None = None
    inputs: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.states is None and self.positions is None and self.inputs is None:
            raise ConfigurationError("WarmStart needs states, positions or inputs")
        for name in ("states", "positions", "inputs"):
            value = getattr(self, name)
            if value is not None:
                arr = np.asarray(finite_array(value, np.shape(value), f"WarmStart.{name}"))
                if arr.ndim != 2:
                    raise ConfigurationError(
                        f"WarmStart.{name} must be a 2-d array (time first), got shape "
                        f"{arr.shape}")
                object.__setattr__(self, name, arr)

    def checked(self, horizon: int, n: int, n_input: int) -> WarmStart:
        """Return ``self`` after checking the shapes against a controller.

        Raises
        ------
        robots.errors.ShapeError
            If a part has the wrong shape.
        """
        for name, shape in (("states", (horizon + 1, n)), ("positions", (horizon + 1, 2)),
                            ("inputs", (horizon, n_input))):
            value = getattr(self, name)
            if value is not None:
                finite_array(value, shape, f"warm_start.{name}")
        return self


def path_warm_start(controller: Any, x0: np.ndarray, poses: np.ndarray,
                    alpha: np.ndarray | None = None) -> WarmStart:
    """Return the initial guess of any controller from poses along a planned path.

    The states are ``x0`` followed by the poses; for a robot with inverse kinematics
    (:class:`robots.model.InputsForPath`, e.g. the unicycle and the bicycle) the inputs are
    ``robot.inputs_for(states, e, dt)`` with the mean road parameter ``e = sum_i alpha_i e_i``
    of the controller's model (``controller.model_alpha(alpha)``, e.g. the fixed weights of
    the smooth-road nominal), clipped to the input bounds (not to the rate limits: it is a
    guess). For another robot only the states are given.

    The nonlinear controller starts IPOPT from it; the convex ones linearize around its
    inputs instead of their previous plan shifted. That matters on the period a path is new:
    the shifted plan (at the first solve, the held input ``start.d0`` rolled out) may run
    straight into an obstacle the path turns away from, where the path's foot of every stage
    is the path's start and the guided half-space is the tangent facing the robot; a margin
    that leaves no room before that tangent then makes standing still (``d = 0``) the plan of
    least slack, and its roll-out the next linearization: the plan never turns.

    Parameters
    ----------
    controller : drmpc.controllers.base.BaseMPC
        The controller the guess is for (its ``model``, ``cfg`` and ``model_alpha``).
    x0 : numpy.ndarray
        Measured state, shape ``(n,)``.
    poses : numpy.ndarray
        States of stages ``1..N`` along the path, shape ``(N, n)``, e.g.
        :func:`drmpc.planning.reference_states`.
    alpha : numpy.ndarray or None
        Model weights, shape ``(p,)``; ``None``: the first predictor's alone.

    Returns
    -------
    WarmStart
        To pass as ``solve(..., warm_start=...)`` on the period the path is new.

    Raises
    ------
    ShapeError
        If ``x0``, ``poses`` or ``alpha`` has the wrong shape or is not finite.
    """
    model, cfg = controller.model, controller.cfg
    x0 = finite_array(x0, (model.n,), "x0")
    poses = finite_array(poses, (cfg.horizon, model.n), "poses")
    states = np.vstack([x0, poses])
    robot = model.robot
    if not isinstance(robot, InputsForPath):
        return WarmStart(states=states)
    if alpha is None:
        a = np.zeros(model.p)
        a[0] = 1.0
    else:
        a = controller.model_alpha(finite_array(alpha, (model.p,), "alpha"))
    e = a @ np.asarray(model.e_list)
    inputs = np.clip(robot.inputs_for(states, e, model.dt), cfg.v_min, cfg.v_max)
    return WarmStart(states=states, inputs=inputs)
