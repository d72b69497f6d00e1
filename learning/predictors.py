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

import numpy as np

from learning.errors import ConfigurationError, ShapeError

__all__ = [
    "PredictorSet",
    "FunctionPredictors",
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


@dataclass(frozen=True)
class UnicyclePredictors(PredictorSet):
    """The differential-drive predictors of the Simulations section (eq. "unicycle", w = 0).

    Predictor i is::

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

    def __post_init__(self) -> None:
        if not (self.h > 0 and self.r > 0 and self.R > 0):
            raise ConfigurationError(
                f"h, r, R must be positive, got h={self.h}, r={self.r}, R={self.R}")
        e = tuple((float(a), float(b)) for a, b in self.e)
        if len(e) < 1:
            raise ConfigurationError("UnicyclePredictors needs at least one road parameter e")
        object.__setattr__(self, "e", e)
        object.__setattr__(self, "p", len(e))

    @property
    def E(self) -> np.ndarray:
        """Road parameters as an array, shape (p, 2), rad/s."""
        return np.array(self.e, dtype=float)

    def alpha_star(self, e_true: Sequence[float]) -> np.ndarray:
        """Weights alpha* that reproduce the model with road parameter ``e_true`` exactly.

        The model is affine in e, so ``sum_i alpha_i f^(i) = f`` for every (x, d) iff
        ``sum_i alpha_i = 1`` and ``sum_i alpha_i e^(i) = e_true``. Among the solutions the
        minimum-norm one is returned (unique when the p = 3 road parameters are affinely
        independent, as in the paper).

        Parameters
        ----------
        e_true : sequence of float, length 2
            True road parameter (e1, e2), rad/s.

        Returns
        -------
        numpy.ndarray, shape (p,)
        """
        Aeq = np.vstack([np.ones(self.p), self.E.T])
        rhs = np.array([1.0, float(e_true[0]), float(e_true[1])])
        return np.linalg.lstsq(Aeq, rhs, rcond=None)[0]

    def batch(self, t: np.ndarray, X: np.ndarray, D: np.ndarray) -> np.ndarray:  # noqa: D102
        X = np.asarray(X, dtype=float).reshape(-1, 3)
        D = np.asarray(D, dtype=float).reshape(-1, 2)
        E = self.E
        u1 = 0.5 * self.r * (D[:, 0:1] + D[:, 1:2] + E[None, :, 0])          # (K, p)
        u2 = 0.5 * self.r / self.R * (D[:, 0:1] - D[:, 1:2] + E[None, :, 1])  # (K, p)
        out = np.empty((X.shape[0], self.p, 3))
        out[:, :, 0] = X[:, 0:1] + self.h * np.cos(X[:, 2:3]) * u1
        out[:, :, 1] = X[:, 1:2] + self.h * np.sin(X[:, 2:3]) * u1
        out[:, :, 2] = X[:, 2:3] - self.h * u2
        return out

    def flat(self, t: float, x: Sequence[float], d: Sequence[float]) -> list[float]:  # noqa: D102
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
    return UnicyclePredictors(h=h, r=r, R=R, e=tuple(tuple(map(float, ei)) for ei in e))
