"""Run-level targets of issue 17: per-run collision rates against the run budget.

Three ``drmpc compare`` campaigns (resumable; each one directory under ``--out``), run under
``nice -n 10`` on a local Dask cluster, then one table per campaign from the runs'
``metrics.json``:

* ``three_zones``: the nominal MPC and the DR-MPC at its default run budget (delta = 0.05)
  and at ``--run-risks 0.01``, paired seeds: per-run collision rate with its Clopper-Pearson
  95 % interval against delta, goal reached, and the price of robustness (paired median path
  length and time to goal, DR-MPC minus nominal);
* ``targets``: library scenarios with obstacles and the stress maps ``stress_*``, planner
  clearance 0 (the default), the nominal MPC and the DR-MPC at delta = 0.05
  (``--run-risks 0.05``; the per-step DR-MPC of the base scenario runs too);
* ``frontier``: ``three_zones_goal``, the nominal MPC and the DR-MPC at the hand clearances
  0, 0.025, 0.05, 0.1, 0.2 m and the DR-MPC at the run budgets 0.01, 0.05, 0.2, one campaign
  (its report has the run-level frontier figure).

Besides the collision rate (any plant step, 1 ms) each table counts the runs with a
violation at a period end (the constraints the ledger's union bound covers), and the runs
whose ledger was overspent.

Usage::

    python benchmarks/run_budget.py [--part three_zones,targets,frontier] [--seeds-tz 100]
        [--seeds 10] [--seeds-frontier 12] [--out results/run_budget] [--workers 2]
        [--tables three_zones]      # tabulate a part already run, without running it
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from scenarios.campaigns.campaign import load_run_metrics
from scenarios.campaigns.integrity import read_manifest
from scenarios.reporting.run_frontier import clopper_pearson

TARGET_SCENARIOS = ("three_zones_goal", "gap_after_change_goal", "noisy_road_goal",
                    "obstacle_row", "zone_obstacles", "slippery_uturn_goal", "yaw_slip",
                    "gap_ahead", "stress_gap_change", "stress_noise3x", "stress_slalom")


def _children_cpu() -> float:
    u = resource.getrusage(resource.RUSAGE_CHILDREN)
    return u.ru_utime + u.ru_stime


def _compare(out: Path, args: list[str], workers: int) -> tuple[float, float]:
    """Run ``nice -n 10 drmpc compare ...``; return (wall s, CPU s of the children)."""
    drmpc = str(Path(sys.executable).with_name("drmpc"))    # the venv's console script
    cmd = ["nice", "-n", "10", drmpc, "compare", *args, "--out", str(out), "--workers",
           str(workers), "--quiet", "--max-runs", "100000"]
    print("$ nice -n 10 drmpc", " ".join(cmd[4:]), flush=True)
    t0, c0 = time.perf_counter(), _children_cpu()
    subprocess.run(cmd, check=True)
    return time.perf_counter() - t0, _children_cpu() - c0


def _rows(out: Path) -> list[dict]:
    manifest = read_manifest(out)
    return load_run_metrics(out, manifest.specs if manifest else None)


def _paired(rows, scenario_dr, scenario_nom, key):
    dr = {r["seed"]: r.get(key) for r in rows if r["scenario"] == scenario_dr
          and r["controller"] == "drmpc" and r.get("reached_goal")}
    nom = {r["seed"]: r.get(key) for r in rows if r["scenario"] == scenario_nom
           and r["controller"] == "nominal" and r.get("reached_goal")}
    d = [dr[s] - nom[s] for s in dr if s in nom and dr[s] is not None and nom[s] is not None]
    return (float(np.median(d)), len(d)) if d else (float("nan"), 0)


def _table(rows: list[dict], title: str) -> None:
    print(f"\n{title}")
    print(f"{'scenario':34s} {'controller':10s} {'delta':>6s} {'clear.':>6s} {'runs':>5s} "
          f"{'coll.':>5s} {'CP 95% upper':>12s} {'target':>7s} {'per.end':>7s} "
          f"{'reached':>7s} {'t goal':>7s} {'overspent':>9s}")
    groups: dict = {}
    for r in rows:
        if r.get("timed_out"):
            continue
        groups.setdefault((r["scenario"], r["controller"]), []).append(r)
    for (scenario, controller), g in groups.items():
        n = len(g)
        k = sum(bool(r.get("collision")) for r in g)
        _, hi = clopper_pearson(k, n)
        delta = g[0].get("controller_run_risk")
        clear = g[0].get("planner_clearance")
        ok = "–" if delta is None else ("MET" if hi <= delta else "not met")
        per_end = sum(sum(r.get("violation_count_per_constraint") or [0]) > 0 for r in g)
        reached = np.mean([bool(r.get("reached_goal")) for r in g])
        ttg = [r["time_to_goal"] for r in g if r.get("time_to_goal") is not None]
        over = sum(bool(r.get("ledger_overspent")) for r in g)
        print(f"{scenario:34s} {controller:10s} "
              f"{'-' if delta is None else f'{delta:g}':>6s} "
              f"{'-' if clear is None else f'{clear:g}':>6s} {n:5d} {k:5d} {hi:12.4f} "
              f"{ok:>7s} {per_end:7d} {reached:7.2f} "
              f"{np.median(ttg) if ttg else float('nan'):7.2f} {over:9d}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--part", default="three_zones,targets,frontier")
    parser.add_argument("--seeds-tz", type=int, default=100)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--seeds-frontier", type=int, default=12)
    parser.add_argument("--scenarios", default=",".join(TARGET_SCENARIOS))
    parser.add_argument("--out", type=Path, default=Path("results/run_budget"))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--tables", default="",
                        help="further campaign parts to tabulate without running them")
    args = parser.parse_args()
    parts = args.part.split(",") if args.part else []
    print(f"machine: {platform.platform()}, {os.cpu_count()} CPUs, Python "
          f"{platform.python_version()}; load average before: {os.getloadavg()}")
    spent = {}
    if "three_zones" in parts:
        spent["three_zones"] = _compare(args.out / "three_zones", [
            "three_zones", "--controllers", "nominal,drmpc", "--seeds", str(args.seeds_tz),
            "--run-risks", "0.01"], args.workers)
    if "targets" in parts:
        spent["targets"] = _compare(args.out / "targets", [
            *args.scenarios.split(","), "--controllers", "nominal,drmpc", "--seeds",
            str(args.seeds), "--run-risks", "0.05"], args.workers)
    if "frontier" in parts:
        spent["frontier"] = _compare(args.out / "frontier", [
            "three_zones_goal", "--controllers", "nominal,drmpc", "--seeds",
            str(args.seeds_frontier), "--clearances", "0.025,0.05,0.1,0.2",
            "--run-risks", "0.01,0.05,0.2"], args.workers)
    print(f"\nload average after: {os.getloadavg()}")
    for part, (wall, cpu) in spent.items():
        print(f"campaign {part}: {wall:.0f} s wall, {cpu:.0f} s CPU (runs found on disk "
              "are not recomputed)")
    for part in dict.fromkeys(parts + [p for p in args.tables.split(",") if p]):
        out = args.out / part
        if not (out / "campaign.json").is_file():
            continue
        rows = _rows(out)
        _table(rows, f"== {part} ({out}); coll.: runs with any penetration (plant steps); "
                     "per.end: runs with a violation at a period end; target: CP upper <= "
                     "delta")
        if part == "three_zones":
            for key, unit in (("path_length", "m"), ("time_to_goal", "s")):
                for variant in ("three_zones", "three_zones-risk0.01"):
                    med, n = _paired(rows, variant, "three_zones", key)
                    print(f"price of robustness, {variant} drmpc - nominal, paired median "
                          f"{key}: {med:+.4f} {unit} over {n} seeds (target path length "
                          "<= +0.10 m)")


if __name__ == "__main__":
    main()
