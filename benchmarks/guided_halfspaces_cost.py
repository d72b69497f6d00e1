"""CPU of one call of the guided half-spaces: the compiled kernel against numpy.

A controller with static obstacles and a guide path computes, in every solve (and every SCP
iteration), the obstacle half-spaces that keep to the path's side: by default with
``drmpc.planning.kernel.GuidedKernel`` (CasADi functions bound to buffers), else with
``drmpc.planning.homotopy.guided_halfspaces`` (numpy), the reference. Both are timed here on
the same inputs, interleaved call by call (``time.thread_time``, the smallest of ``--repeat``
evaluations of each input, summed over the inputs): for each scenario, its static obstacles
(radius + body radius), its guide (the drawn path, or the planner's first plan of a goal-only
scenario) and ``--instants`` sets of linearization points: ``N`` stages spaced by the cruise
speed times the MPC period along the guide from a point of it, moved sideways by up to
0.3 m (seeded). The largest difference of the two forms' results is printed too.

Usage::

    python benchmarks/guided_halfspaces_cost.py [--instants 200] [--repeat 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from drmpc.controllers.base import GUIDE_REACH
from drmpc.planning import FinishLine, Plan, Planner, PlanStatus
from drmpc.planning.homotopy import guided_halfspaces
from drmpc.planning.kernel import GuidedKernel
from scenarios.loop.reference import planning_map
from scenarios.schema.config import load_scenario

SCENARIOS = ("three_zones", "slippery_uturn_goal", "obstacle_row", "zone_obstacles",
             "stress_slalom")


def _guide(sc) -> Plan:
    """The scenario's drawn path as a plan, or the planner's first plan."""
    if sc.goal.path is not None:
        path = np.asarray(sc.goal.path, dtype=float)
        length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
        return Plan(status=PlanStatus.OK, path=path, start=path[0], goal=path[-1],
                    length=length, cost=length, sides=np.zeros(0, dtype=int))
    g = sc.goal
    goal = FinishLine(g.finish_x) if g.finish_x is not None else np.asarray(g.position, float)
    return Planner(planning_map(sc)).plan(np.asarray(sc.start.pose, dtype=float)[:2], goal)


def _points(plan: Plan, n: int, step: float, count: int, rng: np.random.Generator
            ) -> list[np.ndarray]:
    """``count`` sets of ``n`` points along the path, each set moved sideways."""
    path = plan.path
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cum = np.concatenate(([0.0], np.cumsum(seg)))
    out = []
    for _ in range(count):
        s = rng.uniform(0.0, cum[-1]) + step * np.arange(1, n + 1)
        s = np.minimum(s, cum[-1])
        xy = np.column_stack([np.interp(s, cum, path[:, 0]), np.interp(s, cum, path[:, 1])])
        out.append(np.ascontiguousarray(xy + rng.uniform(-0.3, 0.3, size=2)))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--instants", type=int, default=200)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    print("| scenario | N | obstacles | kernel (us/call) | numpy (us/call) | numpy - kernel "
          "(us/call) | largest difference |")
    print("|---|---|---|---|---|---|---|")
    for name in SCENARIOS:
        sc = load_scenario(name)
        static = [o for o in sc.obstacles if o.velocity is None]
        n = sc.controller.horizon
        centers = np.array([o.center for o in static], dtype=float)
        rho = np.array([o.radius for o in static], dtype=float) + sc.robot.body_radius
        plan = _guide(sc)
        track = plan.track
        kernel = GuidedKernel(n, centers, rho, GUIDE_REACH)
        step = sc.controller.cruise_speed * sc.timing.mpc_period
        t_k = t_n = 0.0
        worst = 0.0
        for q in _points(plan, n, step, args.instants, rng):
            best_k = best_n = np.inf
            for _ in range(args.repeat):               # interleaved, call by call
                c0 = time.thread_time()
                nk, ok = kernel(q, track)
                c1 = time.thread_time()
                nn, on = guided_halfspaces(q, track, centers, rho, GUIDE_REACH)
                c2 = time.thread_time()
                best_k, best_n = min(best_k, c1 - c0), min(best_n, c2 - c1)
            t_k += best_k
            t_n += best_n
            worst = max(worst, float(np.abs(nk - nn).max()), float(np.abs(ok - on).max()))
        k_us, n_us = 1e6 * t_k / args.instants, 1e6 * t_n / args.instants
        print(f"| {name} | {n} | {len(static)} | {k_us:.1f} | {n_us:.1f} | {n_us - k_us:.1f} "
              f"| {worst:.1e} |")
        print(f"RESULT scenario={name} kernel_us={k_us:.2f} numpy_us={n_us:.2f}")


if __name__ == "__main__":
    main()
