"""The distributionally robust MPC (its risk construction chosen by name) and the sample average."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import numpy as np

from drmpc.ambiguity import AmbiguityLike
from drmpc.backend import RawSolve, StepData, Tightening
from drmpc.config import MPCConfig
from drmpc.controllers.base import ConvexMPC
from drmpc.errors import ConfigurationError
from drmpc.geometry import HalfSpace, Obstacle
from drmpc.horizon import StageAmbiguity
from drmpc.model import Linearization, ParametricModel
from drmpc.risk import RiskContext, RiskInputs, RiskRule, get_rule, read_risk_inputs
from drmpc.risk.paper import PaperRule

__all__ = ["DRMPC", "SampleAverageMPC"]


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
    """

    def __init__(
        self,
        model: ParametricModel,
        cfg: MPCConfig,
        obstacles: Sequence[Obstacle] = (),
        edges: Sequence[HalfSpace] = (),
        reformulation: Literal["closed_form", "conic"] = "closed_form",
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
        super().__init__(model, cfg, obstacles, edges)
        self.reformulation = reformulation
        self.rule: RiskRule = get_rule(cfg.risk)
        self._conic: dict = {}

    def _read_ambiguity(self, ambiguity: object) -> RiskInputs:
        return read_risk_inputs(ambiguity, self.model.n)

    def _context(self, lin: Linearization, normals: np.ndarray,
                 inputs: RiskInputs) -> RiskContext:
        return RiskContext(lin=lin, normals=normals, inputs=inputs, cfg=self.cfg,
                           steps_per_period=self.model.steps_per_period,
                           position_components=self.model.position_components)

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
        return self.rule.tightening(self._context(lin, normals, ambiguity))

    def _solve_backend(self, data: StepData) -> RawSolve:
        if self.reformulation == "closed_form" or self.K == 0:
            return self._backend.solve(data)
        from drmpc.backends import CvxpyConicLTVProblem

        n_atoms = data.tightening.stage_ambiguity.n_atoms
        if n_atoms not in self._conic:
            self._conic[n_atoms] = CvxpyConicLTVProblem(self.cfg, self._cost(trust=True),
                                                        n_atoms)
        return self._conic[n_atoms].solve(data)


class SampleAverageMPC(DRMPC):
    """Empirical-CVaR MPC over the atoms: the paper's construction with radius zero.

    Parameters are those of :class:`DRMPC`; ``cfg.risk`` is ignored (the construction is the
    empirical CVaR of the stage error atoms, the rule ``PaperRule(radius=0)``) and so is the
    ambiguity set's radius (but it is validated).
    """

    def __init__(self, model: ParametricModel, cfg: MPCConfig,
                 obstacles: Sequence[Obstacle] = (), edges: Sequence[HalfSpace] = (),
                 reformulation: Literal["closed_form", "conic"] = "closed_form") -> None:
        if reformulation == "conic" and cfg.risk != "paper":
            from dataclasses import replace

            cfg = replace(cfg, risk="paper")
        super().__init__(model, cfg, obstacles, edges, reformulation)
        self.rule = PaperRule(name="sample-average", radius=0.0)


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
