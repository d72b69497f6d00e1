"""Where three_zones' binding instants fall, and what a calibrated per-step risk costs there.

Issue 7 wants both a calibrated per-step chance constraint (it spends its risk budget) and 0
DR-MPC collisions in 50 seeds of ``three_zones``, where a violation of an obstacle's stage-1
half-space is a penetration. This script runs the nominal MPC and the DR-MPC variants on seeds
``0..seeds-1`` of three_zones (each run as ``drmpc compare`` makes it) and prints, for each:

* collisions (runs, Wilson 95 %), minimum clearance (mean, sd, min), the paired excess of
  path length and time to goal over the nominal MPC (median, mean, sd), goal reached;
* the binding instants (:func:`scenarios.analysis.evaluation.binding_kept`, every constraint): how
many
  per run, their class (steady / after a zone change / straddling a border,
  :func:`scenarios.campaigns.calibration.classify_instants`), the angle between the constraint
  normal
  and the heading (along-track normals are where the speed model error acts), the violations
  when binding and over all instants, and the instants whose margin gave way;
* the moments of the per-seed statistics that ``tests/scenarios/loop/test_closed_loop.py`` uses.

Usage::

    python benchmarks/calibration_three_zones.py [--seeds 50] [--workers 2]
        [--controllers nominal,drmpc,drmpc-paper]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np


def one(controller: str, seed: int, beta: float | None = None,
        stage_margins: str | None = None, scenario: str = "three_zones") -> dict:
    """Run one seed and return its per-run statistics (picklable)."""
    from scenarios.analysis.evaluation import binding_kept, gave_way, run_metrics, violations
    from scenarios.campaigns.calibration import classify_instants
    from scenarios.loop.closed_loop import run_scenario
    from scenarios.schema.config import load_scenario

    sc = load_scenario(scenario)
    update = {} if beta is None else {"beta": float(beta)}
    if stage_margins is not None:   # "M+jumps": mode M with the jump reserve
        base, _, extra = stage_margins.partition("+")
        update["stage_margins"] = base
        if extra == "jumps":
            update["jump_reserve"] = True
    if update:
        sc = sc.model_copy(update={"controller": sc.controller.model_copy(update=update)})
    r = run_scenario(sc, controller, seed)
    m = run_metrics(r)
    viol, imposed = violations(r)
    kept = binding_kept(r)
    cls = classify_instants(r.zone, r.steps_per_period, r.n_solves, sc.learner.T0)
    heading = np.stack([np.cos(r.x_mpc[:, 2]), np.sin(r.x_mpc[:, 2])], axis=1)
    cosang = np.abs(np.einsum("jkc,jc->jk", np.nan_to_num(r.stage1_normals), heading))
    j, k = np.nonzero(kept)
    return {
        "controller": controller, "seed": seed, "collision": m["collision"],
        "min_clearance": m["min_clearance"], "path_length": m["path_length"],
        "time_to_goal": m["time_to_goal"], "reached": m["reached_goal"],
        "n_binding": int(kept.sum()), "binding_violations": int((kept & viol).sum()),
        "violations": int(viol.sum()), "trials": int(imposed.sum()),
        "gave_way": int(gave_way(r).sum()),
        "binding_cls": [str(c) for c in cls[j]], "binding_cos": cosang[j, k].tolist(),
        "binding_constraint": [r.constraint_names[i] for i in k],
        "binding_violated": viol[j, k].tolist(),
        "margin": np.nanmedian(r.stage1_tightening[kept]) if kept.any() else float("nan"),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--controllers", default="nominal,drmpc,drmpc-paper")
    ap.add_argument("--betas", default="",
                    help="also run the DR-MPC controllers at these beta (e.g. 0.005,0.001)")
    ap.add_argument("--stage-margins", default=None, choices=("period", "propagated", "feedback"),
                    help="controller.stage_margins of the DR-MPC runs (default: the scenario's)")
    args = ap.parse_args()
    from concurrent.futures import ProcessPoolExecutor

    from scenarios.campaigns.calibration import wilson

    print(f"machine: {platform.platform()}, cpu_count={os.cpu_count()}, python "
          f"{platform.python_version()}; three_zones, seeds 0..{args.seeds - 1}")
    t0 = time.perf_counter()
    controllers = args.controllers.split(",")
    betas = [float(b) for b in args.betas.split(",") if b]
    sm = args.stage_margins
    jobs = [(c, s, None, None if c == "nominal" else sm) for c in controllers
            for s in range(args.seeds)]
    jobs += [(c, s, b, sm) for b in betas for c in controllers if c != "nominal"
             for s in range(args.seeds)]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        rows = list(pool.map(one, *zip(*jobs, strict=True)))
    for row, job in zip(rows, jobs, strict=True):
        if job[2] is not None:
            row["controller"] = f"{job[0]} beta={job[2]:g}"
    names = list(dict.fromkeys(r["controller"] for r in rows))
    by = {c: sorted((r for r in rows if r["controller"] == c), key=lambda r: r["seed"])
          for c in names}
    nom = by.get("nominal")
    for c, rs in by.items():
        coll = sum(r["collision"] for r in rs)
        lo, hi = wilson(coll, len(rs))
        clear = np.array([r["min_clearance"] for r in rs])
        print(f"\n== {c}: collisions {coll}/{len(rs)} [{lo:.3f}, {hi:.3f}], min clearance mean "
              f"{clear.mean():.4f} sd {clear.std(ddof=1):.4f} min {clear.min():.4f} m, reached "
              f"{sum(r['reached'] for r in rs)}/{len(rs)}")
        if nom is not None and c != "nominal":
            pairs = {}
            for key in ("path_length", "time_to_goal", "min_clearance"):
                d = np.array([(np.inf if b[key] is None else b[key])
                              - (np.inf if a[key] is None else a[key])
                              for a, b in zip(nom, rs, strict=True)])
                pairs[key] = d
                fin = d[np.isfinite(d)]
                print(f"   paired {key} excess over nominal: median {np.median(d):+.4f}, mean "
                      f"{fin.mean():+.4f}, sd {fin.std(ddof=1):.4f} ({fin.size} finite)")
            print("   MOMENTS for tests/scenarios/loop/test_closed_loop.py: "
                  f"clearance_gain ({pairs['min_clearance'].mean():.4f}, "
                  f"{pairs['min_clearance'].std(ddof=1):.4f}), dr_clearance ({clear.mean():.4f}, "
                  f"{clear.std(ddof=1):.4f}), length_excess "
                  f"({pairs['path_length'].mean():.4f}, {pairs['path_length'].std(ddof=1):.4f}), "
                  f"time_excess ({np.mean(pairs['time_to_goal']):.4f}, "
                  f"{np.std(pairs['time_to_goal'], ddof=1):.4f})")
        nb = np.array([r["n_binding"] for r in rs])
        bv = sum(r["binding_violations"] for r in rs)
        tot_b = int(nb.sum())
        lo, hi = wilson(bv, tot_b)
        v, tr = sum(r["violations"] for r in rs), sum(r["trials"] for r in rs)
        print(f"   binding instants per run: mean {nb.mean():.1f}, max {nb.max()}; violated when "
              f"binding {bv}/{tot_b} = {bv / max(tot_b, 1):.4f} [{lo:.4f}, {hi:.4f}]; all "
              f"imposed constraints {v}/{tr}; runs with a violation when binding "
              f"{sum(r['binding_violations'] > 0 for r in rs)}; margins given way "
              f"{sum(r['gave_way'] for r in rs)} instants")
        cls = np.concatenate([r["binding_cls"] for r in rs]) if tot_b else np.zeros(0)
        cos = np.concatenate([r["binding_cos"] for r in rs]) if tot_b else np.zeros(0)
        cons = np.concatenate([r["binding_constraint"] for r in rs]) if tot_b else np.zeros(0)
        bvio = np.concatenate([r["binding_violated"] for r in rs]) if tot_b else np.zeros(0)
        for name in np.unique(cls):
            sel = cls == name
            print(f"   class {name:<9}: {sel.sum():4d} binding, {int(bvio[sel].sum())} violated")
        for name in np.unique(cons):
            sel = cons == name
            print(f"   {name:<12}: {sel.sum():4d} binding, {int(bvio[sel].sum())} violated, "
                  f"|cos(normal, heading)| median {np.median(cos[sel]):.2f}")
        if tot_b:
            along = cos >= np.cos(np.radians(45))
            print(f"   normal within 45 degrees of the heading (along-track): {along.sum()} of "
                  f"{tot_b} binding instants, {int(bvio[along].sum())} violated")
    print(f"\nwall time {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
