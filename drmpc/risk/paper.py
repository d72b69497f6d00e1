"""The paper's construction: a type-1 Wasserstein ball of radius ``m eps_hat`` and CVaR.

The stage error atoms and radii come from the learner's one-step residuals and radius
(:func:`drmpc.horizon.stage_ambiguity`: overlapping block sums, bootstrap over the horizon,
``eps_1 = m eps_hat``); the margin is the worst-case CVaR over the ball,
``tau_jk = CVaR_beta(a_jk^T e_j) + eps_j ||a_jk|| / beta``
(:func:`drmpc.risk.wasserstein_cvar.closed_form_tightening`). Kept selectable by name
(``MPCConfig(risk="paper")``); with ``radius=0`` it is the sample average's rule
(:class:`~drmpc.SampleAverageMPC`: the empirical CVaR of the atoms). ``docs/formulation.md``
section 4 explains why its ``1/beta`` multiplier of the radius cannot be calibrated.
"""

from __future__ import annotations

from dataclasses import dataclass

from drmpc.backend import Tightening
from drmpc.horizon import StageAmbiguity, stage_ambiguity
from drmpc.risk.base import RiskContext, by_level
from drmpc.risk.wasserstein_cvar import closed_form_tightening

__all__ = ["PaperRule", "paper_stage_ambiguity"]


def paper_stage_ambiguity(ctx: RiskContext, eps_hat: float | None = None) -> StageAmbiguity:
    """Stage error atoms and radii of the paper's construction along the plan.

    Parameters
    ----------
    ctx : RiskContext
    eps_hat : float or None
        One-step radius to use (default: the set's, ``ctx.inputs.eps_hat``; 0 gives the
        sample-average controller).

    Returns
    -------
    StageAmbiguity
    """
    cfg = ctx.cfg
    radius = ctx.inputs.eps_hat if eps_hat is None else eps_hat
    return stage_ambiguity(ctx.inputs.residuals, radius, ctx.lin.A, ctx.steps_per_period,
                           radius_growth=cfg.radius_growth, period=cfg.period_atoms,
                           seed=cfg.seed)


@dataclass(frozen=True)
class PaperRule:
    """``CVaR_beta(a^T e_j) + eps_j ||a|| / beta`` over the block-sum atoms (the paper's rule).

    Attributes
    ----------
    name : str
        ``"paper"`` (registered); ``"sample-average"`` for the sample average's instance.
    radius : float or None
        The one-step radius ``eps_hat`` (m) to use instead of the set's; ``None``: the set's
        (the paper's rule); ``0``: the sample average (empirical CVaR of the atoms).
    """

    name: str = "paper"
    radius: float | None = None
    uses_atoms: bool = True

    def stage_ambiguity(self, ctx: RiskContext) -> StageAmbiguity:
        """Return the stage error atoms and radii this rule tightens with."""
        return paper_stage_ambiguity(ctx, self.radius)

    def tightening(self, ctx: RiskContext) -> Tightening:
        """Return the closed-form worst-case CVaR margins and the stage ambiguity."""
        sa = self.stage_ambiguity(ctx)
        tau = by_level(ctx.levels, ctx.normals.shape[:2], lambda beta: closed_form_tightening(
            ctx.normals, sa.atoms, sa.eps, beta, ctx.position_components))
        return Tightening(tau=tau, stage_ambiguity=sa)
