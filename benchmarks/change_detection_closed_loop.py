"""Closed loop with and without the learner's opt-in change detection.

Runs the given controllers on a library scenario for paired seeds, once as shipped and once
with ``[learner.change_detection]`` switched on (default settings of
``scenarios.schema.config.ChangeDetectionSettings``), and prints collisions, the violation rate of
the
worst chance constraint (pooled steps, Wilson 95%), the alpha error at the MPC instants and the
minimum clearance. Usage::

    python benchmarks/change_detection_closed_loop.py [--scenario three_zones] [--seeds 20]
        [--controllers drmpc,nominal]
"""

from __future__ import annotations

import argparse
import os
import platform

import numpy as np
from _timing import Clock

from scenarios.analysis.evaluation import alpha_error, run_metrics
from scenarios.analysis.metrics import wilson_interval
from scenarios.loop.closed_loop import closed_loop
from scenarios.loop.controllers import build_controller
from scenarios.schema.config import ChangeDetectionSettings, load_scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="three_zones")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--controllers", default="drmpc,nominal")
    args = parser.parse_args()
    base = load_scenario(args.scenario)
    with_cd = base.model_copy(update={"learner": base.learner.model_copy(
        update={"change_detection": ChangeDetectionSettings()})})
    print(f"machine: {platform.platform()}, {os.cpu_count()} CPUs, Python "
          f"{platform.python_version()}; scenario {base.name}, seeds 0..{args.seeds - 1}")
    clock = Clock()
    for name in args.controllers.split(","):
        for label, sc in (("off", base), ("change detection", with_cd)):
            ctrl = build_controller(name, sc)
            coll, viol, trials, err, clear = 0, 0, 0, [], []
            for seed in range(args.seeds):
                r = closed_loop(sc, ctrl, seed)
                met = run_metrics(r)
                coll += bool(met["collision"])
                v = np.array(met["violation_count_per_constraint"])
                n = np.array(met["violation_trials_per_constraint"])
                k = int(np.argmax(v / np.maximum(n, 1)))
                viol, trials = viol + int(v[k]), trials + int(n[k])
                err.append(float(np.nanmean(alpha_error(r)[1:])))
                clear.append(met["min_clearance"])
            lo, hi = wilson_interval(viol, max(trials, 1))
            print(f"{name:8s} {label:16s}: collisions {coll}/{args.seeds}, worst-constraint "
                  f"violations {viol}/{trials} [{lo:.4f}, {hi:.4f}], mean alpha error per run "
                  f"(median) {np.median(err):.4f}, min clearance median {np.median(clear):.3f} m "
                  f"(worst {np.min(clear):.3f})")
    print(clock)


if __name__ == "__main__":
    main()
