"""The application layer: scenarios, the closed loop, comparisons, campaigns and plots.

Public API::

    from scenarios import ClosedLoopResult, load_scenario, run_metrics, run_scenario, to_dataframe
    sc = load_scenario("three_zones")            # a library name or a .toml path
    result = run_scenario(sc, "drmpc", seed=0)   # plant + learner + controller, paired noise
    run_metrics(result), to_dataframe(result), result.save("out"), ClosedLoopResult.load("out")

Campaigns: :func:`scenarios.campaign.run_campaign`; figures: :mod:`scenarios.plots`;
the command line: ``drmpc --help`` (:mod:`scenarios.cli`).

The names are imported on first use (PEP 562), so that ``import scenarios.<module>`` (the
command line, every Dask worker) does not import pandas, scipy.stats and the rest of the
package it does not use. ``closed_loop`` and ``run_scenario`` are imported at once: the
function ``closed_loop`` shares its name with the module :mod:`scenarios.closed_loop`, and
importing that module would otherwise make ``scenarios.closed_loop`` the module.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from scenarios.closed_loop import closed_loop, run_scenario

if TYPE_CHECKING:  # the lazy names below, for type checkers and editors
    from scenarios.campaign import RunSpec, run_campaign
    from scenarios.config import Scenario, load_scenario
    from scenarios.controllers import CONTROLLERS, build_controller, controller_names
    from scenarios.errors import (
        CampaignError,
        ResultFormatError,
        ScenarioError,
        ScenarioPackageError,
    )
    from scenarios.evaluation import run_metrics
    from scenarios.library import DEFAULT_SCENARIO, list_scenarios
    from scenarios.result import ClosedLoopResult
    from scenarios.timeseries import to_dataframe

_LAZY = {
    "CONTROLLERS": "scenarios.controllers",
    "CampaignError": "scenarios.errors",
    "ClosedLoopResult": "scenarios.result",
    "DEFAULT_SCENARIO": "scenarios.library",
    "ResultFormatError": "scenarios.errors",
    "RunSpec": "scenarios.campaign",
    "Scenario": "scenarios.config",
    "ScenarioError": "scenarios.errors",
    "ScenarioPackageError": "scenarios.errors",
    "build_controller": "scenarios.controllers",
    "controller_names": "scenarios.controllers",
    "list_scenarios": "scenarios.library",
    "load_scenario": "scenarios.config",
    "run_campaign": "scenarios.campaign",
    "run_metrics": "scenarios.evaluation",
    "to_dataframe": "scenarios.timeseries",
}
"""Public name -> module that defines it (imported on first access)."""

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


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'scenarios' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value   # later accesses are plain attribute lookups
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
