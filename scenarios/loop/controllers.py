"""The controllers a user can compare: a policy and a feed for each name.

Every controller is a *policy* (:mod:`scenarios.loop.policies`: what decides the wheel speeds,
usually a :mod:`drmpc` controller) and a *feed* (:mod:`scenarios.loop.feeds`: where its weights
``alpha`` and its ambiguity set come from, and whether the learner runs), both chosen here,
once, when the controller is built.

================= ========================== ================ ============================
name              policy                     feed             alpha; ambiguity set
================= ========================== ================ ============================
nominal           ``drmpc.NominalMPC``       LearnedMeanFeed  learned; none
nominal-smooth    ``drmpc.NominalMPC``       FixedMeanFeed    (1, 0, 0); none; no learning
sample-average    ``drmpc.SampleAverageMPC`` LearnedSetFeed   learned; learned atoms,
                                                              radius unused
drmpc             ``drmpc.DRMPC``            LearnedSetFeed   learned; the learner's set
                                                              (residuals, eps_hat, sigma,
                                                              parameter ellipsoid), the
                                                              scenario's risk construction
drmpc-paper       ``drmpc.DRMPC``            LearnedSetFeed   the same with risk "paper"
drmpc-exact-w1    ``drmpc.DRMPC``            LearnedSetFeed   the same with risk "exact-w1"
drmpc-split       ``drmpc.DRMPC``            LearnedSetFeed   the same with risk "split"
drmpc-subgaussian ``drmpc.DRMPC``            LearnedSetFeed   the same with risk
                                                              "subgaussian"
drmpc-gelbrich    ``drmpc.DRMPC``            LearnedSetFeed   the same with risk "gelbrich"
oracle            ``drmpc.DRMPC``            OracleFeed       alpha* of the zone it is in;
                  (``noise-quantile``)                        the noise's std: no model
                                                              error, the whole beta to the
                                                              true period noise (z_{1-beta}
                                                              times its std), the same beta
                                                              and stage margins as drmpc
oracle-quantile   the same as ``oracle``     OracleFeed       (the name that
                                                              benchmarks/calibration.py uses)
nonlinear         ``drmpc.NonlinearMPC``     LearnedMeanFeed  learned; none (IPOPT)
open-loop         the paper's wheel plan     LearnedMeanFeed  learned (recorded only); none
================= ========================== ================ ============================

A new controller is its name and description in
:data:`scenarios.schema.controller_names.CONTROLLER_DESCRIPTIONS` and one :class:`ControllerSpec`
line in :data:`CONTROLLERS`: a policy factory
``(scenario, seed) -> Policy`` (for a :mod:`drmpc` class, ``partial(mpc_policy, "Name")``;
``partial(mpc_policy, "Name", extra=lambda sol: {...})`` also records values of each
solution) and a feed factory ``scenario -> Feed``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import lru_cache, partial
from typing import Any

import numpy as np

import drmpc
from scenarios.errors import CampaignError
from scenarios.loop.build import mpc_config
from scenarios.loop.feeds import Feed, FixedMeanFeed, LearnedMeanFeed, LearnedSetFeed, OracleFeed
from scenarios.loop.policies import MPCPolicy, OpenLoopPolicy, Policy
from scenarios.loop.reference import scenario_reference
from scenarios.schema.config import Scenario
from scenarios.schema.controller_names import (
    COMPARE_DEFAULT,
    CONTROLLER_DESCRIPTIONS,
    ORACLE_DESCRIPTION,
    unknown_controller,
)
from scenarios.schema.robot_kinds import robot_kind, robot_of
from scenarios.sim.plant import paper_wheel_plan

__all__ = ["COMPARE_DEFAULT", "CONTROLLERS", "ORACLE_DESCRIPTION", "BuiltController",
           "ControllerSpec", "build_controller", "controller_lines", "controller_names",
           "get_spec", "mpc_policy", "open_loop_policy", "solution_extra"]


def solution_extra(solution: Any) -> dict[str, Any]:
    """Return what every MPC records per instant beyond the result's fields (``extra``).

    ``constraint_level`` and ``stage1_level`` (:data:`drmpc.solution.CONSTRAINT_LEVELS`:
    which level of the constraints the plan kept) and, where the risk construction splits
    its margin, the stage-1 margins' model-error and noise parts ``tau_model``,
    ``tau_noise`` (m, one per constraint); with a run budget, the ledger's values
    ``ledger_<name>`` (``drmpc.MPCSolution.ledger``: rate, levels, charge, remaining, ...).
    """
    out: dict[str, Any] = {"constraint_level": str(solution.constraint_level),
                           "stage1_level": str(solution.stage1_level)}
    parts = getattr(solution, "tightening_parts", {}) or {}
    for name in ("model", "noise"):
        part = parts.get(name)
        if part is not None and np.ndim(part) == 2 and len(part):
            out[f"tau_{name}"] = np.asarray(part[0], dtype=float)
    ledger = getattr(solution, "ledger", None)
    if ledger:
        out.update({f"ledger_{k}": float(v) for k, v in ledger.items()})
    return out


def mpc_policy(class_name: str, scenario: Scenario, seed: int,
               extra: Callable[[Any], Mapping[str, Any]] | None = solution_extra,
               **overrides: Any) -> MPCPolicy:
    """Build the :mod:`drmpc` controller ``class_name`` for ``scenario``, tracking its reference.

    The reference is :func:`scenarios.loop.reference.scenario_reference`: the drawn path, or a
    path planned on the map when the scenario gives only a goal; every controller is
    warm-started from each new planned path (:func:`drmpc.path_warm_start`: the nonlinear
    one starts IPOPT there, the convex ones linearize around it on that period).

    Parameters
    ----------
    class_name : str
        Name of the controller class in :mod:`drmpc` (e.g. ``"DRMPC"``).
    scenario : Scenario
    seed : int
        Seed of the controller's own randomness (bootstrap of horizon atoms).
    extra : callable, optional
        ``extra(solution) -> {name: value}`` recorded per instant (``MPCPolicy.extra``);
        default :func:`solution_extra` (the constraint levels and the margin's parts).
    **overrides
        ``MPCConfig`` fields that replace the scenario's (e.g. ``risk="paper"`` for the
        registered variants of the DR-MPC).

    Returns
    -------
    MPCPolicy
    """
    t = scenario.timing
    model = _parametric_model(robot_of(scenario),
                              tuple(tuple(float(v) for v in e) for e in robot_kind(scenario).road),
                              t.steps_per_period)
    # static obstacles are built in; moving ones are data of every solve (scenarios.sim.traffic)
    obstacles = [drmpc.Obstacle(center=o.center, radius=o.radius) for o in scenario.obstacles
                 if o.velocity is None]
    edges = [drmpc.HalfSpace(normal=e.normal, offset=e.offset) for e in scenario.road.edges]
    cfg = mpc_config(scenario, seed=int(seed), **overrides)
    n_moving = len(scenario.obstacles) - len(obstacles)
    moving = {"max_moving": n_moving} if n_moving else {}
    if n_moving and class_name == "NonlinearMPC":
        raise CampaignError(f"{scenario.name}: the nonlinear MPC does not handle moving "
                            "obstacles; choose a convex controller")
    controller = getattr(drmpc, class_name)(model, cfg, obstacles=obstacles, edges=edges,
                                            **moving)
    # every controller starts from each new planned path (convex ones linearize around it)
    warm_start = partial(drmpc.path_warm_start, controller)
    reference = scenario_reference(scenario, controller.cfg.cruise_speed)
    return MPCPolicy(controller, reference, t.steps_per_period, extra=extra,
                     warm_start=warm_start)


@lru_cache(maxsize=16)
def _parametric_model(robot: Any, e_list: tuple, steps_per_period: int):
    """``drmpc.ParametricModel(robot, e_list, steps_per_period)``, built once per process.

    Building it (CasADi functions of the period map and its Jacobians) costs about 30 ms,
    nine tenths of building a controller; a campaign builds one controller per run. The
    model holds only functions of its parameters (it is never modified by a controller), so
    controllers may share it; their outputs are the same bits as with a model of their own.
    """
    return drmpc.ParametricModel(robot, e_list, steps_per_period)


def open_loop_policy(scenario: Scenario, seed: int) -> OpenLoopPolicy:
    """Play the paper's open-loop wheel plan ``v = 10 -/+ 0.5 sin(20 h pi k)`` over the run."""
    t = scenario.timing
    return OpenLoopPolicy(paper_wheel_plan(t.n_periods * t.steps_per_period, t.h),
                          t.steps_per_period)


@dataclass(frozen=True)
class ControllerSpec:
    """A named controller: how its policy and its feed are built.

    Attributes
    ----------
    name : str
        Name used on the command line.
    description : str
        One line for ``drmpc --help`` and the reports.
    policy : callable
        ``policy(scenario, seed) -> Policy``.
    feed : callable
        ``feed(scenario) -> Feed``.
    """

    name: str
    description: str
    policy: Callable[[Scenario, int], Policy]
    feed: Callable[[Scenario], Feed]


def _spec(name: str, policy: Callable[[Scenario, int], Policy],
          feed: Callable[[Scenario], Feed]) -> ControllerSpec:
    return ControllerSpec(name, CONTROLLER_DESCRIPTIONS[name], policy, feed)


CONTROLLERS: dict[str, ControllerSpec] = {
    spec.name: spec for spec in (
        _spec("nominal", partial(mpc_policy, "NominalMPC"), LearnedMeanFeed.for_scenario),
        _spec("nominal-smooth", partial(mpc_policy, "NominalMPC"), FixedMeanFeed.for_scenario),
        _spec("sample-average", partial(mpc_policy, "SampleAverageMPC"),
              LearnedSetFeed.for_scenario),
        _spec("drmpc", partial(mpc_policy, "DRMPC"), LearnedSetFeed.for_scenario),
        _spec("drmpc-paper", partial(mpc_policy, "DRMPC", risk="paper"),
              LearnedSetFeed.for_scenario),
        _spec("drmpc-exact-w1", partial(mpc_policy, "DRMPC", risk="exact-w1"),
              LearnedSetFeed.for_scenario),
        _spec("drmpc-split", partial(mpc_policy, "DRMPC", risk="split"),
              LearnedSetFeed.for_scenario),
        _spec("drmpc-subgaussian", partial(mpc_policy, "DRMPC", risk="subgaussian"),
              LearnedSetFeed.for_scenario),
        _spec("drmpc-gelbrich", partial(mpc_policy, "DRMPC", risk="gelbrich"),
              LearnedSetFeed.for_scenario),
        _spec("oracle", partial(mpc_policy, "DRMPC", risk="noise-quantile"),
              OracleFeed.for_scenario),
        _spec("oracle-quantile", partial(mpc_policy, "DRMPC", risk="noise-quantile"),
              OracleFeed.for_scenario),
        _spec("nonlinear", partial(mpc_policy, "NonlinearMPC"), LearnedMeanFeed.for_scenario),
        _spec("open-loop", open_loop_policy, LearnedMeanFeed.for_scenario),
    )
}
"""Every controller by name."""



def controller_lines(names) -> list[str]:
    """Return one Markdown line ``- `name`: description`` per known controller of ``names``."""
    return [f"- `{n}`: {CONTROLLERS[n].description}" for n in dict.fromkeys(names)
            if n in CONTROLLERS]


def controller_names() -> list[str]:
    """Names of every available controller."""
    return list(CONTROLLERS)


def get_spec(name: str) -> ControllerSpec:
    """Return the spec of controller ``name``.

    Raises
    ------
    CampaignError
        If there is no controller of that name.
    """
    try:
        return CONTROLLERS[name]
    except KeyError:
        raise CampaignError(unknown_controller(name)) from None


@dataclass(frozen=True)
class BuiltController:
    """A controller built for one scenario (reusable across seeds).

    Attributes
    ----------
    spec : ControllerSpec
    policy : Policy
        Decides each period's inputs (reset at the start of every run).
    feed : Feed
        Gives the policy its ``alpha`` and ambiguity set.
    """

    spec: ControllerSpec
    policy: Policy
    feed: Feed


def build_controller(name: str, scenario: Scenario, seed: int = 0) -> BuiltController:
    """Build controller ``name`` for ``scenario`` (the optimization problem is built once).

    Parameters
    ----------
    name : str
        One of :func:`controller_names`.
    scenario : Scenario
    seed : int
        Seed of the controller's own randomness (bootstrap of horizon atoms).

    Returns
    -------
    BuiltController
    """
    spec = get_spec(name)
    return BuiltController(spec, spec.policy(scenario, int(seed)), spec.feed(scenario))
