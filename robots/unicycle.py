"""The differential-drive robot of the paper's Simulations section (eq. "unicycle"), once.

One plant step of ``h`` seconds, ``w = 0``::

    x1+ = x1 + h cos(x3) u1,   x2+ = x2 + h sin(x3) u1,   x3+ = x3 - h u2,
    u1 = r/2 (v_l + v_r + e1),   u2 = r/(2R) (v_l - v_r + e2),

state ``x = (p_x, p_y, theta)`` (m, m, rad; theta is not wrapped), input ``d = (v_l, v_r)``
(rad/s), road parameter ``e = (e1, e2)`` (rad/s), ``r`` the wheel radius and ``R`` the
distance between the wheels (m), as in the paper.

With ``d`` and ``e`` held for ``m`` steps the heading is ``theta_k = theta_0 - k phi``,
``phi = h u2``, and the position a trigonometric sum with the closed form
(:meth:`Unicycle.held_input_map`)::

    sum_{k<m} (cos, sin)(theta_0 - k phi) = m sinc(m phi/2) / sinc(phi/2)
                                            (cos, sin)(theta_0 - (m-1) phi/2),

``sinc(x) = sin(x)/x``, valid for ``|phi| < 2 pi`` (``|u2| < 2 pi / h``; at the paper's
``h = 1e-3`` s about 6000 rad/s, far beyond any wheel speed).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from robots.namespace import NUMPY, MathNamespace
from robots.validation import integer, real

__all__ = ["Unicycle"]


@dataclass(frozen=True)
class Unicycle:
    """The paper's unicycle: a ``RobotModel``, ``HeldInputMap`` and ``InputsForPath``.

    Parameters
    ----------
    h : float
        Plant step (s); the paper uses 1e-3.
    r : float
        Wheel radius (m); the paper uses 0.15.
    R : float
        Distance between the wheels (m); the paper uses 0.4.

    Raises
    ------
    robots.errors.ConfigurationError
        If a parameter is not a finite positive number.
    """

    h: float = 1e-3
    r: float = 0.15
    R: float = 0.4

    n: ClassVar[int] = 3
    n_input: ClassVar[int] = 2
    n_road: ClassVar[int] = 2
    angle_components: ClassVar[tuple[int, ...]] = (2,)
    position_components: ClassVar[tuple[int, ...]] = (0, 1)
    heading_component: ClassVar[int | None] = 2

    def __post_init__(self) -> None:
        for name, label in (("h", "h (s)"), ("r", "r (m)"), ("R", "R (m)")):
            object.__setattr__(self, name, real(getattr(self, name), label, low=0.0,
                                                low_open=True))

    def body_speeds(self, d: Any, e: Any) -> tuple[Any, Any]:
        """Forward speed ``u1`` (m/s) and turn rate ``u2`` (rad/s) from wheel speeds and e."""
        return (0.5 * self.r * (d[0] + d[1] + e[0]),
                0.5 * self.r / self.R * (d[0] - d[1] + e[1]))

    def step(self, x: Any, d: Any, e: Any, ns: MathNamespace = NUMPY) -> Any:
        """One plant step (see :class:`robots.model.RobotModel`), shape ``(3,)``."""
        u1, u2 = self.body_speeds(d, e)
        h = self.h
        return ns.stack([x[0] + h * ns.cos(x[2]) * u1, x[1] + h * ns.sin(x[2]) * u1,
                         x[2] - h * u2])

    def held_input_map(self, x: Any, d: Any, e: Any, steps: int,
                       ns: MathNamespace = NUMPY) -> Any:
        """Exact ``steps``-fold composition of :meth:`step` with ``d`` and ``e`` held.

        Equal to composing :meth:`step` ``steps`` times up to rounding (tested to ~1e-13),
        at the cost of one step; continuous and accurate as ``u2 -> 0`` (straight driving),
        with accurate derivatives in the CasADi namespace.

        Returns
        -------
        object
            ``ns.stack`` of the state after ``steps`` plant steps.
        """
        steps = integer(steps, "steps", low=1)
        u1, u2 = self.body_speeds(d, e)
        half = 0.5 * self.h * u2  # phi / 2
        gain = steps * ns.sinc(steps * half) / ns.sinc(half)
        mid = x[2] - (steps - 1) * half
        hu = self.h * u1 * gain
        return ns.stack([x[0] + hu * ns.cos(mid), x[1] + hu * ns.sin(mid),
                         x[2] - steps * self.h * u2])

    def inputs_for(self, states: np.ndarray, e: np.ndarray, dt: float) -> np.ndarray:
        """Wheel speeds that drive each period's displacement and turn on the road ``e``.

        ``u1 = ||p_j - p_{j-1}|| / dt``, ``u2 = -(theta_j - theta_{j-1}) / dt`` (angle
        difference wrapped to ``[-pi, pi)``), then ``v_l + v_r = 2 u1 / r - e1`` and
        ``v_l - v_r = 2 R u2 / r - e2``.

        Parameters
        ----------
        states : numpy.ndarray
            States ``x_0..x_N``, shape ``(N + 1, 3)``.
        e : numpy.ndarray
            The mean road parameter of the model, shape ``(2,)`` (rad/s).
        dt : float
            The period (s) over which each input is held.

        Returns
        -------
        numpy.ndarray
            Wheel speeds ``(v_l, v_r)``, shape ``(N, 2)`` (rad/s), not clipped.
        """
        step = np.diff(states[:, [0, 1]], axis=0)
        u1 = np.hypot(step[:, 0], step[:, 1]) / dt
        turn = np.diff(states[:, 2])
        u2 = -((turn + np.pi) % (2.0 * np.pi) - np.pi) / dt
        total = 2.0 * u1 / self.r - e[0]
        diff = 2.0 * self.R * u2 / self.r - e[1]
        inputs: np.ndarray = np.column_stack([total + diff, total - diff]) / 2.0
        return inputs
