"""Benchmark: cost of one PLearner.update (median over many calls), at several T0.

Usage: python benchmarks/bench_learning_update.py [--n-updates 20000] [--repeats 3]
                                                  [--T0 300 3000]

Three learners: default mode, default mode with ``learning.ChangeDetection()`` (recent = 50,
level = 1e-3, one test every 10 updates; the run crosses the paper's two zone changes, so
the times include the detections and truncations), and paper mode. Feeds transitions of
the paper's open-loop run (plant states precomputed, so only the learner is timed) and
times each ``update`` call with ``time.perf_counter_ns``. Prints the machine, the median /
90th / 99th percentile / mean per update for each learner and T0 (the mean is the
amortized cost, including the periodic exact re-summation and the tests), and the number
of detected changes.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from learning import ChangeDetection, PLearner, unicycle_predictors
from scenarios.noise import paper_noise
from scenarios.plant import UnicycleParams, UnicyclePlant, paper_wheel_plan
from scenarios.zones import paper_zone_map


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n-updates", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--T0", type=int, nargs="*", default=[300, 3000])
    args = ap.parse_args()
    K = args.n_updates
    plant = UnicyclePlant(UnicycleParams(), paper_zone_map(), paper_noise(),
                          np.random.default_rng(0))
    D = paper_wheel_plan(K)
    X = plant.simulate(np.zeros(3), D)
    # the learner receives numpy rows, as from a closed loop
    rows = [(X[k], D[k], X[k + 1]) for k in range(K)]
    print(f"machine: {platform.platform()} | {platform.processor() or platform.machine()} | "
          f"cpu_count={os.cpu_count()} | python {platform.python_version()} | "
          f"numpy {np.__version__}")
    print(f"{'learner':10s} {'T0':>6s} {'median us':>10s} {'p90 us':>8s} {'p99 us':>8s} "
          f"{'mean us':>8s} {'changes':>7s}")
    pred = unicycle_predictors()
    variants = (("default", "default", None), ("default+cd", "default", ChangeDetection()),
                ("paper", "paper", None))
    for label, mode, cd in variants:
        for T0 in args.T0:
            medians, p90s, p99s, means = [], [], [], []
            for _ in range(args.repeats):
                L = PLearner(pred, T0=T0, mode=mode, change_detection=cd)
                ns = np.empty(K)
                clock = time.perf_counter_ns
                upd = L.update
                for k, (x, d, xn) in enumerate(rows):
                    t0 = clock()
                    upd(x, d, xn)
                    ns[k] = clock() - t0
                medians.append(np.median(ns) / 1e3)
                p90s.append(np.percentile(ns, 90) / 1e3)
                p99s.append(np.percentile(ns, 99) / 1e3)
                means.append(ns.mean() / 1e3)
            print(f"{label:10s} {T0:6d} {min(medians):10.2f} {min(p90s):8.2f} "
                  f"{min(p99s):8.2f} {min(means):8.2f} {L.n_changes:7d}")
    print(f"(best of {args.repeats} repeats of {K} updates each; mean includes the exact "
          "re-sum every T0 updates)")


if __name__ == "__main__":
    main()
