"""Wall time of 10 s of simulated driving with the DR-MPC (target: <= 2 s, RTF <= 0.2).

10 s at h = 1 ms and a 50 ms MPC period: 10,000 plant steps, 10,000 learner updates and
200 MPC periods (the first is the warm-up period with d = 0, so 199 solves). The default
scenario is run for exactly 10 s (``stop_at_goal`` off: after the goal the controller keeps
solving to hold it). The controller is built once, outside the timed region, as in a
campaign. Usage::

    python benchmarks/bench_closed_loop.py [--seeds 5] [--controller drmpc]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from scenarios.closed_loop import closed_loop
from scenarios.config import load_scenario
from scenarios.controllers import build_controller
from scenarios.evaluation import run_metrics
from scenarios.library import DEFAULT_SCENARIO


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--controller", default="drmpc")
    parser.add_argument("--scenario", default=DEFAULT_SCENARIO)
    args = parser.parse_args()

    base = load_scenario(args.scenario)
    data = base.model_dump()
    data["timing"].update(duration=10.0, stop_at_goal=False)
    sc = type(base).model_validate(data)
    t0 = time.perf_counter()
    built = build_controller(args.controller, sc)
    build = time.perf_counter() - t0
    print(f"machine: {platform.platform()}, {os.cpu_count()} CPUs, "
          f"Python {platform.python_version()}")
    print(f"scenario {sc.name}, controller {args.controller}: build {build:.3f} s (not timed "
          "below)")
    walls = []
    for seed in range(args.seeds):
        t0 = time.perf_counter()
        r = closed_loop(sc, built, seed)
        wall = time.perf_counter() - t0
        walls.append(wall)
        solves = int(np.isfinite(r.wall_time).sum())
        solve_wall = float(np.nansum(r.wall_time))
        solver = float(np.nansum(r.solve_time))
        print(f"seed {seed}: {len(r.t) - 1} plant steps, {solves} solves, wall {wall:.3f} s "
              f"(RTF {wall / r.t[-1]:.3f}); solve() total {solve_wall:.3f} s of which "
              f"solver {solver:.3f} s; plant + learner + loop {wall - solve_wall:.3f} s; "
              f"median solve {1e3 * np.nanmedian(r.wall_time):.2f} ms, "
              f"collision={run_metrics(r)['collision']}")
    walls = np.array(walls)
    print(f"wall time for 10 s simulated: median {np.median(walls):.3f} s, "
          f"max {walls.max():.3f} s over {args.seeds} seeds; target <= 2 s: "
          f"{'met' if np.median(walls) <= 2.0 else 'NOT met'} (median)")


if __name__ == "__main__":
    main()
