"""The Wasserstein distributionally robust CVaR MPC and its sample-average special case."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np

from drmpc.ambiguity import AmbiguityLike, read_ambiguity
from drmpc.backend import RawSolve, StepData, Tightening
from drmpc.config import MPCConfig
from drmpc.controllers.base import ConvexMPC
from drmpc.errors import ConfigurationError
from drmpc.geometry import HalfSpace, Obstacle
from drmpc.horizon import StageAmbiguity, stage_ambiguity
from drmpc.model import Linearization, ParametricModel
from drmpc.risk import closed_form_tightening

__all__ = ["DRMPC", "SampleAverageMPC"]


class DRMPC(ConvexMPC):
    """DR-MPC: worst-case CVaR_beta <= 0 over a type-1 Wasserstein ball, every stage.

    For every obstacle (linearized) and road edge ``a . p <= b`` at every stage ``j`` the
    controller imposes ``sup_{Q in B_{eps_j}(P_j)} CVaR_beta^Q(a . p_j - b) <= 0`` (softened
    by an exact L1 penalty), ``P_j`` the empirical distribution of the stage error atoms
    ``e_j^(s)`` around the planned position. It implies ``P(a . p_j > b) <= beta`` for every
    distribution in the ball. See ``docs/formulation.md``.

    Parameters
    ----------
    model : ParametricModel
        The parameterized model (e.g. :class:`~drmpc.UnicycleModel`).
    cfg : MPCConfig
        Controller settings (``cfg.backend`` picks the direct Clarabel path or cvxpy).
    obstacles : sequence of Obstacle
        Static circular obstacles.
    edges : sequence of HalfSpace
        Road edges.
    reformulation : {"closed_form", "conic"}
        ``"closed_form"``: the deterministic tightening ``CVaR + eps ||a|| / beta`` (fast);
        ``"conic"``: the general conic program of Mohajerin Esfahani and Kuhn (2018,
        Cor. 5.1), size growing with the number of atoms ``S`` (reference; needs
        ``cfg.backend = "cvxpy"``).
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
        super().__init__(model, cfg, obstacles, edges)
        self.reformulation = reformulation
        self._conic: dict = {}

    def _one_step_radius(self, radius: float) -> float:
        """Return the one-step radius ``eps_hat`` used (m)."""
        return radius

    def _read_ambiguity(self, ambiguity: object) -> tuple[np.ndarray, float] | None:
        if ambiguity is None:
            return None
        return read_ambiguity(ambiguity, self.model.n)

    def stage_ambiguity(self, lin: Linearization,
                        ambiguity: AmbiguityLike | None) -> StageAmbiguity:
        """Stage error atoms ``(N, S, n)`` and radii ``(N,)`` along the linearization.

        Raises
        ------
        ShapeError, ConfigurationError
            If ``ambiguity`` is malformed (see :func:`drmpc.ambiguity.read_ambiguity`).
        """
        return self._stage_ambiguity(lin, self._read_ambiguity(ambiguity))

    def _stage_ambiguity(self, lin: Linearization,
                         amb: tuple[np.ndarray, float] | None) -> StageAmbiguity:
        rho, radius = (None, 0.0) if amb is None else amb
        cfg = self.cfg
        return stage_ambiguity(rho, self._one_step_radius(radius), lin.A,
                               self.model.steps_per_period, radius_growth=cfg.radius_growth,
                               period=cfg.period_atoms, seed=cfg.seed)

    def _tightening(self, lin: Linearization, normals: np.ndarray,
                    ambiguity: tuple[np.ndarray, float] | None) -> Tightening:
        sa = self._stage_ambiguity(lin, ambiguity)
        tau = closed_form_tightening(normals, sa.atoms, sa.eps, self.cfg.beta,
                                     self.model.position_components)
        return Tightening(tau=tau, stage_ambiguity=sa)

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
    """Empirical-CVaR MPC over the atoms: the DR-MPC with radius zero.

    Parameters are those of :class:`DRMPC`; the ambiguity set's radius is ignored (but
    validated).
    """

    def _one_step_radius(self, radius: float) -> float:
        return 0.0
