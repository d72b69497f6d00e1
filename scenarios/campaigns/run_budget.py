"""A campaign's run-budget variants: ``--run-risks`` and ``--clearances`` of ``drmpc compare``.

``[controller] run_risk = delta`` asks for at most ``delta`` of the runs with any violation of
the constraints at the period ends (the DR-MPC's ledger, :mod:`drmpc.risk.ledger`; the
instants it spreads over: :mod:`scenarios.loop.run_instants`). Here: the variants of a
scenario at other budgets or planner clearances, and the keys of the run-level tables.
"""

from __future__ import annotations

import logging
import math

from pydantic import ValidationError

from scenarios.campaigns.runspec import RunSpec, resolve
from scenarios.errors import CampaignError
from scenarios.loop.controllers import CONTROLLERS
from scenarios.schema.config import Scenario, format_validation_error

__all__ = ["CLEARANCE_SUFFIX", "RISK_SUFFIX", "parse_clearances", "parse_run_risks",
           "plans_its_path", "reads_run_risk", "planner_clearance", "run_level_keys",
           "variant_family", "variant_specs", "with_clearance", "with_run_risk"]

RISK_SUFFIX = "-risk"
"""Separator of a run-budget variant's name: ``three_zones`` at 0.01 is ``three_zones-risk0.01``."""
CLEARANCE_SUFFIX = "-clear"
"""Separator of a planner-clearance variant's name (``three_zones_goal-clear0.05``)."""
MAX_VARIANTS = 20
"""Most values one ``--run-risks`` or ``--clearances`` argument may name."""


def parse_run_risks(text: str) -> list[float]:
    """Parse ``--run-risks``: comma-separated run budgets in (0, 1), e.g. ``"0.01,0.05,0.2"``.

    Raises
    ------
    CampaignError
        One line naming the option and the bad value.
    """
    return _parse_values(text, "--run-risks", low=0.0, high=1.0, high_open=True,
                         what="a run budget is the probability that a run has any "
                              "collision", example="0.01,0.05,0.2")


def parse_clearances(text: str) -> list[float]:
    """Parse ``--clearances``: comma-separated planner clearances (m), each in [0, 10].

    Raises
    ------
    CampaignError
        One line naming the option and the bad value.
    """
    return _parse_values(text, "--clearances", low=None, high=10.0, high_open=False,
                         what="a clearance is metres kept from the obstacles",
                         example="0,0.025,0.05,0.1,0.2")


def _parse_values(text: str, option: str, low: float | None, high: float, high_open: bool,
                  what: str, example: str) -> list[float]:
    form = f"expected comma-separated numbers, e.g. {option} {example}"
    parts = [p.strip() for p in str(text).split(",") if p.strip()]
    if not parts:
        raise CampaignError(f"{option} {text!r}: names no value ({form})")
    if len(parts) > MAX_VARIANTS:
        raise CampaignError(f"{option}: {len(parts)} values, more than {MAX_VARIANTS}")
    values = []
    for part in parts:
        try:
            value = float(part)
        except ValueError:
            raise CampaignError(f"{option} {text!r}: {part!r} is not a number ({form})"
                                ) from None
        bad_low = (value <= 0.0) if low is not None else (value < 0.0)
        bad_high = value >= high if high_open else value > high
        if not math.isfinite(value) or bad_low or bad_high:
            span = f"strictly between 0 and {high:g}" if low is not None else \
                f"between 0 and {high:g}"
            raise CampaignError(f"{option} {text!r}: {part} is not {span} ({what})")
        values.append(value)
    return list(dict.fromkeys(values))


def variant_family(name: str) -> str:
    """Return the scenario a run-budget or clearance variant name belongs to (or ``name``)."""
    for suffix in (RISK_SUFFIX, CLEARANCE_SUFFIX):
        head, sep, tail = name.rpartition(suffix)
        if sep and head:
            try:
                float(tail)
            except ValueError:
                continue
            return head
    return name


def _variant(scenario: Scenario, suffix: str, value: float, path: tuple[str, str]
             ) -> Scenario:
    name = f"{scenario.name}{suffix}{float(value)!r}"
    data = scenario.model_dump()
    data["name"] = name
    data[path[0]][path[1]] = float(value)
    try:
        return Scenario.model_validate(data)
    except ValidationError as err:
        raise CampaignError(f"the variant {name} of scenario {scenario.name!r} is not a "
                            "valid scenario: " + format_validation_error(err, name)
                            + " (give the scenario a shorter name)") from None


def with_run_risk(scenario: Scenario, delta: float) -> Scenario:
    """Return the variant with ``controller.run_risk = delta`` (``<name>-risk<delta>``)."""
    return _variant(scenario, RISK_SUFFIX, delta, ("controller", "run_risk"))


def with_clearance(scenario: Scenario, clearance: float) -> Scenario:
    """Return the variant with the hand ``planner.clearance`` (``<name>-clear<clearance>``)."""
    return _variant(scenario, CLEARANCE_SUFFIX, clearance, ("planner", "clearance"))


def reads_run_risk(controller: str) -> bool:
    """Whether controller ``controller`` spends a run budget (a :class:`drmpc.DRMPC`).

    The sample-average MPC keeps its per-step beta (``drmpc.SampleAverageMPC``: no tail to
    invert, so a charge would bound nothing).
    """
    if controller not in CONTROLLERS:
        return False
    policy = CONTROLLERS[controller].policy
    return bool(getattr(policy, "args", None)) and policy.args[0] == "DRMPC"


def plans_its_path(scenario: Scenario) -> bool:
    """Whether the reference planner makes the scenario's path (a goal without a path)."""
    return scenario.goal.path is None and scenario.planner.enabled


def variant_specs(specs: list, run_risks: list[float] | None,
                  clearances: list[float] | None) -> list:
    """Return the run-budget and clearance variants of a campaign's base runs.

    Each base run ``(scenario, controller, seed)`` gets a variant at each run budget if its
    controller spends one (:func:`reads_run_risk`), and one at each clearance if the planner
    makes its scenario's path (:func:`plans_its_path`; others are skipped with a warning).
    A value equal to the scenario's own is not run again: the base run is that point.

    Parameters
    ----------
    specs : list of scenarios.campaigns.runspec.RunSpec
        Resolved base runs (no beta variant).
    run_risks, clearances : list of float or None

    Returns
    -------
    list of scenarios.campaigns.runspec.RunSpec
        Resolved, in the order scenario, variant, controller, seed.
    """
    out, skipped = [], set()
    configs: dict[tuple[str, str, float], Scenario] = {}
    for kind, values in (("risk", run_risks or []), ("clear", clearances or [])):
        for value in values:
            for spec in specs:
                base = spec.config
                if kind == "risk" and not reads_run_risk(spec.controller):
                    continue
                if kind == "clear" and not plans_its_path(base):
                    skipped.add(base.name)
                    continue
                own = base.controller.run_risk if kind == "risk" else planner_clearance(base)
                if own is not None and float(own) == float(value):
                    continue          # the base run is that variant already
                key = (base.name, kind, value)
                if key not in configs:
                    configs[key] = (with_run_risk(base, value) if kind == "risk"
                                    else with_clearance(base, value))
                out.append(resolve(RunSpec(spec.scenario, spec.controller, spec.seed,
                                           config=configs[key])))
    if skipped:
        logging.getLogger(__name__).warning(
            "--clearances: skipped %s (a drawn path: the planner is not used)",
            ", ".join(sorted(skipped)))
    return out


def planner_clearance(scenario: Scenario) -> float:
    """Return the obstacle clearance (m) the planner keeps (``[planner] clearance``)."""
    value = scenario.planner.clearance
    return 0.0 if value is None else float(value)


def run_level_keys(scenario: Scenario, controller: str) -> dict:
    """Return what a run's ``metrics.json`` records for the run-level frontier.

    ``run_family`` (the scenario the run is a variant of, :func:`variant_family`),
    ``controller_run_risk`` (the run budget the controller spent, ``None`` if it did not
    spend one) and ``planner_clearance`` (m; ``None`` if the planner made no path).
    """
    delta = scenario.controller.run_risk if reads_run_risk(controller) else None
    return {"run_family": variant_family(scenario.name),
            "controller_run_risk": None if delta is None else float(delta),
            "planner_clearance": planner_clearance(scenario) if plans_its_path(scenario)
            else None}
