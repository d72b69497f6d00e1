"""The recorder of a run: preallocated per-MPC-instant arrays, turned into the result."""

from __future__ import annotations

from typing import Any

import numpy as np

from scenarios.loop.build import zone_index
from scenarios.loop.feeds import set_residuals
from scenarios.loop.instant import Instant
from scenarios.loop.policies import Decision
from scenarios.loop.result import PER_INSTANT_FIELDS, ClosedLoopResult
from scenarios.schema.config import Scenario
from scenarios.schema.robot_kinds import robot_of

__all__ = ["Recorder"]

_SET_PARTS = {"eps": "eps", "gamma": "gamma", "H": "H", "confidence": "claimed_confidence"}
"""Recorded field -> attribute of a ``learning.AmbiguitySet`` (NaN for other sets)."""


class Recorder:
    """Everything a run records at its MPC instants, then :meth:`finish` builds the result.

    Parameters
    ----------
    scenario : Scenario
    p : int
        Number of predictors (length of ``alpha``).
    snapshot_every : int
        The ambiguity set is kept for the figures at the instants ``j`` with
        ``j % snapshot_every == 1`` (0: never).
    """

    def __init__(self, scenario: Scenario, p: int, snapshot_every: int = 10) -> None:
        J = scenario.timing.n_periods
        C = len(scenario.obstacles) + len(scenario.road.edges)
        N = scenario.controller.horizon
        nan = np.nan
        self.scenario = scenario
        self.T0 = scenario.learner.T0
        self.snapshot_every = snapshot_every
        robot = robot_of(scenario)
        self.n = n = robot.n
        self.d = np.zeros((J, robot.n_input))
        self.alpha = np.full((J, p), nan)
        self.alpha_star = np.full((J, p), nan)
        self.eps_hat = np.full(J, nan)
        self.eps = np.full(J, nan)
        self.gamma = np.full(J, nan)
        self.H = np.full(J, nan)
        self.confidence = np.full(J, nan)
        self.cost = np.full(J, nan)
        self.solve_time = np.full(J, nan)
        self.solver_cpu_time = np.full(J, nan)
        self.wall_time = np.full(J, nan)
        self.max_slack = np.full(J, nan)
        self.iterations = np.full(J, -1, dtype=int)
        self.status = np.full(J, "", dtype="<U24")
        self.fallback = np.zeros(J, dtype=bool)
        self.stage1_normals = np.full((J, C, 2), nan)
        self.stage1_offsets = np.full((J, C), nan)
        self.stage1_tightening = np.full((J, C), nan)
        self.plan_x = np.full((J, N + 1, n), nan)
        self.snapshot_index: list[int] = []
        self.snapshot_residuals: list[np.ndarray] = []
        self.snapshot_radius: list[float] = []
        self.extra: dict[str, dict[int, Any]] = {}

    def record(self, now: Instant, alpha: np.ndarray, ambiguity: Any, decision: Decision
               ) -> None:
        """Record instant ``now.j``: the feed's ``alpha`` and set, and the decision."""
        j = now.j
        self.alpha_star[j] = now.alpha_star
        self.alpha[j] = alpha
        self.d[j] = decision.d
        self.status[j] = decision.status
        if decision.solution is not None:
            self._solution(j, decision.solution)
        if ambiguity is not None:
            self._ambiguity(j, ambiguity)
        for key, value in decision.extra.items():
            self.extra.setdefault(key, {})[j] = value
        if now.obstacles is not None:   # the moving obstacles' forecast (figures)
            self.extra.setdefault("moving_centers", {})[j] = now.obstacles.centers
            self.extra.setdefault("moving_covariances", {})[j] = now.obstacles.covariances

    def _solution(self, j: int, sol: Any) -> None:
        self.cost[j] = sol.cost
        self.solve_time[j] = sol.solve_time
        self.solver_cpu_time[j] = getattr(sol, "solver_cpu_time", np.nan)
        self.wall_time[j] = sol.wall_time
        self.max_slack[j] = sol.max_slack
        self.iterations[j] = sol.iterations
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

    def _ambiguity(self, j: int, ambiguity: Any) -> None:
        self.eps_hat[j] = ambiguity.radius
        for name, attribute in _SET_PARTS.items():
            getattr(self, name)[j] = getattr(ambiguity, attribute, np.nan)
        if self.snapshot_every > 0 and j % self.snapshot_every == 1:
            residuals = np.full((self.T0, self.n), np.nan)
            r = set_residuals(ambiguity)[-self.T0:]
            residuals[: len(r)] = r
            self.snapshot_index.append(j)
            self.snapshot_residuals.append(residuals)
            self.snapshot_radius.append(float(ambiguity.radius))

    def _extra_arrays(self, J: int) -> dict[str, np.ndarray]:
        """``extra`` as arrays over the ``J`` instants (NaN, or "" for text, where absent)."""
        out = {}
        for key, by_instant in self.extra.items():
            values = [np.asarray(v) for v in by_instant.values()]
            text = all(v.dtype.kind in "US" for v in values)
            shape = values[0].shape
            arr = np.full((J, *shape), "" if text else np.nan,
                          dtype=np.result_type(*values) if text else float)
            for j, v in by_instant.items():
                if j < J:
                    arr[j] = v
            out[key] = arr
        return out

    def finish(self, X: np.ndarray, J: int, controller: str, description: str, seed: int,
               run_wall_time: float, info: dict[str, Any] | None = None,
               obstacle_track: np.ndarray | None = None) -> ClosedLoopResult:
        """Return the result of the run after ``J`` MPC periods.

        Parameters
        ----------
        X : numpy.ndarray, shape (J m + 1, n)
            States at every plant step.
        J : int
            MPC periods run.
        controller, description : str
            Name and one-line description of the controller.
        seed : int
        run_wall_time : float
            Seconds.
        info : dict, optional
            More metadata merged into ``ClosedLoopResult.info`` (JSON-serializable), e.g. the
            policy's ``summary()`` (a planner's paths under ``"planner"``).
        obstacle_track : numpy.ndarray or None
            Centres of every obstacle at every plant step, ``(J m + 1, M, 2)``, where one
            moves (:meth:`scenarios.sim.traffic.Traffic.track`); ``None``: all static.
        """
        sc = self.scenario
        h, m = sc.timing.h, sc.timing.steps_per_period
        per_instant = {name: getattr(self, name)[:J] for name in PER_INSTANT_FIELDS}
        keep = [i for i, j in enumerate(self.snapshot_index) if j < J]
        return ClosedLoopResult(
            scenario=sc.name, controller=controller, seed=int(seed), h=h,
            steps_per_period=m, body_radius=sc.robot.body_radius,
            beta=sc.controller.beta, goal=np.asarray(sc.goal.position, dtype=float),
            goal_tolerance=sc.goal.tolerance,
            obstacles=np.array([[*o.center, o.radius] for o in sc.obstacles]).reshape(-1, 3),
            edges=np.array([[*e.normal, e.offset] for e in sc.road.edges]).reshape(-1, 3),
            zone_names=[z.name for z in sc.zones],
            zone_e=np.array([z.e for z in sc.zones], dtype=float).reshape(-1, 2),
            t=np.arange(len(X)) * h, x=X, zone=zone_index(sc, X), **per_instant,
            snapshot_index=np.array([self.snapshot_index[i] for i in keep], dtype=int),
            snapshot_residuals=np.array([self.snapshot_residuals[i] for i in keep]).reshape(
                -1, self.T0, self.n),
            snapshot_radius=np.array([self.snapshot_radius[i] for i in keep], dtype=float),
            constraint_names=[f"obstacle[{i}]" for i in _constraint_order(sc)]
            + [f"edge[{i}]" for i in range(len(sc.road.edges))],
            run_wall_time=run_wall_time,
            info={"scenario": sc.model_dump(mode="json"), "controller": controller,
                  "controller_description": description, **(info or {})},
            extra=self._extra_arrays(J),
            **({} if obstacle_track is None
               else {"obstacle_track": np.asarray(obstacle_track)[: len(X)]}),
        )


def _constraint_order(scenario: Scenario) -> list[int]:
    """Obstacle indices in the controllers' row order: the static ones, then the moving ones."""
    moving = [i for i, o in enumerate(scenario.obstacles) if o.velocity is not None]
    return [i for i in range(len(scenario.obstacles)) if i not in moving] + moving
