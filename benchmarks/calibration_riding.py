"""Per-step risk where the road makes the DR-MPC ride a constraint, for each stage-margin mode.

Issue 17's per-step target: on riding scenarios, the realized per-period violation rate over
**all** instants where the reference lies beyond the constraint (not only the instants whose
stage-1 constraint binds) has a Wilson 95 % upper bound <= beta and a point estimate
>= beta / 5, at beta 0.02 / 0.05 / 0.1 / 0.2, at steady state and after zone changes.

Three roads, the reference 0.2 m beyond the upper edge ``y <= 0.5`` (body radius 0.2 m: the
centre's bound is ``y <= 0.3``):

* ``calibration_riding`` (library): one slippery road, steady state;
* ``calibration_zones`` (library): yaw-slip zones every 0.6 m;
* ``riding_zones`` (built here from calibration_riding): the paper's zones, slippery
  ``(4, 0)``, sandy ``(-6, 0)`` and the smooth road between, every 2 m from x = 2 to 12.

An instant counts when it is not in the warm-up, the realized centre's reference point (the
drawn path's point nearest to the centre) lies beyond the centre's physical bound of the
upper edge, and the controller solved; it is violated when the realized centre at the next
instant lies beyond that bound (the event the stage-1 chance constraint bounds by beta).
Classes as :func:`scenarios.campaigns.calibration.classify_instants` (steady, after a change within
T0
plant steps, straddle: a border inside the period). Printed per (road, class, mode, beta):
counted instants, violations, rate, the per-instant Wilson 95 % and the per-seed (cluster)
95 % interval (:func:`scenarios.analysis.cluster_rate.cluster_rate`: the seeds as clusters,
since violations come in short runs after a give-way; the risk verdict reads its upper
bound), the verdict of each half of the target,
the stage-1 binding instants (:func:`scenarios.analysis.evaluation.binding_kept`), the median gap of
the realized centre to the physical bound (mm), the median stage-1 margin, and the instants
whose applied wheel speeds were at the rate limit or the speed bound (what the ancillary
feedback would cost the inputs).

Usage::

    nice -n 10 python benchmarks/calibration_riding.py
        [--modes propagated,period,feedback,recovery] [--betas 0.02,0.05,0.1,0.2]
        [--seeds 12,8,6,5] [--seed-start 0] [--roads ...] [--workers 2] [--controller drmpc]

A mode ``M+jumps`` is the stage-margin mode ``M`` with ``jump_reserve = true`` (the reserve
for jumps of the road, :mod:`drmpc.risk.jumps`). ``--seeds`` gives the seeds at each beta
(in the order of ``--betas``; one number: the same at every beta); seeds are
``seed_start .. seed_start + n - 1``, the same for every mode (paired). ``gave`` counts the
instants whose stage-1 margin gave way.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

ROADS = ("calibration_riding", "calibration_zones", "riding_zones")
RIDING_ZONES = (("slippery-1", (4.0, 0.0), 2.0, 4.0), ("sandy-1", (-6.0, 0.0), 4.0, 6.0),
                ("slippery-2", (4.0, 0.0), 8.0, 10.0), ("sandy-2", (-6.0, 0.0), 10.0, 12.0))
"""``riding_zones``: name, ``e``, x from, x to (the smooth road ``(0, 0)`` elsewhere)."""


def road(name: str):
    """Return the scenario of a road (a library name or ``riding_zones``)."""
    from scenarios.schema.config import ZoneSpec, load_scenario

    if name != "riding_zones":
        return load_scenario(name)
    base = load_scenario("calibration_riding")
    zones = [ZoneSpec(name=n, e=e, rectangle=(x0, x1, -0.5, 0.5))
             for n, e, x0, x1 in RIDING_ZONES]
    return base.model_copy(update={
        "name": "riding_zones", "zones": zones,
        "road": base.road.model_copy(update={"default_e": (0.0, 0.0)}),
        "description": "calibration_riding with the paper's zones every 2 m"})


def one(road_name: str, controller: str, mode: str, beta: float, seed: int) -> dict:
    """Run one closed loop and return its per-instant record (picklable)."""
    from scenarios.analysis.evaluation import binding_kept, gave_way, reference_path
    from scenarios.campaigns.calibration import classify_instants
    from scenarios.loop.closed_loop import run_scenario

    sc = road(road_name)
    base, _, extra = mode.partition("+")
    sc = sc.model_copy(update={"controller": sc.controller.model_copy(
        update={"beta": float(beta), "stage_margins": base,
                "jump_reserve": extra == "jumps"})})
    t0 = time.process_time()
    r = run_scenario(sc, controller, seed)
    cpu = time.process_time() - t0
    J = r.n_solves
    upper = int(np.argmax(r.edges[:, 1]))            # the edge y <= 0.5
    a, off = r.edges[upper, :2], r.edges[upper, 2] - r.body_radius
    p = r.x_mpc[:, :2]
    path = reference_path(r)
    dense = np.concatenate([np.linspace(path[i], path[i + 1], 200, endpoint=False)
                            for i in range(len(path) - 1)] + [path[-1:]])
    nearest = dense[np.argmin(np.linalg.norm(p[:, None, :] - dense[None], axis=2), axis=1)]
    beyond = nearest @ a > off
    nxt = r.x_next_mpc[:, :2] @ a
    # which recorded constraint is the upper edge (normals recorded per instant)
    k = int(np.argmax(np.nan_to_num(r.stage1_normals[0]) @ a)) if J else 0
    kept = binding_kept(r)[:, k]
    d = np.asarray(r.d, dtype=float)
    cfg_v = sc.robot.wheel_speed_max
    dv = sc.controller.dv_max
    dprev = np.vstack([d[:1], d[:-1]])
    at_bound = (np.abs(d) >= cfg_v - 1e-6).any(axis=1) | (np.abs(d - dprev) >= dv - 1e-6).any(
        axis=1)
    return {
        "road": road_name, "mode": mode, "beta": float(beta), "seed": int(seed), "cpu": cpu,
        "cls": classify_instants(r.zone, r.steps_per_period, J, sc.learner.T0),
        "solved": np.asarray(r.status != "warmup"), "beyond": beyond,
        "violated": nxt > off, "gap": off - nxt, "binding": kept,
        "margin": np.asarray(r.stage1_tightening[:, k], dtype=float), "at_bound": at_bound,
        "gave": gave_way(r),
    }


def summarize(rows, betas, modes, roads) -> list[dict]:
    """One line per (road, class, mode, beta) pooled over the seeds."""
    from scenarios.analysis.cluster_rate import cluster_rate
    from scenarios.campaigns.calibration import wilson

    out = []
    for rd in roads:
        for cls in ("steady", "after", "straddle"):
            for mode in modes:
                for beta in betas:
                    rs = [x for x in rows if x["road"] == rd and x["mode"] == mode
                          and x["beta"] == beta]
                    sel = [x["solved"] & x["beyond"] & (x["cls"] == cls) for x in rs]
                    n = int(sum(s.sum() for s in sel))
                    if n == 0:
                        continue
                    v = int(sum((s & x["violated"]).sum() for s, x in zip(sel, rs, strict=True)))
                    b = int(sum((s & x["binding"]).sum() for s, x in zip(sel, rs, strict=True)))
                    gap = np.concatenate([x["gap"][s] for s, x in zip(sel, rs, strict=True)])
                    mar = np.concatenate([x["margin"][s] for s, x in zip(sel, rs, strict=True)])
                    atb = int(sum((s & x["at_bound"]).sum() for s, x in zip(sel, rs,
                                                                            strict=True)))
                    gave = int(sum((s & x["gave"]).sum() for s, x in zip(sel, rs, strict=True)))
                    lo, hi = wilson(v, n)
                    per_seed = cluster_rate([(s & x["violated"]).sum() for s, x in
                                             zip(sel, rs, strict=True)], [s.sum() for s in sel])
                    out.append({"road": rd, "cls": cls, "mode": mode, "beta": beta,
                                "seeds": len(rs), "n": n, "v": v, "rate": v / n, "lo": lo,
                                "hi": hi, "c_lo": per_seed.lo, "c_hi": per_seed.hi,
                                "deff": per_seed.deff, "binding": b, "gap": float(np.median(gap)),
                                "margin": float(np.nanmedian(mar)), "at_bound": atb, "gave": gave,
                                "risk_ok": per_seed.hi <= beta, "use_ok": v / n >= beta / 5,
                                "risk_ok_wilson": hi <= beta})
    return out


def print_table(lines) -> None:
    """Print the table and, per mode, how many (road, class, beta) cells meet the target."""
    print(f"{'road':<19} {'class':<8} {'mode':<10} {'beta':>5} {'seeds':>5} {'inst':>5} "
          f"{'viol':>4} {'rate':>7} {'Wilson 95 %':>17} {'per-seed 95 %':>17} {'deff':>5} "
          f"{'<=b':>3} {'>=b/5':>5} {'bind':>5} {'gap':>6} {'margin':>6} {'atlim':>5} "
          f"{'gave':>5}")
    for x in lines:
        print(f"{x['road']:<19} {x['cls']:<8} {x['mode']:<10} {x['beta']:>5.2f} "
              f"{x['seeds']:>5d} {x['n']:>5d} {x['v']:>4d} {x['rate']:>7.4f} "
              f"[{x['lo']:.4f}, {x['hi']:.4f}] [{x['c_lo']:.4f}, {x['c_hi']:.4f}] "
              f"{x['deff']:>5.2f} {'y' if x['risk_ok'] else 'N':>3} "
              f"{'y' if x['use_ok'] else 'N':>5} {x['binding']:>5d} {1e3 * x['gap']:>5.1f}m "
              f"{1e3 * x['margin']:>5.2f}m {x['at_bound']:>5d} {x['gave']:>5d}")
    print("(inst: instants whose reference lies beyond the edge; rate: violations of the edge "
          "at the next instant / inst; Wilson: the instants taken as independent; per-seed: "
          "the seeds as clusters, scenarios.analysis.cluster_rate, whose upper bound the <=b "
          "verdict reads; deff: its design effect; bind: of those, stage-1 binding instants; "
          "gap: median "
          "distance of the realized centre to the edge's bound at the next instant; margin: "
          "median stage-1 margin; atlim: instants whose applied wheel speeds were at the rate "
          "limit or the speed bound)")
    print("\nTarget met (per-seed upper <= beta and rate >= beta/5), steady and after cells "
          "(in brackets: with the per-instant Wilson upper instead):")
    for mode in dict.fromkeys(x["mode"] for x in lines):
        cells = [x for x in lines if x["mode"] == mode and x["cls"] in ("steady", "after")]
        both = sum(x["risk_ok"] and x["use_ok"] for x in cells)
        risk = sum(x["risk_ok"] for x in cells)
        use = sum(x["use_ok"] for x in cells)
        both_w = sum(x["risk_ok_wilson"] and x["use_ok"] for x in cells)
        risk_w = sum(x["risk_ok_wilson"] for x in cells)
        print(f"  {mode:<10}: both {both}/{len(cells)} ({both_w}), risk side {risk}/{len(cells)} "
              f"({risk_w}), use side {use}/{len(cells)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", default="propagated,period,feedback,recovery")
    ap.add_argument("--betas", default="0.02,0.05,0.1,0.2")
    ap.add_argument("--seeds", default="12,8,6,5")
    ap.add_argument("--seed-start", type=int, default=0)
    ap.add_argument("--roads", default=",".join(ROADS))
    ap.add_argument("--controller", default="drmpc")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    betas = [float(b) for b in args.betas.split(",")]
    seeds = [int(s) for s in args.seeds.split(",")]
    seeds = seeds * len(betas) if len(seeds) == 1 else seeds
    if len(seeds) != len(betas):
        raise SystemExit("--seeds needs one number or one per beta")
    modes = args.modes.split(",")
    roads = args.roads.split(",")
    print(f"machine: {platform.platform()}, cpu_count={os.cpu_count()}, python "
          f"{platform.python_version()}; load {os.getloadavg()}; controller {args.controller}")
    jobs = [(rd, args.controller, mode, beta, s) for rd in roads
            for beta, n in zip(betas, seeds, strict=True)
            for s in range(args.seed_start, args.seed_start + n) for mode in modes]
    print(f"{len(jobs)} runs: roads {roads}, modes {modes}, betas {betas}, seeds {seeds} "
          f"from {args.seed_start}")
    t0, c0 = time.perf_counter(), time.process_time()
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        rows = list(pool.map(one, *zip(*jobs, strict=True), chunksize=2))
    print_table(summarize(rows, betas, modes, roads))
    print(f"\nwall {time.perf_counter() - t0:.0f} s, CPU of the runs "
          f"{sum(x['cpu'] for x in rows):.0f} s (+ {time.process_time() - c0:.0f} s here); "
          f"load {os.getloadavg()}")


if __name__ == "__main__":
    main()
