"""Predictor sets: the functions f^(i)(t, x, d) of Assumption "predictor".

A predictor set bundles p predictors R x R^n x R^m -> R^n and evaluates all of them at
once. Two evaluation paths are offered:

* :meth:`PredictorSet.__call__` / :meth:`PredictorSet.batch` return numpy arrays
  (``(p, n)`` and ``(K, p, n)``), vectorized over time for the batch;
* :meth:`PredictorSet.flat` returns a plain list of ``p * n`` floats (row-major, predictor
  first). It is the hot path of :meth:`learning.PLearner.update` and avoids numpy
  temporaries for tiny arrays.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import cast

import numpy as np

from learning.errors import ConfigurationError, ShapeError
from robots.model import RobotModel
from robots.namespace import NUMPY, PYMATH
from robots.unicycle import Unicycle

__all__ = [
    "PredictorSet",
    "FunctionPredictors",
    "RobotPredictors",
    "UnicyclePredictors",
    "unicycle_predictors",
    "PAPER_E",
]

#: The road parameters e^(i) = (e1, e2) of the paper's three predictors (Simulations section).
PAPER_E: tuple[tuple[float, float], ...] = ((0.0, 0.0), (10.0, 0.0), (0.0, 10.0))


class PredictorSet:
    """Base class of a set of p predictors f^(i): (t, x, d) -> R^n.

    Subclasses set the attributes ``n`` (state dimension), ``m`` (input dimension) and ``p``
    (number of predictors) and implement :meth:`batch`; :meth:`__call__` and :meth:`flat`
    have generic implementations built on it that subclasses may override for speed.
    """

    n: int
    m: int
    p: int
    #: Components that are angles (radians); the paper mode's P_k is 1 on them.
    angle_components: tuple[int, ...] = ()

    def batch(self, t: np.ndarray, X: np.ndarray, D: np.ndarray) -> np.ndarray:
        """Evaluate every predictor at K points.

        Parameters
        ----------
        t : numpy.ndarray, shape (K,)
            Time indices (plant steps).
        X : numpy.ndarray, shape (K, n)
            States.
        D : numpy.ndarray, shape (K, m)
            Inputs.

        Returns
        -------
        numpy.ndarray, shape (K, p, n)
            ``out[k, i]`` is f^(i)(t_k, X_k, D_k).
        """
        raise NotImplementedError

    def __call__(self, t: float, x: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Evaluate every predictor at one point.

        Parameters
        ----------
        t : float
            Time index (plant steps).
        x : array_like, shape (n,)
            State.
        d : array_like, shape (m,)
            Input.

        Returns
        -------
        numpy.ndarray, shape (p, n)
            Row i is f^(i)(t, x, d).
        """
        x = np.asarray(x, dtype=float).reshape(1, self.n)
        d = np.asarray(d, dtype=float).reshape(1, self.m)
        return self.batch(np.array([float(t)]), x, d)[0]

    def flat(self, t: float, x: Sequence[float], d: Sequence[float]) -> list[float]:
        """Evaluate every predictor at one point, as a flat list of floats.

        Parameters
        ----------
        t : float
            Time index (plant steps).
        x : sequence of float, length n
            State.
        d : sequence of float, length m
            Input.

        Returns
        -------
        list of float, length p * n
            ``out[i * n + j]`` is component j of f^(i)(t, x, d).
        """
        return self(t, np.asarray(x, dtype=float), np.asarray(d, dtype=float)).ravel().tolist()


@dataclass(frozen=True)
class FunctionPredictors(PredictorSet):
    """Predictor set built from plain Python callables.

    Parameters
    ----------
    functions : sequence of callable
        ``functions[i](t, x, d)`` returns f^(i)(t, x, d) as an array of shape (n,);
        ``x`` has shape (n,), ``d`` shape (m,).
    n : int
        State dimension.
    m : int
        Input dimension.
    """

    functions: tuple[Callable[[float, np.ndarray, np.ndarray], np.ndarray], ...]
    n: int
    m: int
    p: int = field(init=False)

    def __post_init__(self) -> None:
        if len(self.functions) < 1:
            raise ConfigurationError("FunctionPredictors needs at least one predictor")
        if self.n < 1 or self.m < 0:
            raise ConfigurationError(f"need n >= 1 and m >= 0, got n={self.n}, m={self.m}")
        object.__setattr__(self, "functions", tuple(self.functions))
        object.__setattr__(self, "p", len(self.functions))

    def batch(self, t: np.ndarray, X: np.ndarray, D: np.ndarray) -> np.ndarray:  # noqa: D102
        t = np.asarray(t, dtype=float).reshape(-1)
        X = np.asarray(X, dtype=float).reshape(-1, self.n)
        D = np.asarray(D, dtype=float).reshape(-1, self.m)
        out = np.empty((X.shape[0], self.p, self.n))
        for k in range(X.shape[0]):
            for i, f in enumerate(self.functions):
                val = np.asarray(f(t[k], X[k], D[k]), dtype=float)
                if val.shape != (self.n,):
                    raise ShapeError(f"predictor {i} returned shape {val.shape}, expected "
                                     f"({self.n},)")
                out[k, i] = val
        return out


class _RobotPredictorSet(PredictorSet):
    """Predictors ``f^(i)(t, x, d) = f(x, d, e^(i))`` of a :class:`robots.RobotModel`.

    Subclasses provide the attributes ``robot`` and ``e`` (the road parameters, a tuple of
    ``p`` tuples of ``robot.n_road`` floats).
    """

    robot: RobotModel
    e: tuple[tuple[float, ...], ...]

    @property
    def E(self) -> np.ndarray:
        """Road parameters as an array, shape (p, n_road)."""
        return np.array(self.e, dtype=float)

    def alpha_star(self, e_true: Sequence[float]) -> np.ndarray:
        """Weights alpha* that reproduce the model with road parameter ``e_true`` exactly.

        The robot model is affine in e (the paper's unicycle is), so
        ``sum_i alpha_i f^(i) = f(., ., e_true)`` for every (x, d) iff ``sum_i alpha_i = 1``
        and ``sum_i alpha_i e^(i) = e_true``. Among the solutions the minimum-norm one is
        returned (unique when the road parameters are affinely independent and
        ``p = n_road + 1``, as in the paper).

        Parameters
        ----------
        e_true : sequence of float, length n_road
            True road parameter (rad/s for the unicycle).

        Returns
        -------
        numpy.ndarray, shape (p,)
        """
        Aeq = np.vstack([np.ones(self.p), self.E.T])
        rhs = np.concatenate([[1.0], np.asarray(e_true, dtype=float).reshape(-1)])
        return np.linalg.lstsq(Aeq, rhs, rcond=None)[0]

    def batch(self, t: np.ndarray, X: np.ndarray, D: np.ndarray) -> np.ndarray:  # noqa: D102
        X = np.asarray(X, dtype=float).reshape(-1, self.n)
        D = np.asarray(D, dtype=float).reshape(-1, self.m)
        # components broadcast to (K, p): states and inputs along K, road parameters along p
        return self.robot.step(X.T[:, :, None], D.T[:, :, None], self.E.T[:, None, :], NUMPY)

    def flat(self, t: float, x: Sequence[float], d: Sequence[float]) -> list[float]:  # noqa: D102
        step = self.robot.step
        return [float(v) for e in self.e for v in step(x, d, e, PYMATH)]


@dataclass(frozen=True)
class RobotPredictors(_RobotPredictorSet):
    """The predictors of any robot model: ``f^(i) = robot.step(., ., e^(i))``.

    Parameters
    ----------
    robot : robots.RobotModel
        The physical model (``robots.Unicycle``, or a new robot).
    e : sequence of sequence of float
        The road parameters e^(i) of the p predictors, each of length ``robot.n_road``.
    """

    robot: RobotModel
    e: tuple[tuple[float, ...], ...]
    n: int = field(init=False)
    m: int = field(init=False)
    p: int = field(init=False)
    angle_components: tuple[int, ...] = field(init=False)

    def __post_init__(self) -> None:
        if not isinstance(self.robot, RobotModel):
            raise ConfigurationError(
                f"robot must satisfy robots.RobotModel, got {type(self.robot).__name__}")
        e = tuple(tuple(float(v) for v in ei) for ei in self.e)
        if len(e) < 1 or any(len(ei) != self.robot.n_road for ei in e):
            raise ConfigurationError(
                f"RobotPredictors needs p >= 1 road parameters of length {self.robot.n_road}")
        object.__setattr__(self, "e", e)
        object.__setattr__(self, "n", int(self.robot.n))
        object.__setattr__(self, "m", int(self.robot.n_input))
        object.__setattr__(self, "p", len(e))
        object.__setattr__(self, "angle_components", tuple(self.robot.angle_components))


@dataclass(frozen=True)
class UnicyclePredictors(_RobotPredictorSet):
    """The differential-drive predictors of the Simulations section (eq. "unicycle", w = 0).

    Predictor i is :class:`robots.Unicycle` with road parameter e^(i)::

        x1+ = x1 + h cos(x3) u1,   x2+ = x2 + h sin(x3) u1,   x3+ = x3 - h u2,
        u1 = r/2 (v_l + v_r + e1^(i)),   u2 = r/(2R) (v_l - v_r + e2^(i)).

    The state is ``x = (p_x, p_y, theta)`` (m, m, rad; theta is not wrapped) and the input
    ``d = (v_l, v_r)`` (rad/s). The predictors do not depend on t.

    Parameters
    ----------
    h : float
        Plant step, seconds.
    r : float
        Wheel radius, metres.
    R : float
        Distance between the wheels, metres.
    e : tuple of (float, float)
        The road parameters e^(i) = (e1, e2) of the p predictors, rad/s.
    """

    h: float = 1e-3
    r: float = 0.15
    R: float = 0.4
    e: tuple[tuple[float, float], ...] = PAPER_E
    n: int = field(init=False, default=3)
    m: int = field(init=False, default=2)
    p: int = field(init=False)
    angle_components: tuple[int, ...] = field(init=False, default=(2,))
    robot: Unicycle = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        try:
            robot = Unicycle(h=self.h, r=self.r, R=self.R)
        except ConfigurationError as exc:
            raise ConfigurationError(f"UnicyclePredictors: {exc}") from None
        e = tuple((float(a), float(b)) for a, b in self.e)
        if len(e) < 1:
            raise ConfigurationError("UnicyclePredictors needs at least one road parameter e")
        object.__setattr__(self, "robot", robot)
        object.__setattr__(self, "e", e)
        object.__setattr__(self, "p", len(e))

    def flat(self, t: float, x: Sequence[float], d: Sequence[float]) -> list[float]:  # noqa: D102
        # Deliberate hot-path copy of robots.Unicycle.step for PLearner.update: one cos/sin
        # shared by the p predictors and no per-predictor call (measured 1.0 us against 5.7 us
        # for the generic _RobotPredictorSet.flat); tests/learning/test_predictors.py checks
        # that it equals the generic definition.
        x1, x2, x3 = x
        vl, vr = d
        hc = self.h * math.cos(x3)
        hs = self.h * math.sin(x3)
        k1 = 0.5 * self.r
        k2 = self.h * 0.5 * self.r / self.R
        s = vl + vr
        dd = vl - vr
        out = []
        for e1, e2 in self.e:
            u1 = k1 * (s + e1)
            out.append(x1 + hc * u1)
            out.append(x2 + hs * u1)
            out.append(x3 - k2 * (dd + e2))
        return out

    def flat_many(self, X: np.ndarray, D: np.ndarray) -> np.ndarray:
        """:meth:`flat` of K points at once (the batch path of ``PLearner.update_many``).

        The same floating-point operations as :meth:`flat`, elementwise in the same order,
        with ``cos`` and ``sin`` from :mod:`math` (numpy's may differ in the last bit), so
        each row equals ``flat(t, X[k], D[k])`` bit for bit (tested).

        Parameters
        ----------
        X : numpy.ndarray, shape (K, 3)
            States (float64).
        D : numpy.ndarray, shape (K, 2)
            Inputs (float64).

        Returns
        -------
        numpy.ndarray, shape (K, 3 p)
            Row k is ``flat(t, X[k], D[k])`` (the predictors do not depend on t).
        """
        x1, x2, x3 = X[:, 0], X[:, 1], X[:, 2]
        vl, vr = D[:, 0], D[:, 1]
        theta = x3.tolist()
        hc = self.h * np.array([math.cos(v) for v in theta])
        hs = self.h * np.array([math.sin(v) for v in theta])
        k1 = 0.5 * self.r
        k2 = self.h * 0.5 * self.r / self.R
        s = vl + vr
        dd = vl - vr
        out = np.empty((X.shape[0], 3 * len(self.e)))
        for i, (e1, e2) in enumerate(self.e):
            u1 = k1 * (s + e1)
            out[:, 3 * i] = x1 + hc * u1
            out[:, 3 * i + 1] = x2 + hs * u1
            out[:, 3 * i + 2] = x3 - k2 * (dd + e2)
        return out


def unicycle_predictors(h: float = 1e-3, r: float = 0.15, R: float = 0.4,
                        e: Sequence[Sequence[float]] = PAPER_E) -> UnicyclePredictors:
    """Return the paper's unicycle predictor set (Simulations section).

    Parameters
    ----------
    h : float, default 1e-3
        Plant step, seconds.
    r : float, default 0.15
        Wheel radius, metres.
    R : float, default 0.4
        Distance between the wheels, metres.
    e : sequence of (e1, e2), default ``PAPER_E``
        Road parameters of the predictors, rad/s; the paper uses (0, 0), (10, 0), (0, 10).

    Returns
    -------
    UnicyclePredictors
        p = len(e) predictors on n = 3 states and m = 2 inputs.
    """
    # the pairs are checked (two numbers each) by UnicyclePredictors.__post_init__
    pairs = cast("tuple[tuple[float, float], ...]", tuple(tuple(map(float, ei)) for ei in e))
    return UnicyclePredictors(h=h, r=r, R=R, e=pairs)
