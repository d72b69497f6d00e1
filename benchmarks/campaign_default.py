"""The 50-seed paired comparison on the default scenario, and the targets it checks.

Runs (resumably, on a local Dask cluster of 2 workers) every controller on seeds 0..49 of
the default scenario, writes the campaign to ``results/campaign_default`` (runs, summary,
comparison tables, report with figures) and prints:

* the DR-MPC's violation rate of its worst chance constraint, pooled over the 50 seeds,
  with its Wilson 95% interval, against beta;
* every controller's collision rate (Wilson 95% interval over runs);
* the price of robustness: paired (same seed) differences of time to goal and path length
  between the DR-MPC and the nominal MPC.

Usage::

    python benchmarks/campaign_default.py [--seeds 50] [--out results/campaign_default]
        [--controllers nominal,nominal-smooth,sample-average,drmpc,oracle,nonlinear]
"""

from __future__ import annotations

import argparse
import os
import platform
from pathlib import Path

import numpy as np
import pandas as pd
from _timing import Clock

from scenarios.campaigns.campaign import RunSpec, load_run_metrics, run_campaign
from scenarios.reporting.report import write_campaign_outputs
from scenarios.schema.library import DEFAULT_SCENARIO


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=50)
    parser.add_argument("--out", type=Path, default=Path("results/campaign_default"))
    parser.add_argument("--controllers",
                        default="nominal,nominal-smooth,sample-average,drmpc,oracle,nonlinear")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()

    machine = (f"{platform.platform()}, {os.cpu_count()} CPUs, "
               f"Python {platform.python_version()}")
    controllers = args.controllers.split(",")
    specs = [RunSpec(DEFAULT_SCENARIO, c, s) for c in controllers for s in range(args.seeds)]
    clock = Clock()
    done = []
    run_campaign(specs, args.out, n_workers=args.workers,
                 on_done=lambda spec, m: done.append(spec))
    elapsed, cpu = clock.read()   # CPU includes the local cluster's workers (closed by now)
    table, report, _ = write_campaign_outputs(args.out, specs, machine)
    rows = pd.DataFrame(load_run_metrics(args.out, specs))
    print(f"machine: {machine}")
    print(f"{len(specs)} runs ({args.seeds} seeds x {len(controllers)} controllers) in "
          f"{elapsed:.1f} s wall, {cpu:.1f} s CPU (runs found on disk are not recomputed)")
    beta = 0.05
    print("\ncontroller       collisions  rate  [Wilson 95%]     worst-constraint violation "
          "rate [Wilson 95%]  (pooled steps)   binding-step violation rate")
    for _, r in table.iterrows():
        n_c = int(round(r["collision_rate"] * r["n_runs"]))
        print(f"{r['controller']:15s}  {n_c:3d}/{int(r['n_runs']):3d}  {r['collision_rate']:.2f} "
              f"[{r['collision_ci_low']:.3f}, {r['collision_ci_high']:.3f}]   "
              f"{r['max_constraint_violation_rate']:.4f} "
              f"[{r['max_constraint_violation_ci_low']:.4f}, "
              f"{r['max_constraint_violation_ci_high']:.4f}]              "
              f"{r['binding_violation_rate']:.3f} of {int(r['binding_trials'])}")
    dr = table[table["controller"] == "drmpc"]
    if len(dr):
        d = dr.iloc[0]
        ok = d["max_constraint_violation_rate"] <= beta
        print(f"\nDR-MPC worst-constraint violation rate {d['max_constraint_violation_rate']:.4f}"
              f" (95% CI [{d['max_constraint_violation_ci_low']:.4f}, "
              f"{d['max_constraint_violation_ci_high']:.4f}]) vs beta = {beta}: "
              f"{'at most beta' if ok else 'ABOVE beta'}; upper bound "
              f"{'below' if d['max_constraint_violation_ci_high'] <= beta else 'above'} beta")
    if {"drmpc", "nominal"} <= set(rows["controller"]):
        a = rows[rows["controller"] == "drmpc"].set_index("seed")
        b = rows[rows["controller"] == "nominal"].set_index("seed")
        common = a.index.intersection(b.index)
        for metric, unit in (("time_to_goal", "s"), ("path_length", "m")):
            x = pd.to_numeric(a.loc[common, metric]) - pd.to_numeric(b.loc[common, metric])
            x = x.dropna().to_numpy(float)
            print(f"price of robustness, {metric} (DR-MPC - nominal, paired over {x.size} "
                  f"seeds): median {np.median(x):+.3f} {unit}, mean {x.mean():+.3f} {unit}, "
                  f"range [{x.min():+.3f}, {x.max():+.3f}]")
        reached = a.loc[common, "reached_goal"].astype(bool)
        print(f"DR-MPC reached the goal in {int(reached.sum())}/{len(common)} runs; nominal in "
              f"{int(b.loc[common, 'reached_goal'].astype(bool).sum())}/{len(common)}")
        # the moments behind tests/scenarios/loop/test_closed_loop.py (MOMENTS there)
        print("per-seed moments (mean, sd) for test_closed_loop.MOMENTS:")
        for label, x in (
                ("clearance_gain", a.loc[common, "min_clearance"] - b.loc[common, "min_clearance"]),
                ("dr_clearance", a.loc[common, "min_clearance"]),
                ("length_excess", a.loc[common, "path_length"] - b.loc[common, "path_length"]),
                ("time_excess", pd.to_numeric(a.loc[common, "time_to_goal"])
                 - pd.to_numeric(b.loc[common, "time_to_goal"]))):
            x = pd.to_numeric(x).to_numpy(float)
            print(f"  {label:15s} ({np.nanmean(x):.4f}, {np.nanstd(x, ddof=1):.4f}) over "
                  f"{np.isfinite(x).sum()} seeds, range [{np.nanmin(x):+.4f}, {np.nanmax(x):+.4f}]")
    print(f"\nreport: {report.resolve()}")


if __name__ == "__main__":
    main()
