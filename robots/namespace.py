"""The few math functions a robot model's formulas use, for floats, numpy and CasADi.

A robot model writes its equations once against a :class:`MathNamespace` ``ns`` (``ns.cos``,
``ns.sin``, ``ns.sinc``, ``ns.stack``); the numeric and the symbolic versions are the same
source evaluated with another namespace:

* :data:`PYMATH`: Python floats (``math``), the fastest for one point;
* :data:`NUMPY`: numpy arrays, broadcast against each other (batches of points);
* :func:`casadi_namespace`: CasADi ``SX``/``MX`` expressions (imported on first use, so that
  :mod:`learning`, which does not need CasADi, does not import it).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

__all__ = ["NUMPY", "PYMATH", "MathNamespace", "casadi_namespace"]

#: Below this |x| the symbolic sinc uses its Taylor series (see :func:`casadi_namespace`).
SINC_SERIES_BELOW = 0.1


@dataclass(frozen=True)
class MathNamespace:
    """The functions of one numeric or symbolic backend.

    Attributes
    ----------
    name : str
        ``"math"``, ``"numpy"`` or ``"casadi"``.
    cos, sin : callable
        Elementwise cosine and sine (radians).
    sinc : callable
        The unnormalized ``sin(x) / x``, equal to 1 at ``x = 0``, accurate to rounding and
        smooth (so its derivatives are accurate too) for every ``|x| < pi``.
    stack : callable
        ``stack([c_0, ..., c_{n-1}])``: the components of one vector, a numpy array with the
        components along the last axis (``(n,)`` for scalars, ``(..., n)`` for broadcast
        arrays) or a CasADi column ``(n, 1)``.
    """

    name: str
    cos: Callable[[Any], Any]
    sin: Callable[[Any], Any]
    sinc: Callable[[Any], Any]
    stack: Callable[[Sequence[Any]], Any]


def _sinc_float(x: float) -> float:
    # sin is accurate to rounding in relative terms for small x, so the ratio is too
    return math.sin(x) / x if x != 0.0 else 1.0


def _stack_numpy(components: Sequence[Any]) -> np.ndarray:
    return np.stack(np.broadcast_arrays(*components), axis=-1)


def _stack_float(components: Sequence[float]) -> np.ndarray:
    """Return the components of one point as a float array, shape ``(n,)``."""
    return np.array(components, dtype=float)


#: Python floats (one point; the plant's hot path).
PYMATH = MathNamespace("math", math.cos, math.sin, _sinc_float, _stack_float)

#: numpy arrays broadcast against each other (batches).
NUMPY = MathNamespace("numpy", np.cos, np.sin, lambda x: np.sinc(np.asarray(x) / np.pi),
                      _stack_numpy)


@lru_cache(maxsize=1)
def casadi_namespace() -> MathNamespace:
    """Return the CasADi namespace (``SX`` or ``MX`` expressions).

    ``sinc`` switches to its Taylor series ``1 - x^2/3! + x^4/5! - x^6/7! + x^8/9!`` below
    ``|x| = 0.1`` (truncation below ``x^10 / 11! < 3e-18``): ``sin(x) / x`` itself is accurate
    there, but its derivatives, which IPOPT and the linearization evaluate, lose digits to
    cancellation as ``x -> 0`` (absolute error about ``1e-16 / |x|^k`` for the ``k``-th).

    Returns
    -------
    MathNamespace
    """
    import casadi as ca  # on demand: robots, the leaf, imports without CasADi (layering rule)

    def sinc(x: Any) -> Any:
        small = ca.fabs(x) < SINC_SERIES_BELOW
        x2 = x * x
        series = 1 - x2 / 6 * (1 - x2 / 20 * (1 - x2 / 42 * (1 - x2 / 72)))
        safe = ca.if_else(small, 1.0, x)  # the unused branch must stay finite
        return ca.if_else(small, series, ca.sin(safe) / safe)

    return MathNamespace("casadi", ca.cos, ca.sin, sinc, lambda c: ca.vertcat(*c))
