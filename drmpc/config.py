"""Configuration of the model predictive controllers."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import drmpc.risk as risk_rules  # RULES read at check time: the registry, not a copy
from drmpc.errors import ConfigurationError
from robots.validation import integer, real

STAGE_MARGINS = ("period", "propagated", "feedback", "recovery")
"""Values of ``MPCConfig.stage_margins``."""


@dataclass(frozen=True)
class MPCConfig:
    """Settings shared by every controller; validated when built.

    Attributes
    ----------
    horizon : int
        Number of stages ``N`` (MPC periods) in the plan.
    beta : float
        CVaR level and admissible violation probability of each chance constraint, in (0, 1).
    body_radius : float
        Radius of the robot's disk (m), added to every obstacle radius and subtracted from every
        road-edge offset.
    v_max : float
        Upper bound of each input component (wheel speed, rad/s, for the unicycle).
    v_min : float
        Lower bound of each input component; ``None`` when built means ``-v_max``, and the
        built config holds the number (so ``cfg.v_min`` is always the bound used).
    dv_max : float
        Largest change of each input component from one MPC period to the next (rad/s per
        period for the unicycle), also relative to the input applied in the last period.
    w_track : float
        Weight of the squared position error to the reference at stages 1..N (1/m^2).
    w_terminal : float
        Extra weight of the squared position error at stage N (1/m^2).
    w_effort : float
        Weight of the squared wheel speeds (1/(rad/s)^2).
    w_smooth : float
        Weight of the squared change of wheel speeds between periods (1/(rad/s)^2).
    w_heading : float
        Weight of the squared heading error to the direction of the reference (1/rad^2); it
        keeps the robot driving forwards along the path (0 disables it).
    w_trust : float
        Weight of the squared deviation of the wheel speeds from the linearization point
        (1/(rad/s)^2); a soft trust region for the sequential convexification.
    slack_penalty : float
        Weight of the exact L1 penalty on the slacks ``s^t`` of the tightened constraints
        (1/m): the risk margin gives way at this price. It must exceed the largest Lagrange
        multiplier of the tightened problem for the penalty to be exact; see
        ``docs/formulation.md`` section 7.
    physical_penalty : float
        Weight of the exact L1 penalty on the slacks ``s^p`` of the physical (untightened)
        constraints (1/m), larger than ``slack_penalty`` so that the margin gives way first;
        ``None`` when built means ``10 * slack_penalty`` (1e5 by default: larger weights cost
        Clarabel iterations, 12 at 1e6 and 15 at 1e7 against 10 on the benchmark).
    cruise_speed : float
        Speed (m/s) of the straight-line reference built when ``solve`` is given a goal.
    risk : str
        The risk construction of :class:`~drmpc.DRMPC`, a name of
        :data:`drmpc.risk.RULES`: ``"split"`` (default: model error in a type-infinity ball plus
        the Gaussian quantile of the period noise), ``"subgaussian"`` (the same with the
        sub-Gaussian tail), ``"gelbrich"`` (mean-covariance ambiguity), ``"noise-quantile"``
        (no model error: the oracle's rule), ``"paper"`` (type-1 Wasserstein ball of radius
        ``m eps_hat`` and CVaR) or ``"exact-w1"`` (the same ball, exact chance constraint).
    risk_share : float
        Share of ``beta`` given to the model-error set (``delta = risk_share * beta``; the
        noise gets ``(1 - risk_share) beta``), in (0, 1); read by ``split``,
        ``subgaussian`` and ``gelbrich``.
    stage_margins : {"propagated", "period", "feedback", "recovery"}
        Margins of stages 2..N of the ``split``, ``subgaussian``, ``gelbrich`` and
        ``noise-quantile`` constructions (planning margins, no guarantee): ``"propagated"``
        (default), the open-loop covariance and model-error sensitivity propagated through
        the plan (a tube: the plan keeps room to absorb the next periods' noise), or
        ``"period"``, the one-period margin at each stage's linearization (what that
        constraint will get when it becomes the stage-1 constraint; a plan that rides the
        bounds more, and gives way more often), or ``"feedback"``, the covariance and
        sensitivity propagated under the ancillary feedback of re-planning
        (:mod:`drmpc.risk.feedback`; between the two), or ``"recovery"``, the one-period
        margin plus a reserve for the part of the next deviation that one period of
        correction at the rate limits cannot undo (:mod:`drmpc.risk.recovery`). Stage 1 is
        the same in every mode. See ``docs/formulation.md`` sections 4.6 and 4.10.
    jump_reserve : bool
        Whether stages 2..N keep room for the next jump of the road, sized from the
        learner's record of detected changes (how often, how large; the ambiguity set's
        ``change_history``) and allocated as risk (:mod:`drmpc.risk.jumps`,
        ``docs/formulation.md`` 4.11); on top of any ``stage_margins``. Default False.
    radius_growth : {"constant", "sqrt", "linear"}
        Radius of stages 2..N of the ``paper`` and ``exact-w1`` constructions:
        ``"constant"`` keeps ``eps_1`` (the spread growth is carried by the propagated
        atoms), ``"sqrt"`` is the planning margin ``eps_1 sqrt(sum ||Phi||^2)``, ``"linear"``
        the triangle-inequality bound ``eps_1 sum ||Phi||``. Only stage 1 carries the
        learner's guarantee in every case; see ``docs/formulation.md`` for the choice.
    period_atoms : {"blocks", "convolution"}
        How the one-step residuals become period-noise atoms: overlapping m-block sums (keep
        the residuals' serial correlation) or samples of the m-fold convolution of their
        empirical law (the law the radius ``m eps_hat`` refers to).
    backend : {"clarabel", "cvxpy"}
        ``"clarabel"`` (default) assembles the QP once and updates Clarabel's data in place;
        ``"cvxpy"`` re-solves a DPP cvxpy problem with Clarabel, the reference that tests the
        direct path, and the only backend of the general conic reformulation.
    seed : int
        Seed of the bootstrap resampling of period-noise atoms over the horizon.
    max_iter : int
        Iteration limit of Clarabel (or IPOPT for :class:`~drmpc.NonlinearMPC`).
    slack_tol : float
        A solution whose largest slack exceeds this (m) is reported with status ``"soft"``.
    scp_iterations : int
        Largest number of convex solves per call of the sequential convex controllers: after
        a solve whose planned positions moved farther than ``scp_tol`` from the points they
        were linearized at, the model and the obstacles are linearized again around the new
        plan and the problem solved again (:meth:`drmpc.controllers.base.BaseMPC.solve`).
        1 (default): one solve per period. Ignored by :class:`~drmpc.NonlinearMPC`.
    scp_tol : float
        Largest distance (m) between a stage's planned position and its linearization point
        that ends the iterations (default 0.05).
    run_risk : float or None
        Run budget ``delta`` in (0, 1): the admissible probability that a run has any
        violation of the constraints at the period ends. Set, the DR-MPC keeps a risk ledger
        (:mod:`drmpc.risk.ledger`) that turns it into a level per instant and stage
        constraint (``beta`` is then unused); ``None`` (default): the per-step mode, every
        constraint at ``beta``. See ``docs/formulation.md`` section 4.9.
    run_instants : int
        Expected number of MPC instants of a run at which a stage-1 constraint is within
        reach of the plan (the ledger's ``instants``; read only with ``run_risk``).
    iterative_refinement : bool
        Clarabel's iterative refinement of every linear solve on the direct path (default
        False since issue 22; Clarabel's own default is True). Without it the DR-MPC's QPs
        take about 0.55-0.6 of their CPU time with the same iterations and primal residual,
        the optimum within the solver's tolerance of the refined one (objective within about
        1e-9 relative) but not bit for bit the same (``docs/benchmarks.md``,
        ``docs/decisions.md``, issue 22). True refines every linear solve as Clarabel does
        by default. Ignored by the cvxpy and IPOPT backends.
    """

    horizon: int = 20
    beta: float = 0.05
    body_radius: float = 0.2
    v_max: float = 20.0
    # the constructor takes None for -v_max and stores that float: readers see a float
    v_min: float = None  # type: ignore[assignment]
    dv_max: float = 4.0
    w_track: float = 10.0
    w_terminal: float = 20.0
    w_effort: float = 1e-4
    w_smooth: float = 1e-2
    w_heading: float = 1.0
    w_trust: float = 1e-2
    slack_penalty: float = 1e4
    physical_penalty: float | None = None
    cruise_speed: float = 1.0
    risk: str = "split"
    risk_share: float = 0.5
    stage_margins: Literal["period", "propagated", "feedback", "recovery"] = "propagated"
    radius_growth: Literal["sqrt", "linear", "constant"] = "constant"
    period_atoms: Literal["blocks", "convolution"] = "blocks"
    backend: Literal["clarabel", "cvxpy"] = "clarabel"
    seed: int = 0
    max_iter: int = 200
    slack_tol: float = 1e-6
    scp_iterations: int = 1
    scp_tol: float = 0.05
    run_risk: float | None = None
    run_instants: int = 100
    iterative_refinement: bool = False
    jump_reserve: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "horizon", integer(self.horizon, "horizon", low=1))
        real(self.beta, "beta", low=0.0, low_open=True, high=1.0)
        if self.beta == 1.0:
            raise ConfigurationError("beta must lie in (0, 1), got 1.0")
        real(self.body_radius, "body_radius (m)", low=0.0)
        real(self.v_max, "v_max (rad/s)", low=0.0, low_open=True)
        v_min = -self.v_max if self.v_min is None else real(self.v_min, "v_min (rad/s)")
        object.__setattr__(self, "v_min", v_min)
        if v_min >= self.v_max:
            raise ConfigurationError(
                f"need v_min < v_max, got v_min={v_min}, v_max={self.v_max}")
        real(self.dv_max, "dv_max (rad/s per period)", low=0.0, low_open=True)
        for name in ("w_track", "w_terminal", "w_effort", "w_smooth", "w_heading", "w_trust"):
            real(getattr(self, name), name, low=0.0)
        real(self.slack_penalty, "slack_penalty", low=0.0, low_open=True)
        physical = float(10.0 * self.slack_penalty if self.physical_penalty is None
                         else real(self.physical_penalty, "physical_penalty"))
        object.__setattr__(self, "physical_penalty", physical)
        if not physical > self.slack_penalty:
            raise ConfigurationError(
                f"physical_penalty must exceed slack_penalty (the margin gives way before the "
                f"physical constraint), got {physical} <= {self.slack_penalty}")
        if not isinstance(self.risk, str) or self.risk not in risk_rules.RULES:
            raise ConfigurationError(
                f"risk must be one of {', '.join(risk_rules.RULES)}, got {self.risk!r}")
        real(self.risk_share, "risk_share", low=0.0, low_open=True, high=1.0)
        if self.risk_share == 1.0:
            raise ConfigurationError("risk_share must lie in (0, 1), got 1.0")
        if not isinstance(self.jump_reserve, bool):
            raise ConfigurationError(f"jump_reserve must be a bool, got {self.jump_reserve!r}")
        if self.stage_margins not in STAGE_MARGINS:
            raise ConfigurationError(
                f"stage_margins must be one of {', '.join(STAGE_MARGINS)}, got "
                f"{self.stage_margins!r}")
        real(self.cruise_speed, "cruise_speed (m/s)", low=0.0, low_open=True)
        if self.radius_growth not in ("sqrt", "linear", "constant"):
            raise ConfigurationError(
                f"radius_growth must be 'sqrt', 'linear' or 'constant', got "
                f"{self.radius_growth!r}"
            )
        if self.period_atoms not in ("blocks", "convolution"):
            raise ConfigurationError(
                f"period_atoms must be 'blocks' or 'convolution', got {self.period_atoms!r}")
        if self.backend not in ("clarabel", "cvxpy"):
            raise ConfigurationError(f"backend must be 'clarabel' or 'cvxpy', got {self.backend!r}")
        object.__setattr__(self, "seed", integer(self.seed, "seed", low=0))
        object.__setattr__(self, "max_iter", integer(self.max_iter, "max_iter", low=1))
        real(self.slack_tol, "slack_tol (m)", low=0.0)
        object.__setattr__(self, "scp_iterations",
                           integer(self.scp_iterations, "scp_iterations", low=1))
        real(self.scp_tol, "scp_tol (m)", low=0.0)
        if self.run_risk is not None:
            real(self.run_risk, "run_risk", low=0.0, low_open=True, high=1.0)
            if self.run_risk == 1.0:
                raise ConfigurationError("run_risk must lie in (0, 1), got 1.0")
        object.__setattr__(self, "run_instants",
                           integer(self.run_instants, "run_instants", low=1))
        if not isinstance(self.iterative_refinement, bool):
            raise ConfigurationError(f"iterative_refinement must be True or False, got "
                                     f"{self.iterative_refinement!r}")
