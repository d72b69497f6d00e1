"""The risk layer: how an ambiguity set becomes the margins ``tau_jk`` of the constraints.

One construction per module, each a :class:`~drmpc.risk.base.RiskRule` selected by name
(``MPCConfig.risk``; :data:`RULES`):

================== ============================================================ ==========
name               stage-1 margin of ``a . p_1 <= b``                            module
================== ============================================================ ==========
``split``          ``r_a + z_{1-beta_w} s_a``: W-infinity ball (bounded           split
                   translation) of the model error + Gaussian quantile of the
                   period noise (default)
``subgaussian``    ``r_a + sqrt(2 ln(1/beta_w)) s_a``: the same, sub-Gaussian    split
                   tail (no Gaussian approximation)
``gelbrich``       ``r_a + sqrt((1-beta_w)/beta_w) s_a``: mean-covariance          gelbrich
                   (Gelbrich) ambiguity, worst-case CVaR = VaR
``noise-quantile`` ``z_{1-beta} s_a``: no model error, the whole beta to the       split
                   noise (the oracle's rule)
``paper``          ``CVaR_beta(a^T e) + m eps_hat / beta``: type-1 Wasserstein     paper
                   ball + CVaR (the paper's construction)
``exact-w1``       the paper's ball with the exact Wasserstein chance             exact_w1
                   constraint (Chen, Kuhn and Wiesemann; Xie) instead of CVaR
================== ============================================================ ==========

``r_a`` is the support function of the learner's parameter confidence ellipsoid in the
direction ``(dF/dalpha)^T a`` (:mod:`drmpc.risk.model_error`), ``s_a`` the standard deviation
bound of the period noise along ``a`` (:mod:`drmpc.risk.noise`), ``beta_w = (1 - share)
beta`` and ``delta = share beta`` the union-bound split. ``docs/formulation.md`` section 4
has the proofs and what each one assumes.
"""

from drmpc.risk.base import RULES, RiskContext, RiskInputs, RiskRule, get_rule, read_risk_inputs
from drmpc.risk.wasserstein_cvar import (
    closed_form_tightening,
    conic_worst_case_cvar,
    conic_worst_case_cvar_constraint,
    worst_case_cvar,
)

__all__ = ["RULES", "RiskContext", "RiskInputs", "RiskRule", "closed_form_tightening",
           "conic_worst_case_cvar", "conic_worst_case_cvar_constraint", "get_rule",
           "read_risk_inputs", "worst_case_cvar"]
