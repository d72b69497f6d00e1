"""Why the per-step target of issue 17 fails on the riding roads: per-instant data.

Runs the DR-MPC on a riding road (``benchmarks/calibration_riding.py``'s roads) and records,
at every MPC instant, what the per-step target's rate is made of: the stage margins
``tau_j`` of the upper edge at every stage (model and noise parts), the planned gap of every
stage to its tightened bound, the window length of the learner's set (a change detection
cuts it), the learned weights' error, the realized stage-1 error along the edge normal and
its model-error part ``a . (F(x0, d0; alpha*) - F(x0, d0; alpha))``, and the stage-1 level.
Prints, per class (steady / after a change, by periods since the change) and per beta, the
quantities the diagnosis in ``docs/formulation.md`` section 4.10 quotes. A diagnostic: it
wraps ``DRMPC.solve`` in its worker processes to keep the solutions (the closed loop records
only their stage-1 rows).

Usage::

    nice -n 10 python benchmarks/riding_diagnosis.py [--road calibration_zones]
        [--betas 0.02,0.05] [--seeds 6] [--modes propagated] [--workers 2]
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np


def one(road_name: str, mode: str, beta: float, seed: int) -> dict:
    """Run one closed loop with the DR-MPC's solutions recorded; return per-instant arrays."""
    from calibration_riding import road

    import drmpc.controllers.dr as dr
    from scenarios.campaigns.calibration import classify_instants
    from scenarios.loop.closed_loop import run_scenario

    calls: list[dict] = []
    original = dr.DRMPC.solve

    def solve(self, x0, alpha, ambiguity=None, *args, **kwargs):
        sol = original(self, x0, alpha, ambiguity, *args, **kwargs)
        res = getattr(ambiguity, "residuals", None)
        calls.append({"x0": np.array(x0, dtype=float), "alpha": np.array(alpha, dtype=float),
                      "T": -1 if res is None else int(np.shape(res)[0]), "sol": sol,
                      "model": self.model})
        return sol

    dr.DRMPC.solve = solve
    try:
        sc = road(road_name)
        sc = sc.model_copy(update={"controller": sc.controller.model_copy(
            update={"beta": float(beta), "stage_margins": mode})})
        r = run_scenario(sc, "drmpc", seed)
    finally:
        dr.DRMPC.solve = original
    J = r.n_solves
    m = r.steps_per_period
    upper = int(np.argmax(r.edges[:, 1]))
    a, off = r.edges[upper, :2], r.edges[upper, 2] - r.body_radius
    cls = classify_instants(r.zone, m, J, sc.learner.T0)
    changes = np.flatnonzero(r.zone[1:] != r.zone[:-1]) + 1
    since = np.full(J, -1)
    for j in range(J):
        past = changes[changes <= j * m]
        since[j] = (j * m - past[-1]) // m if past.size else -1
    # the calls are the solves in order (warm-up instants are not solved)
    solved = np.flatnonzero(np.asarray(r.status) != "warmup")
    if len(solved) != len(calls):
        raise RuntimeError(f"{len(solved)} solved instants, {len(calls)} recorded calls")
    N = r.plan_x.shape[1] - 1
    tau = np.full((J, N), np.nan)
    tau_model = np.full((J, N), np.nan)
    gap_plan = np.full((J, N), np.nan)
    T = np.full(J, -1)
    model_err = np.full(J, np.nan)
    level = np.array(["warmup"] * J, dtype="<U10")
    for j, c in zip(solved, calls, strict=True):
        sol = c["sol"]
        normals = np.asarray(sol.stage1_normals)
        k = int(np.argmax(normals @ a))
        tau[j] = sol.tightening[:, k]
        if "model" in sol.tightening_parts:
            tau_model[j] = sol.tightening_parts["model"][:, k]
        gap_plan[j] = off - tau[j] - sol.plan_x[1:, :2] @ a
        T[j] = c["T"]
        level[j] = sol.stage1_level
        mdl = c["model"]
        star = np.asarray(r.alpha_star[j], dtype=float)
        f_true = mdl.period_map(c["x0"], np.asarray(sol.d, dtype=float), star)
        f_plan = mdl.period_map(c["x0"], np.asarray(sol.d, dtype=float), c["alpha"])
        model_err[j] = (np.asarray(f_true)[:2] - np.asarray(f_plan)[:2]) @ a
    p1_plan = r.plan_x[:, 1, :2] @ a
    nxt = r.x_next_mpc[:, :2] @ a
    return {"road": road_name, "mode": mode, "beta": beta, "seed": seed, "cls": cls,
            "since": since, "tau": tau, "tau_model": tau_model, "gap_plan": gap_plan,
            "T": T, "level": level, "model_err": model_err,
            "err": nxt - p1_plan,
            "theta_err": r.x_next_mpc[:, 2] - r.plan_x[:, 1, 2],
            "violated": nxt > off, "gap_next": off - nxt,
            "y0": r.x_mpc[:, :2] @ a, "theta0": r.x_mpc[:, 2],
            "alpha_err": np.max(np.abs(r.alpha - r.alpha_star), axis=1),
            "solved": np.asarray(r.status) != "warmup"}


def report(rows, betas, modes) -> None:
    """Print the diagnosis tables."""
    for mode in modes:
        for beta in betas:
            rs = [x for x in rows if x["mode"] == mode and x["beta"] == beta]
            if not rs:
                continue
            cat = {key: np.concatenate([x[key] for x in rs]) for key in rs[0]
                   if isinstance(rs[0][key], np.ndarray)}
            print(f"\n=== {rs[0]['road']}, mode {mode}, beta {beta}, {len(rs)} seeds ===")
            ok = cat["solved"]
            groups = [("steady", ok & (cat["cls"] == "steady")),
                      ("straddle", ok & (cat["cls"] == "straddle"))]
            for p in range(0, 8):
                groups.append((f"after +{p}", ok & (cat["cls"] == "after") & (cat["since"] == p)))
            print(f"{'class':<10} {'n':>5} {'viol':>5} {'rate':>6} {'gave':>5} {'v|gave':>6} "
                  f"{'tau1':>6} {'mod1':>6} {'tau2':>6} {'gap1':>6} {'gap2':>6} {'minGj':>6} "
                  f"{'bind1':>5} {'merr':>6} {'|merr|>tau_m':>6} {'T':>5} {'aerr':>6}")
            for name, sel in groups:
                n = int(sel.sum())
                if n == 0:
                    continue
                v = int(cat["violated"][sel].sum())
                gave = sel & np.isin(cat["level"], ("physical", "violated"))
                vg = int((gave & cat["violated"]).sum())
                g = cat["gap_plan"][sel]
                bind1 = int((np.abs(g[:, 0]) <= 1e-3).sum())
                merr = cat["model_err"][sel]
                over = int((merr > cat["tau_model"][sel][:, 0]).sum())
                print(f"{name:<10} {n:>5d} {v:>5d} {v / n:>6.3f} {int(gave.sum()):>5d} "
                      f"{vg:>6d} {1e3 * np.median(cat['tau'][sel][:, 0]):>6.2f} "
                      f"{1e3 * np.median(cat['tau_model'][sel][:, 0]):>6.2f} "
                      f"{1e3 * np.median(cat['tau'][sel][:, 1]):>6.2f} "
                      f"{1e3 * np.median(g[:, 0]):>6.2f} {1e3 * np.median(g[:, 1]):>6.2f} "
                      f"{1e3 * np.median(np.min(g[:, 1:], axis=1)):>6.2f} {bind1:>5d} "
                      f"{1e3 * np.median(merr):>6.2f} {over:>6d} "
                      f"{np.median(cat['T'][sel]):>5.0f} {np.median(cat['alpha_err'][sel]):>6.3f}")
            print("(tau1/tau2: median stage-1/2 margin of the upper edge, mm; mod1: its model "
                  "part; gap1/gap2: median planned gap to the tightened bound at stage 1/2; "
                  "minGj: median over instants of the smallest planned gap at stages 2..N; "
                  "bind1: stage-1 gap within 1 mm; merr: median model error of the period "
                  "along the normal (mm, + = towards the edge); |merr|>tau_m: instants whose "
                  "model error exceeded the model margin; T: window length; aerr: "
                  "||alpha - alpha*||_inf)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--road", default="calibration_zones")
    ap.add_argument("--betas", default="0.02,0.05")
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--modes", default="propagated")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--save", default=None, help="write the per-instant arrays (npz)")
    args = ap.parse_args()
    betas = [float(b) for b in args.betas.split(",")]
    modes = args.modes.split(",")
    jobs = [(args.road, mode, beta, s) for beta in betas for mode in modes
            for s in range(args.seeds)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        rows = list(pool.map(one, *zip(*jobs, strict=True)))
    report(rows, betas, modes)
    if args.save:
        import pickle

        with open(args.save, "wb") as fh:
            pickle.dump(rows, fh)
    print(f"\n{len(jobs)} runs, wall {time.perf_counter() - t0:.0f} s; load {os.getloadavg()}")


if __name__ == "__main__":
    main()
