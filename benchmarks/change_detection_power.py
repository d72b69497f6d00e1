"""Power, detection delay and false-alarm rate of learning.ChangeDetection variants.

Usage: python benchmarks/change_detection_power.py [--seeds 100] [--windows 2000]
                                                   [--T0 300] [--variants all]

Open-loop unicycle with the paper's wheel plan (about 10 rad/s per wheel) and the paper's
noise (``h * w``, w the mixture of ``scenarios.sim.noise.paper_noise``), predictors of the paper.

* **Power and delay**, for each of the three zone changes of ``three_zones`` (smooth ->
  slippery: alpha_2 jumps by 0.4; slippery -> sandy: by 1.0; sandy -> smooth: by 0.6): the
  change happens at step ``c = T0 + 100`` (the window is full and stationary before it) and
  the run continues 600 steps. Per seed: whether a detection fired before c (a false alarm),
  and the delay of the first detection after c. Printed: the fraction detected within 150,
  300 and 600 steps, the median and 90th percentile delay (of the detected runs).
* **False-alarm probability of one test**, over ``--windows`` independent stationary windows
  (a fresh learner and fresh noise each, slippery road, exactly one test at T = T0), at
  level 0.05 (where a rate can be measured) and at the variant's own level; printed with
  the Wilson 95 % interval (``scipy.stats.binomtest``).

Every variant sees the same data (same seeds).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
from dataclasses import replace

import numpy as np
from _timing import Clock
from scipy.stats import binomtest

from learning import ChangeDetection, PLearner, unicycle_predictors
from scenarios.sim.noise import paper_noise

H = 1e-3
SIGMA = 0.5 * H
CHANGES = (("smooth->slippery", (0.0, 0.0), (4.0, 0.0)),
           ("slippery->sandy", (4.0, 0.0), (-6.0, 0.0)),
           ("sandy->smooth", (-6.0, 0.0), (0.0, 0.0)))

VARIANTS = {
    "r50 hkz (old default)": ChangeDetection(),
    "r50 chernoff": ChangeDetection(bound="chernoff"),
    "r50+150 hkz": ChangeDetection(longer=(150,)),
    "r50+150 chernoff": ChangeDetection(longer=(150,), bound="chernoff"),
    "r50+100+200 chernoff": ChangeDetection(longer=(100, 200), bound="chernoff"),
    "r50+100+150+200+250 chernoff": ChangeDetection(longer=(100, 150, 200, 250),
                                                    bound="chernoff"),
    "r10+50+150 chernoff every 10": ChangeDetection(
        recent=10, every=10, longer=(50, 150), bound="chernoff"),
    "r10+50+150 chernoff every 50 (scenario default)": ChangeDetection(
        recent=10, every=50, longer=(50, 150), bound="chernoff"),
    "r50 gaussian": ChangeDetection(bound="gaussian"),
    "r50+100+150+200+250 gaussian": ChangeDetection(longer=(100, 150, 200, 250),
                                                    bound="gaussian"),
}


def simulate(K: int, seed: int, e_of_k) -> tuple[np.ndarray, np.ndarray]:
    """Open-loop run with the paper's wheel plan; returns X (K+1, 3), D (K, 3)."""
    pred = unicycle_predictors()
    rng = np.random.default_rng(seed)
    W = paper_noise().sample(rng, K)
    X = np.zeros((K + 1, 3))
    D = np.empty((K, 2))
    stars: dict = {}
    for k in range(K):
        e = e_of_k(k)
        if e not in stars:
            stars[e] = pred.alpha_star(e)
        s = 0.5 * math.sin(20e-3 * math.pi * k)
        D[k] = (10 - s, 10 + s)
        X[k + 1] = stars[e] @ pred(k, X[k], D[k]) + H * W[k]
    return X, D


def power(variants: dict, T0: int, seeds: int) -> None:
    c = T0 + 100
    K = c + 600
    pred = unicycle_predictors()
    print(f"\n== power and delay: change at step {c} (T0 = {T0}), {seeds} seeds, run to "
          f"{K} ==")
    print(f"{'change':17s} {'variant':30s} {'<=150':>6s} {'<=300':>6s} {'<=600':>6s} "
          f"{'med delay':>9s} {'p90 delay':>9s} {'pre-change alarms':>17s}")
    for name, e0, e1 in CHANGES:
        data = [simulate(K, 10_000 + s, lambda k, e0=e0, e1=e1: e0 if k < c else e1)
                for s in range(seeds)]
        for vname, cd in variants.items():
            delays, pre = [], 0
            for X, D in data:
                L = PLearner(pred, T0=T0, sigma=SIGMA, change_detection=cd)
                first = None
                for k in range(K):
                    L.update(X[k], D[k], X[k + 1], t=k)
                    if L.last_change_t == k + 1:
                        if k < c:
                            pre += 1
                        elif first is None:
                            first = k + 1 - c
                delays.append(math.inf if first is None else first)
            d = np.array(delays)
            det = d[np.isfinite(d)]
            med = f"{np.median(det):9.0f}" if det.size else f"{'-':>9s}"
            p90 = f"{np.percentile(det, 90):9.0f}" if det.size else f"{'-':>9s}"
            print(f"{name:17s} {vname:30s} {np.mean(d <= 150):6.2f} {np.mean(d <= 300):6.2f} "
                  f"{np.mean(d <= 600):6.2f} {med} {p90} {pre:17d}")


def false_alarms(variants: dict, T0: int, windows: int) -> None:
    pred = unicycle_predictors()
    print(f"\n== false alarms of one test: {windows} stationary windows of T0 = {T0} "
          "(slippery road), one test each ==")
    print(f"{'variant':30s} {'level':>7s} {'alarms':>7s} {'rate':>8s} {'Wilson 95 %':>20s}")
    X, D = simulate(T0 * windows, 20_000, lambda k: (4.0, 0.0))
    for vname, cd in variants.items():
        for level in (0.05, cd.level):
            cfg = replace(cd, level=level, every=T0)
            alarms = tests = 0
            for i in range(windows):
                L = PLearner(pred, T0=T0 + 1, sigma=SIGMA, change_detection=cfg)
                for k in range(T0 * i, T0 * (i + 1)):
                    L.update(X[k], D[k], X[k + 1], t=k)
                alarms += L.n_changes
                tests += L.n_change_tests
            ci = binomtest(alarms, tests).proportion_ci(0.95, method="wilson")
            print(f"{vname:30s} {level:7.3g} {alarms:7d} {alarms / tests:8.4f} "
                  f"[{ci.low:.4f}, {ci.high:.4f}] ({tests} tests)")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--windows", type=int, default=2000)
    ap.add_argument("--T0", type=int, default=300)
    ap.add_argument("--variants", default="all",
                    help="comma-separated variant names, or 'all'")
    ap.add_argument("--skip-power", action="store_true")
    ap.add_argument("--skip-false-alarms", action="store_true")
    args = ap.parse_args()
    variants = (VARIANTS if args.variants == "all" else
                {v: VARIANTS[v] for v in args.variants.split(",")})
    print(f"machine: {platform.platform()} | cpu_count={os.cpu_count()} | python "
          f"{platform.python_version()} | numpy {np.__version__}")
    clock = Clock()
    if not args.skip_power:
        power(variants, args.T0, args.seeds)
    if not args.skip_false_alarms:
        false_alarms(variants, args.T0, args.windows)
    print(f"\n({clock})")


if __name__ == "__main__":
    main()
