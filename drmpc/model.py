"""The learned model ``sum_i alpha_i f^(i)`` of a robot and its MPC period map, in CasADi.

Predictor ``i`` is the robot's plant step with road parameter ``e^(i)``,
``f^(i)(x, d) = f(x, d, e^(i))`` (Assumption "predictor" of the paper), and the learned
model is ``f_alpha = sum_i alpha_i f^(i)``. The MPC period holds the input for
``steps_per_period`` plant steps; its period map ``F(x, d; alpha)`` is

* the robot's exact closed form (:class:`robots.model.HeldInputMap`) evaluated at
  ``e = sum_i alpha_i e^(i)`` when ``sum_i alpha_i = 1`` (the default learner mode): the robot
  is affine in ``e``, so ``f_alpha`` is then the robot itself with that road parameter;
* the ``steps_per_period``-fold composition of ``f_alpha`` otherwise (paper mode), or when
  the robot has no closed form.

Both are generated from the robot's one definition (:mod:`robots`), with their Jacobians, and
evaluated along a whole plan in one CasADi call.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import casadi as ca
import numpy as np

from drmpc.errors import ConfigurationError, ShapeError
from robots.model import HeldInputMap, RobotModel
from robots.namespace import casadi_namespace
from robots.unicycle import Unicycle
from robots.validation import finite_array, integer

__all__ = ["Linearization", "ParametricModel", "UnicycleModel", "SUM_ALPHA_TOL"]

#: ``|sum(alpha) - 1|`` up to which the closed-form period map is used. The map of the
#: mixture then differs from the composed one by at most about
#: ``steps_per_period * |sum(alpha) - 1| * |x|`` (1e-10 m at 50 steps and 2 m).
SUM_ALPHA_TOL = 1e-12


@dataclass(frozen=True)
class Linearization:
    """An LTV model along a nominal trajectory: ``x_{j+1} ~ A_j x_j + B_j d_j + c_j``.

    Attributes
    ----------
    x_nom : numpy.ndarray
        Nominal states ``x_0..x_N``, shape ``(N + 1, n)``.
    d_nom : numpy.ndarray
        Nominal inputs ``d_0..d_{N-1}``, shape ``(N, n_input)``.
    A : numpy.ndarray
        State Jacobians of the period map, shape ``(N, n, n)``.
    B : numpy.ndarray
        Input Jacobians of the period map, shape ``(N, n, n_input)``.
    c : numpy.ndarray
        Affine terms ``F(x_j, d_j) - A_j x_j - B_j d_j``, shape ``(N, n)``.
    G : numpy.ndarray or None
        Sensitivities ``dF/dalpha`` of the period map to the weights at ``(x_j, d_j)``,
        shape ``(N, n, p)`` (the model-error term of the risk layer, :mod:`drmpc.risk`);
        ``None`` for a linearization built without them.
    """

    x_nom: np.ndarray
    d_nom: np.ndarray
    A: np.ndarray
    B: np.ndarray
    c: np.ndarray
    G: np.ndarray | None = None

    def is_finite(self) -> bool:
        """Whether the roll-out and every Jacobian are finite."""
        return bool(np.isfinite(self.x_nom).all() and np.isfinite(self.A).all()
                    and np.isfinite(self.B).all() and np.isfinite(self.c).all())


class ParametricModel:
    """A robot's learned model with the predictor weights ``alpha`` as parameters.

    Parameters
    ----------
    robot : robots.RobotModel
        The physical model (one plant step ``f(x, d, e)``).
    e_list : sequence of sequence of float
        Road parameters ``e^(i)`` of the ``p`` predictors, shape ``(p, robot.n_road)``.
    steps_per_period : int
        Plant steps per MPC period (input held).

    Raises
    ------
    ConfigurationError
        If ``robot`` is not a :class:`robots.RobotModel` or ``steps_per_period < 1``.
    ShapeError
        If ``e_list`` is not a finite ``(p, n_road)`` array with ``p >= 1``.
    """

    def __init__(self, robot: RobotModel, e_list: object, steps_per_period: int = 50) -> None:
        if not isinstance(robot, RobotModel):
            raise ConfigurationError(
                f"robot must satisfy robots.RobotModel, got {type(robot).__name__}")
        self.robot = robot
        try:
            e = np.asarray(e_list, dtype=float)
        except (TypeError, ValueError):
            raise ShapeError(f"e_list must be numbers of shape (p, {robot.n_road}), got "
                             f"{e_list!r}") from None
        if e.ndim != 2 or e.shape[1] != robot.n_road or e.shape[0] < 1:
            raise ShapeError(f"e_list must have shape (p, {robot.n_road}), p >= 1, got "
                             f"{e.shape}")
        finite_array(e, e.shape, "e_list")
        self.E = e
        self.E.setflags(write=False)
        self.e_list = tuple(tuple(float(v) for v in row) for row in e)
        self.steps_per_period = integer(steps_per_period, "steps_per_period", low=1)
        # (a runtime Protocol check costs ~90 us: done once)
        self._held_input_map: HeldInputMap | None = (
            robot if isinstance(robot, HeldInputMap) else None)
        self._has_closed_form = self._held_input_map is not None
        self._fn: dict = {}
        self._build()

    # ------------------------------------------------------------------ properties
    @property
    def p(self) -> int:
        """Number of predictors."""
        return self.E.shape[0]

    @property
    def n(self) -> int:
        """State dimension."""
        return self.robot.n

    @property
    def n_input(self) -> int:
        """Input dimension."""
        return self.robot.n_input

    @property
    def h(self) -> float:
        """Plant step (s)."""
        return self.robot.h

    @property
    def dt(self) -> float:
        """MPC period ``steps_per_period * h`` (s)."""
        return self.steps_per_period * self.robot.h

    @property
    def position_components(self) -> tuple[int, int]:
        """State components of the position that the stage constraints act on."""
        # two by the RobotModel contract (robots.model); BaseMPC refuses any other count
        return cast("tuple[int, int]", tuple(self.robot.position_components))

    @property
    def heading_component(self) -> int | None:
        """State component the heading reference tracks (``None``: no heading term)."""
        return self.robot.heading_component

    @property
    def has_closed_form(self) -> bool:
        """Whether the robot provides an exact held-input map (used when sum(alpha) = 1)."""
        return self._has_closed_form

    def uses_closed_form(self, alpha: np.ndarray) -> bool:
        """Whether the period map at these weights is the closed form (else the composition)."""
        return self._has_closed_form and abs(float(np.sum(alpha)) - 1.0) <= SUM_ALPHA_TOL

    # ------------------------------------------------------------------ symbolic model
    def mixture_step_expr(self, x: ca.SX, d: ca.SX, alpha: ca.SX) -> ca.SX:
        """Return one plant step of ``sum_i alpha_i f^(i)`` as a CasADi expression ``(n, 1)``."""
        ns = casadi_namespace()
        # p >= 1 terms, so the sum (0 + an SX) is an SX
        return cast(ca.SX, sum(alpha[i] * self.robot.step(x, d, ca.DM(self.E[i]), ns)
                               for i in range(self.p)))

    def period_map_expr(self, x: ca.SX, d: ca.SX, alpha: ca.SX, closed_form: bool) -> ca.SX:
        """Return the period map as a CasADi expression ``(n, 1)``.

        Parameters
        ----------
        x, d, alpha : casadi.SX or casadi.MX
            State ``(n,)``, input ``(n_input,)`` and weights ``(p,)``.
        closed_form : bool
            The robot's exact held-input map at ``e = E^T alpha`` (valid when
            ``sum(alpha) = 1``) rather than the composition of ``steps_per_period`` steps.
        """
        if closed_form:
            held = self._held_input_map
            if held is None:
                raise ConfigurationError(
                    f"{type(self.robot).__name__} has no closed-form held-input map")
            e_bar = ca.mtimes(ca.DM(self.E.T), alpha)
            return held.held_input_map(x, d, e_bar, self.steps_per_period,
                                             casadi_namespace())
        step = self._fn["step"]
        xk = x
        for _ in range(self.steps_per_period):
            xk = step(xk, d, alpha)
        return xk

    def _build(self) -> None:
        n, nu, p = self.n, self.n_input, self.p
        x, d, alpha = ca.SX.sym("x", n), ca.SX.sym("d", nu), ca.SX.sym("alpha", p)
        self._fn["step"] = ca.Function(
            "step", [x, d, alpha], [ca.cse(self.mixture_step_expr(x, d, alpha))])
        if self.has_closed_form:  # the default learner's map; the composition on first use
            self._build_map(True)

    def _build_map(self, closed: bool) -> None:
        """Build ``F`` and ``F_lin`` of one period map.

        The composed one costs about 80 ms of CPU (mostly the common-subexpression pass over
        its 50 steps): it is built only when a caller needs it, e.g. for paper mode's weights
        that do not sum to one.
        """
        n, nu, p = self.n, self.n_input, self.p
        x, d, alpha = ca.SX.sym("x", n), ca.SX.sym("d", nu), ca.SX.sym("alpha", p)
        xk = self.period_map_expr(x, d, alpha, closed)
        names = (["x", "d", "alpha"], ["x_next"])
        self._fn["F", closed] = ca.Function("F", [x, d, alpha], [xk], *names)
        outs = ca.cse([xk, ca.jacobian(xk, x), ca.jacobian(xk, d), ca.jacobian(xk, alpha)])
        self._fn["F_lin", closed] = ca.Function(
            "F_lin", [x, d, alpha], outs, ["x", "d", "alpha"], ["x_next", "A", "B", "G"])

    def _map(self, kind: str, closed: bool) -> ca.Function:
        """``F`` or ``F_lin`` of the closed-form or the composed period map (built once)."""
        key = (kind, bool(closed))
        fn = self._fn.get(key)
        if fn is None:
            self._build_map(bool(closed))
            fn = self._fn[key]
        return fn

    def _along(self, n_stages: int, closed: bool) -> ca.Function:
        """Roll out ``F`` from ``x0`` over ``n_stages`` held inputs, linearized at each stage.

        One input, ``z = (x0, d_0, ..., d_{N-1}, alpha)``, and one output,
        ``(n, N + 1 + N n + N n_input + N p)``, of an SX function (the MX graph of the
        stages expanded): converting one argument and one result between numpy and CasADi
        is most of the cost of a call (43 us a call instead of 72 us for N = 10; the same
        values, the same operations).
        """
        key = ("along", n_stages, closed)
        if key not in self._fn:
            n, nu = self.n, self.n_input
            z = ca.MX.sym("z", n + nu * n_stages + self.p)
            x0, alpha = z[:n], z[n + nu * n_stages:]
            lin = self._map("F_lin", closed)
            xs, As, Bs, Gs = [x0], [], [], []
            for j in range(n_stages):
                xn, Aj, Bj, Gj = lin(xs[-1], z[n + nu * j:n + nu * (j + 1)], alpha)
                xs.append(xn)
                As.append(Aj)
                Bs.append(Bj)
                Gs.append(Gj)
            # one output: converting one DM to numpy costs a quarter of converting four
            self._fn[key] = ca.Function("along", [z], [ca.hcat(xs + As + Bs + Gs)]).expand()
        return self._fn[key]

    # ------------------------------------------------------------------ numeric API
    def casadi_period_map(self, closed_form: bool = False) -> ca.Function:
        """CasADi function ``F(x (n,), d (n_input,), alpha (p,)) -> x_next (n,)``.

        ``closed_form=True`` is valid only for weights with ``sum(alpha) = 1``.
        """
        return self._map("F", bool(closed_form))

    @property
    def casadi_step(self) -> ca.Function:
        """CasADi function of one plant step ``(x, d, alpha) -> x_next``."""
        return self._fn["step"]

    def check_alpha(self, alpha: object) -> np.ndarray:
        """Return ``alpha`` as a float array of shape ``(p,)`` (raise :class:`ShapeError`)."""
        given = np.asarray(alpha, dtype=float)
        a = given.reshape(-1)
        if a.shape != (self.p,):
            raise ShapeError(f"alpha must have shape ({self.p},), got {given.shape}")
        return a

    def step(self, x: np.ndarray, d: np.ndarray, alpha: np.ndarray) -> np.ndarray:
        """One plant step of the learned model (no noise).

        Parameters
        ----------
        x : numpy.ndarray
            State, shape ``(n,)``.
        d : numpy.ndarray
            Input, shape ``(n_input,)``.
        alpha : numpy.ndarray
            Predictor weights, shape ``(p,)``.

        Returns
        -------
        numpy.ndarray
            Next state, shape ``(n,)``.
        """
        return np.asarray(self._fn["step"](x, d, self.check_alpha(alpha))).reshape(self.n)

    def period_map(self, x: np.ndarray, d: np.ndarray, alpha: np.ndarray) -> np.ndarray:
        """State after one MPC period (input held), shape ``(n,)``."""
        a = self.check_alpha(alpha)
        return np.asarray(self._map("F", self.uses_closed_form(a))(x, d, a)).reshape(self.n)

    def jacobians(
        self, x: np.ndarray, d: np.ndarray, alpha: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Period map and its Jacobians at one point.

        Returns
        -------
        x_next : numpy.ndarray
            ``F(x, d)``, shape ``(n,)``.
        A : numpy.ndarray
            ``dF/dx``, shape ``(n, n)``.
        B : numpy.ndarray
            ``dF/dd``, shape ``(n, n_input)``.
        """
        a = self.check_alpha(alpha)
        xn, A, B, _ = self._map("F_lin", self.uses_closed_form(a))(x, d, a)
        return np.asarray(xn).reshape(self.n), np.asarray(A), np.asarray(B)

    def rollout(self, x0: np.ndarray, d_plan: np.ndarray, alpha: np.ndarray) -> np.ndarray:
        """States under a sequence of period inputs.

        Parameters
        ----------
        x0 : numpy.ndarray
            Initial state, shape ``(n,)``.
        d_plan : numpy.ndarray
            Input of each period, shape ``(N, n_input)``.
        alpha : numpy.ndarray
            Predictor weights, shape ``(p,)``.

        Returns
        -------
        numpy.ndarray
            States ``x_0..x_N``, shape ``(N + 1, n)``.
        """
        return self.linearize(x0, d_plan, alpha).x_nom

    def linearize(self, x0: np.ndarray, d_nom: np.ndarray, alpha: np.ndarray) -> Linearization:
        """Roll out the nominal inputs from ``x0`` and linearize the period map along them.

        Parameters
        ----------
        x0 : numpy.ndarray
            Measured state, shape ``(n,)``.
        d_nom : numpy.ndarray
            Nominal inputs, shape ``(N, n_input)``.
        alpha : numpy.ndarray
            Predictor weights, shape ``(p,)``.

        Returns
        -------
        Linearization
            The LTV model; ``x_nom`` is dynamically consistent, so ``c_j`` is exact there.
            Its ``G`` holds ``dF/dalpha`` at each stage (same CasADi call).
        """
        n, nu = self.n, self.n_input
        d_nom = np.asarray(d_nom, dtype=float)
        if d_nom.ndim != 2 or d_nom.shape[1] != nu:
            raise ShapeError(f"d_nom must have shape (N, {nu}), got {d_nom.shape}")
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (n,):
            raise ShapeError(f"x0 must have shape ({n},), got {x0.shape}")
        a = self.check_alpha(alpha)
        N = d_nom.shape[0]
        z = np.concatenate((x0, d_nom.reshape(-1), a))
        out = self._along(N, self.uses_closed_form(a))(z).full()
        p = self.p
        i1, i2, i3 = N + 1, N + 1 + N * n, N + 1 + N * (n + nu)
        X = out[:, :i1].T  # (N+1, n)
        A = out[:, i1:i2].reshape(n, N, n).transpose(1, 0, 2)
        B = out[:, i2:i3].reshape(n, N, nu).transpose(1, 0, 2)
        G = out[:, i3:].reshape(n, N, p).transpose(1, 0, 2)
        c = (X[1:] - np.matmul(A, X[:-1, :, None])[..., 0]
             - np.matmul(B, d_nom[:, :, None])[..., 0])
        return Linearization(x_nom=X, d_nom=d_nom.copy(), A=A, B=B, c=c, G=G)


class UnicycleModel(ParametricModel):
    """The paper's unicycle (:class:`robots.Unicycle`) with learned predictor weights.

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
        Plant steps per MPC period (wheel speeds held).
    """

    robot: Unicycle

    def __init__(self, h: float = 1e-3, r: float = 0.15, R: float = 0.4,
                 e_list: object = ((0.0, 0.0), (10.0, 0.0), (0.0, 10.0)),
                 steps_per_period: int = 50) -> None:
        super().__init__(Unicycle(h=h, r=r, R=R), e_list, steps_per_period)

    @property
    def r(self) -> float:
        """Wheel radius (m)."""
        return self.robot.r

    @property
    def R(self) -> float:
        """Distance between the wheels (m)."""
        return self.robot.R

    def __repr__(self) -> str:
        return (f"UnicycleModel(h={self.h}, r={self.r}, R={self.R}, e_list={self.e_list}, "
                f"steps_per_period={self.steps_per_period})")
