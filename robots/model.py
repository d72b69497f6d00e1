"""What every robot model provides: dimensions, the meaning of its components, one plant step.

A robot model is the physical model ``x+ = f(x, d, e)`` of one plant step of ``h`` seconds:
state ``x`` in R^n, input ``d`` in R^{n_input} and road (environment) parameter ``e`` in
R^{n_road}, with ``w = 0`` (the plant adds the noise). :mod:`learning` builds its predictors
``f^(i) = f(., ., e^(i))`` from it, :mod:`drmpc` the parametric model
``sum_i alpha_i f^(i)`` and its period map, :mod:`scenarios` the plant. Adding a robot means
writing one class that satisfies :class:`RobotModel` (see :mod:`robots.unicycle`).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from robots.namespace import MathNamespace

__all__ = ["HeldInputMap", "InputsForPath", "RobotModel"]


@runtime_checkable
class RobotModel(Protocol):
    """A robot's one-step model, written once against a math namespace.

    Attributes
    ----------
    h : float
        Plant step (s).
    n : int
        State dimension.
    n_input : int
        Input dimension (the paper's ``d in R^m``).
    n_road : int
        Dimension of the road parameter ``e``.
    angle_components : tuple of int
        State components that are angles (rad, not wrapped).
    position_components : tuple of int
        The two state components ``(p_x, p_y)`` (m) that obstacles and road edges constrain
        and the reference positions track.
    heading_component : int or None
        The state component that the heading reference tracks (rad), ``None`` if the robot
        has no heading (the controllers then drop the heading term of their cost).
    """

    # read-only members (properties), so that a frozen dataclass with class-level constants
    # (robots.Unicycle) satisfies the Protocol for a type checker too
    @property
    def h(self) -> float: ...  # noqa: D102
    @property
    def n(self) -> int: ...  # noqa: D102
    @property
    def n_input(self) -> int: ...  # noqa: D102
    @property
    def n_road(self) -> int: ...  # noqa: D102
    @property
    def angle_components(self) -> tuple[int, ...]: ...  # noqa: D102
    @property
    def position_components(self) -> tuple[int, ...]: ...  # noqa: D102
    @property
    def heading_component(self) -> int | None: ...  # noqa: D102

    def step(self, x: Any, d: Any, e: Any, ns: MathNamespace) -> Any:
        """One plant step ``f(x, d, e)`` (no noise).

        Parameters
        ----------
        x, d, e : indexable
            State, input and road parameter, indexed by component: ``x[i]`` is a float, a
            numpy array (broadcast against the other components) or a CasADi scalar.
        ns : MathNamespace
            The functions to compute with (``robots.namespace``).

        Returns
        -------
        object
            ``ns.stack([...])`` of the ``n`` components of the next state.
        """
        ...


@runtime_checkable
class HeldInputMap(Protocol):
    """Optional: the exact state after ``steps`` plant steps with ``d`` and ``e`` held.

    A robot implements it when the composition has a closed form. It must also be *affine in
    e*: then ``sum_i alpha_i f(x, d, e^(i)) = f(x, d, sum_i alpha_i e^(i))`` whenever
    ``sum_i alpha_i = 1``, so :mod:`drmpc` uses it for the learned mixture in that case (the
    default learner mode) and composes ``steps`` mixture steps otherwise.
    """

    def held_input_map(self, x: Any, d: Any, e: Any, steps: int, ns: MathNamespace) -> Any:
        """``f^steps(x)`` with ``d`` and ``e`` held, same conventions as ``RobotModel.step``."""
        ...


@runtime_checkable
class InputsForPath(Protocol):
    """Optional: the inputs that drive a robot along given states (its inverse kinematics).

    :func:`drmpc.path_warm_start` uses it to start a controller on a planned path: a robot
    that has it gets inputs with the states, one that has not only the states.
    """

    def inputs_for(self, states: np.ndarray, e: np.ndarray, dt: float) -> np.ndarray:
        """Return the inputs ``(N, n_input)`` that drive ``states`` ``(N + 1, n)``.

        Each input is held over a period of ``dt`` seconds on the road ``e`` ``(n_road,)``;
        the inputs need not satisfy any bound (the caller clips them).
        """
        ...
