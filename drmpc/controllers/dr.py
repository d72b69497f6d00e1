"""The distributionally robust MPC (its risk construction chosen by name) and the sample average."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any, Literal

import numpy as np

from drmpc import backends
from drmpc.ambiguity import AmbiguityLike, ParameterSet
from drmpc.backend import RawSolve, StepData, Tightening
from drmpc.config import MPCConfig
from drmpc.controllers.base import ConvexMPC
from drmpc.errors import ConfigurationError
from drmpc.geometry import HalfSpace, Obstacle
from drmpc.horizon import StageAmbiguity
from drmpc.model import Linearization, ParametricModel
from drmpc.obstacles import ObstacleForecast, moving_std
from drmpc.risk import RiskContext, RiskInputs, RiskRule, get_rule, read_risk_inputs
from drmpc.risk.gelbrich import GelbrichRule
from drmpc.risk.jumps import jump_tightening
from drmpc.risk.ledger import Allocation, LedgerState, RiskLedger
from drmpc.risk.ledger_fast import charge_split_fast
from drmpc.risk.paper import PaperRule
from drmpc.risk.split import SplitRule, tail_factors
from drmpc.solution import MPCSolution

__all__ = ["DRMPC", "OBSTACLE_SAMPLES", "SampleAverageMPC"]

OBSTACLE_SAMPLES = 200
"""Samples of each moving obstacle's prediction error the sample-average MPC uses."""


class DRMPC(ConvexMPC):
    """DR-MPC: every stage constraint tightened by the risk construction ``cfg.risk``.

    For every obstacle (linearized) and road edge ``a . p <= b`` at every stage ``j`` the
    controller imposes ``a . pbar_j <= b - tau_jk`` on the planned position, ``tau`` from
    :mod:`drmpc.risk` (default ``"split"``: the support of the learner's parameter set along
    ``dF/dalpha^T a`` plus the Gaussian quantile of the period noise, so that the stage-1
    chance constraint ``P(a . p_1 > b) <= beta`` holds; ``"paper"``: worst-case CVaR over the
    type-1 Wasserstein ball of radius ``m eps_hat``). Each constraint has two levels (the
    tightened one gives way before the physical one, exact L1 penalties; ``docs/formulation.md``
    section 7). See ``docs/formulation.md`` section 4 for every construction.

    Parameters
    ----------
    model : ParametricModel
        The parameterized model (e.g. :class:`~drmpc.UnicycleModel`).
    cfg : MPCConfig
        Controller settings (``cfg.risk`` the construction, ``cfg.backend`` the direct
        Clarabel path or cvxpy).
    obstacles : sequence of Obstacle
        Static circular obstacles.
    edges : sequence of HalfSpace
        Road edges.
    reformulation : {"closed_form", "conic"}
        For ``cfg.risk = "paper"`` only. ``"closed_form"``: the deterministic tightening
        ``CVaR + eps ||a|| / beta`` (fast); ``"conic"``: the general conic program of
        Mohajerin Esfahani and Kuhn (2018, Cor. 5.1), size growing with the number of atoms
        ``S`` (reference; needs ``cfg.backend = "cvxpy"``).
    max_moving : int
        Slots for moving obstacles (:class:`~drmpc.controllers.base.BaseMPC`); their rows
        are tightened by :meth:`_moving_tightening`.
    """

    def __init__(
        self,
        model: ParametricModel,
        cfg: MPCConfig,
        obstacles: Sequence[Obstacle] = (),
        edges: Sequence[HalfSpace] = (),
        reformulation: Literal["closed_form", "conic"] = "closed_form",
        *,
        max_moving: int = 0,
    ) -> None:
        if reformulation not in ("closed_form", "conic"):
            raise ConfigurationError(
                f"reformulation must be 'closed_form' or 'conic', got {reformulation!r}")
        if reformulation == "conic" and cfg.backend != "cvxpy":
            raise ConfigurationError("the conic reformulation is built with cvxpy: set "
                                     "MPCConfig(backend='cvxpy')")
        if reformulation == "conic" and cfg.risk != "paper":
            raise ConfigurationError("the conic reformulation is the paper's construction: set "
                                     "MPCConfig(risk='paper')")
        if max_moving and reformulation == "conic":
            raise ConfigurationError("moving obstacles need the closed-form reformulation")
        super().__init__(model, cfg, obstacles, edges, max_moving=max_moving)
        self.reformulation = reformulation
        self.rule: RiskRule = get_rule(cfg.risk)
        self._conic: dict = {}
        self.ledger = None if cfg.run_risk is None else RiskLedger(cfg.run_risk,
                                                                   cfg.run_instants)
        """The run budget's policy (:class:`drmpc.risk.ledger.RiskLedger`), or ``None``."""
        self.ledger_state = None if self.ledger is None else self.ledger.start()
        """The ledger after the instants solved since the last :meth:`reset`."""
        self._allocation: Allocation | None = None
        self._confidence: ParameterSet | None = None
        self._forecast: ObstacleForecast | None = None   # this step's, padded
        self._level_grid: np.ndarray | None = None        # this step's levels (N, K)
        self._moving_stage1: tuple[np.ndarray, np.ndarray] | None = None

    def reset(self) -> None:
        """Forget the previous plan and start the run budget's ledger again."""
        super().reset()
        if self.ledger is not None:
            self.ledger_state = self.ledger.start()

    def solve(self, *args, **kwargs) -> MPCSolution:
        """Plan as :meth:`drmpc.controllers.base.BaseMPC.solve`; with a run budget, charge it.

        With ``cfg.run_risk`` the levels of this instant come from the ledger
        (:meth:`drmpc.risk.ledger.RiskLedger.allocate`, at the gaps of the linearization
        points), and after the solve the instant is charged what its plan risks at stage 1
        (:func:`drmpc.risk.ledger.charge_split` for the split and Gelbrich constructions; for
        the atom-based ones, the levels of the stage-1 constraints within reach of the
        plan). The solution's ``ledger`` records it (:meth:`ledger_record`).
        """
        self._allocation = None
        self._forecast = self._level_grid = self._moving_stage1 = None
        solution = super().solve(*args, **kwargs)
        if self.ledger is None:
            return solution
        state = self.ledger_state
        assert state is not None                 # a ledger has its state
        allocation = self._allocation
        if allocation is None:   # no tightening was computed (a non-finite linearization)
            allocation = self.ledger.allocate(state, np.zeros(solution.tightening.shape))
            cost = math.nan
        else:
            cost = self._charge(solution, allocation)
        self.ledger_state = self.ledger.charge(state, allocation, cost)
        charged = self.ledger_state.spent - state.spent
        return replace(solution, ledger=self.ledger_record(allocation, self.ledger_state,
                                                           charged))

    @staticmethod
    def ledger_record(allocation: Allocation, state: LedgerState, charge: float
                      ) -> dict[str, float]:
        """Return what an instant's solution records of the ledger (``MPCSolution.ledger``).

        Parameters
        ----------
        allocation : Allocation
            The instant's levels.
        state : LedgerState
            The ledger after the instant was charged.
        charge : float
            What the instant was charged.
        """
        beta1 = allocation.beta[0] if allocation.beta.size else np.array([allocation.rate])
        return {"rate": allocation.rate, "beta_min": float(np.min(beta1)),
                "beta_max": float(np.max(beta1)),
                "in_reach": float(allocation.stage1_in_reach), "charge": float(charge),
                "remaining": state.remaining, "spent": state.spent,
                "instants_left": float(state.instants_left),
                "exhausted": float(state.exhausted)}

    def _step_data(self, step: Any) -> tuple[StepData, str]:
        """Keep this step's moving obstacles (the ledger's gaps and charge read them)."""
        self._forecast = step.obstacles
        return super()._step_data(step)

    def _levels(self, lin: Linearization, normals: np.ndarray) -> np.ndarray | None:
        """Return the ledger's levels ``(N, K)`` at the linearization points, or ``None``."""
        if self.ledger is None:
            return None
        positions = lin.x_nom[1:][:, list(self.model.position_components)]
        cols = self._ledger_columns()
        covered = normals[:, cols]
        gaps = self._physical_offsets(covered, cols) - np.einsum("jka,ja->jk", covered,
                                                                 positions)
        assert self.ledger_state is not None     # a ledger has its state
        self._allocation = self.ledger.allocate(self.ledger_state, gaps)
        if cols.all():
            self._level_grid = self._allocation.beta
            return self._allocation.beta
        levels = np.full(normals.shape[:2], self.cfg.beta)
        levels[:, cols] = self._allocation.beta
        self._level_grid = levels
        return levels

    def _ledger_columns(self) -> np.ndarray:
        """Which of the ``K`` stage constraints the run budget covers, ``(K,)`` booleans.

        The static obstacles, the road edges and the moving obstacles of this step's
        forecast (``docs/formulation.md`` 4.9 and 11); the slots without an obstacle (no
        forecast, or ``active`` false) are not covered: they keep ``cfg.beta``, and with no
        moving obstacle the levels are those of a controller without slots.
        """
        cols = np.ones(self.K, dtype=bool)
        moving = self.moving_columns()
        f = self._forecast
        cols[moving] = False if f is None else f.active
        return cols

    def _physical_offsets(self, normals: np.ndarray,
                          cols: np.ndarray | None = None) -> np.ndarray:
        """Offsets ``(N, K')`` (m) of the untightened stage constraints of these normals.

        Every obstacle half-space, tangent or guided, is ``a . p <= a . c - R`` (a tangent
        of the inflated disk, ``R`` = radius + body radius; a moving obstacle's ``c`` its
        predicted centre at the stage); the edges' are fixed. ``cols`` (``(K,)`` bool)
        says which of the ``K`` constraints ``normals`` holds (default: all).
        """
        n_obs = len(self.obstacles)
        N = normals.shape[0]
        out = np.empty((N, self.K))
        full = np.zeros((N, self.K, 2))
        cols = np.ones(self.K, dtype=bool) if cols is None else cols
        full[:, cols] = normals
        if n_obs:
            centers, radii = self._guide_circles    # built once (BaseMPC.__init__)
            out[:, :n_obs] = np.einsum("jka,ka->jk", full[:, :n_obs], centers) - radii
        if self.max_moving:
            moving = self.moving_columns()
            f = self._forecast
            if f is None:
                out[:, moving] = np.inf
            else:
                out[:, moving] = (np.einsum("jka,jka->jk", full[:, moving], f.centers[:N])
                                  - (f.radii + self.cfg.body_radius)[None, :])
        if self.edges:
            out[:, n_obs + self.max_moving:] = (self._edge_offsets if N == self.cfg.horizon else
                                         np.tile(self._edge_offsets[:1], (N, 1)))
        return out[:, cols]

    def _charge(self, solution: MPCSolution, allocation: Allocation) -> float:
        """Return what the plan of ``solution`` risks at stage 1 (see :meth:`solve`).

        A moving obstacle's row is charged on the relative position (``docs/formulation.md``
        4.9, "Moving obstacles"): its gap less the forecast's translation bound, and the
        standard deviation ``sqrt(s_robot^2 + a^T Sigma_1k a)`` of the robot's period noise
        and the obstacle's one-period error, independent, under the construction's tail.
        """
        if solution.tightening.size == 0:
            return 0.0
        assert self.ledger is not None           # solve charges only with a ledger
        cols = self._ledger_columns()
        p1 = solution.plan_x[1, list(self.model.position_components)]
        gaps = (solution.stage1_offsets + solution.tightening[0]
                - solution.stage1_normals @ p1)
        parts = solution.tightening_parts
        tail = _rule_tail(self.rule)
        if tail is None or "noise_std" not in parts:
            within = ~(gaps[cols] > self.ledger.reach)
            return float(np.sum(allocation.beta[0][within]))
        noise_std = parts["noise_std"][0]
        if self._moving_stage1 is not None:
            sd_obs, translation = self._moving_stage1
            gaps, noise_std = gaps.copy(), noise_std.copy()
            moving = self.moving_columns()
            gaps[moving] -= translation
            noise_std[moving] = np.sqrt(noise_std[moving] ** 2 + sd_obs ** 2)
        beta1 = allocation.beta[0]
        model, levels = parts["model"][0][cols], np.zeros(1)
        pc = self._confidence
        if pc is not None and _models_error(self.rule):
            levels, model = _model_candidates(pc, self.cfg.risk_share * beta1, model)
        return charge_split_fast(gaps[cols], model, noise_std[cols], levels, tail)

    def _read_ambiguity(self, ambiguity: object) -> RiskInputs:
        return read_risk_inputs(ambiguity, self.model.n)

    def _context(self, lin: Linearization, normals: np.ndarray,
                 inputs: RiskInputs, levels: np.ndarray | None = None) -> RiskContext:
        return RiskContext(lin=lin, normals=normals, inputs=inputs, cfg=self.cfg,
                           steps_per_period=self.model.steps_per_period,
                           position_components=self.model.position_components,
                           heading_component=self.model.heading_component,
                           beta_levels=levels)

    def stage_ambiguity(self, lin: Linearization,
                        ambiguity: AmbiguityLike | None) -> StageAmbiguity:
        """Stage error atoms ``(N, S, n)`` and radii ``(N,)`` of the paper's construction.

        The atoms and radii of ``risk = "paper"`` and ``"exact-w1"`` (and of the sample
        average, with radius 0), along the linearization, whatever ``cfg.risk`` is.

        Raises
        ------
        ShapeError, ConfigurationError
            If ``ambiguity`` is malformed (see :func:`drmpc.ambiguity.read_ambiguity`).
        """
        inputs = self._read_ambiguity(ambiguity)
        ctx = self._context(lin, np.zeros((lin.A.shape[0], 0, 2)), inputs)
        rule = self.rule if isinstance(self.rule, PaperRule) else PaperRule()
        return rule.stage_ambiguity(ctx)

    def _tightening(self, lin: Linearization, normals: np.ndarray,
                    ambiguity: RiskInputs) -> Tightening:
        if _faulty(ambiguity):
            return Tightening(tau=np.full(normals.shape[:2], np.nan))
        self._confidence = ambiguity.parameter_confidence
        ctx = self._context(lin, normals, ambiguity, self._levels(lin, normals))
        if self.cfg.jump_reserve:
            return jump_tightening(self.rule, ctx)
        return self.rule.tightening(ctx)

    def _moving_tightening(self, tight: Tightening, normals: np.ndarray,
                           forecast: ObstacleForecast) -> Tightening:
        """Add the moving obstacles' uncertainty to their rows' margins.

        For the split constructions (``split``, ``subgaussian``, ``noise-quantile``) the
        obstacle's error and the robot's are independent and enter the relative position
        with opposite signs, so their variances add under the rule's one noise quantile:
        ``q sqrt(s_robot^2 + a^T Sigma_jk a)`` replaces ``q s_robot`` (the robot's noise
        share ``beta_w`` covers both). For the other constructions the obstacle's Gaussian
        quantile ``z_{1-beta} sqrt(a^T Sigma_jk a)`` is added to the rule's margin (a
        planning margin: conservative for Gaussian errors, no joint guarantee). The
        forecast's ``translation`` is added in both cases. The addition is the part
        ``"obstacle"`` of the margins. ``beta`` is ``cfg.beta``, or under a run budget each
        row's level from the ledger (:meth:`_levels`).
        """
        cols = self.moving_columns()
        sd_obs = moving_std(normals[:, cols], forecast)
        translation = np.where(forecast.active[None, :], forecast.translation, 0.0)
        levels = (self.cfg.beta if self._level_grid is None
                  else self._level_grid[:normals.shape[0], cols])
        noise = tight.parts.get("noise")
        if isinstance(self.rule, SplitRule) and noise is not None:
            share = self.cfg.risk_share if self.rule.model_error else 0.0
            q = tail_factors(self.rule.tail, (1.0 - share) * levels)
            robot = noise[:, cols]
            std = tight.parts.get("noise_std")
            s_robot = robot / q if std is None else std[:, cols]
            added = q * np.sqrt(s_robot ** 2 + sd_obs ** 2) - robot
        else:
            added = self._obstacle_quantile(sd_obs, normals[:, cols], forecast, levels)
        if self.ledger is not None:   # what the charge reads (stage 1, active slots)
            active = forecast.active
            self._moving_stage1 = (np.where(active, sd_obs[0], 0.0),
                                   np.where(active, translation[0], 0.0))
        return _with_obstacle_part(tight, cols, added + translation)

    def _obstacle_quantile(self, sd_obs: np.ndarray, normals: np.ndarray,
                           forecast: ObstacleForecast,
                           levels: float | np.ndarray) -> np.ndarray:
        """Margin (m) of the obstacle error alone, ``(N, K_m)``: ``z_{1-beta}`` times its std."""
        return tail_factors("gaussian", levels) * sd_obs

    def _solve_backend(self, data: StepData) -> RawSolve:
        if self.reformulation == "closed_form" or self.K == 0:
            return self._backend.solve(data)
        sa = data.tightening.stage_ambiguity
        if sa is None:
            raise ValueError("the conic problem needs the stage ambiguity of its S atoms")
        n_atoms = sa.n_atoms
        if n_atoms not in self._conic:
            self._conic[n_atoms] = backends.CvxpyConicLTVProblem(
                self.cfg, self._cost(trust=True), n_atoms)
        return self._conic[n_atoms].solve(data)


class SampleAverageMPC(DRMPC):
    """Empirical-CVaR MPC over the atoms: the paper's construction with radius zero.

    Parameters are those of :class:`DRMPC`; ``cfg.risk`` is ignored (the construction is the
    empirical CVaR of the stage error atoms, the rule ``PaperRule(radius=0)``) and so is the
    ambiguity set's radius (but it is validated).
    """

    def __init__(self, model: ParametricModel, cfg: MPCConfig,
                 obstacles: Sequence[Obstacle] = (), edges: Sequence[HalfSpace] = (),
                 reformulation: Literal["closed_form", "conic"] = "closed_form", *,
                 max_moving: int = 0) -> None:
        if reformulation == "conic" and cfg.risk != "paper":
            cfg = replace(cfg, risk="paper")
        super().__init__(model, cfg, obstacles, edges, reformulation, max_moving=max_moving)
        self.rule = PaperRule(name="sample-average", radius=0.0)
        # a per-step baseline: its charge would not be a bound (no tail to invert), so it
        # keeps cfg.beta at every constraint whatever cfg.run_risk says
        self.ledger = None
        self.ledger_state = None
        # fixed standard-normal draws of the obstacles' errors (the sample average's samples)
        self._obstacle_draws = np.random.default_rng(
            [int(cfg.seed), 7]).standard_normal((OBSTACLE_SAMPLES, 2))

    def _obstacle_quantile(self, sd_obs: np.ndarray, normals: np.ndarray,
                           forecast: ObstacleForecast,
                           levels: float | np.ndarray) -> np.ndarray:
        """Empirical CVaR_beta (m) of ``-a . e`` over ``OBSTACLE_SAMPLES`` samples of each error.

        The samples are ``e = L_jk z_s``, ``L_jk L_jk^T = Sigma_jk``, ``z_s`` fixed standard
        normal draws of the controller's seed; added to the atoms' CVaR (CVaR is
        sub-additive, so the sum bounds the CVaR of the relative position's error).
        """
        cov = forecast.covariances[:normals.shape[0]]
        # a . L z = (L^T a) . z; ||L^T a|| = sqrt(a^T Sigma a): the projected samples are
        # sd * (u . z) with u the unit vector L^T a / ||L^T a||
        L = np.linalg.cholesky(cov + 1e-15 * np.eye(2))
        u = np.einsum("jkba,jkb->jka", L, normals)             # L^T a
        proj = -np.einsum("jka,sa->jks", u, self._obstacle_draws)
        k = max(1, int(math.ceil(self.cfg.beta * proj.shape[-1])))
        worst = -np.sort(-proj, axis=-1)[..., :k]
        return np.where(forecast.active[None, :], np.maximum(worst.mean(axis=-1), 0.0), 0.0)


def _rule_tail(rule: object) -> str | None:
    """Return the noise tail of a split-type construction (exact charge), or ``None``."""
    if isinstance(rule, SplitRule):
        return rule.tail
    if isinstance(rule, GelbrichRule):
        return "chebyshev"
    return None


MODEL_CANDIDATES = 6
"""Candidate levels of the model-error event in a charge: the largest allocated one and
each tenth of it below, down to 1e-5 of it (:func:`drmpc.risk.ledger.charge_split`)."""


def _model_candidates(pc: object, allocated: np.ndarray, margins: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Return candidate levels ``(I,)`` and the stage-1 model margins there ``(I, K)``.

    The margin of a parameter ellipsoid scales with its radius, so ``r_k(L) = r_k
    radius(L) / radius(allocated_k)`` (``learning.ParameterConfidence.with_delta``); a set
    that cannot move to another level gives the allocated levels alone.
    """
    top = float(np.max(allocated))
    with_delta = getattr(pc, "with_delta", None)
    radius = getattr(pc, "radius", None)
    if not callable(with_delta) or not isinstance(radius, float) or not (
            math.isfinite(radius) and radius > 0.0):
        return np.array([top]), margins[None, :]
    radius_at = getattr(pc, "radius_at", None)     # the radius alone, no set built
    radius_of = radius_at if callable(radius_at) else (lambda L: with_delta(L).radius)
    try:
        levels = top * 10.0 ** -np.arange(MODEL_CANDIDATES)
        at = np.array([radius_of(L) for L in levels])
        own = np.array(_radii_at(radius_of, allocated.tolist()))
    except ValueError:          # a set without its sigma
        return np.array([top]), margins[None, :]
    return levels, margins[None, :] * at[:, None] / own[None, :]


def _radii_at(radius_at: Callable[[float], float], levels: list[float]) -> list[float]:
    """``[radius_at(L) for L in levels]``, each distinct level evaluated once."""
    seen: dict[float, float] = {}
    out: list[float] = []
    for level in levels:
        radius = seen.get(level)
        if radius is None:
            radius = seen[level] = radius_at(level)
        out.append(radius)
    return out


def _models_error(rule: object) -> bool:
    """Whether a construction gives a share of each level to the model-error set."""
    return bool(getattr(rule, "model_error", True))


def _with_obstacle_part(tight: Tightening, cols: slice, added: np.ndarray) -> Tightening:
    """Return ``tight`` plus ``added`` (m, ``(N, K_m)``) on the columns ``cols``.

    The addition is the margins' part ``"obstacle"``.
    """
    extra = np.zeros_like(tight.tau)
    extra[:, cols] = added
    parts = dict(tight.parts)
    parts["obstacle"] = extra
    return replace(tight, tau=tight.tau + extra, parts=parts)


def _faulty(inputs: RiskInputs) -> bool:
    """Whether the set is unusable: a non-finite radius, residual or sigma.

    An infinite radius is a source's statement that it knows nothing (the learner without
    data), a NaN a faulty source; so is a NaN or infinite ``sigma`` (unknown is ``None``).
    Every construction then gives NaN margins, so the controller falls back instead of
    solving (``docs/formulation.md`` section 7), whether or not it reads the radius.
    """
    if not math.isfinite(inputs.eps_hat):
        return True
    if inputs.sigma is not None and not math.isfinite(inputs.sigma):
        return True
    return inputs.residuals is not None and not np.isfinite(inputs.residuals).all()
