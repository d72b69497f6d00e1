"""What the planner's reference, the guided half-spaces and SCP iterations each buy, and cost.

Every goal-only scenario of the library (and ``three_zones``, whose drawn path is the CPU
budget's reference), for the nominal MPC and the DR-MPC, on paired seeds, under variants:

* ``straight``: no planner (``planner.enabled = false``): the straight line to the goal, the
  behaviour before issue 8 (goal-only scenarios only);
* ``planned``: the planned reference, half-spaces tangent at the previous plan
  (``planner.guide = false``);
* ``guided``: the planned (or drawn) reference and the half-spaces that keep to its side
  (the default), one convex solve per period;
* ``scp2``, ``scp3``: as ``guided`` with ``MPCConfig.scp_iterations`` 2 and 3 (a further
  solve only while a planned position moved more than ``scp_tol`` = 5 cm from its
  linearization point);
* ``scp2-always``: two solves every period (``scp_tol = 0``).

Printed per scenario, controller and variant: runs that reached the goal, stalled
(``scenarios.analysis.evaluation.progress_metrics``), collided; the median time to goal; the
controller's CPU time per simulated second (sum of ``MPCSolution.cpu_time``, s/s) and the
share of periods with more than one solve. Runs are spread over worker processes. Usage::

    python benchmarks/goal_only_scp.py [--seeds 10] [--workers 2] [--scenarios a,b]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

SCENARIOS = ("three_zones", "three_zones_goal", "heavy_tail_goal", "narrow_gap", "yaw_slip",
             "obstacle_row", "gap_ahead", "zone_obstacles", "rest_near_obstacle")
CONTROLLERS = ("nominal", "drmpc")
VARIANTS = {
    "straight": ({"enabled": False}, {}),
    "planned": ({"guide": False}, {}),
    "guided": ({}, {}),
    "scp2": ({}, {"scp_iterations": 2}),
    "scp3": ({}, {"scp_iterations": 3}),
    "scp2-always": ({}, {"scp_iterations": 2, "scp_tol": 0.0}),
}


def _scenario(name: str, planner: dict):
    from scenarios.schema.config import load_scenario

    sc = load_scenario(name)
    if not planner:
        return sc
    data = sc.model_dump()
    data["planner"].update(planner)
    return type(sc).model_validate(data)


def run(job: tuple[str, str, str, int]) -> dict:
    """One closed loop of ``(scenario, controller, variant, seed)``; its figures."""
    from scenarios.analysis.evaluation import run_metrics
    from scenarios.loop.closed_loop import closed_loop
    from scenarios.loop.controllers import build_controller

    name, controller, variant, seed = job
    planner, overrides = VARIANTS[variant]
    sc = _scenario(name, planner)
    built = build_controller(controller, sc, seed=seed)
    ctrl = built.policy.controller
    if overrides:
        from dataclasses import replace

        ctrl.cfg = replace(ctrl.cfg, **overrides)
    calls = {"cpu": 0.0, "n": 0, "multi": 0}
    solve = ctrl.solve

    def counted(*args, **kwargs):
        sol = solve(*args, **kwargs)
        calls["cpu"] += sol.cpu_time
        calls["n"] += 1
        calls["multi"] += sol.scp_solves > 1
        return sol

    ctrl.solve = counted
    r = closed_loop(sc, built, seed)
    m = run_metrics(r)
    return {"scenario": name, "controller": controller, "variant": variant, "seed": seed,
            "reached": bool(m["reached_goal"]), "stalled": bool(m["stalled"]),
            "collision": bool(m["collision"]), "time_to_goal": m["time_to_goal"],
            "cpu_per_s": calls["cpu"] / float(r.t[-1]),
            "multi": calls["multi"] / max(calls["n"], 1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--scenarios", default=",".join(SCENARIOS))
    parser.add_argument("--variants", default=",".join(VARIANTS))
    args = parser.parse_args()
    names = args.scenarios.split(",")
    variants = args.variants.split(",")
    jobs = [(s, c, v, seed) for s in names for c in CONTROLLERS for v in variants
            for seed in range(args.seeds) if not (v == "straight" and s == "three_zones")]
    print(f"machine: {platform.platform()}, {os.cpu_count()} CPUs; {len(jobs)} runs on "
          f"{args.workers} workers")
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(run, jobs, chunksize=4))
    print(f"wall {time.perf_counter() - t0:.0f} s\n")
    print("| scenario | controller | variant | reached | stalled | collisions | median time "
          "to goal (s) | controller CPU per simulated s | periods with > 1 solve |")
    print("|---|---|---|---|---|---|---|---|---|")
    for s in names:
        for c in CONTROLLERS:
            for v in variants:
                g = [r for r in rows if (r["scenario"], r["controller"], r["variant"])
                     == (s, c, v)]
                if not g:
                    continue
                ttg = [r["time_to_goal"] for r in g if r["time_to_goal"] is not None]
                med = f"{np.median(ttg):.2f}" if ttg else "–"
                print(f"| {s} | {c} | {v} | {sum(r['reached'] for r in g)}/{len(g)} | "
                      f"{sum(r['stalled'] for r in g)} | {sum(r['collision'] for r in g)} | "
                      f"{med} | {np.mean([r['cpu_per_s'] for r in g]):.4f} | "
                      f"{np.mean([r['multi'] for r in g]):.2f} |")


if __name__ == "__main__":
    main()
