"""Moving obstacles (issue 18): paired closed loops, calibration and speed; prints what it measured.

Commands::

    nice -n 10 python benchmarks/moving_obstacles.py campaign --seeds 20
    nice -n 10 python benchmarks/moving_obstacles.py speed --repeats 150
    python benchmarks/moving_obstacles.py identity     # rewrite the static identity digests

``campaign`` runs every scenario with moving obstacles of the library (or ``--scenarios``)
with each controller on the same seeds (paired: the same robot noise and the same obstacle
motion for every controller) and prints per scenario and controller: runs, collisions with
a moving obstacle and in all, goal reached, the moving rows' binding instants and the
violations of their chance constraint there (on the realized relative position,
:func:`scenarios.analysis.evaluation.moving_violations`) with the Wilson 95 % upper bound, and the
coverage of the learned one-period prediction sets (the obstacle's true position at the next
instant in the ellipse of the claimed level :data:`scenarios.sim.traffic.PREDICTION_LEVEL`) with
its Wilson 95 % lower bound. Each row says how its controller spent its risk (``mode``: the
run budget ``delta`` of ``[controller] run_risk``, the per-step ``beta``, or ``mean`` for the
nominal MPC's mean prediction), the Clopper-Pearson upper bound of its runs with a collision,
its overspent runs and the ledger's level at the binding instants; ``--out`` keeps every
run's metrics.

``speed`` times ``DRMPC.solve`` (thread CPU time, :attr:`MPCSolution.cpu_time`) at ``N = 20``
with 3 static obstacles, two road edges and 0, 1, 5, 10, 20 moving ones, the contenders
interleaved call by call, and the nominal MPC beside it; the yardstick (``_yardstick.py``)
before and after, the medians also in yardsticks, and ``RESULT K=...`` lines for
``benchmarks/ab.py``; ``--no-refinement`` builds the controllers with
``MPCConfig(iterative_refinement=False)`` (the default since issue 22: to compare against
a tree before it).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
IDENTITY = ROOT / "tests" / "scenarios" / "data" / "static_identity.json"
IDENTITY_CASES = [("three_zones", "nominal", 0), ("three_zones", "drmpc", 1),
                  ("gap_ahead", "drmpc", 0), ("three_zones_goal", "sample-average", 2),
                  ("obstacle_row", "drmpc", 3)]


def moving_library() -> list[str]:
    """Names of the library scenarios with a moving obstacle."""
    from scenarios.schema.config import load_scenario
    from scenarios.schema.library import list_scenarios

    return [e.name for e in list_scenarios()
            if any(o.velocity is not None for o in load_scenario(e.name).obstacles)]


def set_coverage(result) -> tuple[int, int]:
    """Hits and trials of the one-period sets: the true centre at ``j + 1`` in the ellipse."""
    from scenarios.analysis.evaluation import moving_mask
    from scenarios.sim.traffic import PREDICTION_LEVEL

    centers = result.extra.get("moving_centers")
    covs = result.extra.get("moving_covariances")
    if centers is None or result.obstacle_track is None:
        return 0, 0
    m, J = result.steps_per_period, result.n_solves
    moving = np.flatnonzero(moving_mask(result))
    true_next = result.obstacle_track[m: (J + 1) * m: m][:, moving]
    n = min(len(true_next), J)
    d = true_next[:n] - centers[:n, 0]
    quad = np.einsum("jka,jkab,jkb->jk", d, np.linalg.inv(covs[:n, 0]), d)
    chi2 = -2.0 * np.log(1.0 - PREDICTION_LEVEL)
    ok = np.isfinite(quad)
    return int((quad[ok] <= chi2).sum()), int(ok.sum())


def run_mode(scenario, controller: str) -> str:
    """How a controller spends its risk on a scenario: ``delta=...``, ``beta=...`` or ``mean``."""
    from scenarios.campaigns.run_budget import reads_run_risk

    if controller in ("nominal", "nonlinear", "open-loop"):
        return "mean"
    delta = scenario.controller.run_risk
    if delta is not None and reads_run_risk(controller):
        return f"delta={delta:g}"
    return f"beta={scenario.controller.beta:g}"


def binding_levels(result) -> list[float]:
    """The ledger's largest stage-1 level at each instant a moving row bound (empty per step)."""
    from scenarios.analysis.evaluation import moving_violations

    top = result.extra.get("ledger_beta_max")
    if top is None:
        return []
    _, _, binding = moving_violations(result)
    at = np.flatnonzero(binding.any(axis=1))
    top = np.asarray(top, dtype=float)
    return [float(top[j]) for j in at if j < len(top)]


def campaign(args: argparse.Namespace) -> None:
    from scenarios.analysis.evaluation import run_metrics
    from scenarios.analysis.metrics import wilson_interval
    from scenarios.loop.closed_loop import run_scenario
    from scenarios.reporting.run_frontier import clopper_pearson
    from scenarios.schema.config import load_scenario
    from scenarios.sim.traffic import PREDICTION_LEVEL

    names = args.scenarios.split(",") if args.scenarios else moving_library()
    controllers = args.controllers.split(",")
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    print(f"seeds {seeds.start}..{seeds.stop - 1} ({len(seeds)} paired), claimed one-period "
          f"level {PREDICTION_LEVEL}; coll_ub: Clopper-Pearson 95 % upper bound of the runs "
          "with any collision; b_rate_ub: Wilson 95 % upper bound of the binding violation "
          "rate; lvl_bind: median ledger stage-1 level (largest) at the binding instants")
    header = (f"{'scenario':18} {'controller':15} {'mode':10} {'runs':>4} {'coll_mov':>8} "
              f"{'coll':>4} {'coll_ub':>7} {'goal':>4} {'over':>4} {'bind':>5} {'b_viol':>6} "
              f"{'b_rate_ub':>9} {'lvl_bind':>8} {'cover':>7} {'cov_lb':>6} {'cpu_s':>6}")
    print(header)
    saved: dict = {}
    c0_all, w0_all = time.process_time(), time.perf_counter()
    for name in names:
        scenario = load_scenario(name)
        for controller in controllers:
            c0 = time.process_time()
            rows, hits, trials, levels = [], 0, 0, []
            for seed in seeds:
                result = run_scenario(name, controller, seed)
                rows.append(run_metrics(result))
                h, t = set_coverage(result)
                hits, trials = hits + h, trials + t
                levels += binding_levels(result)
            saved[f"{name}/{controller}"] = rows
            n_bind = sum(r["moving_binding_count"] for r in rows)
            n_bv = sum(r["moving_binding_violation_count"] for r in rows)
            ub = wilson_interval(n_bv, n_bind)[1] if n_bind else float("nan")
            lb = wilson_interval(hits, trials)[0] if trials else float("nan")
            n_coll = sum(r["collision"] for r in rows)
            over = sum(bool(r.get("ledger_overspent")) for r in rows)
            lvl = float(np.median(levels)) if levels else float("nan")
            print(f"{name:18} {controller:15} {run_mode(scenario, controller):10} "
                  f"{len(rows):4d} {sum(r['collision_moving'] for r in rows):8d} "
                  f"{n_coll:4d} {clopper_pearson(n_coll, len(rows))[1]:7.3f} "
                  f"{sum(r['reached_goal'] for r in rows):4d} {over:4d} {n_bind:5d} "
                  f"{n_bv:6d} {ub:9.3f} {lvl:8.1e} {hits / max(trials, 1):7.3f} {lb:6.3f} "
                  f"{time.process_time() - c0:6.1f}", flush=True)
    print(f"total CPU {time.process_time() - c0_all:.1f} s, wall "
          f"{time.perf_counter() - w0_all:.1f} s")
    if args.out:
        Path(args.out).write_text(json.dumps(saved, default=str) + "\n")
        print(f"wrote the per-run metrics to {args.out}")


def speed(args: argparse.Namespace) -> None:
    import os
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    from _yardstick import Yardstick

    import drmpc
    from learning import PAPER_E

    print(f"load average {os.getloadavg()[0]:.2f}")
    ys = Yardstick()

    model = drmpc.UnicycleModel(h=1e-3, r=0.15, R=0.4,
                                e_list=tuple(tuple(float(v) for v in e) for e in PAPER_E),
                                steps_per_period=50)
    N = 20
    extra = {"iterative_refinement": False} if args.no_refinement else {}
    cfg = drmpc.MPCConfig(horizon=N, beta=0.05, body_radius=0.2, cruise_speed=1.2, **extra)
    static = [drmpc.Obstacle((3.0, 1.2), 0.4), drmpc.Obstacle((6.0, -1.2), 0.4),
              drmpc.Obstacle((9.0, 1.1), 0.4)]
    edges = [drmpc.HalfSpace((0.0, 1.0), 2.0), drmpc.HalfSpace((0.0, -1.0), 2.0)]
    rng = np.random.default_rng(0)
    amb = drmpc.SimpleAmbiguity(residuals=5e-4 * rng.standard_normal((300, 3)), radius=2e-4,
                                sigma=6e-4)
    counts = (0, 1, 5, 10, 20)
    ctrls = {(cls.__name__, k): cls(model, cfg, static, edges, max_moving=k)
             for cls in (drmpc.DRMPC, drmpc.NominalMPC) for k in counts}
    times: dict = {key: [] for key in ctrls}
    stages = np.arange(1, N + 1)[:, None]

    def forecast(k: int, t: float) -> drmpc.ObstacleForecast:
        # crossers spread along the road ahead, walking across it at 0.5 m/s
        x = 2.0 + 10.0 * (np.arange(k) + 0.5) / k
        y0 = -1.5 + ((0.5 * t + 0.37 * np.arange(k)) % 3.0)
        centers = np.stack([np.broadcast_to(x, (N, k)),
                            y0[None, :] + 0.5 * 0.05 * stages], axis=-1)
        cov = (0.02 ** 2 + 0.01 ** 2 * stages)[:, :, None, None] * np.eye(2)
        return drmpc.ObstacleForecast(centers=centers, radii=np.full(k, 0.3),
                                      covariances=np.broadcast_to(cov[:, :1], (N, k, 2, 2)))

    state = {key: np.zeros(3) for key in ctrls}
    alpha = np.array([1.0, 0.0, 0.0])
    goal = np.array([13.0, 0.0])
    for i in range(args.repeats):
        if i % 50 == 0:
            for key, c in ctrls.items():
                c.reset()
                state[key] = np.zeros(3)
        for key, c in ctrls.items():          # interleaved call by call
            f = forecast(key[1], 0.05 * i) if key[1] else None
            sol = c.solve(state[key], alpha, amb, goal, obstacles=f)
            times[key].append(sol.cpu_time)
            state[key] = sol.plan_x[1]
    ys.measure()
    print(f"N = {N}, 3 static obstacles + 2 edges + K moving, {args.repeats} calls each, "
          "thread CPU per solve (median / p95, ms; the median in yardsticks)")
    print(f"{'K moving':>8} {'DRMPC':>16} {'ys':>6} {'NominalMPC':>16} {'ys':>6}")
    for k in counts:
        d = np.array(times[("DRMPC", k)]) * 1e3
        n = np.array(times[("NominalMPC", k)]) * 1e3
        print(f"{k:8d} {np.median(d):7.2f} / {np.percentile(d, 95):6.2f} "
              f"{np.median(d) * 1e-3 / ys.value:6.2f} "
              f"{np.median(n):7.2f} / {np.percentile(n, 95):6.2f} "
              f"{np.median(n) * 1e-3 / ys.value:6.2f}")
    print(ys.describe())
    for k in counts:
        d = np.median(times[("DRMPC", k)])
        print(f"RESULT K={k} dr_ms={1e3 * d:.4f} dr_ys={d / ys.value:.4f}")


def identity(args: argparse.Namespace) -> None:
    from scenarios.loop.closed_loop import run_scenario

    out = {}
    for name, controller, seed in IDENTITY_CASES:
        r = run_scenario(name, controller, seed)
        out[f"{name}/{controller}/{seed}"] = hashlib.sha256(
            np.ascontiguousarray(r.x).tobytes() + np.ascontiguousarray(r.plan_x).tobytes()
            + np.ascontiguousarray(r.stage1_offsets).tobytes()).hexdigest()
    IDENTITY.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {IDENTITY}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    c = sub.add_parser("campaign")
    c.add_argument("--seeds", type=int, default=20)
    c.add_argument("--first-seed", type=int, default=0)
    c.add_argument("--scenarios", default="")
    c.add_argument("--controllers", default="nominal,drmpc")
    c.add_argument("--out", default="", help="write every run's metrics here (JSON)")
    s = sub.add_parser("speed")
    s.add_argument("--repeats", type=int, default=150)
    s.add_argument("--no-refinement", action="store_true",
                   help="MPCConfig(iterative_refinement=False): Clarabel without refinement "
                        "(the default since issue 22; for a tree before it)")
    sub.add_parser("identity")
    args = parser.parse_args()
    {"campaign": campaign, "speed": speed, "identity": identity}[args.command](args)


if __name__ == "__main__":
    main()
