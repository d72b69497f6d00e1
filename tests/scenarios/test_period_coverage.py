"""Does the DR-MPC's stage-1 ball (radius eps_1 = m eps_hat) cover the true period law?

The quantity the closed-form tightening needs (docs/formulation.md, section 4.2) is the 1-D
W1 distance between the projections a^T e of the true law of ``x_{t+m} - xbar_1`` and of the
stage-1 atoms, for unit normals ``a`` in the position plane. ``benchmarks/coverage_period.py``
measures it at 120 steady-state instants per seed on the paper's open loop; this test checks
the same claim at a small size on a seed the benchmark did not use (seed 7, chosen before the
test was first run). See the docstring of the coverage test for the binomial bound.
"""

import numpy as np
import pytest
from scipy.stats import binom

from drmpc import DRMPC, MPCConfig, UnicycleModel
from learning import PLearner, unicycle_predictors
from learning.wasserstein import w1_1d
from scenarios.paper import PaperConfig
from scenarios.sim.noise import paper_noise
from scenarios.sim.plant import UnicyclePlant, paper_wheel_plan
from scenarios.sim.zones import paper_zone_map

SEED = 7
DIRECTIONS_DEG = (0.0, 45.0, 90.0, 135.0)
K_SAMPLES = 4           # true samples per atom (M = k S)
PER_ZONE = 10           # steady-state instants per zone (30 in all)


def _period_rollout(params, zones, x, d, W):
    """m plant steps from x with d held, vectorized over the samples of W (m, M, 3)."""
    h, r, R = params.h, params.r, params.R
    X = np.repeat(np.asarray(x, dtype=float)[None], W.shape[1], axis=0)
    for w in W:
        e = zones.e_at_many(X[:, :2])
        u1 = 0.5 * r * (d[0] + d[1] + e[:, 0])
        u2 = 0.5 * r / R * (d[0] - d[1] + e[:, 1])
        X = X + h * np.column_stack([np.cos(X[:, 2]) * u1, np.sin(X[:, 2]) * u1, -u2]) + h * w
    return X



@pytest.fixture(scope="module")
def paper_run():
    cfg = PaperConfig()
    p = cfg.params
    zones = paper_zone_map()
    noise = paper_noise(cfg.sigma_w)
    plant = UnicyclePlant(p, zones, noise, np.random.default_rng(SEED))
    D = paper_wheel_plan(cfg.steps, p.h)
    X = plant.simulate(np.zeros(3), D)
    return cfg, zones, noise, X, D


def test_vectorized_period_rollout_equals_the_plant_step_by_step(paper_run):
    cfg, zones, noise, _, _ = paper_run
    p = cfg.params
    plant = UnicyclePlant(p, zones, noise, np.random.default_rng(0))
    x0, d, m = np.array([5.97, 0.1, 0.05]), np.array([10.0, 10.3]), 50   # crosses x = 6
    W = noise.sample(np.random.default_rng(1), 6 * m).reshape(m, 6, 3)
    vec = _period_rollout(p, zones, x0, d, W)
    for i in range(6):
        x = x0.copy()
        for step in range(m):
            x = plant.mean_step(x, d) + p.h * W[step, i]
        np.testing.assert_allclose(vec[i], x, rtol=0, atol=1e-14)
    assert all(zones.zone_at(q).name == "sandy" for q in vec[:, :2])   # the zone lookup mattered


def test_stage1_ball_covers_the_projected_true_period_law_at_steady_state(paper_run):
    """Claim: at >= 25 of 30 steady-state instants the 1-D W1 distance of the projections on
    all four directions is <= eps_1 = m eps_hat (theorem radius, "blocks" period atoms).

    Measured by benchmarks/coverage_period.py (k = 3): 120/120 steady instants covered on
    seed 0 and 120/120 on seed 1 (Wilson 95 % lower bound 0.969 per seed, 0.984 pooled) on
    the per-instant coverage probability q. The 30 instants here are ~290-330 steps apart,
    about the window T0 = 300, so their windows (and the fresh true samples) barely overlap
    and the outcomes are close to independent. With q >= 0.969 (the one-seed bound, below the
    pooled one), P(Bin(30, q) <= 24) <= 3e-4 (asserted below): the false-alarm probability if
    the benchmark's figure holds. What it rejects: the after-zone-change coverage (q ~ 0.35)
    passes with probability 7e-8, q = 0.5 with 2e-4, q = 0.7 with 0.08; the radius
    sqrt(m) eps_hat (~9e-4 m, below the median distance ~2e-3 m) would fail it.
    """
    cfg, zones, noise, X, D = paper_run
    p = cfg.params
    q_low, X_min = 0.969, 25
    assert binom.cdf(X_min - 1, 30, q_low) <= 3e-4

    model = UnicycleModel(h=p.h, r=p.r, R=p.R)
    m = model.steps_per_period
    ctrl = DRMPC(model, MPCConfig(period_atoms="blocks"))
    N = ctrl.cfg.horizon
    names = [getattr(zones.zone_at(q), "name", None) for q in X[:, :2]]
    changes = [c for c in range(1, len(names)) if names[c] != names[c - 1]]
    assert len(changes) == 2
    bounds = [0, *changes, cfg.steps - 1]
    instants = sorted(int(t) for a, b in zip(bounds[:-1], bounds[1:], strict=True)
                      for t in np.linspace(a + cfg.T0 + m, b - m, PER_ZONE).round())
    assert len(set(instants)) == 3 * PER_ZONE

    learner = PLearner(unicycle_predictors(p.h, p.r, p.R), T0=cfg.T0, beta=cfg.beta,
                       sigma=cfg.sigma, mode="default")
    rng = np.random.default_rng(1000 + SEED)
    covered, ratios = [], []
    want = set(instants)
    for k in range(max(instants)):
        learner.update(X[k], D[k], X[k + 1], t=k)
        t = k + 1
        if t not in want:
            continue
        amb = learner.ambiguity_set(D[t], t=t)
        lin = model.linearize(X[t], np.tile(D[t], (N, 1)), amb.alpha)
        sa = ctrl.stage_ambiguity(lin, amb)          # what DRMPC.solve uses
        atoms1, eps1 = sa.atoms[0], float(sa.eps[0])
        assert eps1 == pytest.approx(m * amb.radius, rel=1e-12)
        S = atoms1.shape[0]
        W = noise.sample(rng, m * K_SAMPLES * S).reshape(m, K_SAMPLES * S, 3)
        Y = _period_rollout(p, zones, X[t], D[t], W) - lin.x_nom[1]
        th = X[t, 2]
        dist = [w1_1d(Y @ a, atoms1 @ a) for a in
                (np.array([np.cos(th + np.radians(g)), np.sin(th + np.radians(g)), 0.0])
                 for g in DIRECTIONS_DEG)]
        covered.append(max(dist) <= eps1)
        ratios.append(max(dist) / eps1)
    assert len(covered) == 30
    assert sum(covered) >= X_min, (sum(covered), np.round(ratios, 2))
