"""Coverage of the learned ambiguity set: is d_W(true next-state law, atoms) <= eps_hat?

Usage: python benchmarks/coverage_learning.py [--instants 120] [--k 3] [--seed 0]

Runs the paper's open-loop example (scenarios.paper defaults). At ``instants`` time steps
spread over the run (after the first T0 steps), the learner's ambiguity set for the input
actually applied next is compared with the true law of the next state, known in simulation:
``mean_step(x_t, d_t) + h w``. The true law is represented by M = k T fresh samples and the
type-1 Wasserstein distance (Euclidean ground norm) to the T atoms is computed exactly as an
assignment between the M samples and the atoms replicated k times
(scipy.optimize.linear_sum_assignment). The M-sample adds an upward bias (d_W(P_M, atoms)
can exceed d_W(P, atoms) by up to d_W(P_M, P)). As a reference the script also prints the
distance from the M-sample to a fresh T-sample of the true law: what an ideal radius must
cover.

Printed per mode: fraction of instants with d_W <= eps_hat (the theorem's radius), the mean
claimed confidence, the median d_W, eps, eps_hat; the same for the ball of Lemma
"perfectenv" around the perfect-information atoms (alpha = alpha*), which isolates the eps
part; and for the data-driven radius of :func:`learning.radius.data_driven_radius`.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from learning import PLearner, unicycle_predictors
from learning.radius import data_driven_radius
from learning.wasserstein import w1_exact
from scenarios.paper import PaperConfig
from scenarios.sim.noise import paper_noise
from scenarios.sim.plant import UnicyclePlant, paper_wheel_plan
from scenarios.sim.zones import paper_zone_map


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--instants", type=int, default=120)
    ap.add_argument("--k", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--modes", default="default,paper")
    args = ap.parse_args()
    cfg = PaperConfig(seconds=args.seconds)
    p = cfg.params
    zones = paper_zone_map()
    noise = paper_noise(cfg.sigma_w)
    plant = UnicyclePlant(p, zones, noise, np.random.default_rng(args.seed))
    K = cfg.steps
    D = paper_wheel_plan(K, p.h)
    X = plant.simulate(np.zeros(3), D)
    pred = unicycle_predictors(p.h, p.r, p.R)
    instants = set(np.linspace(cfg.T0, K - 2, args.instants).astype(int).tolist())
    print(f"machine: {platform.platform()} | cpu_count={os.cpu_count()} | "
          f"python {platform.python_version()}")
    print(f"seed {args.seed}, {len(instants)} instants, k = {args.k} (M = k T samples), "
          f"T0 = {cfg.T0}, sigma(h w) = {cfg.sigma:g}")
    for mode in args.modes.split(","):
        L = PLearner(pred, T0=cfg.T0, beta=cfg.beta, theta=cfg.theta, sigma=cfg.sigma,
                     mode=mode)
        rng = np.random.default_rng(10_000 + args.seed)
        rec = []
        t0, c0 = time.perf_counter(), time.thread_time()
        for k in range(K - 1):
            L.update(X[k], D[k], X[k + 1], t=k)
            t = k + 1
            if t not in instants:
                continue
            amb = L.ambiguity_set(D[t], t=t)
            T = amb.T
            mean = plant.mean_step(X[t], D[t])
            samples = mean[None] + p.h * noise.sample(rng, args.k * T)
            w1 = w1_exact(samples, amb.atoms)
            # perfect-information atoms (Lemma "perfectenv"): true f in the window
            F_win, Xn = L.window()
            e_now = zones.e_at(X[t, :2])
            a_star = pred.alpha_star(e_now)
            q_atoms = mean[None] + (Xn - np.einsum("kin,i->kn", F_win, a_star))
            w1_q = w1_exact(samples, q_atoms)
            fresh = mean[None] + p.h * noise.sample(rng, T)
            scale = w1_exact(samples, fresh)
            dd = data_driven_radius(amb, cfg.beta, cfg.sigma)
            rec.append((w1, amb.radius, amb.eps, amb.claimed_confidence, w1_q, scale, dd))
        R = np.array(rec)
        el, cpu = time.perf_counter() - t0, time.thread_time() - c0
        w1, rad, eps, conf, w1q, scale, dd = R.T
        print(f"\n[{mode}] {len(R)} instants in {el:.0f} s wall, {cpu:.0f} s CPU")
        print(f"  theorem radius : covered {np.mean(w1 <= rad):.3f} of instants; claimed "
              f"confidence mean {conf.mean():.3f}")
        print(f"  median d_W(true, atoms) {np.median(w1):.3e}  median eps {np.median(eps):.3e}"
              f"  median eps_hat {np.median(rad):.3e}")
        print(f"  perfect-information ball (alpha*, radius eps): covered "
              f"{np.mean(w1q <= eps):.3f}; median d_W {np.median(w1q):.3e}")
        print(f"  reference: d_W(M-sample, fresh T-sample of the true law) median "
              f"{np.median(scale):.3e}")
        print(f"  data-driven radius (no theorem): covered {np.mean(w1 <= dd):.3f}; "
              f"median radius {np.median(dd):.3e}")


if __name__ == "__main__":
    main()
