"""A kinematic bicycle (car-like robot), written once against a math namespace.

One plant step of ``h`` seconds, ``w = 0``, reference point on the rear axle::

    x1+ = x1 + h v cos(x3),   x2+ = x2 + h v sin(x3),   x3+ = x3 + h v tan(delta) / L,
    v = (1 + e1) d1,   delta = d2 + e2,

state ``x = (p_x, p_y, theta)`` (m, m, rad; theta is not wrapped), input ``d = (speed,
steering angle)`` (m/s, rad), ``L`` the wheelbase (m) and road parameter ``e = (e1, e2)``:
``e1`` a speed gain (dimensionless; sand or a slippery road, ``e1 < 0``, makes the car slower
than commanded) and ``e2`` a steering offset (rad; a cross slope or a pulling tyre).
``tan(delta)`` is written ``sin(delta) / cos(delta)`` (the namespaces have no ``tan``); the
steering angle must stay within ``(-pi/2, pi/2)``, which the input bounds of the application
ensure (``[robot] wheel_speed_max`` below 1.5).

The step is not affine in ``e`` (``tan(d2 + e2)``), so the bicycle has no
:class:`~robots.model.HeldInputMap`: :mod:`drmpc` composes the period's steps.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from robots.namespace import NUMPY, MathNamespace
from robots.validation import real

__all__ = ["BICYCLE_E", "Bicycle"]

#: Road parameters ``e^(i) = (speed gain, steering offset rad)`` of the bicycle's three
#: predictors: the nominal road, a road that halves the speed (deep sand), and a steering
#: offset of 0.2 rad (a strong cross slope). Every road ``(e1, e2)`` with ``e1`` in
#: ``[-0.5, 0]`` and ``e2`` in ``[0, 0.2]`` lies in their convex hull along each axis.
BICYCLE_E: tuple[tuple[float, float], ...] = ((0.0, 0.0), (-0.5, 0.0), (0.0, 0.2))


@dataclass(frozen=True)
class Bicycle:
    """The kinematic bicycle; satisfies :class:`robots.model.RobotModel` and ``InputsForPath``.

    Parameters
    ----------
    h : float
        Plant step (s).
    wheelbase : float
        Distance ``L`` between the axles (m).

    Raises
    ------
    robots.errors.ConfigurationError
        If a parameter is not a finite positive number.
    """

    h: float = 1e-3
    wheelbase: float = 0.3

    n: ClassVar[int] = 3
    n_input: ClassVar[int] = 2
    n_road: ClassVar[int] = 2
    angle_components: ClassVar[tuple[int, ...]] = (2,)
    position_components: ClassVar[tuple[int, ...]] = (0, 1)
    heading_component: ClassVar[int | None] = 2

    def __post_init__(self) -> None:
        for name, label in (("h", "h (s)"), ("wheelbase", "wheelbase (m)")):
            object.__setattr__(self, name, real(getattr(self, name), label, low=0.0,
                                                low_open=True))

    def step(self, x: Any, d: Any, e: Any, ns: MathNamespace = NUMPY) -> Any:
        """One plant step (see :class:`robots.model.RobotModel`), shape ``(3,)``."""
        v = (1.0 + e[0]) * d[0]
        delta = d[1] + e[1]
        h = self.h
        return ns.stack([x[0] + h * v * ns.cos(x[2]), x[1] + h * v * ns.sin(x[2]),
                         x[2] + h * v * ns.sin(delta) / (self.wheelbase * ns.cos(delta))])

    def inputs_for(self, states: np.ndarray, e: np.ndarray, dt: float) -> np.ndarray:
        """Return the inputs that drive each period's displacement and turn on the road ``e``.

        The speed ``v = ||p_j - p_{j-1}|| / dt``, the turn rate ``omega = (theta_j -
        theta_{j-1}) / dt`` (wrapped to ``[-pi, pi)``), then ``delta = atan(omega L / v)``
        (0 where the car stands), undone for the road: ``d1 = v / (1 + e1)``,
        ``d2 = delta - e2``.

        Parameters
        ----------
        states : numpy.ndarray
            States ``x_0..x_N``, shape ``(N + 1, 3)``.
        e : numpy.ndarray
            The mean road parameter of the model, shape ``(2,)``.
        dt : float
            The period (s) over which each input is held.

        Returns
        -------
        numpy.ndarray
            Shape ``(N, 2)`` (m/s, rad), not clipped to any bound.
        """
        step = np.diff(states[:, :2], axis=0)
        v = np.hypot(step[:, 0], step[:, 1]) / dt
        turn = np.diff(states[:, 2])
        omega = ((turn + np.pi) % (2.0 * np.pi) - np.pi) / dt
        delta = np.where(v > 1e-9, np.arctan2(omega * self.wheelbase, np.maximum(v, 1e-9)),
                         0.0)
        gain = 1.0 + float(e[0])
        speed = v / gain if gain > 1e-9 else v
        return np.column_stack([speed, delta - float(e[1])])
