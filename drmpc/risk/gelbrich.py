"""Mean-covariance (Gelbrich, type-2) ambiguity: worst-case CVaR over first and second moments.

The set: every law of the period error whose mean lies in the model-error set (the image of
the learner's parameter ellipsoid, :mod:`drmpc.risk.model_error`) and whose covariance is
below the noise bound ``Sigma`` (:mod:`drmpc.risk.noise`). For one mean ``mu`` and one
covariance ``Sigma`` (a Gelbrich ball of radius 0), the worst-case CVaR of ``a^T xi`` over
all laws with these moments is ``a^T mu + kappa sqrt(a^T Sigma a)``, ``kappa =
sqrt((1 - beta)/beta)``, and equals the worst-case VaR (Zymler, Kuhn and Rustem 2013,
Thm 2.2, after El Ghaoui, Oks and Oustry 2003); it grows with ``Sigma`` and is maximized over
the mean set by the support function ``r_a``. With the union-bound split of beta
(``beta_w = (1 - share) beta`` for the law, ``delta = share beta`` for the mean set),

    a . pbar_1 + r_a + sqrt((1 - beta_w)/beta_w) s_a <= b   implies   P(a . p_1 > b) <= beta

for every noise law of that covariance bound: no Gaussian approximation, no sub-Gaussian
tail; the price is the Chebyshev factor (4.36 against 1.96 at ``beta_w = 0.05``).
"""

from __future__ import annotations

from dataclasses import dataclass

from drmpc.backend import Tightening
from drmpc.risk.base import RiskContext
from drmpc.risk.split import stage_tightening

__all__ = ["GelbrichRule"]


@dataclass(frozen=True)
class GelbrichRule:
    """Worst-case CVaR over the mean-covariance set (see the module docstring).

    Attributes
    ----------
    name : str
        ``"gelbrich"``.
    """

    name: str = "gelbrich"
    uses_atoms: bool = False

    def tightening(self, ctx: RiskContext) -> Tightening:
        """Return ``tau = r + sqrt((1 - beta_w)/beta_w) s`` (m), shape ``(N, K)``."""
        return stage_tightening(ctx, "chebyshev", True)
