"""Coverage of the DR-MPC's stage-1 ambiguity set: is W1(true period law, stage-1 atoms) <= eps_1?

Usage: python benchmarks/coverage_period.py [--instants 120] [--change-instants 40] [--k 3]
                                            [--seed 0] [--change-detection]

``--change-detection`` gives the learner ``learning.ChangeDetection()`` (recent = 50,
level = 1e-3, test every 10 updates, change point located on detection); everything else,
the instants included, is the same as without it.

Runs the paper's open-loop example (scenarios.paper defaults: zones, wheel plan, mixture noise,
10 s) with a default-mode ``learning.PLearner`` (sigma = h * 0.5). At each selected instant t
the learner's ambiguity set for the input d = D[t] is handed to the DR-MPC's own
``DRMPC.stage_ambiguity`` (the method its ``solve`` calls; it calls
``drmpc.ambiguity.residuals`` and ``drmpc.horizon.stage_ambiguity``), along the
controller's linearization with d held over the horizon. Stage 1 is one MPC period
(m = 50 plant steps) later: the controller models ``x_{t+m} - xbar_1`` (``xbar_1`` the learned
model's m-step prediction, ``lin.x_nom[1]``) by the stage-1 atoms ``sa.atoms[0]`` and imposes
the radius ``eps_1 = sa.eps[0] = m eps_hat``.

The TRUE law of ``x_{t+m} - xbar_1`` is known in simulation: the plant's m steps from x_t with
d held and fresh noise (vectorized over samples, zone looked up per sample and step). It is
represented by M = k S samples; the exact discrete W1 (Euclidean ground norm on R^3) to the S
atoms replicated k times is an assignment problem (scipy.optimize.linear_sum_assignment). The
DR-MPC only ever evaluates 1-D projections ``a^T e`` with ``a`` a unit normal in the position
plane; the closed-form tightening's guarantee needs W1 of the projected laws only (the
function ``(a^T xi - t)_+`` is 1-Lipschitz in ``a^T xi``), computed exactly from sorted
samples, on four directions relative to the current heading (0, 45, 90, 135 degrees;
-a gives the same distance as a).

Instants: "steady" instants lie in a zone, at least T0 + m steps after its start (after the
start of the run, for the first zone) and at least m steps before its end, so that the window
and the coming period see one road; "zone-change" instants t satisfy c - m < t < c + T0 + m
for a zone change at step c (where model error dominates), reported separately.

Sample-size bias: d_W(P_M, atoms) can exceed d_W(P, atoms) by up to d_W(P_M, P). As a
reference, the script prints d_W between the M-sample and a fresh S-sample of the true law:
the distance a perfect set of S independent atoms would show here.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform

import numpy as np
from _timing import Clock

from drmpc import DRMPC, MPCConfig, UnicycleModel
from learning import ChangeDetection, PLearner, unicycle_predictors
from learning.radius import data_driven_radius
from learning.wasserstein import w1_1d, w1_exact
from scenarios.analysis.metrics import wilson_interval
from scenarios.paper import PaperConfig
from scenarios.sim.noise import paper_noise
from scenarios.sim.plant import UnicyclePlant, paper_wheel_plan
from scenarios.sim.zones import ZoneMap, paper_zone_map

DIRECTIONS_DEG = (0.0, 45.0, 90.0, 135.0)  # relative to the heading at x_t
RULES = ("blocks", "convolution")


# ---------------------------------------------------------------- true law of x_{t+m}
def period_rollout(params, zones: ZoneMap, x: np.ndarray, d: np.ndarray,
                   W: np.ndarray) -> np.ndarray:
    """Plant states after ``m`` steps from x with d held: ``x+ = f_e(x, d) + h w``.

    Parameters
    ----------
    W : numpy.ndarray, shape (m, M, 3)
        The noise w of each step and sample (the plant adds ``h * w``).

    Returns
    -------
    numpy.ndarray, shape (M, 3)
    """
    h, r, R = params.h, params.r, params.R
    X = np.repeat(np.asarray(x, dtype=float)[None], W.shape[1], axis=0)
    for w in W:
        e = zones.e_at_many(X[:, :2])
        u1 = 0.5 * r * (d[0] + d[1] + e[:, 0])
        u2 = 0.5 * r / R * (d[0] - d[1] + e[:, 1])
        X = X + h * np.column_stack([np.cos(X[:, 2]) * u1, np.sin(X[:, 2]) * u1, -u2]) + h * w
    return X


def check_rollout_against_plant(params, zones: ZoneMap, noise, m: int) -> float:
    """Max |vectorized roll-out - UnicyclePlant.mean_step loop| over 8 samples crossing a zone."""
    plant = UnicyclePlant(params, zones, noise, np.random.default_rng(0))
    x0, d = np.array([5.97, 0.1, 0.05]), np.array([10.0, 10.3])   # crosses x = 6 (slippery/sandy)
    W = noise.sample(np.random.default_rng(1), 8 * m).reshape(m, 8, 3)
    vec = period_rollout(params, zones, x0, d, W)
    err = 0.0
    for i in range(8):
        x = x0.copy()
        for step in range(m):
            x = plant.mean_step(x, d) + params.h * W[step, i]
        err = max(err, float(np.abs(x - vec[i]).max()))
    return err


# ---------------------------------------------------------------- distances


# ---------------------------------------------------------------- instants
def zone_changes(zones: ZoneMap, X: np.ndarray) -> list[int]:
    """Steps c with zone(x_c) != zone(x_{c-1})."""
    names = [getattr(zones.zone_at(p), "name", None) for p in X[:, :2]]
    return [c for c in range(1, len(names)) if names[c] != names[c - 1]]


def select_instants(K: int, changes: list[int], T0: int, m: int, n_steady: int,
                    n_change: int) -> tuple[list[int], list[int]]:
    """Steady instants spread evenly over the zone segments, and zone-change instants."""
    bounds = [0, *changes, K - 1]
    segs = [(a + T0 + m, b - m) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
    segs = [(a, b) for a, b in segs if b > a]
    per = np.diff(np.linspace(0, n_steady, len(segs) + 1).round().astype(int))
    steady = sorted({int(t) for (a, b), n in zip(segs, per, strict=True)
                     for t in np.linspace(a, b, n).round()})
    per_c = np.diff(np.linspace(0, n_change, len(changes) + 1).round().astype(int))
    change = sorted({int(t) for c, n in zip(changes, per_c, strict=True)
                     for t in np.linspace(c - m + 1, min(c + T0 + m - 1, K - m - 1), n).round()})
    return steady, change


# ---------------------------------------------------------------- report
def _q(v: np.ndarray) -> str:
    return f"{np.median(v):.3e} / {np.quantile(v, 0.95):.3e} / {np.max(v):.3e}"


def _cov(ok: np.ndarray) -> str:
    n, s = ok.size, int(ok.sum())
    lo, hi = wilson_interval(s, n)
    return f"{s / n:.3f} [{lo:.3f}, {hi:.3f}] ({s}/{n})"


def report(group: str, rule: str, R: dict[str, np.ndarray]) -> None:
    print(f"\n[{group} | period_atoms={rule!r}] {R['w1'].size} instants, S = "
          f"{int(np.median(R['S']))} atoms")
    print("  quantity                                      median / p95 / max")
    print(f"  d_W(true, stage-1 atoms), R^3                 {_q(R['w1'])}")
    print(f"  reference d_W(true M-sample, fresh S-sample)  {_q(R['ref'])}")
    print(f"  |mean(true) - mean(atoms)|, R^3               {_q(R['bias'])}")
    print(f"  1-D W1, max over the {len(DIRECTIONS_DEG)} directions          {_q(R['w1d'].max(1))}")
    for j, deg in enumerate(DIRECTIONS_DEG):
        print(f"    direction {deg:5.1f} deg from heading          {_q(R['w1d'][:, j])}"
              f"   (reference {np.median(R['ref1d'][:, j]):.3e})")
    print(f"  eps_1 = m eps_hat (theorem)                   {_q(R['eps1'])}")
    print(f"  eps_1 = m eps_hat (data rule)                 {_q(R['eps1_data'])}")
    print("  coverage fraction [Wilson 95 %]:")
    print(f"    R^3   d_W <= eps_1 (theorem)                {_cov(R['w1'] <= R['eps1'])}")
    print(f"    R^3   d_W <= eps_1 (data rule)              {_cov(R['w1'] <= R['eps1_data'])}")
    all1 = (R['w1d'] <= R['eps1'][:, None]).all(1)
    print(f"    1-D   all 4 directions <= eps_1 (theorem)   {_cov(all1)}")
    for j, deg in enumerate(DIRECTIONS_DEG):
        print(f"    1-D   {deg:5.1f} deg <= eps_1 (theorem)          "
              f"{_cov(R['w1d'][:, j] <= R['eps1'])}")
    all1d = (R['w1d'] <= R['eps1_data'][:, None]).all(1)
    print(f"    1-D   all 4 directions <= eps_1 (data rule) {_cov(all1d)}")
    print(f"    reference: fresh S-sample within eps_1 (theorem), R^3  "
          f"{_cov(R['ref'] <= R['eps1'])}")
    if group == "zone-change":
        print("  1-D all-directions coverage (theorem) by steps t - c since the nearest change c:")
        edges = (-R['lag'].max() - 1, 0, 100, 200, 300, R['lag'].max() + 1)
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            sel = (R['lag'] >= lo) & (R['lag'] < hi)
            if sel.any():
                lab = f"[{max(lo, -50):.0f}, {hi:.0f})"
                print(f"    t - c in {lab:11s} {_cov(all1[sel])}   median 1-D max distance "
                      f"{np.median(R['w1d'][sel].max(1)):.2e}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--instants", type=int, default=120, help="steady-state instants")
    ap.add_argument("--change-instants", type=int, default=40, help="after-zone-change instants")
    ap.add_argument("--k", type=int, default=3, help="true samples per atom (M = k S)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--change-detection", action="store_true",
                    help="learner with learning.ChangeDetection() (default settings)")
    args = ap.parse_args()
    clock = Clock()
    cfg = PaperConfig()
    p = cfg.params
    zones = paper_zone_map()
    noise = paper_noise(cfg.sigma_w)
    plant = UnicyclePlant(p, zones, noise, np.random.default_rng(args.seed))
    K = cfg.steps
    D = paper_wheel_plan(K, p.h)
    X = plant.simulate(np.zeros(3), D)
    model = UnicycleModel(h=p.h, r=p.r, R=p.R)
    m = model.steps_per_period
    ctrl = {rule: DRMPC(model, MPCConfig(period_atoms=rule)) for rule in RULES}
    N = ctrl["blocks"].cfg.horizon
    beta_mpc = ctrl["blocks"].cfg.beta
    changes = zone_changes(zones, X)
    steady, change = select_instants(K, changes, cfg.T0, m, args.instants, args.change_instants)
    group_of = {t: "steady" for t in steady} | {t: "zone-change" for t in change}
    print(f"machine: {platform.platform()} | cpu_count={os.cpu_count()} | "
          f"python {platform.python_version()} | numpy {np.__version__}")
    print(f"settings: seed {args.seed}, paper open loop {cfg.seconds:g} s (K = {K} steps, "
          f"h = {p.h:g} s), learner mode 'default', T0 = {cfg.T0}, beta = {cfg.beta}, "
          f"sigma(h w) = {cfg.sigma:g}; DR-MPC m = {m}, N = {N}, beta = {beta_mpc}, "
          f"MPCConfig defaults; k = {args.k} (M = k S); change detection "
          f"{ChangeDetection() if args.change_detection else 'off'}")
    print(f"zone changes at steps {changes}; {len(steady)} steady instants, {len(change)} "
          f"zone-change instants")
    print(f"self-check: vectorized period roll-out vs UnicyclePlant.mean_step loop, max abs "
          f"difference {check_rollout_against_plant(p, zones, noise, m):.1e}")

    L = PLearner(unicycle_predictors(p.h, p.r, p.R), T0=cfg.T0, beta=cfg.beta,
                 theta=cfg.theta, sigma=cfg.sigma, mode="default",
                 change_detection=ChangeDetection() if args.change_detection else None)
    rng = np.random.default_rng(20_000 + args.seed)
    keys = ("w1", "ref", "bias", "w1d", "ref1d", "eps1", "eps1_data", "S", "lag")
    rec = {(g, r): {k: [] for k in keys} for g in ("steady", "zone-change") for r in RULES}
    conf = []
    for k in range(K - 1):
        L.update(X[k], D[k], X[k + 1], t=k)
        t = k + 1
        if t not in group_of:
            continue
        d = D[t]
        amb = L.ambiguity_set(d, t=t)
        conf.append(amb.claimed_confidence)
        amb_data = dataclasses.replace(amb, radius=data_driven_radius(amb, cfg.beta, cfg.sigma))
        lin = model.linearize(X[t], np.tile(d, (N, 1)), amb.alpha)
        xbar1 = lin.x_nom[1]
        theta = X[t, 2]
        dirs = np.array([[np.cos(theta + np.radians(a)), np.sin(theta + np.radians(a)), 0.0]
                         for a in DIRECTIONS_DEG])                     # (4, 3) unit normals
        sas = {r: ctrl[r].stage_ambiguity(lin, amb) for r in RULES}
        S_max = max(sa.atoms.shape[1] for sa in sas.values())
        W = noise.sample(rng, m * (args.k + 1) * S_max).reshape(m, (args.k + 1) * S_max, 3)
        Y_all = period_rollout(p, zones, X[t], d, W) - xbar1            # true x_{t+m} - xbar_1
        Y, Y_fresh = Y_all[: args.k * S_max], Y_all[args.k * S_max:]
        for r, sa in sas.items():
            atoms1 = sa.atoms[0]                                          # (S, 3) stage 1
            S = atoms1.shape[0]
            y = Y[: args.k * S]
            out = rec[(group_of[t], r)]
            out["S"].append(S)
            out["lag"].append(min((t - c for c in changes), key=abs) if changes else 0)
            out["w1"].append(w1_exact(y, atoms1))
            out["ref"].append(w1_exact(y, Y_fresh[:S]))
            out["bias"].append(float(np.linalg.norm(y.mean(0) - atoms1.mean(0))))
            out["w1d"].append([w1_1d(y @ a, atoms1 @ a) for a in dirs])
            out["ref1d"].append([w1_1d(y @ a, Y_fresh[:S] @ a) for a in dirs])
            out["eps1"].append(float(sa.eps[0]))
            out["eps1_data"].append(float(ctrl[r].stage_ambiguity(lin, amb_data).eps[0]))
    if args.change_detection:
        print(f"change detections: {L.n_changes} (last at t = {L.last_change_t})")
    print(f"learner's claimed one-step confidence (mean) {np.mean(conf):.3f}; a union bound over "
          f"the m = {m} steps of the period gives 1 - {m} (1 - conf) = "
          f"{1 - m * (1 - np.mean(conf)):.1f}, i.e. no stage-1 guarantee from the theorem")
    for (g, r), out in rec.items():
        if out["w1"]:
            report(g, r, {k: np.asarray(v, dtype=float) for k, v in out.items()})
    print(f"\ntotal: {clock}")


if __name__ == "__main__":
    main()
