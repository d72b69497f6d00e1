"""The planner's plans on the library's goal-only maps, digested (a helper of the tests).

For every library scenario whose reference is planned (no drawn path, planner on), the
scenario's map is built once (``scenarios.loop.reference.planning_map``) and planned on:

* from the scenario's start to its goal (``Planner.plan``);
* replans (``Planner.replan``) from ``points`` positions drawn uniformly (seeded) in the box
  around the map, start and goal, and from the waypoints of the first path shifted by 0.3 m
  sideways (the places a stalled or strayed robot replans from).

Every plan's status, waypoints (their bytes), sides, cost, length, escapes and graph size go
into one SHA-256 digest per scenario. ``tests/scenarios/loop/test_planner_digest.py`` holds the
digests of main at 614df74 (before the planner's cached graph stopped being mutated);
``benchmarks/planner_plans.py`` times the same plans. Print them with::

    python tests/scenarios/loop/planner_digest.py
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable

import numpy as np

from drmpc.planning import FinishLine, Plan, Planner
from scenarios.loop.reference import planning_map
from scenarios.schema.config import load_scenario
from scenarios.schema.library import list_scenarios

POINTS = 40
"""Replans from random positions per scenario (besides those along the first path)."""


def goal_only_names() -> list[str]:
    """Library scenarios whose reference is planned (no drawn path, planner enabled)."""
    out = []
    for entry in list_scenarios():
        name = entry.name
        sc = load_scenario(name)
        if sc.goal.path is None and sc.planner.enabled:
            out.append(name)
    return out


def _feed(h: hashlib._Hash, plan: Plan) -> None:
    h.update(str(plan.status).encode())
    for arr in (plan.path, plan.sides):
        a = np.ascontiguousarray(arr)
        h.update(str(a.shape).encode() + str(a.dtype).encode())
        h.update(a.tobytes())
    h.update(np.array([plan.cost, plan.length], dtype=float).tobytes())
    h.update(f"{plan.escape_start}{plan.escape_goal}{plan.n_nodes}/{plan.n_edges}".encode())


def scenario_plans(name: str, points: int = POINTS, repeat: int = 1
                   ) -> tuple[str, int, list[float], float]:
    """Digest, number of plans, CPU (s) per plan and the map's build CPU (s) of ``name``."""
    sc = load_scenario(name)
    world = planning_map(sc)
    planner = Planner(world)
    g = sc.goal
    goal = FinishLine(g.finish_x) if g.finish_x is not None else np.asarray(g.position, float)
    start = np.asarray(sc.start.pose, dtype=float)[:2]
    h = hashlib.sha256()
    cpu: list[float] = []

    def timed(fn: Callable[..., Plan], *args: object) -> Plan:
        best = np.inf
        for _ in range(repeat):
            c0 = time.thread_time()
            plan = fn(*args)
            best = min(best, time.thread_time() - c0)
        cpu.append(best)
        return plan

    first = timed(planner.plan, start, goal)
    _feed(h, first)
    x0, x1, y0, y1 = world.extent()
    gx = goal.x if isinstance(goal, FinishLine) else goal[0]
    gy = start[1] if isinstance(goal, FinishLine) else goal[1]
    lo = np.minimum([x0, y0], np.minimum(start, [gx, gy])) - 1.0
    hi = np.maximum([x1, y1], np.maximum(start, [gx, gy])) + 1.0
    rng = np.random.default_rng(12345)
    starts = list(rng.uniform(lo, hi, size=(points, 2)))
    if first.ok and first.path.shape[0] >= 2:
        d = np.diff(first.path, axis=0)
        n = np.column_stack([-d[:, 1], d[:, 0]])
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
        starts += list(first.path[:-1] + 0.3 * n)
    for p in starts:
        _feed(h, timed(planner.replan, first, p))
    return h.hexdigest(), len(cpu), cpu, float(planner.build_cpu_time)


if __name__ == "__main__":
    for scenario in goal_only_names():
        digest, n, _, _ = scenario_plans(scenario)
        print(f'    "{scenario}": "{digest[:16]}",  # {n} plans')
