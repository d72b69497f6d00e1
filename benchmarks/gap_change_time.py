"""stress_gap_change: the DR-MPC's time to goal against the nominal MPC at hand clearances.

Issue 17's "not over-cautious" target on a goal-only map: the DR-MPC at a run budget
delta = 0.05 reaches the goal no later (median, paired) than the nominal MPC at the smallest
hand clearance whose collision rate is <= 0.05 in the same campaign. This script runs seeds
``seed_start .. seed_start + seeds - 1`` of a scenario (default ``stress_gap_change``) for
the nominal MPC at each hand clearance of ``--clearances`` and the DR-MPC at
``run_risk = --run-risk`` (planner clearance 0, the scenario's default) in each stage-margin
mode of ``--modes`` (``M+jumps``: mode ``M`` with ``jump_reserve = true``), paired, and
prints per variant: runs with a collision, goal reached, median time to goal, the paired
median difference against the nominal MPC at the smallest clearance with no collision (or
the largest clearance), and CPU.

Usage::

    nice -n 10 python benchmarks/gap_change_time.py [--seeds 10] [--seed-start 0]
        [--clearances 0,0.025,0.05,0.1] [--modes propagated,recovery+jumps] [--workers 2]
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np


def one(scenario: str, variant: str, seed: int, run_risk: float) -> dict:
    """Run one variant (``nominal@<clearance>`` or ``drmpc:<mode>``) on one seed."""
    from scenarios.analysis.evaluation import run_metrics
    from scenarios.loop.closed_loop import run_scenario
    from scenarios.schema.config import load_scenario

    sc = load_scenario(scenario)
    kind, _, arg = variant.partition("@") if "@" in variant else variant.partition(":")
    if kind == "nominal":
        sc = sc.model_copy(update={"planner": sc.planner.model_copy(
            update={"clearance": float(arg)})})
    else:
        base, _, extra = arg.partition("+")
        sc = sc.model_copy(update={"controller": sc.controller.model_copy(update={
            "run_risk": run_risk, "stage_margins": base, "jump_reserve": extra == "jumps"})})
    t0 = time.process_time()
    r = run_scenario(sc, kind, seed)
    cpu = time.process_time() - t0
    m = run_metrics(r)
    ttg = m["time_to_goal"]
    return {"variant": variant, "seed": seed, "collision": bool(m["collision"]),
            "reached": bool(m["reached_goal"]),
            "ttg": float("nan") if ttg is None else float(ttg), "cpu": cpu}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="stress_gap_change")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--seed-start", type=int, default=0)
    ap.add_argument("--clearances", default="0,0.025,0.05,0.1")
    ap.add_argument("--modes", default="propagated,recovery+jumps")
    ap.add_argument("--run-risk", type=float, default=0.05)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    clear = [float(c) for c in args.clearances.split(",")]
    variants = [f"nominal@{c:g}" for c in clear] + [f"drmpc:{m}" for m in args.modes.split(",")]
    seeds = list(range(args.seed_start, args.seed_start + args.seeds))
    print(f"{args.scenario}: seeds {seeds[0]}..{seeds[-1]}, variants {variants}, "
          f"DR-MPC run_risk {args.run_risk}; load {os.getloadavg()}")
    jobs = [(args.scenario, v, s, args.run_risk) for s in seeds for v in variants]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        rows = list(pool.map(one, *zip(*jobs, strict=True)))
    by = {v: sorted((r for r in rows if r["variant"] == v), key=lambda r: r["seed"])
          for v in variants}
    safe = [v for v in variants[:len(clear)] if not any(r["collision"] for r in by[v])]
    ref = safe[0] if safe else variants[len(clear) - 1]
    print(f"reference: {ref} (the smallest hand clearance without a collision)")
    print(f"{'variant':<22} {'collided':>8} {'reached':>7} {'median ttg':>10} "
          f"{'paired median vs ref':>21} {'CPU/run':>8}")
    for v in variants:
        rs = by[v]
        ttg = np.array([r["ttg"] for r in rs])
        diff = ttg - np.array([r["ttg"] for r in by[ref]])
        print(f"{v:<22} {sum(r['collision'] for r in rs):>4d}/{len(rs):<3d} "
              f"{sum(r['reached'] for r in rs):>4d}/{len(rs):<2d} {np.nanmedian(ttg):>10.3f} "
              f"{np.nanmedian(diff):>+20.3f}s {np.mean([r['cpu'] for r in rs]):>7.2f}s")
    print(f"wall {time.perf_counter() - t0:.0f} s, CPU of the runs "
          f"{sum(r['cpu'] for r in rows):.0f} s; load {os.getloadavg()}")


if __name__ == "__main__":
    main()
