"""The closed loop of plant, learner and controller (a free function returning a result).

One MPC period (``m`` plant steps)::

    x at the instant --> feed: alpha, ambiguity set (for the held input) --> policy: inputs
    --> m x (plant step, learner update if the feed learns) --> recorder

The feed and the policy come from :func:`scenarios.loop.controllers.build_controller`; the loop
does not know which controller it runs. Warm-up: during the policy's first
``warmup_periods`` (1 for every MPC) ``d = 0`` (or the scenario's ``start.d0``) is applied
(status ``"warmup"``, no constraint imposed), so that every controller starts with ``m``
transitions in the learner's window; it is the same for every controller, so comparisons stay
paired. The run stops at the goal (``timing.stop_at_goal``): within ``goal.tolerance`` of a
point goal, or past a finish line (``goal.finish_x``). The plant draws its
noise from its own generator seeded by the run's seed only (:func:`scenarios.loop.build.plant_rng`):
the same seed gives every controller the same noise realization. Moving obstacles
(:mod:`scenarios.sim.traffic`) move after the robot over each period, on a stream of their own;
at each instant the robot measures them and the forecast goes to the controller with the
instant (``Instant.obstacles``).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from scenarios.loop.build import build_learner, build_plant, oracle_rng, run_seed
from scenarios.loop.controllers import BuiltController, build_controller
from scenarios.loop.feeds import Sources, Truth
from scenarios.loop.instant import Instant
from scenarios.loop.policies import warmup_decision
from scenarios.loop.recorder import Recorder
from scenarios.loop.result import ClosedLoopResult
from scenarios.schema.config import Scenario, check_scenario, load_scenario
from scenarios.schema.robot_kinds import initial_state
from scenarios.sim.traffic import build_traffic

__all__ = ["closed_loop", "run_scenario"]


def run_scenario(scenario: Scenario | str, controller: str, seed: int, *,
                 snapshot_every: int = 10,
                 progress: Callable[[int, int], None] | None = None) -> ClosedLoopResult:
    """Build the controller for a scenario and run one closed loop.

    Parameters
    ----------
    scenario : Scenario or str
        A scenario, a library name or a path.
    controller : str
        Controller name (:func:`scenarios.loop.controllers.controller_names`).
    seed : int
        Seed of the noise realization.
    snapshot_every : int
        The ambiguity set is stored for the figures every this many MPC instants.
    progress : callable, optional
        Called as ``progress(j, J)`` after each MPC period.

    Returns
    -------
    ClosedLoopResult

    Raises
    ------
    ScenarioError
        If ``scenario`` does not follow the schema (e.g. a field replaced by
        ``Scenario.model_copy(update=...)``, which does not validate), naming the field,
        or ``seed`` is not an integer in [0, 2^63 - 1] (``1.5`` or ``"3"`` are refused).
    """
    seed = run_seed(seed)
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    else:
        check_scenario(scenario)
    built = build_controller(controller, scenario, seed=seed)
    return closed_loop(scenario, built, seed, snapshot_every=snapshot_every, progress=progress)


def closed_loop(scenario: Scenario, controller: BuiltController, seed: int, *,
                snapshot_every: int = 10,
                progress: Callable[[int, int], None] | None = None) -> ClosedLoopResult:
    """Run plant, learner and controller in closed loop on a scenario.

    Parameters
    ----------
    scenario : Scenario
    controller : BuiltController
        From :func:`scenarios.loop.controllers.build_controller` (it can be reused across seeds).
    seed : int
        Seed of the noise realization (the plant's generator, and the oracle's atoms).
    snapshot_every : int
        The ambiguity set is stored for the figures every this many MPC instants.
    progress : callable, optional
        Called as ``progress(j, J)`` after each MPC period.

    Returns
    -------
    ClosedLoopResult
        Arrays with time on the first axis (plant steps and MPC instants).
    """
    start_wall = time.perf_counter()
    timing = scenario.timing
    m, J_max = timing.steps_per_period, timing.n_periods
    goal = scenario.goal
    d0 = None if scenario.start.d0 is None else np.asarray(scenario.start.d0, dtype=float)
    plant, learner = build_plant(scenario, seed), build_learner(scenario)
    traffic = build_traffic(scenario, seed)   # None when no obstacle moves
    robot = plant.robot
    pos = list(robot.position_components)
    i, k = pos
    run = Sources(learner=learner, predictors=learner.predictors,
                  truth=Truth(noise=plant.noise, rng=oracle_rng(seed), h=timing.h))
    feed, policy = controller.feed, controller.policy
    policy.reset()  # a controller reused across seeds must not carry its last plan over
    recorder = Recorder(scenario, run.predictors.p, snapshot_every)

    X = np.empty((J_max * m + 1, robot.n))
    X[0] = initial_state(robot, scenario.start.pose)
    d_held = np.zeros(robot.n_input) if d0 is None else d0.copy()
    alpha_star_of: dict[tuple[float, float], np.ndarray] = {}   # one least squares per zone
    J = 0
    for j in range(J_max):
        k0 = j * m
        x = X[k0].copy()
        e = plant.zones.e_xy(float(x[i]), float(x[k]))
        if e not in alpha_star_of:
            alpha_star_of[e] = run.predictors.alpha_star(e)
        now = Instant(j=j, k=k0, x=x, d_held=d_held, alpha_star=alpha_star_of[e].copy(),
                      obstacles=None if traffic is None else traffic.forecast())
        alpha = feed.alpha(now, run)
        if j < policy.warmup_periods:
            ambiguity, decision = None, warmup_decision(m, d0, robot.n_input)
        else:
            ambiguity = feed.ambiguity(now, run)
            decision = policy.decide(now, alpha, ambiguity)
        if np.shape(decision.inputs) != (m, robot.n_input):
            raise ValueError(f"{controller.spec.name}: a decision holds inputs of shape "
                             f"{np.shape(decision.inputs)}, not (m, n_input) = ({m}, "
                             f"{robot.n_input})")
        recorder.record(now, alpha, ambiguity, decision)
        # the period's m plant steps at once, then the learner's m updates at once (each
        # bit-identical to m single calls; the plant does not depend on the learner)
        X[k0 + 1: k0 + m + 1] = plant.simulate(X[k0], decision.inputs)[1:]
        if traffic is not None:
            traffic.advance(m)
        if feed.learns:
            learner.update_many(X[k0: k0 + m + 1], decision.inputs)
        d_held = decision.d
        J = j + 1
        if progress is not None:
            progress(J, J_max)
        if timing.stop_at_goal and goal.reached(X[J * m, pos])[0]:
            break
    summary = getattr(policy, "summary", None)
    return recorder.finish(X[: J * m + 1], J, controller.spec.name,
                           controller.spec.description, seed,
                           time.perf_counter() - start_wall,
                           info={} if summary is None else summary(),
                           obstacle_track=None if traffic is None else traffic.track())
