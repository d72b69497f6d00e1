"""Paired campaign over the whole scenario library, and issue 7's campaign targets.

Runs every library scenario (whatever ``scenarios/library`` holds when it starts, so new
scenarios and goal-only twins are picked up) with every controller on the same seeds
(paired: for a given seed every controller sees the same noise), on a local Dask cluster
(or ``--scheduler``), resumably: runs already in ``--out`` are not recomputed. Then it prints
the machine, the code version, one table per scenario and the targets of issue 7:

* ``collisions <= nominal``: the DR-MPC has no more collisions than the nominal MPC;
* ``none where nominal none``: no DR-MPC collision in a scenario where the nominal has none;
* ``reaches goal >= 95%``: the DR-MPC reaches the goal in at least 95% of the runs;
* ``three_zones``, with at least 50 seeds: 0 DR-MPC collisions, and the price of robustness,
  the paired median of (DR-MPC path length - nominal path length) over the seeds where both
  reached the goal, at most +0.10 m.

The exit status is 1 when a target fails (0 otherwise), so that the script can gate a merge.
Scenarios whose ``[controller] default`` is ``open-loop`` (the paper's open-loop run, with no
goal to reach in its 10 s) and the calibration instruments ``calibration_*`` (their reference
runs beyond a road edge on purpose, so that every controller crosses it by millimetres and none
reaches the goal: ``benchmarks/calibration.py`` reads them) are left out unless named with
``--scenarios``.

Usage::

    python benchmarks/campaign_library.py [--seeds 20] [--three-zones-seeds 50]
        [--controllers nominal,sample-average,drmpc,oracle] [--dr drmpc]
        [--scenarios 'three_zones,*_goal'] [--exclude NAME,...] [--workers 2]
        [--scheduler tcp://...] [--out results/campaign_library] [--no-report]
"""

from __future__ import annotations

import argparse
import fnmatch
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from scenarios.analysis.metrics import wilson_interval
from scenarios.campaigns.campaign import load_run_metrics, plan_runs, run_campaign
from scenarios.campaigns.versioning import code_version
from scenarios.schema.config import load_scenario
from scenarios.schema.library import DEFAULT_SCENARIO, list_scenarios

REACH_TARGET = 0.95
"""Fraction of runs in which the DR-MPC must reach the goal."""
PRICE_TARGET = 0.10
"""Largest paired median path-length excess of the DR-MPC over nominal on three_zones, m."""
THREE_ZONES_SEEDS = 50
"""Seeds the three_zones targets need."""


def machine() -> str:
    """Platform, CPU count and Python version."""
    return (f"{platform.platform()}, {os.cpu_count()} CPUs, "
            f"Python {platform.python_version()}")


def git_version() -> str:
    """``<commit> (<branch>)``, with ``+ uncommitted changes`` if the tree is dirty."""
    root = Path(__file__).resolve().parents[1]
    try:
        def git(*args):
            return subprocess.run(["git", "-C", str(root), *args], capture_output=True,
                                  text=True, check=True, timeout=10).stdout.strip()
        commit = git("rev-parse", "--short=12", "HEAD")
        branch = git("rev-parse", "--abbrev-ref", "HEAD")
        dirty = " + uncommitted changes" if git("status", "--porcelain", "--",
                                                 "robots", "learning", "drmpc",
                                                 "scenarios") else ""
    except (OSError, subprocess.SubprocessError):
        return "not a git checkout"
    return f"{commit} ({branch}){dirty}"


def choose_scenarios(patterns: str | None, exclude: str | None) -> list[str]:
    """Library scenarios to run: every one (open-loop defaults and ``calibration_*`` left out),
    or those named.

    Parameters
    ----------
    patterns : str or None
        Comma-separated names or shell patterns (``*_goal``); None: the whole library.
    exclude : str or None
        Comma-separated names or patterns to leave out.

    Returns
    -------
    list of str
        Library names, the default scenario first.
    """
    entries = [e.name for e in list_scenarios()]
    if patterns:
        wanted = [p.strip() for p in patterns.split(",") if p.strip()]
        chosen = [n for n in entries if any(fnmatch.fnmatchcase(n, p) for p in wanted)]
        unmatched = [p for p in wanted if not any(fnmatch.fnmatchcase(n, p) for n in entries)]
        if unmatched:
            sys.exit(f"--scenarios: {', '.join(unmatched)} match no library scenario "
                     f"(library: {', '.join(entries)})")
    else:
        chosen = [n for n in entries if load_scenario(n).controller.default != "open-loop"
                  and not n.startswith("calibration_")]
    if exclude:
        drop = [p.strip() for p in exclude.split(",") if p.strip()]
        chosen = [n for n in chosen if not any(fnmatch.fnmatchcase(n, p) for p in drop)]
    if not chosen:
        sys.exit("no scenario left to run")
    return chosen


def scenario_table(rows: pd.DataFrame, controllers: list[str], baseline: str) -> pd.DataFrame:
    """One scenario's summary per controller (paired differences against ``baseline``)."""
    base = rows[rows["controller"] == baseline].set_index("seed")
    out = []
    for name in controllers:
        g = rows[rows["controller"] == name].set_index("seed")
        if g.empty:
            continue
        n = len(g)
        coll = int(g["collision"].astype(bool).sum())
        lo, hi = wilson_interval(coll, n)
        reached = g["reached_goal"].astype(bool)
        both = g.index.intersection(base.index)
        both = [s for s in both if bool(g.loc[s, "reached_goal"])
                and bool(base.loc[s, "reached_goal"])]
        excess = (pd.to_numeric(g.loc[both, "path_length"])
                  - pd.to_numeric(base.loc[both, "path_length"])).to_numpy(float)
        bind = int(g["binding_count"].sum())
        bviol = int(g["binding_violation_count"].sum())
        soft = sum(int(sc.get("soft", 0)) if isinstance(sc, dict) else 0
                   for sc in g["status_counts"])
        ttg = pd.to_numeric(g["time_to_goal"]).dropna()
        out.append({
            "controller": name, "runs": n, "collisions": coll, "collision_ci": (lo, hi),
            "reached": int(reached.sum()), "reached_rate": float(reached.mean()),
            "time_to_goal_median": float(ttg.median()) if len(ttg) else math.nan,
            "path_length_median": float(pd.to_numeric(g["path_length"]).median()),
            "paired_length_excess_median": float(np.median(excess)) if excess.size else math.nan,
            "paired_seeds": len(both),
            "min_clearance_min": float(g["min_clearance"].min()),
            "binding": bind, "binding_violations": bviol, "soft_solves": soft,
            "fallbacks": int(g["fallback_count"].sum()),
        })
    return pd.DataFrame(out)


def print_table(name: str, table: pd.DataFrame, seeds: int, baseline: str) -> None:
    print(f"\n{name}: {seeds} paired seeds")
    head = (f"  {'controller':15s} {'collisions':>10s} {'[Wilson 95%]':>15s} {'reached':>8s} "
            f"{'t goal s':>8s} {'length m':>8s} {'Δlen m':>7s} {'min clr cm':>10s} "
            f"{'viol/bind':>10s} {'soft':>6s} {'fallb.':>6s}")
    print(head)
    for _, r in table.iterrows():
        lo, hi = r["collision_ci"]
        excess = r["paired_length_excess_median"]
        print(f"  {r['controller']:15s} {r['collisions']:>4d}/{r['runs']:<5d} "
              f"[{lo:5.3f}, {hi:5.3f}]  {r['reached']:>3d}/{r['runs']:<4d} "
              f"{_num(r['time_to_goal_median'], '8.2f', 8)} {r['path_length_median']:8.2f} "
              f"{_num(excess, '+7.3f', 7)} {100 * r['min_clearance_min']:10.1f} "
              f"{r['binding_violations']:>4d}/{r['binding']:<5d} {r['soft_solves']:6d} "
              f"{r['fallbacks']:6d}")
    print(f"  (Δlen: paired median path length minus {baseline}'s over the seeds where both "
          "reached the goal; viol/bind: stage-1 violations on binding steps; soft: solves "
          "with slack > 1e-6 m)")


def check_targets(name: str, table: pd.DataFrame, dr: str, baseline: str
                  ) -> list[tuple[str, str, bool | None, str]]:
    """Issue 7's targets for one scenario: ``(scenario, target, passed or None, detail)``."""
    rows = table.set_index("controller")
    if dr not in rows.index or baseline not in rows.index:
        return [(name, f"{dr} and {baseline} both run", None,
                 f"controllers run: {', '.join(rows.index)}")]
    d, b = rows.loc[dr], rows.loc[baseline]
    out = [
        (name, f"{dr} collisions <= {baseline}", d["collisions"] <= b["collisions"],
         f"{d['collisions']}/{d['runs']} vs {b['collisions']}/{b['runs']}"),
        (name, f"no {dr} collision where {baseline} has none",
         None if b["collisions"] else d["collisions"] == 0,
         f"{baseline} {b['collisions']}/{b['runs']}, {dr} {d['collisions']}/{d['runs']}"),
        (name, f"{dr} reaches the goal in >= {REACH_TARGET:.0%}",
         d["reached_rate"] >= REACH_TARGET, f"{d['reached']}/{d['runs']}"),
    ]
    if name == DEFAULT_SCENARIO:
        enough = d["runs"] >= THREE_ZONES_SEEDS
        out.append((name, f"0 {dr} collisions in >= {THREE_ZONES_SEEDS} seeds",
                    (d["collisions"] == 0) if enough else None,
                    f"{d['collisions']}/{d['runs']}" + ("" if enough else
                                                        f" (fewer than {THREE_ZONES_SEEDS})")))
        excess = d["paired_length_excess_median"]
        out.append((name, f"price of robustness <= +{PRICE_TARGET:.2f} m",
                    (excess <= PRICE_TARGET) if enough and math.isfinite(excess) else None,
                    f"paired median path length excess {excess:+.3f} m over "
                    f"{d['paired_seeds']} seeds"))
    return [(s, t, None if ok is None else bool(ok), detail) for s, t, ok, detail in out]


def _num(value: float, spec: str, width: int) -> str:
    """``value`` in format ``spec`` (of ``width`` characters), or a dash if not finite."""
    return f"{'–':>{width}s}" if not math.isfinite(value) else f"{value:{spec}}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=20,
                        help="paired seeds 0..N-1 per scenario (default 20)")
    parser.add_argument("--three-zones-seeds", type=int, default=THREE_ZONES_SEEDS,
                        help=f"seeds of {DEFAULT_SCENARIO} (default {THREE_ZONES_SEEDS})")
    parser.add_argument("--controllers", default="nominal,sample-average,drmpc,oracle")
    parser.add_argument("--dr", default="drmpc", help="controller the targets are about")
    parser.add_argument("--baseline", default="nominal", help="controller compared against")
    parser.add_argument("--scenarios", default=None,
                        help="comma-separated library names or patterns (default: all)")
    parser.add_argument("--exclude", default=None, help="names or patterns to leave out")
    parser.add_argument("--out", type=Path, default=Path("results/campaign_library"))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--scheduler", default=None,
                        help="address of a running Dask scheduler, or 'synchronous'")
    parser.add_argument("--no-report", action="store_true",
                        help="skip report.md / report.html (tables only)")
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.three_zones_seeds < 1:
        parser.error("--seeds and --three-zones-seeds must be >= 1")

    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    for needed in (args.dr, args.baseline):
        if needed not in controllers:
            controllers.append(needed)
    names = choose_scenarios(args.scenarios, args.exclude)
    seeds = {n: args.three_zones_seeds if n == DEFAULT_SCENARIO else args.seeds for n in names}
    specs = []
    for n in names:
        specs += plan_runs([n], controllers, list(range(seeds[n])))

    print(f"machine: {machine()}")
    print(f"code: git {git_version()}; code version {code_version()}")
    print(f"scenarios ({len(names)}): " + ", ".join(f"{n} ({seeds[n]} seeds)" for n in names))
    print(f"controllers: {', '.join(controllers)}; {len(specs)} runs into {args.out}")
    t0, c0 = time.perf_counter(), time.process_time()
    run_campaign(specs, args.out, scheduler=args.scheduler, n_workers=args.workers)
    elapsed = time.perf_counter() - t0
    print(f"campaign: {elapsed:.1f} s wall (runs already on disk are not recomputed; "
          f"this process {time.process_time() - c0:.1f} s CPU)")
    if not args.no_report:
        import matplotlib

        matplotlib.use("Agg")
        from scenarios.reporting.report import write_campaign_outputs

        _, report, _ = write_campaign_outputs(args.out, specs, machine())
        print(f"report: {report.resolve()} and report.html")

    rows = pd.DataFrame(load_run_metrics(args.out, specs))
    results = []
    for n in names:
        mine = rows[rows["scenario"] == n]
        table = scenario_table(mine, controllers, args.baseline)
        print_table(n, table, seeds[n], args.baseline)
        results += check_targets(n, table, args.dr, args.baseline)

    print(f"\nissue 7 campaign targets for {args.dr} (PASS / FAIL / n/a):")
    width = max(len(r[0]) for r in results)
    for scenario, target, ok, detail in results:
        verdict = "n/a " if ok is None else ("PASS" if ok else "FAIL")
        print(f"  {verdict}  {scenario:{width}s}  {target}: {detail}")
    failed = [r for r in results if r[2] is False]
    passed = sum(r[2] is True for r in results)
    print(f"{passed} passed, {len(failed)} failed, {len(results) - passed - len(failed)} not "
          "applicable")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
