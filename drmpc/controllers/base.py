"""The shared solve loop of the sequential convex controllers."""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from drmpc.ambiguity import AmbiguityLike
from drmpc.config import MPCConfig
from drmpc.errors import ConfigurationError, DimensionError
from drmpc.fallback import brake_plan, shift_plan
from drmpc.geometry import HalfSpace, Obstacle, edge_constraints, linearize_obstacles
from drmpc.ltv_problem import CvxpyLTVProblem, RawSolve, StepData
from drmpc.model import Linearization, UnicycleModel
from drmpc.reference import Goal, reference_headings, reference_positions
from drmpc.solution import MPCSolution


def as_vector(value: object, size: int, name: str) -> np.ndarray:
    """Validate a finite float vector of a given length (raise :class:`DimensionError`)."""
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (size,):
        raise DimensionError(f"{name} must have shape ({size},), got {np.shape(value)}")
    if not np.all(np.isfinite(arr)):
        raise DimensionError(f"{name} must be finite, got {arr}")
    return arr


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
            Never raises on solver failure: the status says what happened.
        """
        t_start = time.perf_counter()
        cfg = self.cfg
        x0 = as_vector(x0, 3, "x0")
        alpha = as_vector(alpha, self.model.p, "alpha")
        if reference is None:
            raise ConfigurationError("solve needs a reference: a Goal, a (2,) goal or a path")
        if d_prev is None:
            d_prev = np.zeros(2) if self._prev_plan_d is None else self._prev_plan_d[0]
        d_prev = np.clip(as_vector(d_prev, 2, "d_prev"), cfg.vmin, cfg.v_max)
        alpha = self._model_alpha(alpha)
        if self._prev_plan_d is None:
            d_nom = np.tile(d_prev, (cfg.horizon, 1))
        else:
            d_nom = shift_plan(self._prev_plan_d)
        lin = self.model.linearize(x0, d_nom, alpha)
        ref = reference_positions(reference, x0, cfg.horizon, self.model.dt, cfg.cruise_speed)
        normals, offsets = self.constraint_geometry(lin.x_nom[1:, :2])
        tau = self._tightening(lin, normals, ambiguity)
        data = StepData(x0=x0, lin=lin, reference=ref, heading=reference_headings(ref, x0),
                        d_prev=d_prev, normals=normals,
                        offsets=offsets, tightening=tau)
        if np.all(np.isfinite(tau)):
            raw = self._solve_backend(data, ambiguity)
        else:  # e.g. an infinite radius or NaN atoms from the learner: do not feed the solver
            raw = RawSolve(False, "failed", "non-finite tightening (check the ambiguity set)",
                           None, None, None, np.nan, np.nan, -1)
        return self._finish(raw, data, alpha, t_start)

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
            plan_x = self.model.rollout(data.x0, plan_d, alpha)
            message = f"solver returned {raw.solver_status!r}"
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
