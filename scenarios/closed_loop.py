"""The closed loop of plant, learner and controller (a free function returning a result).

One MPC period (``m`` plant steps, the wheel speeds held):

1. measure ``x`` at the MPC instant;
2. get ``alpha`` and the ambiguity set for the held input from the controller's feed
   (:mod:`scenarios.controllers`);
3. solve, hold ``sol.d`` for ``m`` plant steps, each plant step followed by
   ``learner.update``;
4. record.

Warm-up: the first period applies ``d = 0`` (status ``"warmup"``, no constraint imposed) so
that every controller starts with ``m`` transitions in the learner's window; it is the same
for every controller, so comparisons stay paired. The plant draws its noise from its own
generator seeded by the run's seed only (:func:`scenarios.build.plant_rng`): the same seed
gives every controller the same noise realization.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from scenarios.build import build_learner, build_plant, learner_sigma, oracle_rng, zone_index
from scenarios.config import Scenario, load_scenario
from scenarios.controllers import BuiltController, build_controller, oracle_atoms
from scenarios.reference import path_reference
from scenarios.result import ClosedLoopResult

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
        Controller name (:func:`scenarios.controllers.controller_names`).
    seed : int
        Seed of the noise realization.
    snapshot_every : int
        The ambiguity set is stored for the figures every this many MPC instants.
    progress : callable, optional
        Called as ``progress(j, J)`` after each MPC period.

    Returns
    -------
    ClosedLoopResult
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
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
        From :func:`scenarios.controllers.build_controller` (it can be reused across seeds).
    seed : int
        Seed of the noise realization (the plant's generator, and the oracle's atoms).
    snapshot_every : int
        The ambiguity set is stored for the figures every this many MPC instants.
    progress : callable, optional
        Called as ``progress(j, J)`` after each MPC period.

    Returns
    -------
    ClosedLoopResult
        Arrays with time on the first axis (plant steps and MPC instants) and the metrics.
    """
    from learning.radius import eps_lemma
    from scenarios.plant import paper_wheel_plan

    start_wall = time.perf_counter()
    spec = controller.spec
    ctrl = controller.controller
    if ctrl is not None:
        ctrl.reset()  # a controller reused across seeds must not carry its last plan over
    t_cfg = scenario.timing
    h, m, J_max = t_cfg.h, t_cfg.steps_per_period, t_cfg.n_periods
    K_max = J_max * m
    plant = build_plant(scenario, seed)
    learner = build_learner(scenario)
    pred = learner.predictors
    zmap = plant.zones
    noise = plant.noise
    orng = oracle_rng(seed)
    sigma = learner_sigma(scenario)
    T0 = scenario.learner.T0
    goal = np.asarray(scenario.goal.position, dtype=float)
    tol = scenario.goal.tolerance
    path = None if scenario.goal.path is None else np.asarray(scenario.goal.path, float)
    N = scenario.controller.horizon
    spacing = (scenario.controller.cruise_speed
               or getattr(getattr(ctrl, "cfg", None), "cruise_speed", 1.0)) * h * m
    n_con = len(scenario.obstacles) + len(scenario.road.edges)
    p = pred.p
    fixed_alpha = np.zeros(p)
    fixed_alpha[0] = 1.0
    open_plan = paper_wheel_plan(K_max, h) if spec.kind == "open-loop" else None

    X = np.empty((K_max + 1, 3))
    X[0] = scenario.start.pose
    rec = _Recorder(J_max, p, n_con, N, T0)
    d_prev = np.zeros(2)
    J = 0
    for j in range(J_max):
        k0 = j * m
        x = X[k0]
        alpha_star = pred.alpha_star(zmap.e_at(x[:2]))
        rec.alpha_star[j] = alpha_star
        if j == 0 and spec.kind != "open-loop":
            d_block = None
            d = np.zeros(2)
            rec.status[j] = "warmup"
            rec.alpha[j] = {"learned": learner.alpha, "fixed": fixed_alpha,
                            "oracle": alpha_star}[spec.alpha_source]
        elif spec.kind == "open-loop":
            d_block = open_plan[k0:k0 + m]
            d = d_block[0]
            rec.status[j] = "open-loop"
            rec.alpha[j] = learner.alpha
        else:
            d_block = None
            alpha, amb = _feed(spec.alpha_source, spec.ambiguity_source, learner, pred,
                               alpha_star, fixed_alpha, x, d_prev, j * m, noise, orng, h, T0,
                               sigma, scenario.learner.beta, eps_lemma)
            rec.alpha[j] = alpha
            reference = goal if path is None else path_reference(path, x[:2], N, spacing)
            sol = ctrl.solve(x, alpha, amb, reference, d_prev)
            d = np.asarray(sol.d, dtype=float)
            rec.store_solution(j, sol)
            if amb is not None:
                rec.store_ambiguity(j, amb, snapshot_every > 0 and j % snapshot_every == 1)
        # hold d (or play the open-loop block) for m plant steps; learn from each
        for k in range(k0, k0 + m):
            dk = d if d_block is None else d_block[k - k0]
            X[k + 1] = plant.step(X[k], dk)
            if spec.learns:
                learner.update(X[k], dk, X[k + 1])
        rec.d[j] = d
        d_prev = d
        J = j + 1
        if progress is not None:
            progress(J, J_max)
        if t_cfg.stop_at_goal and math.hypot(*(X[k0 + m, :2] - goal)) <= tol:
            break

    K = J * m
    X = X[: K + 1]
    t = np.arange(K + 1) * h
    zone = zone_index(scenario, X)
    wall = time.perf_counter() - start_wall
    return ClosedLoopResult(
        scenario=scenario.name, controller=spec.name, seed=int(seed), h=h,
        steps_per_period=m, body_radius=scenario.robot.body_radius,
        beta=scenario.controller.beta, goal=goal, goal_tolerance=tol,
        obstacles=np.array([[*o.center, o.radius] for o in scenario.obstacles]).reshape(-1, 3),
        edges=np.array([[*e.normal, e.offset] for e in scenario.road.edges]).reshape(-1, 3),
        zone_names=[z.name for z in scenario.zones],
        zone_e=np.array([z.e for z in scenario.zones], dtype=float).reshape(-1, 2),
        t=t, x=X, zone=zone, **rec.arrays(J),
        constraint_names=[f"obstacle[{i}]" for i in range(len(scenario.obstacles))]
        + [f"edge[{i}]" for i in range(len(scenario.road.edges))],
        run_wall_time=wall,
        info={"scenario": scenario.model_dump(mode="json"), "controller": spec.name,
              "controller_description": spec.description},
    )


def _feed(alpha_source, ambiguity_source, learner, pred, alpha_star, fixed_alpha, x, d_prev,
          k, noise, orng, h, T0, sigma, beta, eps_lemma):
    """Weights and ambiguity set given to the controller at one MPC instant."""
    from drmpc.ambiguity import SimpleAmbiguity

    if alpha_source == "learned":
        alpha = learner.alpha
    elif alpha_source == "fixed":
        alpha = fixed_alpha
    else:
        alpha = alpha_star
    if ambiguity_source == "none":
        return alpha, None
    if ambiguity_source == "learned":
        return alpha, learner.ambiguity_set(d_prev, x=x)
    residuals = oracle_atoms(orng, noise, h, T0)
    return alpha, SimpleAmbiguity(residuals=residuals, radius=eps_lemma(T0, beta, sigma, 3))


class _Recorder:
    """Preallocated per-MPC-instant arrays of a run."""

    def __init__(self, J: int, p: int, n_con: int, N: int, T0: int) -> None:
        nan = np.nan
        self.d = np.zeros((J, 2))
        self.alpha = np.full((J, p), nan)
        self.alpha_star = np.full((J, p), nan)
        self.eps_hat = np.full(J, nan)
        self.eps = np.full(J, nan)
        self.gamma = np.full(J, nan)
        self.H = np.full(J, nan)
        self.confidence = np.full(J, nan)
        self.cost = np.full(J, nan)
        self.solve_time = np.full(J, nan)
        self.wall_time = np.full(J, nan)
        self.max_slack = np.full(J, nan)
        self.iterations = np.full(J, -1, dtype=int)
        self.status = np.full(J, "", dtype="<U24")
        self.fallback = np.zeros(J, dtype=bool)
        self.stage1_normals = np.full((J, n_con, 2), nan)
        self.stage1_offsets = np.full((J, n_con), nan)
        self.stage1_tightening = np.full((J, n_con), nan)
        self.plan_x = np.full((J, N + 1, 3), nan)
        self.T0 = T0
        self.snapshot_index: list[int] = []
        self.snapshot_atoms: list[np.ndarray] = []
        self.snapshot_center: list[np.ndarray] = []
        self.snapshot_radius: list[float] = []

    def store_solution(self, j: int, sol) -> None:
        self.cost[j] = sol.cost
        self.solve_time[j] = sol.solve_time
        self.wall_time[j] = sol.wall_time
        self.max_slack[j] = sol.max_slack
        self.iterations[j] = sol.iterations
        self.status[j] = sol.status
        self.fallback[j] = sol.fallback is not None
        normals = np.asarray(sol.stage1_normals, dtype=float).reshape(-1, 2)
        offsets = np.asarray(sol.stage1_offsets, dtype=float).reshape(-1)
        c = min(len(offsets), self.stage1_offsets.shape[1])
        self.stage1_normals[j, :c] = normals[:c]
        self.stage1_offsets[j, :c] = offsets[:c]
        tightening = np.asarray(sol.tightening, dtype=float)
        if tightening.ndim == 2 and tightening.shape[0] >= 1:
            self.stage1_tightening[j, :c] = tightening[0, :c]
        else:
            self.stage1_tightening[j, :c] = 0.0
        plan = np.asarray(sol.plan_x, dtype=float)
        n = min(len(plan), self.plan_x.shape[1])
        self.plan_x[j, :n] = plan[:n]

    def store_ambiguity(self, j: int, amb, snapshot: bool) -> None:
        self.eps_hat[j] = amb.radius
        for name in ("eps", "gamma", "H", "confidence"):
            getattr(self, name)[j] = getattr(amb, name, np.nan)
        if snapshot:
            atoms = np.full((self.T0, 3), np.nan)
            # a set without centre (drmpc.SimpleAmbiguity) is stored as residuals around 0
            a = np.asarray(getattr(amb, "atoms", amb.residuals), dtype=float)[-self.T0:]
            atoms[: len(a)] = a
            self.snapshot_index.append(j)
            self.snapshot_atoms.append(atoms)
            self.snapshot_center.append(np.asarray(getattr(amb, "center", np.zeros(3)),
                                                   dtype=float))
            self.snapshot_radius.append(float(amb.radius))

    def arrays(self, J: int) -> dict[str, np.ndarray]:
        out = {name: getattr(self, name)[:J] for name in (
            "d", "alpha", "alpha_star", "eps_hat", "eps", "gamma", "H", "confidence", "cost",
            "solve_time", "wall_time", "max_slack", "iterations", "status", "fallback",
            "stage1_normals", "stage1_offsets", "stage1_tightening", "plan_x")}
        keep = [i for i, j in enumerate(self.snapshot_index) if j < J]
        out["snapshot_index"] = np.array([self.snapshot_index[i] for i in keep], dtype=int)
        out["snapshot_atoms"] = np.array([self.snapshot_atoms[i] for i in keep]).reshape(
            -1, self.T0, 3)
        out["snapshot_center"] = np.array([self.snapshot_center[i] for i in keep]).reshape(-1, 3)
        out["snapshot_radius"] = np.array([self.snapshot_radius[i] for i in keep], dtype=float)
        return out
