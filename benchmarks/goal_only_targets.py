"""Issue 8's targets on the goal-only library, as a resumable campaign on the local Dask cluster.

Every library scenario in goal-only form (the ``*_goal`` twins and the scenarios without
``goal.path``; the two ``calibration_*`` instruments, whose drawn path is what they measure,
have none) and the drawn-path originals of the twins (for the time-to-goal comparison), for
the nominal MPC and the DR-MPC, on paired seeds, through
:func:`scenarios.campaigns.campaign.run_campaign` (the same runs as ``drmpc compare``; resumable,
keyed
by scenario digest and code version). Printed per scenario and
controller: runs, goal reached (target >= 95 %), stalled (deadlocked runs, counted as not
reaching the goal), collisions (target for the DR-MPC: 0), the median time to goal and,
where a drawn twin exists, its ratio to the twin's (target: within 10 %), the replans and the
median planning CPU per run (``plan_cpu_time``). The DR-MPC measured is the one of the
checked-out code (see the printed code version). Usage::

    python benchmarks/goal_only_targets.py [--seeds 20] [--out results/goal_only]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
import pandas as pd

from scenarios.campaigns.campaign import run_campaign
from scenarios.campaigns.runspec import plan_runs
from scenarios.campaigns.versioning import code_version

GOAL_ONLY = ("three_zones_goal", "heavy_tail_goal", "gap_after_change_goal", "noisy_road_goal",
             "slippery_uturn_goal", "narrow_gap", "yaw_slip", "obstacle_row", "gap_ahead",
             "zone_obstacles", "rest_near_obstacle", "paper_open_loop")
TWINS = {"three_zones_goal": "three_zones", "heavy_tail_goal": "heavy_tail",
         "gap_after_change_goal": "gap_after_change", "noisy_road_goal": "noisy_road",
         "slippery_uturn_goal": "slippery_uturn"}
CONTROLLERS = ("nominal", "drmpc")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--out", default="results/goal_only")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    scenarios = [*GOAL_ONLY, *TWINS.values()]
    specs = plan_runs(scenarios, CONTROLLERS, list(range(args.seeds)))
    print(f"machine: {platform.platform()}, {os.cpu_count()} CPUs; code version "
          f"{code_version()[:12]}; {len(specs)} runs, {args.workers} Dask workers")
    t0 = time.perf_counter()
    summary = run_campaign(specs, args.out, n_workers=args.workers)
    print(f"campaign wall time {time.perf_counter() - t0:.0f} s; out: {args.out}\n")
    df = pd.DataFrame(summary)
    ttg = df.groupby(["scenario", "controller"])["time_to_goal"].median()
    print("| scenario | controller | runs | reached | stalled | collisions | median time to "
          "goal (s) | drawn twin (s) | ratio | replans | median planning CPU per run (ms) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for s in scenarios:
        for c in CONTROLLERS:
            g = df[(df["scenario"] == s) & (df["controller"] == c)]
            if g.empty:
                continue
            n = len(g)
            reached = int(g["reached_goal"].astype(bool).sum())
            stalled = int(g["stalled"].astype(bool).sum()) if "stalled" in g else 0
            coll = int(g["collision"].astype(bool).sum())
            med = float(pd.to_numeric(g["time_to_goal"]).median())
            twin = TWINS.get(s)
            t_twin = float(ttg.get((twin, c), np.nan)) if twin else np.nan
            ratio = f"{med / t_twin:.3f}" if np.isfinite(t_twin) else "–"
            plan_cpu = pd.to_numeric(g.get("plan_cpu_time"), errors="coerce")
            cpu = f"{1e3 * plan_cpu.median():.1f}" if plan_cpu.notna().any() else "–"
            print(f"| {s} | {c} | {n} | {reached}/{n} ({100 * reached / n:.0f} %) | "
                  f"{stalled} | {coll} | {med:.2f} | "
                  f"{'–' if not np.isfinite(t_twin) else f'{t_twin:.2f}'} | {ratio} | "
                  f"{int(pd.to_numeric(g['replans']).sum())} | {cpu} |")


if __name__ == "__main__":
    main()
