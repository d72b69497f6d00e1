"""Build the runtime objects of a scenario: noise, zone map, plant, learner, MPC settings."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from drmpc import MPCConfig
from drmpc.errors import DRMPCError
from learning import ChangeDetection, LearnerConfig, PLearner, unicycle_predictors
from learning.errors import LearningError
from learning.predictors import RobotPredictors
from robots import Unicycle
from robots.errors import ConfigurationError, ShapeError
from scenarios.errors import CampaignError, ScenarioError
from scenarios.loop.run_instants import expected_instants
from scenarios.schema.config import (
    ChangeDetectionSettings,
    GaussianNoiseSpec,
    MixtureNoiseSpec,
    Scenario,
    UniformNoiseSpec,
)
from scenarios.schema.controller_names import is_controller, unknown_controller
from scenarios.schema.robot_kinds import robot_kind, robot_of
from scenarios.sim.noise import GaussianNoise, MixtureNoise, UniformNoise
from scenarios.sim.plant import Plant, UnicycleParams, UnicyclePlant
from scenarios.sim.zones import Zone, ZoneMap

__all__ = ["DEFAULT_CHANGE_DETECTION", "build_learner", "build_noise", "build_plant",
           "build_predictors", "build_zone_map", "change_detection", "check_buildable",
           "learner_sigma", "mpc_config", "plant_rng", "run_seed", "zone_index", "MAX_RUN_SEED"]

DEFAULT_CHANGE_DETECTION = {"recent": 10, "every": 50, "longer": (50, 150), "bound": "chernoff",
                            "level": 1e-3, "locate": True}
"""Change detection of a default-mode learner whose scenario has no
``[learner.change_detection]`` table (``learning.ChangeDetection`` fields; lengths not below
T0 are left out; ``every`` is the MPC period's plant steps, at most 50, so that a test runs
right before each set is read). The recent lengths 10, 50 and 150 see a large jump within a
few transitions and a small one within about 150 (``docs/learning.md``, "Change
detection")."""

_PLANT_STREAM = 0
_ORACLE_STREAM = 1


def build_noise(spec: GaussianNoiseSpec | UniformNoiseSpec | MixtureNoiseSpec, n: int = 3):
    """Return the :mod:`scenarios.sim.noise` law of ``w`` described by ``spec``, on R^n.

    ``n`` is the robot's state dimension (``robot.n``; 3 for both robot kinds).
    """
    if isinstance(spec, GaussianNoiseSpec):
        return GaussianNoise(spec.sigma, n=n)
    if isinstance(spec, UniformNoiseSpec):
        return UniformNoise(spec.half_width, n=n)
    return MixtureNoise(tuple(build_noise(c, n) for c in spec.components),
                        tuple(spec.weights))


def build_zone_map(scenario: Scenario):
    """Return the :class:`scenarios.sim.zones.ZoneMap` of the scenario (first listed zone wins)."""
    zones = tuple(Zone(z.name, z.e, z.vertices()) for z in scenario.zones)
    return ZoneMap(zones, default_e=scenario.road.default_e)


MAX_RUN_SEED = 2**63 - 1
"""Largest seed of a run (the rule of ``drmpc run --seed`` and of a campaign's files,
``scenarios.campaigns.campaign_folder.MAX_SEED``)."""


def run_seed(seed: Any) -> int:
    """Return ``seed`` as an int if it is an integer in ``[0, MAX_RUN_SEED]``, else refuse it.

    A fractional (``1.5``), boolean or text seed was turned into another seed by ``int``
    (``run_scenario(sc, "drmpc", 1.5)`` ran seed 1); numpy integers are accepted.

    Raises
    ------
    ScenarioError
        Naming the seed.
    """
    if isinstance(seed, bool | np.bool_) or not isinstance(seed, int | np.integer):
        raise ScenarioError(f"seed {seed!r}: not an integer (a run's seed is an integer in "
                            f"[0, {MAX_RUN_SEED}])")
    if not 0 <= int(seed) <= MAX_RUN_SEED:
        raise ScenarioError(f"seed {seed!r}: not in [0, {MAX_RUN_SEED}]")
    return int(seed)


def plant_rng(seed: int) -> np.random.Generator:
    """Return the generator of the plant's noise for ``seed``; the same for every controller."""
    return np.random.default_rng([run_seed(seed), _PLANT_STREAM])


def oracle_rng(seed: int) -> np.random.Generator:
    """Return the generator of the oracle's atoms, independent of the plant's noise."""
    return np.random.default_rng([run_seed(seed), _ORACLE_STREAM])


def build_plant(scenario: Scenario, seed: int):
    """Return the plant of the scenario with the noise realization of ``seed``.

    The generic :class:`scenarios.sim.plant.Plant` of the scenario's robot; for the unicycle its
    fast path :class:`~scenarios.sim.plant.UnicyclePlant` (the same bits, tested).
    """
    robot = robot_of(scenario)
    noise = build_noise(scenario.noise, robot.n)
    if isinstance(robot, Unicycle):
        params = UnicycleParams(h=robot.h, r=robot.r, R=robot.R)
        return UnicyclePlant(params, build_zone_map(scenario), noise, plant_rng(seed))
    return Plant(robot, build_zone_map(scenario), noise, plant_rng(seed))


def learner_sigma(scenario: Scenario) -> float:
    """Sub-Gaussian parameter of ``h * w`` given to the learner (metres)."""
    if scenario.learner.sigma is not None:
        return scenario.learner.sigma
    return scenario.timing.h * build_noise(scenario.noise, robot_of(scenario).n
                                           ).subgaussian_sigma


def build_predictors(scenario: Scenario):
    """Return the learner's predictors ``robot.step(., ., e^(i))`` of the scenario's robot.

    The road parameters are the robot kind's (``scenarios.schema.robot_kinds``); for the unicycle
    the paper's three, on the learner's scalar fast path
    (:func:`learning.unicycle_predictors`, tested equal to the generic definition).
    """
    robot, road = robot_of(scenario), robot_kind(scenario).road
    if isinstance(robot, Unicycle):
        return unicycle_predictors(h=robot.h, r=robot.r, R=robot.R, e=road)
    return RobotPredictors(robot, road)


def build_learner(scenario: Scenario):
    """Return the ``learning.PLearner`` of the scenario on its robot kind's predictors."""
    ls = scenario.learner
    config = LearnerConfig(T0=ls.T0, beta=ls.beta, theta=ls.theta,
                           sigma=learner_sigma(scenario), mode=ls.mode,
                           radius_rule=ls.radius_rule, change_detection=change_detection(scenario))
    return PLearner(build_predictors(scenario), config)


def change_detection(scenario: Scenario):
    """Return the ``learning.ChangeDetection`` of the scenario's learner, or None (off).

    Without a ``[learner.change_detection]`` table, :data:`DEFAULT_CHANGE_DETECTION` in
    default mode (off if its ``recent`` is not below T0) and off in paper mode; a table
    changes the fields it names and keeps those defaults for the others (``enabled = false``:
    off).
    """
    ls = scenario.learner
    cd = ls.change_detection
    if cd is None:
        if ls.mode != "default" or DEFAULT_CHANGE_DETECTION["recent"] >= ls.T0:
            return None
        cd = ChangeDetectionSettings()   # its defaults are DEFAULT_CHANGE_DETECTION's (tested)
    if not cd.enabled:
        return None
    fields = cd.model_dump(exclude={"enabled"})
    if cd.longer is None:   # omitted: the default lengths that fit between recent and T0
        fields["longer"] = tuple(r for r in DEFAULT_CHANGE_DETECTION["longer"]
                                 if cd.recent < r < ls.T0)
    else:
        fields["longer"] = tuple(cd.longer)
    if cd.every is None:    # omitted: once per MPC period, at most every 50 plant steps
        fields["every"] = max(1, min(scenario.timing.steps_per_period,
                                     DEFAULT_CHANGE_DETECTION["every"]))
    return ChangeDetection(**fields)


def mpc_config(scenario: Scenario, **overrides: Any):
    """Return the ``drmpc.MPCConfig`` of a scenario (omitted settings keep its defaults).

    Parameters
    ----------
    scenario : Scenario
    **overrides
        Extra ``MPCConfig`` fields (e.g. ``seed``).

    Returns
    -------
    drmpc.MPCConfig
    """
    c = scenario.controller
    w = c.weights
    kwargs: dict[str, Any] = {
        "horizon": c.horizon, "beta": c.beta, "body_radius": scenario.robot.body_radius,
        "v_max": scenario.robot.wheel_speed_max, "v_min": scenario.robot.wheel_speed_min,
    }
    optional = {"w_track": w.track, "w_terminal": w.terminal, "w_effort": w.effort,
                "w_smooth": w.smooth, "w_trust": w.trust, "slack_penalty": w.slack,
                "physical_penalty": w.physical, "cruise_speed": c.cruise_speed,
                "dv_max": c.dv_max, "risk": c.risk, "risk_share": c.risk_share,
                "stage_margins": c.stage_margins, "radius_growth": c.radius_growth,
                "backend": c.backend, "run_risk": c.run_risk, "jump_reserve": c.jump_reserve}
    kwargs.update({k: v for k, v in optional.items() if v is not None})
    if c.run_risk is not None:   # the ledger's instants, along the reference path
        kwargs["run_instants"] = expected_instants(scenario, cruise_speed=c.cruise_speed)
    kwargs.update(overrides)
    return MPCConfig(**kwargs)


def check_buildable(scenario: Scenario, controllers: Iterable[str] = ()) -> None:
    """Build what a run of ``scenario`` needs, turning setting errors into ScenarioError.

    The schema checks each field; the learner's and the controllers' own constructors check
    combinations of them (e.g. wheel-speed limits against the rate limit). Building the
    learner and the ``MPCConfig`` is cheap, so the command line calls this before a run.

    Parameters
    ----------
    scenario : Scenario
    controllers : iterable of str
        Controller names to check (unknown names raise ``CampaignError``).

    Raises
    ------
    ScenarioError
        If the learner or the controller settings are rejected.
    """
    for name in controllers:
        if not is_controller(name):
            raise CampaignError(unknown_controller(name))
    try:
        build_learner(scenario)
    except (LearningError, ConfigurationError, ShapeError) as err:
        raise ScenarioError(f"{scenario.name}: learner settings rejected: {err}") from None
    try:
        mpc_config(scenario)
    except (DRMPCError, ConfigurationError, ShapeError) as err:
        raise ScenarioError(f"{scenario.name}: controller settings rejected: {err}") from None


def zone_index(scenario: Scenario, positions: np.ndarray) -> np.ndarray:
    """Index of the zone containing each position (-1: default road), shape ``(K,)``.

    The plant's own lookup (:meth:`scenarios.sim.zones.ZoneMap.index_at`, vectorized): closed
    zones, the first listed zone wins.
    """
    return build_zone_map(scenario).index_at(positions)
