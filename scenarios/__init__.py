"""The application layer: scenarios, the closed loop, comparisons, campaigns and plots.

Public API::

    from scenarios import ClosedLoopResult, load_scenario, run_metrics, run_scenario, to_dataframe
    sc = load_scenario("three_zones")            # a library name or a .toml path
    result = run_scenario(sc, "drmpc", seed=0)   # plant + learner + controller, paired noise
    run_metrics(result), to_dataframe(result), result.save("out"), ClosedLoopResult.load("out")

Campaigns: :func:`scenarios.campaign.run_campaign`; figures: :mod:`scenarios.plots`;
the command line: ``drmpc --help`` (:mod:`scenarios.cli`).
"""

from scenarios.campaign import RunSpec, run_campaign
from scenarios.closed_loop import closed_loop, run_scenario
from scenarios.config import Scenario, load_scenario
from scenarios.controllers import CONTROLLERS, build_controller, controller_names
from scenarios.errors import CampaignError, ResultFormatError, ScenarioError, ScenarioPackageError
from scenarios.evaluation import run_metrics
from scenarios.library import DEFAULT_SCENARIO, list_scenarios
from scenarios.result import ClosedLoopResult
from scenarios.timeseries import to_dataframe

__all__ = [
    "CONTROLLERS",
    "CampaignError",
    "ClosedLoopResult",
    "DEFAULT_SCENARIO",
    "ResultFormatError",
    "RunSpec",
    "Scenario",
    "ScenarioError",
    "ScenarioPackageError",
    "build_controller",
    "closed_loop",
    "controller_names",
    "list_scenarios",
    "load_scenario",
    "run_campaign",
    "run_metrics",
    "run_scenario",
    "to_dataframe",
]
