"""Benchmark: cost of one PLearner.update (median over many calls), at several T0.

Usage: python benchmarks/bench_learning_update.py [--n-updates 20000] [--repeats 5]

Feeds transitions of the paper's open-loop run (plant states precomputed, so only the
learner is timed) and times each ``update`` call with ``time.perf_counter_ns``. Prints the
machine, the median / 90th percentile / mean per update for each mode and T0, and the
amortized cost including the periodic exact re-summation.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from learning import PLearner, unicycle_predictors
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
    print(f"{'mode':8s} {'T0':>6s} {'median us':>10s} {'p90 us':>8s} {'mean us':>8s}")
    pred = unicycle_predictors()
    for mode in ("default", "paper"):
        for T0 in args.T0:
            medians, p90s, means = [], [], []
            for _ in range(args.repeats):
                L = PLearner(pred, T0=T0, mode=mode)
                ns = np.empty(K)
                clock = time.perf_counter_ns
                upd = L.update
                for k, (x, d, xn) in enumerate(rows):
                    t0 = clock()
                    upd(x, d, xn)
                    ns[k] = clock() - t0
                medians.append(np.median(ns) / 1e3)
                p90s.append(np.percentile(ns, 90) / 1e3)
                means.append(ns.mean() / 1e3)
            print(f"{mode:8s} {T0:6d} {min(medians):10.2f} {min(p90s):8.2f} {min(means):8.2f}")
    print(f"(best of {args.repeats} repeats of {K} updates each; mean includes the exact "
          "re-sum every T0 updates)")


if __name__ == "__main__":
    main()
