"""CPU and wall time of 10 s of simulated driving, and where the CPU goes.

Target (issue 22): the DR-MPC closed loop on ``three_zones`` costs <= 10 yardsticks of CPU per
simulated second, learner, plant and recording included (issue 10's was <= 0.05 s). The
yardstick (``_yardstick.py``: Clarabel on a fixed MPC-shaped QP, a fresh solver each solve,
thread-CPU median) is measured before the runs, after each seed and at the end, in this
process: the host's speed drifts by up to 1.8x within a minute, the ratio much less.

10 s at h = 1 ms and a 50 ms MPC period: 10,000 plant steps, 10,000 learner updates and
200 MPC periods (the first is the warm-up period with d = 0, so 199 solves). The scenario is
run for exactly 10 s (``stop_at_goal`` off: after the goal the controller keeps solving to
hold it). The controller is built once, outside the timed region, as in a campaign.

For each seed the script runs the closed loop twice:

1. as shipped, timed as a whole: CPU time of the thread (``time.thread_time``) next to wall
   time (``time.perf_counter``); the headline figure;
2. instrumented, for the breakdown: the feed's calls (``alpha`` and the ambiguity set: the
   learner's reads), the controller's ``solve``, the rest of the policy (the reference), the
   recorder (``record`` at every instant and ``finish``) and the plant
   (``UnicyclePlant.simulate``, one call per period) are timed by wrappers (about 1 us each,
   about 1,000 calls per run); the learner's updates (``update_many``, one call per period)
   are timed by replaying the run's transitions through a fresh learner;
   ``other`` is the instrumented run's CPU minus the parts (the loop itself, the instants,
   alpha*, the zone index of the result).

Usage::

    python benchmarks/bench_closed_loop.py [--seeds 5] [--controller drmpc]
        [--scenario three_zones] [--seconds 10] [--no-breakdown]

With ``PYTHONPATH=TREE`` it measures another source tree (``benchmarks/ab.py`` interleaves
two trees); ``--no-breakdown`` skips the instrumented runs.
"""

from __future__ import annotations

import argparse
import importlib
import os
import platform
import time
from collections import defaultdict

import numpy as np
from _yardstick import Yardstick

from scenarios.analysis.evaluation import run_metrics
from scenarios.loop.build import build_learner, build_plant
from scenarios.loop.closed_loop import closed_loop
from scenarios.loop.controllers import build_controller
from scenarios.loop.recorder import Recorder
from scenarios.schema.config import load_scenario
from scenarios.schema.library import DEFAULT_SCENARIO

# the module, not the function of the same name that the package exports
loop_module = importlib.import_module("scenarios.loop.closed_loop")
cpu = time.thread_time
wall = time.perf_counter

PARTS = ("plant", "learner update", "learner reads", "solve", "reference", "record", "other")


class _Timed:
    """Wrap a callable: accumulate its CPU time under ``key``."""

    def __init__(self, fn, key, acc):
        self.fn, self.key, self.acc = fn, key, acc

    def __call__(self, *args, **kwargs):
        c0 = cpu()
        try:
            return self.fn(*args, **kwargs)
        finally:
            self.acc[self.key] += cpu() - c0


def _instrumented(sc, built, seed):
    """Run once with wrappers; return (result, {part: CPU s}, total CPU s)."""
    acc = defaultdict(float)
    feed, policy = built.feed, built.policy
    ctrl = getattr(policy, "controller", None)
    saved = []

    def patch(obj, name, key):
        saved.append((obj, name, obj.__dict__.get(name)))
        object.__setattr__(obj, name, _Timed(getattr(obj, name), key, acc))

    class TimedRecorder(Recorder):
        def record(self, *a, **k):
            c0 = cpu()
            super().record(*a, **k)
            acc["record"] += cpu() - c0

        def finish(self, *a, **k):
            c0 = cpu()
            try:
                return super().finish(*a, **k)
            finally:
                acc["record"] += cpu() - c0

    inputs = []

    def timed_plant(scenario, seed_):
        plant = build_plant(scenario, seed_)
        simulate = plant.simulate

        def timed(x0, D):
            inputs.append(np.array(D, dtype=float))
            c0 = cpu()
            try:
                return simulate(x0, D)
            finally:
                acc["plant"] += cpu() - c0

        plant.simulate = timed
        return plant

    patch(feed, "alpha", "learner reads")
    patch(feed, "ambiguity", "learner reads")
    patch(policy, "decide", "policy")
    if ctrl is not None:
        patch(ctrl, "solve", "solve")
    loop_module.Recorder = TimedRecorder
    loop_module.build_plant = timed_plant
    try:
        c0 = cpu()
        r = closed_loop(sc, built, seed)
        total = cpu() - c0
    finally:
        loop_module.Recorder = Recorder
        loop_module.build_plant = build_plant
        for obj, name, old in reversed(saved):
            if old is None:
                object.__delattr__(obj, name)
            else:
                object.__setattr__(obj, name, old)
    acc["reference"] = acc.pop("policy", 0.0) - acc["solve"]   # decide() minus solve()
    D = np.concatenate(inputs) if inputs else np.zeros((0, 2))
    return r, acc, total, D


def _replay_learner(sc, X: np.ndarray, D: np.ndarray) -> float:
    """CPU of the run's learner updates, replayed through a fresh learner as the loop feeds
    it (``update_many`` of each period's m transitions), in s."""
    m = sc.timing.steps_per_period
    learner = build_learner(sc)
    c0 = cpu()
    for k0 in range(0, len(D), m):
        learner.update_many(X[k0: k0 + m + 1], D[k0: k0 + m])
    return cpu() - c0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--controller", default="drmpc")
    parser.add_argument("--scenario", default=DEFAULT_SCENARIO)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--no-breakdown", action="store_true",
                        help="only the runs as shipped (no instrumented runs)")
    args = parser.parse_args()

    base = load_scenario(args.scenario)
    data = base.model_dump()
    data["timing"].update(duration=args.seconds, stop_at_goal=False)
    sc = type(base).model_validate(data)
    import clarabel

    print(f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}, Python "
          f"{platform.python_version()}, numpy {np.__version__}, clarabel "
          f"{clarabel.__version__}")
    yard = Yardstick()
    c0 = cpu()
    built = build_controller(args.controller, sc)
    print(f"scenario {sc.name}, controller {args.controller}, {args.seconds:g} s simulated: "
          f"build {cpu() - c0:.3f} s CPU (not timed below)")
    closed_loop(sc, built, 10_000)   # warm-up run (first-call costs), not reported
    cpus, walls, parts, per_ys = [], [], defaultdict(list), []
    for seed in range(args.seeds):
        c0, w0 = cpu(), wall()
        r = closed_loop(sc, built, seed)
        c, w = cpu() - c0, wall() - w0
        cpus.append(c)
        walls.append(w)
        ys = yard.measure()
        per_ys.append(c / float(r.t[-1]) / ys)
        solver_cpu = float(np.nansum(getattr(r, "solver_cpu_time", np.nan)))
        if args.no_breakdown:
            print(f"seed {seed}: CPU {c:.3f} s ({c / float(r.t[-1]):.4f} s per simulated s = "
                  f"{per_ys[-1]:.1f} yardsticks of {1e3 * ys:.3f} ms), wall {w:.3f} s, solver "
                  f"calls' CPU {solver_cpu:.3f} s", flush=True)
            continue
        ri, acc, total, D = _instrumented(sc, built, seed)
        if not np.array_equal(ri.x, r.x):
            raise RuntimeError("the instrumented run differs from the run as shipped")
        acc["learner update"] = _replay_learner(sc, ri.x, D) if built.feed.learns else 0.0
        acc["other"] = total - sum(acc[k] for k in PARTS if k != "other")
        for k in PARTS:
            parts[k].append(acc[k])
        sim = float(r.t[-1])
        solves = int(np.isfinite(r.wall_time).sum())
        print(f"seed {seed}: {len(r.t) - 1} plant steps, {solves} solves: CPU {c:.3f} s "
              f"({c / sim:.4f} s per simulated s = {per_ys[-1]:.1f} yardsticks of "
              f"{1e3 * ys:.3f} ms), wall {w:.3f} s; solver calls' CPU {solver_cpu:.3f} s; "
              f"collision={run_metrics(r)['collision']}; "
              "instrumented: " + ", ".join(f"{k} {acc[k]:.3f}" for k in PARTS), flush=True)
    sim = args.seconds
    print(yard.describe())
    ys_med = float(np.median(per_ys))
    print(f"TARGET <= 10 yardsticks of CPU per simulated second: {ys_med:.1f} ("
          f"{'met' if ys_med <= 10 else 'NOT met'}; median over {args.seeds} seeds, per seed "
          f"{', '.join(f'{v:.1f}' for v in per_ys)})")
    print(f"RESULT ys_per_sim_s={ys_med:.3f} cpu_per_sim_s={np.median(cpus) / sim:.5f}")
    if args.no_breakdown:
        return
    med = {k: float(np.median(v)) for k, v in parts.items()}
    print(f"\nmedians over {args.seeds} seeds, CPU s per simulated second (CPU s per run):")
    print(f"  {'total (as shipped)':<20} {np.median(cpus) / sim:.4f}  ({np.median(cpus):.3f})"
          f"   wall {np.median(walls) / sim:.4f} ({np.median(walls):.3f})")
    for k in PARTS:
        print(f"  {k:<20} {med[k] / sim:.4f}  ({med[k]:.3f})")
    nonsolver = np.median(cpus) - med["solve"]
    print(f"  {'all but solve':<20} {nonsolver / sim:.4f}  ({nonsolver:.3f})")
    print(f"(issue 10's target, <= 0.05 s CPU per simulated second: "
          f"{np.median(cpus) / sim:.4f}, median over {args.seeds} seeds)")


if __name__ == "__main__":
    main()
