"""Benchmark: CPU cost of the learner's calls, per call, at several T0.

Usage: python benchmarks/bench_learning_update.py [--calls 2000] [--runs 2]
                                                  [--T0 300 3000] [--amb-T0 300 3000 10000]
                                                  [--amb-calls 200] [--no-cd]

What is timed (each call on its own, CPU time ``time.thread_time_ns`` next to wall time
``time.perf_counter_ns``; medians over ``--calls`` calls, the contenders interleaved in one
process so that a load change affects them alike, in a new random order at every call so
that no contender always follows the same one):

1. ``update`` then ``alpha``, one pair per transition (what a controller that wants the
   weights at every step pays), for the default learner, the default learner with
   ``learning.ChangeDetection()`` ("default+cd") and with the recommended
   ``ChangeDetection(longer=(150,), bound="chernoff")`` ("default+cd2"), and the paper-mode
   learner; also ``update`` alone and ``alpha`` alone (the latter right after an update, so
   never a cached value); and ``update`` then ``alpha`` with each learner timed alone. The
   transitions cross the paper's zone changes, so detections and
   truncations are inside the change-detection timings.
2. ``update_many`` of blocks of 50 transitions (one MPC period of the closed loop, which
   feeds the learner this way), per transition, interleaved with 50 single ``update`` calls
   on the same transitions (default learner, no change detection: the batch path);
3. ``ambiguity_set(d)`` right after an update (nothing cached), against T0.

The transitions are those of the paper's open-loop run (precomputed plant states, so only the
learner is timed); every learner is warmed up with ``T0 + 500`` transitions first, so its
window is full. The script prints the machine, the clock overhead (median of an empty timed
region, included in every figure) and, per run, the medians and 90th percentiles.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
from _yardstick import Yardstick

from learning import ChangeDetection, PLearner, unicycle_predictors
from scenarios.sim.noise import paper_noise
from scenarios.sim.plant import UnicycleParams, UnicyclePlant, paper_wheel_plan
from scenarios.sim.zones import paper_zone_map

cpu = time.thread_time_ns
wall = time.perf_counter_ns


def _rows(K: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    plant = UnicyclePlant(UnicycleParams(), paper_zone_map(), paper_noise(),
                          np.random.default_rng(0))
    D = paper_wheel_plan(K)
    X = plant.simulate(np.zeros(3), D)
    return [(X[k], D[k], X[k + 1]) for k in range(K)]


def _overhead(n: int = 2000) -> tuple[float, float]:
    c = np.empty(n)
    w = np.empty(n)
    for i in range(n):
        c0, w0 = cpu(), wall()
        c1, w1 = cpu(), wall()
        c[i], w[i] = c1 - c0, w1 - w0
    return float(np.median(c)) / 1e3, float(np.median(w)) / 1e3


def _time_steps(learners: dict, rows, start: int, calls: int, what: str) -> dict:
    """Interleave the learners over the same transitions; return CPU/wall samples (us)."""
    out = {name: (np.empty(calls), np.empty(calls)) for name in learners}
    order = list(learners.items())
    rng = np.random.default_rng(0)
    for i in range(calls):
        x, d, xn = rows[start + i]
        # a new random order at every call: a learner timed right after a paper-mode one
        # (numpy-heavy) was measured ~2.5 us slower; a fixed or rotated order would always
        # give it the same predecessor
        for j in rng.permutation(len(order)):
            name, L = order[j]
            if what == "update+alpha":
                c0, w0 = cpu(), wall()
                L.update(x, d, xn)
                _ = L.alpha
                c1, w1 = cpu(), wall()
            elif what == "update":
                c0, w0 = cpu(), wall()
                L.update(x, d, xn)
                c1, w1 = cpu(), wall()
            else:  # "alpha" (fresh, after an untimed update)
                L.update(x, d, xn)
                c0, w0 = cpu(), wall()
                _ = L.alpha
                c1, w1 = cpu(), wall()
            out[name][0][i] = (c1 - c0) / 1e3
            out[name][1][i] = (w1 - w0) / 1e3
    return out


def _time_ambiguity(learners: dict, rows, start: int, calls: int) -> dict:
    out = {name: (np.empty(calls), np.empty(calls)) for name in learners}
    order = list(learners.items())
    rng = np.random.default_rng(1)
    for i in range(calls):
        x, d, xn = rows[start + i]
        d_next = rows[start + i + 1][1]
        for j in rng.permutation(len(order)):
            name, L = order[j]
            L.update(x, d, xn)
            c0, w0 = cpu(), wall()
            L.ambiguity_set(d_next)
            c1, w1 = cpu(), wall()
            out[name][0][i] = (c1 - c0) / 1e3
            out[name][1][i] = (w1 - w0) / 1e3
    return out


def _time_blocks(single: PLearner, batch: PLearner, rows, start: int, blocks: int,
                 m: int = 50) -> dict:
    """Time 50 ``update`` calls against one ``update_many`` of the same 50 transitions."""
    out = {"50 x update": (np.empty(blocks), np.empty(blocks)),
           "update_many": (np.empty(blocks), np.empty(blocks))}
    for b in range(blocks):
        block = rows[start + b * m: start + (b + 1) * m]
        X = np.array([x for x, _, _ in block] + [block[-1][2]])
        D = np.array([d for _, d, _ in block])
        order = ("50 x update", "update_many") if b % 2 else ("update_many", "50 x update")
        for what in order:
            c0, w0 = cpu(), wall()
            if what == "update_many":
                batch.update_many(X, D)
            else:
                for k in range(m):
                    single.update(X[k], D[k], X[k + 1])
            c1, w1 = cpu(), wall()
            out[what][0][b] = (c1 - c0) / 1e3 / m
            out[what][1][b] = (w1 - w0) / 1e3 / m
    return out


def _learner(pred, T0: int, mode: str, cd, rows) -> PLearner:
    L = PLearner(pred, T0=T0, mode=mode, change_detection=cd)
    for x, d, xn in rows[: T0 + 500]:
        L.update(x, d, xn)
    return L


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--calls", type=int, default=2000)
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--T0", type=int, nargs="*", default=[300, 3000])
    ap.add_argument("--amb-T0", type=int, nargs="*", default=[300, 3000, 10000])
    ap.add_argument("--amb-calls", type=int, default=200)
    ap.add_argument("--no-cd", action="store_true", help="skip the change-detection learner")
    args = ap.parse_args()
    T0s = sorted(set(args.T0) | set(args.amb_T0))
    need = max(T0s) + 500 + max(args.calls, 2 * args.amb_calls) * 3 + 2
    rows = _rows(need)
    pred = unicycle_predictors()
    print(f"machine: {platform.platform()} | {platform.processor() or platform.machine()} | "
          f"cpu_count={os.cpu_count()} | load avg {os.getloadavg()[0]:.2f} | "
          f"python {platform.python_version()} | numpy {np.__version__}")
    yard = Yardstick()
    oc, ow = _overhead()
    print(f"clock overhead (median of an empty timed region, included below): CPU {oc:.2f} us, "
          f"wall {ow:.2f} us")
    variants = [("default", "default", None)]
    if not args.no_cd:
        variants.append(("default+cd", "default", ChangeDetection()))
        variants.append(("default+cd2", "default",
                         ChangeDetection(longer=(150,), bound="chernoff")))
    variants.append(("paper", "paper", None))
    for run in range(1, args.runs + 1):
        print(f"\n== run {run}: per-step calls, medians over {args.calls} calls "
              "(CPU us | wall us), p90 CPU ==")
        print(f"{'learner':11s} {'T0':>6s} {'what':>13s} {'CPU med':>8s} {'CPU p90':>8s} "
              f"{'wall med':>8s}")
        med = {}
        for what in ("update+alpha", "update", "alpha"):
            learners = {(lab, T0): _learner(pred, T0, mode, cd, rows)
                        for lab, mode, cd in variants for T0 in args.T0}
            start = max(args.T0) + 500
            res = _time_steps(learners, rows, start, args.calls, what)
            for (lab, T0), (c, w) in res.items():
                med[(lab, T0, what)] = np.median(c)
                print(f"{lab:11s} {T0:6d} {what:>13s} {np.median(c):8.2f} "
                      f"{np.percentile(c, 90):8.2f} {np.median(w):8.2f}")
        # the same pairs with each learner timed alone (one after the other, same data): no
        # other learner's work between two calls evicts its caches
        for lab, mode, cd in variants:
            for T0 in args.T0:
                L = _learner(pred, T0, mode, cd, rows)
                c, w = _time_steps({(lab, T0): L}, rows, max(args.T0) + 500, args.calls,
                                   "update+alpha")[(lab, T0)]
                med[(lab, T0, "alone")] = np.median(c)
                print(f"{lab:11s} {T0:6d} {'alone u+a':>13s} {np.median(c):8.2f} "
                      f"{np.percentile(c, 90):8.2f} {np.median(w):8.2f}")
        if len(args.T0) >= 2:
            lo, hi = min(args.T0), max(args.T0)
            for lab, _, _ in variants:
                r = med[(lab, hi, "update+alpha")] / med[(lab, lo, "update+alpha")]
                ra = med[(lab, hi, "alone")] / med[(lab, lo, "alone")]
                print(f"ratio update+alpha T0={hi} / T0={lo}, {lab}: {r:.3f} interleaved, "
                      f"{ra:.3f} alone")
        print(f"\n== run {run}: a block of 50 transitions (one MPC period), per transition, "
              f"medians over {max(1, args.calls // 50)} blocks (CPU us | wall us) ==")
        for T0 in args.T0:
            single, batch = (_learner(pred, T0, "default", None, rows) for _ in range(2))
            res = _time_blocks(single, batch, rows, max(args.T0) + 500,
                               max(1, args.calls // 50))
            for what, (c, w) in res.items():
                print(f"{'default':11s} {T0:6d} {what:>13s} {np.median(c):8.2f} "
                      f"{np.percentile(c, 90):8.2f} {np.median(w):8.2f}")
        print(f"\n== run {run}: ambiguity_set(d) after an update, medians over "
              f"{args.amb_calls} calls ==")
        print(f"{'learner':11s} {'T0':>6s} {'CPU med us':>10s} {'CPU p90 us':>10s} "
              f"{'wall med us':>11s}")
        learners = {(lab, T0): _learner(pred, T0, mode, None, rows)
                    for lab, mode, cd in variants if cd is None for T0 in args.amb_T0}
        res = _time_ambiguity(learners, rows, max(args.amb_T0) + 500, args.amb_calls)
        for (lab, T0), (c, w) in res.items():
            print(f"{lab:11s} {T0:6d} {np.median(c):10.1f} {np.percentile(c, 90):10.1f} "
                  f"{np.median(w):11.1f}")
        print("same, each learner timed alone:")
        for key, L in learners.items():
            c, w = _time_ambiguity({key: L}, rows, max(args.amb_T0) + 500 + args.amb_calls,
                                   args.amb_calls)[key]
            print(f"{key[0]:11s} {key[1]:6d} {np.median(c):10.1f} {np.percentile(c, 90):10.1f} "
                  f"{np.median(w):11.1f}")
        ys = yard.measure()
        print(f"run {run}: default update+alpha, interleaved, in yardsticks (x 1000): "
              + ", ".join(f"T0={T0} {1e3 * 1e-6 * med[('default', T0, 'update+alpha')] / ys:.2f}"
                          for T0 in args.T0) + f" (yardstick {1e3 * ys:.3f} ms)")
    print(yard.describe())


if __name__ == "__main__":
    main()
