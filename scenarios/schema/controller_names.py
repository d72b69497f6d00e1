"""The names of the controllers a user can compare, with their one-line descriptions.

The one list of the names: the schema's ``[controller] default`` is checked against it, the
command line's help texts and the reports print it. It imports nothing of the application,
so the schema does not import the controllers to validate a name. What each name builds (its
policy and its feed) is :data:`scenarios.loop.controllers.CONTROLLERS`, one
``ControllerSpec`` per name here, in this order (``tests/test_registries.py``).
"""

from __future__ import annotations

from types import MappingProxyType

__all__ = ["COMPARE_DEFAULT", "CONTROLLER_DESCRIPTIONS", "ORACLE_DESCRIPTION", "is_controller",
           "unknown_controller"]

ORACLE_DESCRIPTION = (
    "reference with perfect knowledge at the same per-step beta and stage margins as drmpc: "
    "knows alpha* of the zone it is in (not the next one) and the noise law, so no "
    "model-error margin and the whole beta to the true period noise (z_{1-beta} times its "
    "std); it spends its per-step budget, it does not promise fewer collisions per run")
"""What ``oracle`` is (issue 17; ``docs/formulation.md`` section 4.6)."""

CONTROLLER_DESCRIPTIONS = MappingProxyType({
    "nominal": "nominal MPC on the learned mean model (certainty equivalent)",
    "nominal-smooth": "nominal MPC on the fixed smooth-road model alpha = (1, 0, 0); does "
                      "not learn",
    "sample-average": "sample-average CVaR MPC: learned atoms, radius 0",
    "drmpc": "DR-MPC on the learned set, the scenario's risk construction (default split: "
             "model error in a W-infinity ball + period-noise quantile)",
    "drmpc-paper": "the paper's DR-MPC: W1 ball of radius m eps_hat + CVaR on the learned set",
    "drmpc-exact-w1": "the paper's W1 ball with the exact chance constraint "
                      "(Chen-Kuhn-Wiesemann) instead of CVaR",
    "drmpc-split": "DR-MPC, split construction: model error in a W-infinity ball + Gaussian "
                   "period-noise quantile",
    "drmpc-subgaussian": "DR-MPC, split construction with the sub-Gaussian tail (no Gaussian "
                         "approximation)",
    "drmpc-gelbrich": "DR-MPC, mean-covariance (Gelbrich) ambiguity: model-error mean set + "
                      "Chebyshev factor",
    "oracle": ORACLE_DESCRIPTION,
    "oracle-quantile": "the same controller as oracle (the name benchmarks/calibration.py "
                       "uses)",
    "nonlinear": "nonlinear nominal MPC (CasADi + IPOPT) on the learned mean model",
    "open-loop": "the paper's open-loop wheel-speed plan v = 10 -/+ 0.5 sin(20 h pi t); no "
                 "solve",
})
"""Every controller's name (in the order of the help texts) and its one-line description."""

COMPARE_DEFAULT = ("nominal", "nominal-smooth", "sample-average", "drmpc", "oracle")
"""Controllers compared by ``drmpc compare`` when none are named."""


def unknown_controller(name: str) -> str:
    """Return the message of an unknown controller name (the schema's and the CLI's)."""
    return f"unknown controller {name!r}; choose from {', '.join(CONTROLLER_DESCRIPTIONS)}"


def is_controller(name: str) -> bool:
    """Whether ``name`` is a controller's name (read at each call: a test may add one)."""
    return name in CONTROLLER_DESCRIPTIONS
