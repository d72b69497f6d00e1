"""The shared solve loop of the sequential convex controllers."""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from drmpc.ambiguity import AmbiguityLike
from drmpc.config import MPCConfig
from drmpc.errors import ConfigurationError
from drmpc.fallback import brake_plan, shift_plan
from drmpc.geometry import HalfSpace, Obstacle, edge_constraints, linearize_obstacles
from drmpc.ltv_problem import CvxpyLTVProblem, RawSolve, StepData
from drmpc.model import Linearization, UnicycleModel
from drmpc.reference import Goal, reference_headings, reference_positions
from drmpc.solution import MPCSolution
from robots.validation import finite_array


def as_vector(value: object, size: int, name: str) -> np.ndarray:
    """Validate a finite float vector of a given length (raise :class:`DimensionError`)."""
    return finite_array(value, (size,), name)


def _is_finite(lin: Linearization) -> bool:
    """Whether the roll-out and every Jacobian of a linearization are finite."""
    return bool(np.isfinite(lin.x_nom).all() and np.isfinite(lin.A).all()
                and np.isfinite(lin.B).all() and np.isfinite(lin.c).all())


def _not_solved(reason: str) -> RawSolve:
    """Return the result of a step on which the solver is not called (``reason`` says why)."""
    return RawSolve(False, "not_called", reason, None, None, None, np.nan, np.nan, -1)


class BaseMPC:
    """Common machinery: geometry, reference, warm start, fallback, result assembly.

    Parameters
    ----------
    model : UnicycleModel
        The parameterized model (the learned weights are passed to ``solve``).
    cfg : MPCConfig
        Controller settings.
    obstacles : sequence of Obstacle
        Static circular obstacles.
    edges : sequence of HalfSpace
        Road edges ``normal . p <= offset``.
    """

    def __init__(
        self,
        model: UnicycleModel,
        cfg: MPCConfig,
        obstacles: Sequence[Obstacle] = (),
        edges: Sequence[HalfSpace] = (),
    ) -> None:
        if not isinstance(model, UnicycleModel):
            raise ConfigurationError(f"model must be a UnicycleModel, got {type(model).__name__}")
        if not isinstance(cfg, MPCConfig):
            raise ConfigurationError(f"cfg must be an MPCConfig, got {type(cfg).__name__}")
        self.model = model
        self.cfg = cfg
        self.obstacles = tuple(obstacles)
        self.edges = tuple(edges)
        for o in self.obstacles:
            if not isinstance(o, Obstacle):
                raise ConfigurationError(f"obstacles must be Obstacle, got {type(o).__name__}")
        for e in self.edges:
            if not isinstance(e, HalfSpace):
                raise ConfigurationError(f"edges must be HalfSpace, got {type(e).__name__}")
        self.K = len(self.obstacles) + len(self.edges)
        # the road edges do not move: their stage constraints are computed once
        self._edge_normals, self._edge_offsets = edge_constraints(
            self.edges, cfg.body_radius, cfg.horizon)
        self._prev_plan_d: np.ndarray | None = None
        self._n_shifts = 0

    # ------------------------------------------------------------------ public
    def reset(self) -> None:
        """Forget the previous plan (the next call linearizes around ``d_prev`` held)."""
        self._prev_plan_d = None
        self._n_shifts = 0

    def constraint_geometry(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Half-spaces of every stage: obstacles linearized at ``positions``, then edges.

        Parameters
        ----------
        positions : numpy.ndarray
            Linearization points of stages 1..N (m), shape ``(N, 2)``.

        Returns
        -------
        normals : numpy.ndarray
            Shape ``(N, K, 2)``.
        offsets : numpy.ndarray
            Shape ``(N, K)`` (m), body radius included, no tightening.
        """
        n_o, b_o = linearize_obstacles(positions, self.obstacles, self.cfg.body_radius)
        if positions.shape[0] == self.cfg.horizon:
            n_e, b_e = self._edge_normals, self._edge_offsets
        else:
            n_e, b_e = edge_constraints(self.edges, self.cfg.body_radius, positions.shape[0])
        return np.concatenate([n_o, n_e], axis=1), np.concatenate([b_o, b_e], axis=1)

    def solve(
        self,
        x0: np.ndarray,
        alpha: np.ndarray,
        ambiguity: AmbiguityLike | None = None,
        reference: Goal | np.ndarray | None = None,
        d_prev: np.ndarray | None = None,
    ) -> MPCSolution:
        """Plan from the measured state and return the input to apply now.

        Parameters
        ----------
        x0 : numpy.ndarray
            Measured state ``(p_x, p_y, theta)`` now, shape ``(3,)``.
        alpha : numpy.ndarray
            Learned predictor weights, shape ``(p,)``.
        ambiguity : AmbiguityLike or None
            One-step ambiguity set (atoms ``(T, 3)``, center ``(3,)``, radius in m); ignored by
            :class:`~drmpc.NominalMPC`; ``None`` means a single zero atom and radius 0.
        reference : Goal or numpy.ndarray
            A goal (``Goal`` or ``(2,)``) or a path ``(N + 1, 2)`` (m).
        d_prev : numpy.ndarray or None
            Wheel speeds applied in the last period (rad/s), shape ``(2,)``; ``None`` uses the
            first input of the previous solution, or zeros. Values outside the speed bounds
            are clipped to them (so the rate limits stay satisfiable).

        Returns
        -------
        MPCSolution
            Never raises on solver failure, on a non-finite ambiguity set or on a non-finite
            linearization: the status says what happened (``fallback_*``) and ``message`` why.

        Raises
        ------
        DimensionError
            If ``x0``, ``alpha``, ``d_prev`` or the reference has the wrong shape or a
            non-finite entry, or ``ambiguity`` lacks ``atoms``/``center``/``radius`` or has
            atoms of the wrong shape.
        ConfigurationError
            If ``reference`` is missing or the ambiguity radius is negative.
        """
        t_start = time.perf_counter()
        x0, alpha, d_prev, lin, ref = self._prepare(x0, alpha, reference, d_prev)
        lin_ok = _is_finite(lin)
        # a non-finite roll-out (e.g. absurd weights) gives no usable linearization points:
        # the geometry is then taken at the current position and no solver is called
        positions = lin.x_nom[1:, :2] if lin_ok else np.tile(x0[:2], (self.cfg.horizon, 1))
        normals, offsets = self.constraint_geometry(positions)
        tau = (self._tightening(lin, normals, ambiguity) if lin_ok
               else np.zeros(normals.shape[:2]))
        data = StepData(x0=x0, lin=lin, reference=ref, heading=reference_headings(ref, x0),
                        d_prev=d_prev, normals=normals,
                        offsets=offsets, tightening=tau)
        if not lin_ok:
            raw = _not_solved("non-finite linearization (check alpha and x0)")
        elif not np.all(np.isfinite(tau)):
            # e.g. an infinite radius or NaN atoms from the learner: do not feed the solver
            raw = _not_solved("non-finite tightening (check the ambiguity set)")
        else:
            raw = self._solve_backend(data, ambiguity)
        return self._finish(raw, data, alpha, t_start)

    def _prepare(self, x0: object, alpha: object, reference: object, d_prev: object
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, Linearization, np.ndarray]:
        """Validate the arguments of ``solve`` and linearize around the nominal plan.

        Returns
        -------
        x0 : numpy.ndarray
            Shape ``(3,)``.
        alpha : numpy.ndarray
            Weights of the model used, shape ``(p,)`` (``fixed_alpha`` if the controller has
            one).
        d_prev : numpy.ndarray
            Wheel speeds of the last period, clipped to the bounds (rad/s), shape ``(2,)``.
        lin : Linearization
            Along the previous plan shifted by one period, or ``d_prev`` held.
        ref : numpy.ndarray
            Reference positions of stages 1..N (m), shape ``(N, 2)``.
        """
        cfg = self.cfg
        x0 = as_vector(x0, 3, "x0")
        alpha = as_vector(alpha, self.model.p, "alpha")
        if reference is None:
            raise ConfigurationError("solve needs a reference: a Goal, a (2,) goal or a path")
        ref = reference_positions(reference, x0, cfg.horizon, self.model.dt, cfg.cruise_speed)
        if d_prev is None:
            d_prev = np.zeros(2) if self._prev_plan_d is None else self._prev_plan_d[0]
        d_prev = np.clip(as_vector(d_prev, 2, "d_prev"), cfg.vmin, cfg.v_max)
        alpha = self._model_alpha(alpha)
        if self._prev_plan_d is None:
            d_nom = np.tile(d_prev, (cfg.horizon, 1))
        else:
            d_nom = shift_plan(self._prev_plan_d)
        with np.errstate(over="ignore", invalid="ignore"):
            lin = self.model.linearize(x0, d_nom, alpha)
        return x0, alpha, d_prev, lin, ref

    # ------------------------------------------------------------------ hooks
    def _model_alpha(self, alpha: np.ndarray) -> np.ndarray:
        return alpha

    def _tightening(
        self, lin: Linearization, normals: np.ndarray, ambiguity: AmbiguityLike | None
    ) -> np.ndarray:
        raise NotImplementedError

    def _solve_backend(self, data: StepData, ambiguity: AmbiguityLike | None) -> RawSolve:
        raise NotImplementedError

    # ------------------------------------------------------------------ result
    def _finish(self, raw: RawSolve, data: StepData, alpha: np.ndarray,
                t_start: float) -> MPCSolution:
        cfg = self.cfg
        if raw.ok:
            max_slack = float(raw.slack.max()) if raw.slack.size else 0.0
            status = "soft" if max_slack > cfg.slack_tol else raw.status
            plan_x, plan_d = raw.X, raw.D
            fallback, message, cost = None, "", raw.cost
            self._n_shifts = 0
        else:
            max_slack, cost = np.nan, np.nan
            if self._prev_plan_d is not None and self._n_shifts < cfg.horizon - 1:
                plan_d = shift_plan(self._prev_plan_d)
                status, fallback = "fallback_shift", "shift"
                self._n_shifts += 1
            else:
                plan_d = brake_plan(data.d_prev, cfg.dv_max, cfg.horizon)
                status, fallback = "fallback_brake", "brake"
            with np.errstate(over="ignore", invalid="ignore"):
                plan_x = self.model.rollout(data.x0, plan_d, alpha)
            message = (f"solver not called: {raw.solver_status}" if raw.status == "not_called"
                       else f"solver returned {raw.solver_status!r}")
        self._prev_plan_d = np.array(plan_d)
        return MPCSolution(
            status=status,
            d=np.array(plan_d[0]),
            plan_x=np.array(plan_x),
            plan_d=np.array(plan_d),
            cost=float(cost),
            solve_time=float(raw.solve_time),
            iterations=int(raw.iterations),
            wall_time=time.perf_counter() - t_start,
            max_slack=max_slack,
            fallback=fallback,
            tightening=np.array(data.tightening),
            stage1_normals=np.array(data.normals[0]),
            stage1_offsets=np.array(data.offsets[0] - data.tightening[0]),
            solver_status=raw.solver_status,
            message=message,
        )


class ConvexMPC(BaseMPC):
    """Sequential convex MPC whose stage constraints are tightened half-spaces.

    Subclasses only decide the tightening; the problem (cvxpy or direct Clarabel) is shared.
    """

    def __init__(
        self,
        model: UnicycleModel,
        cfg: MPCConfig,
        obstacles: Sequence[Obstacle] = (),
        edges: Sequence[HalfSpace] = (),
    ) -> None:
        super().__init__(model, cfg, obstacles, edges)
        if cfg.backend == "clarabel":
            from drmpc.clarabel_direct import ClarabelDirectQP

            self._backend = ClarabelDirectQP(cfg, self.K)
        else:
            self._backend = CvxpyLTVProblem(cfg, self.K)

    def _solve_backend(self, data: StepData, ambiguity: AmbiguityLike | None) -> RawSolve:
        return self._backend.solve(data)
