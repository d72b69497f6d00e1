"""Moments over seeds of the statistics that tests/scenarios/test_paper.py thresholds.

The statistical tests of the paper reproduction state their false-alarm probability with
Cantelli's inequality from the mean and standard deviation of each per-seed statistic over
seeds disjoint from theirs; this script measures those moments. Per seed:

* default mode, 10 s: the largest over the three zones of the mean of
  ``||alpha - alpha*||_inf`` over the zone's second half, of the 95th percentile of
  ``||alpha - alpha*||_inf / gamma`` there, and the fewest steps spent in a zone;
* paper mode, 1 s: ``max |alpha - 1/3|`` at the end;
* the literal-eps check (12 instants of 1.6 s): the smallest ``d_W / eps_hat`` and the largest
  ``d_W / data-driven radius``.

Usage::

    python benchmarks/paper_tracking_moments.py [--seeds 40] [--short-seeds 20]
"""

from __future__ import annotations

import argparse

import numpy as np
from _timing import Clock

from learning import PLearner, unicycle_predictors
from learning.radius import data_driven_radius
from learning.wasserstein import w1_exact
from scenarios.paper import PaperConfig, run_paper, zone_summary
from scenarios.sim.noise import paper_noise
from scenarios.sim.plant import UnicycleParams, UnicyclePlant, paper_wheel_plan
from scenarios.sim.zones import paper_zone_map


def tracking(seed: int) -> tuple[float, float, float]:
    run = run_paper(PaperConfig(seconds=10.0, seeds=(seed,)), seed=seed, mode="default")
    rows = zone_summary(run)
    ratios = []
    for r in rows:
        idx = np.flatnonzero(run.zone == r["zone"])
        second = idx[len(idx) // 2:]
        ratios.append(np.percentile(run.alpha_error[second] / run.gamma[second], 95))
    return (max(r["mean_err_2nd_half"] for r in rows), max(ratios),
            min(r["steps"] for r in rows))


def paper_mode(seed: int) -> float:
    run = run_paper(PaperConfig(seconds=1.0, seeds=(seed,)), seed=seed, mode="paper")
    return float(np.abs(run.alpha[-1] - 1 / 3).max())


def literal_eps(seed: int) -> tuple[float, float]:
    plant = UnicyclePlant(UnicycleParams(), paper_zone_map(), paper_noise(),
                          np.random.default_rng(seed))
    D = paper_wheel_plan(1600)
    X = plant.simulate(np.zeros(3), D)
    learner = PLearner(unicycle_predictors(), T0=300, sigma=5e-4)
    rng = np.random.default_rng(1000 + seed)
    theorem, data = [], []
    for k in range(1599):
        learner.update(X[k], D[k], X[k + 1])
        if k + 1 >= 400 and (k + 1) % 100 == 0:
            amb = learner.ambiguity_set(D[k + 1])
            samples = plant.mean_step(X[k + 1], D[k + 1]) + 1e-3 * paper_noise().sample(rng,
                                                                                        600)
            w1 = w1_exact(samples, amb.atoms)
            theorem.append(w1 / amb.radius)
            data.append(w1 / data_driven_radius(amb, 0.05, 5e-4))
    return min(theorem), max(data)


def report(name: str, values: list[float], threshold: float, n: int = 1) -> None:
    v = np.asarray(values, dtype=float)
    mean, sd = float(v.mean()), float(v.std(ddof=1))
    t = abs(threshold - mean)
    bound = sd * sd / (sd * sd + n * t * t)
    print(f"{name:36s} mean {mean:.4g}  sd {sd:.4g}  min {v.min():.4g}  max {v.max():.4g}  "
          f"threshold {threshold:g} on the mean of {n}: Cantelli {bound:.2g}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=40)
    parser.add_argument("--short-seeds", type=int, default=20)
    args = parser.parse_args()
    clock = Clock()
    rows = np.array([tracking(s) for s in range(args.seeds)])
    print(f"default mode, 10 s, seeds 0..{args.seeds - 1}:")
    report("worst-zone mean error (2nd half)", rows[:, 0], 0.08, n=4)
    report("worst-zone q95(error / gamma)", rows[:, 1], 1.0, n=4)
    report("fewest steps in a zone", rows[:, 2], 1000.0)
    print(f"paper mode and literal eps, seeds 0..{args.short_seeds - 1}:")
    report("paper mode max |alpha - 1/3| at 1 s", [paper_mode(s) for s in
                                                    range(args.short_seeds)], 1e-3)
    eps = np.array([literal_eps(s) for s in range(args.short_seeds)])
    report("min d_W / eps_hat (12 instants)", eps[:, 0], 1.0)
    report("max d_W / data radius (12 instants)", eps[:, 1], 1.0)
    print(clock)


if __name__ == "__main__":
    main()
