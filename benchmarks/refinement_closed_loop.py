"""Closed loops of the DR-MPC with and without Clarabel's iterative refinement, paired.

``MPCConfig.iterative_refinement = False`` (issue 22, solver settings with accuracy checked)
changes the optimum within the solver's tolerance, so closed loops are no longer bit for bit
those of the default. This script runs the DR-MPC on each scenario with both settings on
the same seeds (paired: the same noise, the same obstacle motion), the two interleaved run by
run, and prints per scenario and setting: collisions (moving ones apart), goal reached,
median time to goal, median path length, fallbacks, the median thread CPU of the solver
calls and of the whole run, and the largest distance between the paired runs' trajectories
(m, over the common instants).

Usage::

    nice -n 10 python benchmarks/refinement_closed_loop.py [--seeds 10]
        [--scenarios three_zones,crossing_slippery,oncoming_slow,two_crossers]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _yardstick import Yardstick  # noqa: E402


def build(scenario, flag: bool):
    from scenarios.loop.controllers import BuiltController, get_spec, mpc_policy

    spec = get_spec("drmpc")
    return BuiltController(spec, mpc_policy("DRMPC", scenario, 0, iterative_refinement=flag),
                           spec.feed(scenario))


def main() -> None:
    from scenarios.analysis.evaluation import run_metrics
    from scenarios.loop.closed_loop import closed_loop
    from scenarios.schema.config import load_scenario

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--scenarios",
                    default="three_zones,crossing_slippery,oncoming_slow,two_crossers")
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f}; DR-MPC, seeds 0..{args.seeds - 1} paired")
    ys = Yardstick()
    c_all = time.process_time()
    for name in args.scenarios.split(","):
        sc = load_scenario(name)
        built = {flag: build(sc, flag) for flag in (True, False)}
        rows = {flag: [] for flag in built}
        dist = 0.0
        for seed in range(args.seeds):
            runs = {}
            order = (True, False) if seed % 2 == 0 else (False, True)
            for flag in order:
                c0 = time.thread_time()
                r = closed_loop(sc, built[flag], seed)
                cpu = time.thread_time() - c0
                m = run_metrics(r)
                m["run_cpu"] = cpu
                m["solver_cpu"] = float(np.nansum(r.solver_cpu_time))
                rows[flag].append(m)
                runs[flag] = r
            n = min(len(runs[True].x), len(runs[False].x))
            dist = max(dist, float(np.max(np.abs(runs[True].x[:n, :2]
                                                  - runs[False].x[:n, :2]))))
        for flag, ms in rows.items():
            label = "refinement on (default)" if flag else "refinement off"
            ttg = [m["time_to_goal"] for m in ms if m.get("reached_goal")]
            fallbacks = sum(int(m.get("fallback_count", 0) or 0) for m in ms)
            print(f"{name:18} {label:24} collisions {sum(m['collision'] for m in ms):2d} "
                  f"(moving {sum(m.get('collision_moving', 0) for m in ms):2d}), goal "
                  f"{sum(m['reached_goal'] for m in ms):2d}/{len(ms)}, time to goal median "
                  f"{np.median(ttg) if ttg else float('nan'):.3f} s, path median "
                  f"{np.median([m['path_length'] for m in ms]):.3f} m, fallbacks {fallbacks}, "
                  f"solver CPU per run median {np.median([m['solver_cpu'] for m in ms]):.3f} s, "
                  f"run CPU median {np.median([m['run_cpu'] for m in ms]):.3f} s")
        print(f"{name:18} largest distance between paired trajectories {dist:.2e} m")
    ys.measure()
    print(ys.describe())
    print(f"total CPU {time.process_time() - c_all:.1f} s")


if __name__ == "__main__":
    main()
