"""Open-loop tracking with and without learning.ChangeDetection (paper's run, 5 seeds).

Usage: ``python benchmarks/change_detection_tracking.py [SEEDS] [VARIANTS]`` (about a second
per seed and variant on a quiet machine; VARIANTS a comma-separated subset of the names below).

Replicates scenarios.paper.run_paper's loop (same trajectory, same record: alpha after
transition k vs alpha* of the zone of x_k, ambiguity set for D[k+1]) with a learner built here.
"""
import os
import platform
import sys

import numpy as np
from _timing import Clock

from learning import ChangeDetection, PLearner, unicycle_predictors
from scenarios.paper import PaperConfig, paper_trajectory
from scenarios.sim.zones import paper_zone_map

cfg = PaperConfig()
p = cfg.params
zones = paper_zone_map()
pred = unicycle_predictors(p.h, p.r, p.R)
seeds = range(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
print(f"machine: {platform.platform()} | cpu_count={os.cpu_count()} | python "
      f"{platform.python_version()}")
variants = {"off": None, "cd(locate)": ChangeDetection(),
            "cd(keep recent)": ChangeDetection(locate=False),
            # recent 50 and 150, Chernoff threshold (docs/learning.md)
            "cd(recommended)": ChangeDetection(longer=(150,), bound="chernoff")}
if len(sys.argv) > 2:                     # e.g. "off,cd(recommended)"
    unknown = set(sys.argv[2].split(",")) - set(variants)
    if unknown:
        sys.exit(f"unknown variants {sorted(unknown)}; choose among {sorted(variants)}")
    variants = {v: variants[v] for v in sys.argv[2].split(",")}
res = {v: [] for v in variants}
clock = Clock()
for seed in seeds:
    X, D = paper_trajectory(cfg, seed, zones)
    K = D.shape[0]
    names = np.array([getattr(zones.zone_at(X[k, :2]), "name", "outside") for k in range(K)])
    astar = np.array([pred.alpha_star(zones.e_at(X[k, :2])) for k in range(K)])
    chg = [c for c in range(1, K) if names[c] != names[c - 1]]
    for v, cd in variants.items():
        L = PLearner(pred, T0=cfg.T0, beta=cfg.beta, theta=cfg.theta, sigma=cfg.sigma,
                     change_detection=cd)
        A = np.empty((K, 3))
        G = np.empty(K)
        R = np.empty(K)
        det = []
        for k in range(K):
            L.update(X[k], D[k], X[k + 1], t=k)
            if cd is not None and L.last_change_t == k + 1:
                det.append(k)
            amb = L.ambiguity_set(D[min(k + 1, K - 1)], t=k + 1)
            A[k], G[k], R[k] = amb.alpha, amb.gamma, amb.radius
        err = np.abs(A - astar).max(1)
        bounds = [*chg, K]
        row = {"seed": seed, "det": det, "chg": chg}
        for i, c in enumerate(chg):
            seg = err[c:bounds[i + 1]]
            bad = np.flatnonzero(seg >= 0.1)
            row[f"stay_{i}"] = int(bad[-1] + 1) if bad.size else 0  # < 0.1 from here to zone end
            ok300 = [s for s in range(seg.size - 300) if (seg[s:s + 300] < 0.1).all()]
            row[f"stay300_{i}"] = ok300[0] if ok300 else None
            row[f"first_{i}"] = int(np.argmax(seg < 0.1))
            row[f"mean300_{i}"] = float(seg[:300].mean())
            row[f"peak_{i}"] = float(seg[:400].max())
            row[f"cover300_{i}"] = float(np.mean(seg[:300] <= G[c:c + 300]))
        for z in dict.fromkeys(names.tolist()):
            idx = np.flatnonzero(names == z)
            sec = idx[len(idx) // 2:]
            row[f"{z}_mean"] = float(err[sec].mean())
            row[f"{z}_p95"] = float(np.percentile(err[sec], 95))
            row[f"{z}_cov"] = float(np.mean(err[idx] <= G[idx]))
            row[f"{z}_cov2"] = float(np.mean(err[sec] <= G[sec]))
        row["false"] = sum(1 for k in det if not any(0 <= k - c < 400 for c in chg))
        res[v].append(row)
for v, rows in res.items():
    print(f"\n== {v}")
    for r in rows:
        print(f"seed {r['seed']}: changes at {r['chg']}, detections at {r['det']} "
              f"(false alarms {r['false']})")
        for i in range(2):
            print(f"   change {i}: first <0.1 after {r[f'first_{i}']}, stays <0.1 for 300 steps "
                  f"from {r[f'stay300_{i}']}, stays <0.1 to zone end from {r[f'stay_{i}']}, "
                  f"peak {r[f'peak_{i}']:.3f}, mean err first 300 {r[f'mean300_{i}']:.3f}, "
                  f"err<=gamma first 300 {r[f'cover300_{i}']:.2f}")
    for z in ("slippery", "sandy", "smooth"):
        m = [r[f"{z}_mean"] for r in rows]
        q = [r[f"{z}_p95"] for r in rows]
        c = [r[f"{z}_cov"] for r in rows]
        c2 = [r[f"{z}_cov2"] for r in rows]
        print(f"  {z:9s} 2nd-half mean err avg {np.mean(m):.4f} max {np.max(m):.4f} | p95 avg "
              f"{np.mean(q):.4f} max {np.max(q):.4f} | err<=gamma whole zone {np.mean(c):.3f} "
              f"(min {np.min(c):.3f}), 2nd half {np.mean(c2):.3f}")
    for i in range(2):
        s3 = [r[f"stay300_{i}"] for r in rows]
        print(f"  change {i}: stays<0.1 for 300 steps from {s3}; to zone end from "
              f"{[r[f'stay_{i}'] for r in rows]}; first <0.1 {[r[f'first_{i}'] for r in rows]}")
print(f"\n{clock}")
