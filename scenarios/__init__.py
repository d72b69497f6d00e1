"""The application layer: scenarios, the closed loop, comparisons, campaigns and plots.

Public API::

    from scenarios import ClosedLoopResult, load_scenario, run_metrics, run_scenario, to_dataframe
    sc = load_scenario("three_zones")            # a library name or a .toml path
    result = run_scenario(sc, "drmpc", seed=0)   # plant + learner + controller, paired noise
    run_metrics(result), to_dataframe(result), result.save("out"), ClosedLoopResult.load("out")
    write_run(result, "out")                     # what `drmpc run` writes, figures too

Campaigns: :func:`scenarios.campaigns.campaign.run_campaign`; figures:
:mod:`scenarios.reporting.plots`; the command line: ``drmpc --help`` (:mod:`scenarios.cli`).
The subpackages, by role, from the leaf up (``docs/architecture.md``): :mod:`scenarios.io`,
:mod:`scenarios.schema`, :mod:`scenarios.sim`, :mod:`scenarios.loop`,
:mod:`scenarios.analysis`, :mod:`scenarios.campaigns`, :mod:`scenarios.reporting`, and the
commands' own :mod:`scenarios.logs`, :mod:`scenarios.bags`, :mod:`scenarios.paper`.

The names are imported on first use (PEP 562), so that ``import scenarios.<module>`` (the
command line, every Dask worker) does not import pandas, scipy.stats and the rest of the
package it does not use.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the lazy names below, for type checkers and editors
    from scenarios.analysis.evaluation import run_metrics
    from scenarios.analysis.timeseries import to_dataframe
    from scenarios.campaigns.campaign import RunSpec, run_campaign
    from scenarios.comparison import write_comparison
    from scenarios.errors import (
        CampaignError,
        ResultFormatError,
        ScenarioError,
        ScenarioPackageError,
    )
    from scenarios.loop.closed_loop import closed_loop, run_scenario
    from scenarios.loop.controllers import CONTROLLERS, build_controller, controller_names
    from scenarios.loop.result import ClosedLoopResult
    from scenarios.outputs import write_run
    from scenarios.schema.config import Scenario, load_scenario
    from scenarios.schema.library import DEFAULT_SCENARIO, list_scenarios

_LAZY = {
    "CONTROLLERS": "scenarios.loop.controllers",
    "CampaignError": "scenarios.errors",
    "ClosedLoopResult": "scenarios.loop.result",
    "DEFAULT_SCENARIO": "scenarios.schema.library",
    "ResultFormatError": "scenarios.errors",
    "RunSpec": "scenarios.campaigns.campaign",
    "Scenario": "scenarios.schema.config",
    "ScenarioError": "scenarios.errors",
    "ScenarioPackageError": "scenarios.errors",
    "build_controller": "scenarios.loop.controllers",
    "closed_loop": "scenarios.loop.closed_loop",
    "controller_names": "scenarios.loop.controllers",
    "list_scenarios": "scenarios.schema.library",
    "load_scenario": "scenarios.schema.config",
    "run_campaign": "scenarios.campaigns.campaign",
    "run_metrics": "scenarios.analysis.evaluation",
    "run_scenario": "scenarios.loop.closed_loop",
    "to_dataframe": "scenarios.analysis.timeseries",
    "write_comparison": "scenarios.comparison",
    "write_run": "scenarios.outputs",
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
    "write_comparison",
    "write_run",
]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'scenarios' has no attribute {name!r}")
    # on demand (PEP 562): `import scenarios.<module>` loads no other part of the package
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value   # later accesses are plain attribute lookups
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
