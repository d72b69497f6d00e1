"""Share of the closed loop's CPU time spent on planning (target: at most 5 %).

For every goal-only scenario of the library (and ``three_zones``, whose drawn path guides the
half-spaces without planning), the nominal MPC and the DR-MPC, runs are interleaved in this
process (one thread) and timed with ``time.thread_time``:

* ``run``: the closed loop (``scenarios.loop.closed_loop.closed_loop``; plant, learner, feed,
  reference, controller, recorder), the controller built outside the timed region;
* ``build``: building the planner's visibility graph (``Planner.build_cpu_time``), charged to
  every run although a built controller is reused across seeds (a campaign builds one per run);
* ``reference``: every call of the planner's reference (``extra.plan_cpu_time``: the first
  plan, the checks every 5 periods, the replans and the stage positions of every period);
* ``guided``: the obstacle half-spaces that keep to the path's side
  (``BaseMPC._guided_obstacles``, inside every solve), in full, although they replace the
  plain tangents (``drmpc.geometry.linearize_obstacles``) whose cost ``tangents`` is also
  timed on the same points (outside the run's time).

The share is ``(build + reference + guided) / run``. Usage::

    python benchmarks/goal_only_planning_cpu.py [--seeds 5] [--scenarios a,b]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from drmpc.controllers.base import BaseMPC
from drmpc.geometry import linearize_obstacles
from scenarios.loop.closed_loop import closed_loop
from scenarios.loop.controllers import build_controller
from scenarios.schema.config import load_scenario

SCENARIOS = ("three_zones", "three_zones_goal", "heavy_tail_goal", "gap_after_change_goal",
             "noisy_road_goal", "slippery_uturn_goal", "narrow_gap", "yaw_slip", "obstacle_row",
             "gap_ahead", "zone_obstacles", "rest_near_obstacle")
CONTROLLERS = ("nominal", "drmpc")

_clock = {"guided": 0.0, "tangents": 0.0}
_guided = BaseMPC._guided_obstacles


def _timed_guided(self, positions, guide):
    c0 = time.thread_time()
    out = _guided(self, positions, guide)
    c1 = time.thread_time()
    linearize_obstacles(positions, self.obstacles, self.cfg.body_radius)
    c2 = time.thread_time()
    _clock["guided"] += c1 - c0
    _clock["tangents"] += c2 - c1
    return out


def _kernel_builds(scenarios: tuple[str, ...]) -> None:
    """Print the CPU time of building the compiled half-space functions, once per process.

    A controller with obstacles builds its :class:`drmpc.planning.kernel.GuidedKernel` in
    its constructor (outside the runs timed below); the CasADi functions are cached per
    process by horizon and obstacle count, so only the first controller of each pays.
    """
    from drmpc.planning import kernel

    sizes = sorted({(sc.controller.horizon, len(sc.obstacles))
                    for sc in map(load_scenario, scenarios)})
    for (n, k) in sizes:
        kernel._plain_function.cache_clear()
        kernel._sided_function.cache_clear()
        kernel._feet_function.cache_clear()
        c0 = time.thread_time()
        kernel.GuidedKernel(n, np.zeros((k, 2)), np.ones(k), 0.5)
        print(f"compiled half-spaces for N = {n}, K = {k}: built in "
              f"{1e3 * (time.thread_time() - c0):.1f} ms CPU (once per process, in the "
              f"controller's constructor)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--scenarios", default=",".join(SCENARIOS),
                        help="comma-separated library names (default: the list above)")
    args = parser.parse_args()
    scenarios = tuple(n.strip() for n in args.scenarios.split(",") if n.strip())
    BaseMPC._guided_obstacles = _timed_guided
    print(f"machine: {platform.platform()}, {os.cpu_count()} CPUs; thread CPU time")
    _kernel_builds(scenarios)
    built = {(s, c): build_controller(c, load_scenario(s)) for s in scenarios
             for c in CONTROLLERS}
    rows: dict[tuple[str, str], list[dict]] = {k: [] for k in built}
    for seed in range(args.seeds):              # interleaved: every pair once per seed
        for (s, c), b in built.items():
            _clock.update(guided=0.0, tangents=0.0)
            sc = load_scenario(s)
            c0 = time.thread_time()
            r = closed_loop(sc, b, seed)
            run = time.thread_time() - c0 - _clock["tangents"]
            info = r.info.get("planner", {})
            ref = float(np.nansum(r.extra.get("plan_cpu_time", [0.0])))
            rows[(s, c)].append({"run": run, "build": info.get("build_cpu_time") or 0.0,
                                 "reference": ref, "guided": _clock["guided"],
                                 "tangents": _clock["tangents"], "periods": r.n_solves})
    print("\n| scenario | controller | run CPU (s) | build (ms) | reference (ms) | guided "
          "half-spaces (ms) | plain tangents (ms) | planning share (median) | largest share "
          "| share above the tangents (median) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    worst = 0.0
    for (s, c), g in rows.items():
        med = {k: float(np.median([r[k] for r in g])) for k in g[0]}
        shares = [(r["build"] + r["reference"] + r["guided"]) / r["run"] for r in g]
        above = [(r["build"] + r["reference"] + r["guided"] - r["tangents"]) / r["run"]
                 for r in g]
        worst = max(worst, max(shares))
        print(f"| {s} | {c} | {med['run']:.3f} | {1e3 * med['build']:.2f} | "
              f"{1e3 * med['reference']:.1f} | {1e3 * med['guided']:.1f} | "
              f"{1e3 * med['tangents']:.1f} | {100 * np.median(shares):.2f} % | "
              f"{100 * max(shares):.2f} % | {100 * np.median(above):.2f} % |")
    print(f"\nlargest share of any run: {100 * worst:.2f} % (target <= 5 %)")


if __name__ == "__main__":
    main()
