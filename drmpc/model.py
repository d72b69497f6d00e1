"""The differential-drive model of the paper's Simulations section, written once in CasADi.

One plant step (h seconds) of predictor ``i`` is

    x1+ = x1 + h cos(x3) u1,   x2+ = x2 + h sin(x3) u1,   x3+ = x3 - h u2,
    u1 = r/2 (v_l + v_r + e1^(i)),   u2 = r/(2R) (v_l - v_r + e2^(i)),

and the learned model is ``f = sum_i alpha_i f^(i)`` (Assumption "predictor" of the paper).
The MPC period holds the wheel speeds for ``m = steps_per_period`` plant steps; the m-fold
composition ``F`` and its Jacobians are generated symbolically and evaluated along a whole plan
in one CasADi call.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from drmpc.errors import DimensionError
from robots.validation import integer, real


@dataclass(frozen=True)
class Linearization:
    """An LTV model along a nominal trajectory: ``x_{j+1} ~ A_j x_j + B_j d_j + c_j``.

    Attributes
    ----------
    x_nom : numpy.ndarray
        Nominal states ``x_0..x_N``, shape ``(N + 1, 3)``.
    d_nom : numpy.ndarray
        Nominal wheel speeds ``d_0..d_{N-1}`` (rad/s), shape ``(N, 2)``.
    A : numpy.ndarray
        State Jacobians of the period map, shape ``(N, 3, 3)`` (``A[j, :2, 2]`` in m/rad, the
        rest dimensionless).
    B : numpy.ndarray
        Input Jacobians of the period map, shape ``(N, 3, 2)``: rows 0-1 in m per rad/s,
        row 2 in rad per rad/s.
    c : numpy.ndarray
        Affine terms ``F(x_j, d_j) - A_j x_j - B_j d_j``, shape ``(N, 3)``.
    """

    x_nom: np.ndarray
    d_nom: np.ndarray
    A: np.ndarray
    B: np.ndarray
    c: np.ndarray


@dataclass(frozen=True)
class UnicycleModel:
    """Unicycle with wheel-speed inputs and learned predictor weights as parameters.

    Parameters
    ----------
    h : float
        Plant step (s); the paper uses 1e-3.
    r : float
        Wheel radius (m); the paper uses 0.15.
    R : float
        Distance between the wheels (m); the paper uses 0.4.
    e_list : tuple of tuple of float
        Road parameters ``e^(i) = (e1, e2)`` of the ``p`` predictors (rad/s).
    steps_per_period : int
        Number ``m`` of plant steps per MPC period (wheel speeds held).
    """

    h: float = 1e-3
    r: float = 0.15
    R: float = 0.4
    e_list: tuple[tuple[float, float], ...] = ((0.0, 0.0), (10.0, 0.0), (0.0, 10.0))
    steps_per_period: int = 50
    _fn: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        real(self.h, "h (s)", low=0.0, low_open=True)
        real(self.r, "r (m)", low=0.0, low_open=True)
        real(self.R, "R (m)", low=0.0, low_open=True)
        try:
            e = np.asarray(self.e_list, dtype=float)
        except (TypeError, ValueError):
            raise DimensionError(f"e_list must be numbers of shape (p, 2), got {self.e_list!r}"
                                 ) from None
        if e.ndim != 2 or e.shape[1] != 2 or e.shape[0] < 1:
            raise DimensionError(f"e_list must have shape (p, 2), got {e.shape}")
        if not np.all(np.isfinite(e)):
            raise DimensionError(f"e_list must be finite, got {self.e_list!r}")
        object.__setattr__(self, "steps_per_period",
                           integer(self.steps_per_period, "steps_per_period", low=1))
        object.__setattr__(self, "e_list", tuple((float(a), float(b)) for a, b in e))
        self._build()

    # ------------------------------------------------------------------ properties
    @property
    def p(self) -> int:
        """Number of predictors."""
        return len(self.e_list)

    @property
    def m(self) -> int:
        """Plant steps per MPC period."""
        return self.steps_per_period

    @property
    def dt(self) -> float:
        """MPC period ``m h`` (s)."""
        return self.steps_per_period * self.h

    # ------------------------------------------------------------------ symbolic model
    def _step_expr(self, x: ca.SX, d: ca.SX, alpha: ca.SX) -> ca.SX:
        """One plant step of ``sum_i alpha_i f^(i)`` as a CasADi expression.

        Collected once: ``sum_i alpha_i f^(i)(x, d) = (sum_i alpha_i) x + h (cos(x3) U1,
        sin(x3) U1, -U2)`` with ``U1 = sum_i alpha_i u1^(i)``, ``U2 = sum_i alpha_i u2^(i)``
        (the predictors differ only in ``e``), which is the same function with one cos/sin.
        """
        e = np.asarray(self.e_list)
        s_alpha = ca.sum1(alpha)
        e1 = ca.dot(alpha, ca.DM(e[:, 0]))
        e2 = ca.dot(alpha, ca.DM(e[:, 1]))
        U1 = self.r / 2.0 * (s_alpha * (d[0] + d[1]) + e1)
        U2 = self.r / (2.0 * self.R) * (s_alpha * (d[0] - d[1]) + e2)
        return ca.vertcat(
            s_alpha * x[0] + self.h * ca.cos(x[2]) * U1,
            s_alpha * x[1] + self.h * ca.sin(x[2]) * U1,
            s_alpha * x[2] - self.h * U2,
        )

    def _build(self) -> None:
        x = ca.SX.sym("x", 3)
        d = ca.SX.sym("d", 2)
        alpha = ca.SX.sym("alpha", self.p)
        step = ca.Function("step", [x, d, alpha], [self._step_expr(x, d, alpha)])
        xk = x
        for _ in range(self.steps_per_period):
            xk = step(xk, d, alpha)
        F = ca.Function("F", [x, d, alpha], [xk], ["x", "d", "alpha"], ["x_next"])
        outs = ca.cse([xk, ca.jacobian(xk, x), ca.jacobian(xk, d)])
        jac = ca.Function(
            "F_lin",
            [x, d, alpha],
            outs,
            ["x", "d", "alpha"],
            ["x_next", "A", "B"],
        )
        self._fn["step"] = step
        self._fn["F"] = F
        self._fn["F_lin"] = jac

    def _along(self, n: int) -> ca.Function:
        """Roll out ``F`` from ``x0`` over ``n`` held inputs and linearize at every stage."""
        key = ("along", n)
        if key not in self._fn:
            x0 = ca.MX.sym("x0", 3)
            D = ca.MX.sym("D", 2, n)
            alpha = ca.MX.sym("alpha", self.p)
            lin = self._fn["F_lin"]
            xs, As, Bs = [x0], [], []
            for j in range(n):
                xn, Aj, Bj = lin(xs[-1], D[:, j], alpha)
                xs.append(xn)
                As.append(Aj)
                Bs.append(Bj)
            self._fn[key] = ca.Function(
                "along", [x0, D, alpha], [ca.hcat(xs), ca.hcat(As), ca.hcat(Bs)]
            )
        return self._fn[key]

    # ------------------------------------------------------------------ numeric API
    @property
    def casadi_period_map(self) -> ca.Function:
        """CasADi function ``F(x (3,), d (2,), alpha (p,)) -> x_next (3,)`` of one MPC period."""
        return self._fn["F"]

    @property
    def casadi_step(self) -> ca.Function:
        """CasADi function of one plant step ``(x, d, alpha) -> x_next``."""
        return self._fn["step"]

    def _check_alpha(self, alpha: np.ndarray) -> np.ndarray:
        a = np.asarray(alpha, dtype=float).reshape(-1)
        if a.shape != (self.p,):
            raise DimensionError(f"alpha must have shape ({self.p},), got {np.shape(alpha)}")
        return a

    def step(self, x: np.ndarray, d: np.ndarray, alpha: np.ndarray) -> np.ndarray:
        """One plant step of the learned model (no noise).

        Parameters
        ----------
        x : numpy.ndarray
            State ``(p_x, p_y, theta)`` (m, m, rad), shape ``(3,)``.
        d : numpy.ndarray
            Wheel speeds ``(v_l, v_r)`` (rad/s), shape ``(2,)``.
        alpha : numpy.ndarray
            Predictor weights, shape ``(p,)``.

        Returns
        -------
        numpy.ndarray
            Next state, shape ``(3,)``.
        """
        return np.asarray(self._fn["step"](x, d, self._check_alpha(alpha))).reshape(3)

    def period_map(self, x: np.ndarray, d: np.ndarray, alpha: np.ndarray) -> np.ndarray:
        """State after one MPC period (``m`` plant steps with ``d`` held), shape ``(3,)``."""
        return np.asarray(self._fn["F"](x, d, self._check_alpha(alpha))).reshape(3)

    def jacobians(
        self, x: np.ndarray, d: np.ndarray, alpha: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Period map and its Jacobians at one point.

        Returns
        -------
        x_next : numpy.ndarray
            ``F(x, d)``, shape ``(3,)``.
        A : numpy.ndarray
            ``dF/dx``, shape ``(3, 3)``.
        B : numpy.ndarray
            ``dF/dd``, shape ``(3, 2)``.
        """
        xn, A, B = self._fn["F_lin"](x, d, self._check_alpha(alpha))
        return np.asarray(xn).reshape(3), np.asarray(A), np.asarray(B)

    def rollout(self, x0: np.ndarray, d_plan: np.ndarray, alpha: np.ndarray) -> np.ndarray:
        """States under a sequence of period inputs.

        Parameters
        ----------
        x0 : numpy.ndarray
            Initial state, shape ``(3,)``.
        d_plan : numpy.ndarray
            Wheel speeds of each period (rad/s), shape ``(N, 2)``.
        alpha : numpy.ndarray
            Predictor weights, shape ``(p,)``.

        Returns
        -------
        numpy.ndarray
            States ``x_0..x_N``, shape ``(N + 1, 3)``.
        """
        return self.linearize(x0, d_plan, alpha).x_nom

    def linearize(self, x0: np.ndarray, d_nom: np.ndarray, alpha: np.ndarray) -> Linearization:
        """Roll out the nominal inputs from ``x0`` and linearize the period map along them.

        Parameters
        ----------
        x0 : numpy.ndarray
            Measured state, shape ``(3,)``.
        d_nom : numpy.ndarray
            Nominal wheel speeds (rad/s), shape ``(N, 2)``.
        alpha : numpy.ndarray
            Predictor weights, shape ``(p,)``.

        Returns
        -------
        Linearization
            The LTV model; ``x_nom`` is dynamically consistent, so ``c_j`` is exact there.
        """
        d_nom = np.asarray(d_nom, dtype=float)
        if d_nom.ndim != 2 or d_nom.shape[1] != 2:
            raise DimensionError(f"d_nom must have shape (N, 2), got {d_nom.shape}")
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (3,):
            raise DimensionError(f"x0 must have shape (3,), got {x0.shape}")
        n = d_nom.shape[0]
        X, A, B = self._along(n)(x0, d_nom.T, self._check_alpha(alpha))
        X = np.asarray(X).T  # (N+1, 3)
        A = np.asarray(A).reshape(3, n, 3).transpose(1, 0, 2)
        B = np.asarray(B).reshape(3, n, 2).transpose(1, 0, 2)
        c = (X[1:] - np.matmul(A, X[:-1, :, None])[..., 0]
             - np.matmul(B, d_nom[:, :, None])[..., 0])
        return Linearization(x_nom=X, d_nom=d_nom.copy(), A=A, B=B, c=c)
