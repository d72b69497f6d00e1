"""three_zones safety for each stage-margin mode, and the oracle against the DR-MPC (paired).

Issue 17: a stage-margin mode may become the default only if it does not raise collisions
on ``three_zones``; and the controller named ``oracle`` is measured against the DR-MPC. This
script runs seeds ``0..seeds-1`` of three_zones (each as ``drmpc compare`` runs it,
:func:`benchmarks.calibration_three_zones.one`) for the nominal MPC and, for each mode of
``--modes``, each controller of ``--controllers`` with ``controller.stage_margins`` set to
that mode. ``oracle-before`` is the controller that was called ``oracle`` before issue 17
(the scenario's ``split`` construction fed alpha* and the noise's std, so no model-error
margin but only ``(1 - risk_share) beta`` for the noise), registered here for the
comparison. Printed per (controller, mode): runs with a collision (Wilson 95 %), the paired
median path-length and time-to-goal excess over the nominal MPC, the minimum clearance, the
goal reached, the instants whose stage-1 margin gave way; then paired collision tables
between modes and between controllers (discordant seeds, exact McNemar p).

Usage::

    nice -n 10 python benchmarks/three_zones_modes.py [--seeds 50] [--workers 2]
        [--modes propagated,period,feedback] [--controllers drmpc,oracle,oracle-before]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def _register_before() -> None:
    from functools import partial

    from scenarios.loop.controllers import CONTROLLERS, ControllerSpec, mpc_policy
    from scenarios.loop.feeds import OracleFeed

    CONTROLLERS.setdefault("oracle-before", ControllerSpec(
        "oracle-before", "the oracle before issue 17: split fed alpha* and the noise's std",
        partial(mpc_policy, "DRMPC"), OracleFeed.for_scenario))


def run(controller: str, mode: str | None, seed: int) -> dict:
    """One run of three_zones (picklable result)."""
    from calibration_three_zones import one

    _register_before()
    t0 = time.process_time()
    row = one(controller, seed, None, mode)
    row["cpu"] = time.process_time() - t0
    row["mode"] = mode or "-"
    return row


def _mcnemar(a: np.ndarray, b: np.ndarray) -> tuple[int, int, float]:
    from scipy.stats import binomtest

    only_a, only_b = int((a & ~b).sum()), int((~a & b).sum())
    n = only_a + only_b
    return only_a, only_b, (1.0 if n == 0 else float(binomtest(only_a, n).pvalue))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--modes", default="propagated,period,feedback")
    ap.add_argument("--controllers", default="drmpc,oracle,oracle-before")
    ap.add_argument("--oracle-modes", default="propagated",
                    help="modes of the oracle controllers (default: propagated only)")
    args = ap.parse_args()
    from scenarios.campaigns.calibration import wilson

    modes = args.modes.split(",")
    omodes = args.oracle_modes.split(",")
    jobs = [("nominal", None, s) for s in range(args.seeds)]
    for c in args.controllers.split(","):
        for mode in (omodes if c.startswith("oracle") else modes):
            jobs += [(c, mode, s) for s in range(args.seeds)]
    print(f"machine: {platform.platform()}, cpu_count={os.cpu_count()}, python "
          f"{platform.python_version()}; load {os.getloadavg()}; three_zones seeds "
          f"0..{args.seeds - 1}; {len(jobs)} runs")
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        rows = list(pool.map(run, *zip(*jobs, strict=True), chunksize=2))
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        groups.setdefault((r["controller"], r["mode"]), []).append(r)
    for g in groups.values():
        g.sort(key=lambda r: r["seed"])
    nom = groups[("nominal", "-")]
    coll = {}
    print(f"\n{'controller':<14} {'mode':<10} {'coll':>6} {'Wilson 95 %':>16} {'d path':>8} "
          f"{'d time':>7} {'clear min':>9} {'clear mean':>10} {'reached':>7} {'gave way':>8}")
    for (c, mode), g in groups.items():
        col = np.array([bool(r["collision"]) for r in g])
        coll[(c, mode)] = col
        lo, hi = wilson(int(col.sum()), len(g))
        clear = np.array([r["min_clearance"] for r in g])
        dpath = np.median([b["path_length"] - a["path_length"] for a, b in zip(nom, g,
                                                                                strict=True)])
        dtime = np.median([(np.inf if b["time_to_goal"] is None else b["time_to_goal"])
                           - (np.inf if a["time_to_goal"] is None else a["time_to_goal"])
                           for a, b in zip(nom, g, strict=True)])
        print(f"{c:<14} {mode:<10} {int(col.sum()):>2}/{len(g):<3} [{lo:.3f}, {hi:.3f}] "
              f"{dpath:>+8.4f} {dtime:>+7.3f} {clear.min():>9.4f} {clear.mean():>10.4f} "
              f"{sum(r['reached'] for r in g):>4}/{len(g):<3}"
              f"{sum(r['gave_way'] for r in g):>8d}")
    print("(coll: runs with a collision; d path, d time: paired median excess over the nominal "
          "MPC, m and s; clear: minimum clearance of the body, m; gave way: instants whose "
          "stage-1 margin gave way, summed over runs)")
    print("\nPaired collisions (seeds where only the first / only the second collided, "
          "exact McNemar p):")
    keys = [k for k in coll if k[0] != "nominal"]
    for i, a in enumerate(keys):
        for b in keys[i + 1:]:
            if a[0] == b[0] or a[1] == b[1]:
                oa, ob, p = _mcnemar(coll[a], coll[b])
                print(f"  {a[0]}/{a[1]} vs {b[0]}/{b[1]}: {oa} vs {ob}, p = {p:.3f}")
    cpu = sum(r["cpu"] for r in rows)
    print(f"\nwall {time.perf_counter() - t0:.0f} s, CPU of the runs {cpu:.0f} s; load "
          f"{os.getloadavg()}")


if __name__ == "__main__":
    main()
