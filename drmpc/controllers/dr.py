"""The Wasserstein distributionally robust CVaR MPC and its sample-average special case."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np

from drmpc.ambiguity import AmbiguityLike, residuals
from drmpc.config import MPCConfig
from drmpc.controllers.base import ConvexMPC
from drmpc.errors import ConfigurationError
from drmpc.geometry import HalfSpace, Obstacle
from drmpc.horizon import StageAmbiguity, stage_ambiguity
from drmpc.ltv_problem import CvxpyConicLTVProblem, RawSolve, StepData
from drmpc.model import Linearization, UnicycleModel
from drmpc.risk import closed_form_tightening


class DRMPC(ConvexMPC):
    """DR-MPC: worst-case CVaR_beta <= 0 over a type-1 Wasserstein ball, every stage.

    For every obstacle (linearized) and road edge ``a . p <= b`` at every stage ``j`` the
    controller imposes ``sup_{Q in B_{eps_j}(P_j)} CVaR_beta^Q(a . p_j - b) <= 0`` (softened
    by an exact L1 penalty), ``P_j`` the empirical distribution of the stage error atoms
    ``e_j^(s)`` around the planned position. It implies ``P(a . p_j > b) <= beta`` for every
    distribution in the ball. See ``docs/formulation.md``.

    Parameters
    ----------
    model : UnicycleModel
        The parameterized model.
    cfg : MPCConfig
        Controller settings (``cfg.backend`` picks cvxpy or the direct Clarabel path).
    obstacles : sequence of Obstacle
        Static circular obstacles.
    edges : sequence of HalfSpace
        Road edges.
    reformulation : {"closed_form", "conic"}
        ``"closed_form"``: the deterministic tightening ``CVaR + eps ||a|| / beta`` (fast);
        ``"conic"``: the general conic program of Mohajerin Esfahani and Kuhn (2018,
        Cor. 5.1), size growing with the number of atoms ``S`` (reference; cvxpy only).
    """

    def __init__(
        self,
        model: UnicycleModel,
        cfg: MPCConfig,
        obstacles: Sequence[Obstacle] = (),
        edges: Sequence[HalfSpace] = (),
        reformulation: Literal["closed_form", "conic"] = "closed_form",
    ) -> None:
        if reformulation not in ("closed_form", "conic"):
            raise ConfigurationError(
                f"reformulation must be 'closed_form' or 'conic', got {reformulation!r}")
        if reformulation == "conic" and cfg.backend != "cvxpy":
            raise ConfigurationError("the conic reformulation needs backend='cvxpy'")
        super().__init__(model, cfg, obstacles, edges)
        self.reformulation = reformulation
        self._conic: dict[int, CvxpyConicLTVProblem] = {}
        self.last_stage_ambiguity: StageAmbiguity | None = None

    def _radius(self, ambiguity: AmbiguityLike | None) -> float:
        return 0.0 if ambiguity is None else float(ambiguity.radius)

    def stage_ambiguity(self, lin: Linearization,
                        ambiguity: AmbiguityLike | None) -> StageAmbiguity:
        """Stage error atoms ``(N, S, 3)`` and radii ``(N,)`` along the linearization."""
        rho = None if ambiguity is None else residuals(ambiguity)
        return stage_ambiguity(rho, self._radius(ambiguity), lin.A, self.model.m,
                               radius_growth=self.cfg.radius_growth,
                               period=self.cfg.period_atoms, seed=self.cfg.seed)

    def _tightening(self, lin: Linearization, normals: np.ndarray,
                    ambiguity: AmbiguityLike | None) -> np.ndarray:
        sa = self.stage_ambiguity(lin, ambiguity)
        self.last_stage_ambiguity = sa
        return closed_form_tightening(normals, sa.atoms, sa.eps, self.cfg.beta)

    def _solve_backend(self, data: StepData, ambiguity: AmbiguityLike | None) -> RawSolve:
        if self.reformulation == "closed_form" or self.K == 0:
            return self._backend.solve(data)
        sa = self.last_stage_ambiguity
        prob = self._conic.get(sa.n_atoms)
        if prob is None:
            prob = self._conic[sa.n_atoms] = CvxpyConicLTVProblem(self.cfg, self.K, sa.n_atoms)
        prob.set_atoms(sa.atoms, sa.eps)
        return prob.solve(data)


class SampleAverageMPC(DRMPC):
    """Empirical-CVaR MPC over the atoms: the DR-MPC with radius zero.

    Parameters are those of :class:`DRMPC`; the ambiguity set's radius is ignored.
    """

    def _radius(self, ambiguity: AmbiguityLike | None) -> float:
        return 0.0
