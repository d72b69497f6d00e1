"""The one solve loop of every controller, and its hooks.

:meth:`BaseMPC.solve` is a template method: validate the arguments and linearize around the
nominal plan (:meth:`BaseMPC._prepare`), build the stage constraints and their tightening
(:meth:`BaseMPC._step_data`), hand one :class:`~drmpc.backend.StepData` to the backend and
turn its :class:`~drmpc.backend.RawSolve` into an :class:`~drmpc.MPCSolution`, or into a
fallback plan (:meth:`BaseMPC._finish`). Subclasses fill in hooks only:

* ``_make_backend()``: the solver backend, built once;
* ``_read_ambiguity(ambiguity)``: validate the ambiguity set (default: ignored);
* ``_tightening(lin, normals, ambiguity)``: the margins (:class:`~drmpc.backend.Tightening`);
* ``_solve_backend(data)``: which backend solves this data (default: the one built);
* ``_model_alpha(alpha)``: the weights of the model (e.g. fixed ones);
* ``_stage1_constraints(raw, data)``: the stage-1 half-spaces reported to the caller;
* ``_iterate(step, raw, data)``: further convex solves around the new plan
  (``MPCConfig.scp_iterations``; :class:`~drmpc.NonlinearMPC` does not iterate).

A guide path (``solve(..., guide=path)``, e.g. a planner's) changes only the obstacles'
half-spaces: they keep to the side of each obstacle the path takes
(:meth:`BaseMPC.constraint_geometry`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from drmpc import backends
from drmpc.ambiguity import AmbiguityLike
from drmpc.backend import Backend, RawSolve, StepData, Tightening
from drmpc.concurrency import exclusive
from drmpc.config import MPCConfig
from drmpc.cost import MPCCost
from drmpc.errors import ConfigurationError
from drmpc.fallback import brake_plan, rate_limited, shift_plan
from drmpc.geometry import HalfSpace, Obstacle, edge_constraints, linearize_obstacles
from drmpc.layout import DecisionLayout
from drmpc.model import Linearization, ParametricModel
from drmpc.obstacles import ObstacleForecast, moving_halfspaces
from drmpc.planning._paths import as_track
from drmpc.planning.homotopy import guided_halfspaces
from drmpc.reference import Goal, reference_headings, reference_positions
from drmpc.solution import MPCSolution, constraint_level
from drmpc.warm_start import WarmStart
from robots.validation import finite_array

__all__ = ["GUIDE_REACH", "BaseMPC", "ConvexMPC"]

GUIDE_REACH = 0.5
"""With a guide path, obstacles farther than this (m, beyond the inflated radius) from every
stage's linearization point keep the plain tangent half-space, which cannot bind before the
plan comes that close (``reach`` of :func:`drmpc.planning.side_halfspaces`)."""


def as_vector(value: object, size: int, name: str) -> np.ndarray:
    """Validate a finite float vector of a given length (raise ``ShapeError``)."""
    return finite_array(value, (size,), name)


@dataclass(frozen=True)
class _Prepared:
    """The validated arguments of one ``solve`` and the linearization around the nominal."""

    x0: np.ndarray
    alpha: np.ndarray
    d_prev: np.ndarray
    reference: np.ndarray
    heading: np.ndarray | None
    lin: Linearization
    ambiguity: Any
    warm_start: WarmStart | None
    guide: Any = None
    obstacles: Any = None  # the ObstacleForecast padded to max_moving, or None


class BaseMPC:
    """Common machinery: geometry, reference, warm start, fallback, result assembly.

    Parameters
    ----------
    model : ParametricModel
        The parameterized model of a robot (the learned weights are passed to ``solve``),
        e.g. :class:`~drmpc.UnicycleModel`.
    cfg : MPCConfig
        Controller settings.
    obstacles : sequence of Obstacle
        Static circular obstacles, on the model's position components.
    edges : sequence of HalfSpace
        Road edges ``normal . p <= offset``.
    max_moving : int
        Slots for moving obstacles, given at every call (``solve(..., obstacles=...)``,
        :class:`drmpc.obstacles.ObstacleForecast`); their rows come after the static
        obstacles' and before the edges'. Default 0.

    Notes
    -----
    Not shared between threads: a controller carries its closed loop's plan from one
    ``solve`` to the next, and a second thread entering ``solve`` or ``reset`` while one is
    inside raises :class:`~drmpc.errors.ConcurrentUseError` (:mod:`drmpc.concurrency`).
    Build one controller per thread or process.
    """

    def __init__(
        self,
        model: ParametricModel,
        cfg: MPCConfig,
        obstacles: Sequence[Obstacle] = (),
        edges: Sequence[HalfSpace] = (),
        *,
        max_moving: int = 0,
    ) -> None:
        if not isinstance(model, ParametricModel):
            raise ConfigurationError(
                f"model must be a ParametricModel (e.g. UnicycleModel), got "
                f"{type(model).__name__}")
        if not isinstance(cfg, MPCConfig):
            raise ConfigurationError(f"cfg must be an MPCConfig, got {type(cfg).__name__}")
        if len(model.position_components) != 2:
            raise ConfigurationError(
                f"the model must state two position components, got "
                f"{model.position_components}")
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
        if isinstance(max_moving, bool) or not isinstance(max_moving, int) or max_moving < 0:
            raise ConfigurationError(f"max_moving must be an int >= 0, got {max_moving!r}")
        self.max_moving = max_moving
        self.K = len(self.obstacles) + max_moving + len(self.edges)
        self.layout = DecisionLayout(cfg.horizon, model.n, model.n_input, self.K)
        self._pos = list(model.position_components)
        # the road edges do not move: their stage constraints are computed once
        self._edge_normals, self._edge_offsets = edge_constraints(
            self.edges, cfg.body_radius, cfg.horizon)
        self._prev_plan_d: np.ndarray | None = None
        self._n_shifts = 0
        # the guided half-spaces' circles: centres (K, 2) and inflated radii (K,), m
        self._guide_circles = (
            np.array([o.center for o in self.obstacles], dtype=float).reshape(-1, 2),
            np.array([o.radius for o in self.obstacles], dtype=float) + cfg.body_radius)
        self._backend: Backend = self._make_backend()

    # ------------------------------------------------------------------ public
    def reset(self) -> None:
        """Forget the previous plan (the next call linearizes around ``d_prev`` held)."""
        with exclusive(self, "reset"):
            self._prev_plan_d = None
            self._n_shifts = 0
            self._backend.reset()

    def constraint_geometry(self, positions: np.ndarray, guide: Any = None,
                            obstacles: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Half-spaces of every stage: obstacles linearized at ``positions``, then edges.

        Without a guide, each obstacle's half-space is tangent at the point of the inflated
        disk nearest the linearization point (:func:`drmpc.geometry.linearize_obstacles`);
        with one, at a point turned towards the side of the obstacle the guide path takes
        (:func:`drmpc.planning.side_halfspaces`, same contract), so that a straight
        prediction through an obstacle still gets a half-space that opens to one side.

        Parameters
        ----------
        positions : numpy.ndarray
            Linearization points of the stages (m), shape ``(N_s, 2)``.
        guide : numpy.ndarray, drmpc.planning.Plan or None
            A path (m), shape ``(W, 2)``, or a plan with a path; ``None``: no guide.
        obstacles : drmpc.obstacles.ObstacleForecast or None
            The moving obstacles, padded to ``max_moving`` slots: their rows follow the
            static obstacles' (:func:`drmpc.obstacles.moving_halfspaces`, the plain tangent
            at each stage's predicted centre, whatever the guide); ``None``: inactive rows.

        Returns
        -------
        normals : numpy.ndarray
            Shape ``(N_s, K, 2)``.
        offsets : numpy.ndarray
            Shape ``(N_s, K)`` (m), body radius included, no tightening.
        """
        if guide is None or not self.obstacles:
            n_o, b_o = linearize_obstacles(positions, self.obstacles, self.cfg.body_radius)
        else:   # side_halfspaces with GUIDE_REACH on checked arrays
            n_o, b_o = guided_halfspaces(positions, self._checked_guide(guide),
                                         *self._guide_circles, GUIDE_REACH)
        if positions.shape[0] == self.cfg.horizon:
            n_e, b_e = self._edge_normals, self._edge_offsets
        else:
            n_e, b_e = edge_constraints(self.edges, self.cfg.body_radius, positions.shape[0])
        if self.max_moving:
            n_m, b_m = moving_halfspaces(positions, obstacles, self.cfg.body_radius,
                                         self.max_moving)
            return (np.concatenate([n_o, n_m, n_e], axis=1),
                    np.concatenate([b_o, b_m, b_e], axis=1))
        return np.concatenate([n_o, n_e], axis=1), np.concatenate([b_o, b_e], axis=1)

    def solve(
        self,
        x0: np.ndarray,
        alpha: np.ndarray,
        ambiguity: AmbiguityLike | None = None,
        reference: Goal | np.ndarray | None = None,
        d_prev: np.ndarray | None = None,
        warm_start: WarmStart | None = None,
        guide: Any = None,
        obstacles: Any = None,
    ) -> MPCSolution:
        """Plan from the measured state and return the input to apply now.

        Parameters
        ----------
        x0 : numpy.ndarray
            Measured state now, shape ``(n,)`` (``(p_x, p_y, theta)`` for the unicycle).
        alpha : numpy.ndarray
            Learned predictor weights, shape ``(p,)``.
        ambiguity : AmbiguityLike or None
            One-step ambiguity set (``residuals`` ``(T, n)``, ``radius`` in m); ignored by
            :class:`~drmpc.NominalMPC` and :class:`~drmpc.NonlinearMPC`; ``None`` means a
            single zero residual and radius 0.
        reference : Goal or numpy.ndarray
            A goal (``Goal`` or ``(2,)``) or a path ``(N + 1, 2)`` (m).
        d_prev : numpy.ndarray or None
            Input applied in the last period, shape ``(n_input,)``; ``None`` uses the first
            input of the previous solution, or zeros. Values outside the bounds are clipped to
            them (so the rate limits stay satisfiable).
        warm_start : WarmStart or None
            An initial guess of the plan, e.g. from a path planner (see :class:`WarmStart`
            for what each controller uses); ``None``: the previous plan shifted by one period.
        guide : numpy.ndarray, drmpc.planning.Plan or None
            A collision-free path (m), shape ``(W, 2)``, or a :class:`drmpc.planning.Plan`
            with a path (faster: its segments are cached): the obstacle half-spaces keep to
            the side of each obstacle it takes (:meth:`constraint_geometry`). It need not be
            the reference. ``None``: tangents at the linearization points.
        obstacles : drmpc.obstacles.ObstacleForecast or None
            The moving obstacles at this call (at most ``max_moving``; predicted centres,
            radii, covariances over the horizon): data of this solve, the problem is not
            rebuilt. ``None``: none (every slot inactive).

        Returns
        -------
        MPCSolution
            Never raises on solver failure, on a non-finite ambiguity set or on a non-finite
            linearization: the status says what happened (``fallback_*``) and ``message`` why.

        Raises
        ------
        ShapeError
            If ``x0``, ``alpha``, ``d_prev``, the reference or the warm start has the wrong
            shape or a non-finite entry, or ``ambiguity`` lacks ``residuals``/``radius`` or
            has residuals of the wrong shape.
        ConfigurationError
            If ``reference`` is missing or the ambiguity radius is not a number >= 0.
        """
        with exclusive(self, "solve"):   # one thread at a time (drmpc.concurrency)
            t_start, c_start = time.perf_counter(), time.thread_time()
            step = self._prepare(x0, alpha, ambiguity, reference, d_prev, warm_start)
            if guide is not None:
                step = replace(step, guide=self._checked_guide(guide))
            if obstacles is not None:
                step = replace(step, obstacles=self._checked_forecast(obstacles))
            data, reason = self._step_data(step)
            raw = RawSolve.not_called(reason) if reason else self._solve_backend(data)
            solves = 1
            if raw.ok and self.cfg.scp_iterations > 1:
                raw, data, solves = self._iterate(step, raw, data)
            solution = self._finish(raw, data, t_start, c_start)
            return solution if solves == 1 else replace(solution, scp_solves=solves)

    # ------------------------------------------------------------------ the template
    def _prepare(self, x0: object, alpha: object, ambiguity: object, reference: object,
                 d_prev: object, warm_start: object) -> _Prepared:
        """Validate the arguments of ``solve`` and linearize around the nominal plan.

        The nominal inputs are ``warm_start.inputs`` if given, else the previous plan shifted
        by one period and made admissible from ``d_prev`` (:func:`drmpc.fallback.rate_limited`),
        else ``d_prev`` held.
        """
        cfg, model = self.cfg, self.model
        x0 = as_vector(x0, model.n, "x0")
        alpha = self._model_alpha(as_vector(alpha, model.p, "alpha"))
        if reference is None:
            raise ConfigurationError("solve needs a reference: a Goal, a (2,) goal or a path")
        p0 = x0[self._pos]
        ref = reference_positions(reference, p0, cfg.horizon, model.dt, cfg.cruise_speed)
        hc = model.heading_component
        heading = None if hc is None else reference_headings(ref, p0, x0[hc])
        if d_prev is None:
            d_prev = np.zeros(model.n_input) if self._prev_plan_d is None else \
                self._prev_plan_d[0]
        d_prev = np.clip(as_vector(d_prev, model.n_input, "d_prev"), cfg.v_min, cfg.v_max)
        if warm_start is not None:
            if not isinstance(warm_start, WarmStart):
                raise ConfigurationError(
                    f"warm_start must be a WarmStart, got {type(warm_start).__name__}")
            warm_start.checked(cfg.horizon, model.n, model.n_input)
        amb = self._read_ambiguity(ambiguity)
        if warm_start is not None and warm_start.inputs is not None:
            d_nom = np.array(warm_start.inputs)
        elif self._prev_plan_d is None:
            d_nom = np.tile(d_prev, (cfg.horizon, 1))
        else:
            d_nom = self._shifted(d_prev)
        with np.errstate(over="ignore", invalid="ignore"):
            lin = model.linearize(x0, d_nom, alpha)
        return _Prepared(x0=x0, alpha=alpha, d_prev=d_prev, reference=ref, heading=heading,
                         lin=lin, ambiguity=amb, warm_start=warm_start)

    def _step_data(self, step: _Prepared) -> tuple[StepData, str]:
        """Stage constraints and tightening; the reason not to call the solver, or ``""``."""
        lin = step.lin
        lin_ok = lin.is_finite()
        # a non-finite roll-out (e.g. absurd weights) gives no usable linearization points:
        # the geometry is then taken at the current position and no solver is called
        positions = (lin.x_nom[1:, self._pos] if lin_ok
                     else np.tile(step.x0[self._pos], (self.cfg.horizon, 1)))
        normals, offsets = self.constraint_geometry(positions, step.guide, step.obstacles)
        tight = (self._tightening(lin, normals, step.ambiguity) if lin_ok
                 else Tightening(tau=np.zeros(normals.shape[:2])))
        if lin_ok and step.obstacles is not None:
            tight = self._moving_tightening(tight, normals, step.obstacles)
        data = StepData(x0=step.x0, alpha=step.alpha, lin=lin, reference=step.reference,
                        heading=step.heading, d_prev=step.d_prev, normals=normals,
                        offsets=offsets, tightening=tight, warm_start=step.warm_start)
        if not lin_ok:
            return data, "non-finite linearization (check alpha and x0)"
        if not np.isfinite(tight.tau).all():
            # e.g. an infinite radius or NaN atoms from the learner: do not feed the solver
            return data, "non-finite tightening (check the ambiguity set)"
        return data, ""

    # ------------------------------------------------------------------ moving obstacles
    def _checked_forecast(self, obstacles: Any) -> Any:
        """Return the forecast padded to ``max_moving`` slots (validated).

        Raises
        ------
        ConfigurationError
            If it is not an :class:`~drmpc.obstacles.ObstacleForecast`, has another horizon
            or more obstacles than ``max_moving``.
        """
        if not isinstance(obstacles, ObstacleForecast):
            raise ConfigurationError(f"obstacles must be an ObstacleForecast, got "
                                     f"{type(obstacles).__name__}")
        return obstacles.checked(self.cfg.horizon, self.max_moving)

    def moving_columns(self) -> slice:
        """Columns of the moving obstacles' rows among the ``K`` stage constraints."""
        start = len(self.obstacles)
        return slice(start, start + self.max_moving)

    def _moving_tightening(self, tight: Tightening, normals: np.ndarray,
                           forecast: Any) -> Tightening:
        """Return the margins with the moving obstacles' uncertainty (default: the mean)."""
        return tight

    # ------------------------------------------------------------------ guide path
    def _checked_guide(self, guide: Any) -> Any:
        """Return the guide as a plan (if given one with a path) or a validated track.

        Raises
        ------
        ConfigurationError
            If a plan without a path is given.
        ShapeError
            If an array is not a finite ``(W >= 1, 2)`` array.
        """
        if hasattr(guide, "ok") and hasattr(guide, "path"):
            if not guide.ok:
                raise ConfigurationError(f"guide: the plan has no path (status "
                                         f"{guide.status!s}); pass guide=None")
            return guide.track
        return as_track(guide, "guide")

    # ------------------------------------------------------------------ SCP iterations
    def _iterate(self, step: _Prepared, raw: RawSolve, data: StepData
                 ) -> tuple[RawSolve, StepData, int]:
        """Solve again around the new plan while it moved away from its linearization.

        At most ``cfg.scp_iterations`` solves in all. Each iteration linearizes the model at
        the last plan's inputs (its obstacle half-spaces at the last plan's positions) and
        solves; it stops when every planned position is within ``cfg.scp_tol`` of its
        linearization point, or when a solve fails (the last usable plan is kept). The
        solver times and iterations of all solves are summed. Returns the plan kept, its
        step data and the number of solves.
        """
        solves = 1
        while solves < self.cfg.scp_iterations:
            moved = self._plan_moved(raw, step)
            if not moved > self.cfg.scp_tol:
                break
            with np.errstate(over="ignore", invalid="ignore"):
                lin = self.model.linearize(step.x0, raw.plan()[1], step.alpha)
            next_step = replace(step, lin=lin)
            next_data, reason = self._step_data(next_step)
            if reason:
                break
            next_raw = self._solve_backend(next_data)
            solves += 1
            total = raw.solve_time + next_raw.solve_time
            total_cpu = raw.solver_cpu_time + next_raw.solver_cpu_time
            if not next_raw.ok:
                raw = replace(raw, solve_time=total, solver_cpu_time=total_cpu)
                break
            raw = replace(next_raw, solve_time=total, solver_cpu_time=total_cpu,
                          iterations=raw.iterations + next_raw.iterations)
            step, data = next_step, next_data
        return raw, data, solves

    def _plan_moved(self, raw: RawSolve, step: _Prepared) -> float:
        """Largest distance (m) between a planned position and its linearization point."""
        planned = raw.plan()[0][1:, self._pos]
        nominal = step.lin.x_nom[1:, self._pos]
        return float(np.max(np.hypot(*(planned - nominal).T)))

    def _shifted(self, d_prev: np.ndarray) -> np.ndarray:
        """Return the previous plan shifted by one period, admissible from ``d_prev``."""
        cfg = self.cfg
        assert self._prev_plan_d is not None     # the callers check that there is one
        return rate_limited(shift_plan(self._prev_plan_d), d_prev, cfg.v_min, cfg.v_max,
                            cfg.dv_max)

    def _finish(self, raw: RawSolve, data: StepData, t_start: float,
                c_start: float) -> MPCSolution:
        cfg = self.cfg
        shape = data.offsets.shape
        if raw.ok:
            slack_t = np.array(raw.slack)
            slack_p = (np.zeros(shape) if raw.slack_physical is None
                       else np.array(raw.slack_physical))
            max_slack = float(max(slack_t.max(), slack_p.max())) if slack_t.size else 0.0
            status = "soft" if max_slack > cfg.slack_tol else raw.status
            plan_x, plan_d = raw.plan()
            fallback, message, cost = None, "", raw.cost
            self._n_shifts = 0
            level = constraint_level(slack_t, slack_p, cfg.slack_tol)
            level1 = constraint_level(slack_t[:1], slack_p[:1], cfg.slack_tol)
        else:
            max_slack, cost = np.nan, np.nan
            slack_t = slack_p = np.full(shape, np.nan)
            level = level1 = "none"
            self._backend.reset()  # what it kept belongs to a plan no longer followed
            if self._prev_plan_d is not None and self._n_shifts < cfg.horizon - 1:
                plan_d = self._shifted(data.d_prev)
                status, fallback = "fallback_shift", "shift"
                self._n_shifts += 1
            else:
                plan_d = brake_plan(data.d_prev, cfg.v_min, cfg.v_max, cfg.dv_max,
                                    cfg.horizon)
                status, fallback = "fallback_brake", "brake"
            with np.errstate(over="ignore", invalid="ignore"):
                plan_x = self.model.rollout(data.x0, plan_d, data.alpha)
            message = {"not_called": f"solver not called: {raw.reason}",
                       "solver_error": f"solver raised: {raw.reason}"}.get(
                raw.status, f"solver returned {raw.solver_status!r}")
        self._prev_plan_d = np.array(plan_d)
        normals1, offsets1 = self._stage1_constraints(raw, data)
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
            tightening=np.array(data.tau),
            stage1_normals=np.array(normals1),
            stage1_offsets=np.array(offsets1),
            solver_status=raw.solver_status,
            message=message,
            cpu_time=time.thread_time() - c_start,
            constraint_level=level,
            stage1_level=level1,
            slack=slack_t,
            slack_physical=slack_p,
            tightening_parts={k: np.array(v) for k, v in data.tightening.parts.items()},
            solver_cpu_time=float(raw.solver_cpu_time),
        )

    # ------------------------------------------------------------------ hooks
    def _make_backend(self) -> Backend:
        raise NotImplementedError

    def _model_alpha(self, alpha: np.ndarray) -> np.ndarray:
        return alpha

    def model_alpha(self, alpha: np.ndarray) -> np.ndarray:
        """Return the weights the model runs with for the given ``alpha`` (e.g. fixed ones)."""
        return self._model_alpha(alpha)

    def _read_ambiguity(self, ambiguity: object) -> Any:
        """Validate ``ambiguity`` into what ``_tightening`` reads (default: ignored)."""
        return None

    def _tightening(self, lin: Linearization, normals: np.ndarray,
                    ambiguity: Any) -> Tightening:
        return Tightening(tau=np.zeros(normals.shape[:2]))

    def _solve_backend(self, data: StepData) -> RawSolve:
        return self._backend.solve(data)

    def _stage1_constraints(self, raw: RawSolve,
                            data: StepData) -> tuple[np.ndarray, np.ndarray]:
        """Stage-1 half-spaces as imposed on the planned centre: ``(K, 2)`` and ``(K,)``."""
        return data.normals[0], data.offsets[0] - data.tau[0]

    def _cost(self, trust: bool, physical_penalty: float | None = None) -> MPCCost:
        return MPCCost(self.cfg, self.layout, self.model.position_components,
                       self.model.heading_component, trust=trust,
                       physical_penalty=physical_penalty)


class ConvexMPC(BaseMPC):
    """Sequential convex MPC whose stage constraints are tightened half-spaces.

    Subclasses only decide the tightening; the backend is the direct Clarabel QP
    (``cfg.backend = "clarabel"``, the default) or the cvxpy reference problem.
    """

    def _make_backend(self) -> Backend:
        if self.cfg.backend == "clarabel":
            return backends.ClarabelQP(self.cfg, self._cost(trust=True))
        # the reference backend: drmpc.backends imports cvxpy on first use of it
        return backends.CvxpyLTVProblem(self.cfg, self._cost(trust=True))
