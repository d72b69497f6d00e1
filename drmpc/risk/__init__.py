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

from collections.abc import Mapping
from types import MappingProxyType

from drmpc.errors import ConfigurationError
from drmpc.risk.base import RiskContext, RiskInputs, RiskRule, read_risk_inputs
from drmpc.risk.exact_w1 import ExactW1Rule
from drmpc.risk.gelbrich import GelbrichRule
from drmpc.risk.paper import PaperRule
from drmpc.risk.split import SplitRule
from drmpc.risk.wasserstein_cvar import closed_form_tightening, worst_case_cvar

RULES: Mapping[str, RiskRule] = MappingProxyType({rule.name: rule for rule in (
    SplitRule("split", tail="gaussian"),
    SplitRule("subgaussian", tail="subgaussian"),
    GelbrichRule(),
    SplitRule("noise-quantile", tail="gaussian", model_error=False),
    PaperRule(),
    ExactW1Rule(),
)})
"""Every construction by name, built once when the package is imported (read-only).

The one list of the names: ``MPCConfig.risk`` is checked against it and the scenario
schema's ``[controller] risk`` takes its choices from it; the table above is tested equal to
it (``tests/test_registries.py``). A new construction is one line here."""


def get_rule(name: str) -> RiskRule:
    """Return the construction called ``name``.

    Raises
    ------
    ConfigurationError
        If there is none.
    """
    try:
        return RULES[name]
    except KeyError:
        raise ConfigurationError(f"unknown risk construction {name!r}; choose from "
                                 f"{', '.join(RULES)}") from None


__all__ = ["RULES", "ExactW1Rule", "GelbrichRule", "PaperRule", "RiskContext", "RiskInputs",
           "RiskRule", "SplitRule", "closed_form_tightening", "get_rule",
           "read_risk_inputs", "worst_case_cvar"]
