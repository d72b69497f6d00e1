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
* ``guided``: the obstacle half-spaces that keep to the path's side, computed inside every
  solve by the controller (``drmpc.planning.homotopy.guided_halfspaces``). The benchmark does
  not reach into the controller for them: after the run it replays one call per solve with
  the arguments the controller passes (the controller's ``obstacles``, ``cfg.body_radius``
  and ``drmpc.controllers.base.GUIDE_REACH``),
  on the positions of that solve's plan (``result.plan_x``, a stand-in for its
  linearization points: the previous plan shifted) and the guide of that instant (the
  drawn path, or the run's last plan made at or before it, ``info["planner"]["plans"]``).
  Counted in full, although they replace the plain tangents
  (``drmpc.geometry.linearize_obstacles``), whose cost ``tangents`` is timed on the same
  points. One call per solve: the default of one SCP iteration per period.

The share is ``(build + reference + guided) / run``. Usage::

    python benchmarks/goal_only_planning_cpu.py [--seeds 5] [--scenarios a,b]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from drmpc.controllers.base import GUIDE_REACH
from drmpc.geometry import linearize_obstacles
from drmpc.planning import Plan, PlanStatus
from drmpc.planning.homotopy import guided_halfspaces
from scenarios.loop.closed_loop import closed_loop
from scenarios.loop.controllers import build_controller
from scenarios.schema.config import load_scenario

SCENARIOS = ("three_zones", "three_zones_goal", "heavy_tail_goal", "gap_after_change_goal",
             "noisy_road_goal", "slippery_uturn_goal", "narrow_gap", "yaw_slip", "obstacle_row",
             "gap_ahead", "zone_obstacles", "rest_near_obstacle")
CONTROLLERS = ("nominal", "drmpc")

def _track(path) -> object:
    """The segments of a path (m, ``(W, 2)``), as a controller's guide carries them."""
    path = np.asarray(path, dtype=float)
    length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    return Plan(status=PlanStatus.OK, path=path, start=path[0], goal=path[-1], length=length,
                cost=length, sides=np.zeros(0, dtype=int)).track


def _guides(sc, result) -> list[tuple[int, object]]:
    """``(first instant, track)`` of every guide of the run, in order (empty: none)."""
    if sc.goal.path is not None:
        return [(0, _track(sc.goal.path))]
    plans = result.info.get("planner", {}).get("plans", [])
    return [(int(p["j"]), _track(p["path"])) for p in plans
            if p["status"] == "ok" and len(p["path"]) >= 2]


def _replayed(sc, result, controller) -> tuple[float, float]:
    """CPU (s) of one guided call and one plain-tangent call per solve of ``result``."""
    guides = _guides(sc, result)
    if not controller.obstacles or not guides:
        return 0.0, 0.0
    cfg = controller.cfg
    centers = np.array([o.center for o in controller.obstacles], dtype=float)
    rho = np.array([o.radius for o in controller.obstacles], dtype=float) + cfg.body_radius
    guided = tangents = 0.0
    g = 0
    for j, plan in enumerate(np.asarray(result.plan_x)):
        while g + 1 < len(guides) and guides[g + 1][0] <= j:
            g += 1
        if guides[g][0] > j:
            continue
        q = np.ascontiguousarray(plan[1:, :2])
        if q.shape[0] != cfg.horizon or not np.all(np.isfinite(q)):
            continue
        c0 = time.thread_time()
        guided_halfspaces(q, guides[g][1], centers, rho, GUIDE_REACH)
        c1 = time.thread_time()
        linearize_obstacles(q, controller.obstacles, cfg.body_radius)
        c2 = time.thread_time()
        guided += c1 - c0
        tangents += c2 - c1
    return guided, tangents


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--scenarios", default=",".join(SCENARIOS),
                        help="comma-separated library names (default: the list above)")
    args = parser.parse_args()
    scenarios = tuple(n.strip() for n in args.scenarios.split(",") if n.strip())
    print(f"machine: {platform.platform()}, {os.cpu_count()} CPUs; thread CPU time")
    built = {(s, c): build_controller(c, load_scenario(s)) for s in scenarios
             for c in CONTROLLERS}
    rows: dict[tuple[str, str], list[dict]] = {k: [] for k in built}
    for seed in range(args.seeds):              # interleaved: every pair once per seed
        for (s, c), b in built.items():
            sc = load_scenario(s)
            c0 = time.thread_time()
            r = closed_loop(sc, b, seed)
            run = time.thread_time() - c0
            guided, tangents = _replayed(sc, r, b.policy.controller)
            info = r.info.get("planner", {})
            ref = float(np.nansum(r.extra.get("plan_cpu_time", [0.0])))
            rows[(s, c)].append({"run": run, "build": info.get("build_cpu_time") or 0.0,
                                 "reference": ref, "guided": guided,
                                 "tangents": tangents, "periods": r.n_solves})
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
