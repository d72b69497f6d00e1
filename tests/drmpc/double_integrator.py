"""A second robot model, written as a new robot is added: one class, no other file touched.

A point mass in the plane with acceleration inputs and an additive acceleration bias ``e``
(a slope or a wind, m/s^2) as road parameter; one plant step of ``h`` seconds (explicit
Euler, as the paper's unicycle)::

    p+ = p + h v,   v+ = v + h (a + e),

state ``x = (p_x, p_y, v_x, v_y)`` (m, m, m/s, m/s), input ``d = a = (a_x, a_y)`` (m/s^2).
It is affine in ``e``, and its held-input map has the closed form
``p_q = p + q h v + q (q - 1)/2 h^2 (a + e)``, ``v_q = v + q h (a + e)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from robots.namespace import NUMPY, MathNamespace


@dataclass(frozen=True)
class DoubleIntegrator:
    """Satisfies ``robots.RobotModel`` and ``robots.HeldInputMap``."""

    h: float = 1e-3

    n: ClassVar[int] = 4
    n_input: ClassVar[int] = 2
    n_road: ClassVar[int] = 2
    angle_components: ClassVar[tuple[int, ...]] = ()
    position_components: ClassVar[tuple[int, ...]] = (0, 1)
    heading_component: ClassVar[int | None] = None

    def step(self, x: Any, d: Any, e: Any, ns: MathNamespace = NUMPY) -> Any:
        h = self.h
        return ns.stack([x[0] + h * x[2], x[1] + h * x[3],
                         x[2] + h * (d[0] + e[0]), x[3] + h * (d[1] + e[1])])

    def held_input_map(self, x: Any, d: Any, e: Any, steps: int,
                       ns: MathNamespace = NUMPY) -> Any:
        h, q = self.h, steps
        c = 0.5 * q * (q - 1) * h * h
        return ns.stack([x[0] + q * h * x[2] + c * (d[0] + e[0]),
                         x[1] + q * h * x[3] + c * (d[1] + e[1]),
                         x[2] + q * h * (d[0] + e[0]), x[3] + q * h * (d[1] + e[1])])
