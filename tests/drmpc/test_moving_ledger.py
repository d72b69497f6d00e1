"""The run budget's ledger covers the moving obstacles' rows (issue 18; formulation 4.9, 11)."""

import numpy as np
import pytest
from scipy.stats import norm

from drmpc import DRMPC, MPCConfig, Obstacle, ObstacleForecast, SimpleAmbiguity

GOAL = np.array([3.0, 0.0])
X0, ALPHA = np.zeros(3), np.array([1.0, 0.0, 0.0])
STATIC = [Obstacle(center=(2.5, -0.7), radius=0.2)]


def forecast(N, centers, radius=0.3, sigma=0.0, translation=None):
    centers = np.broadcast_to(np.asarray(centers, dtype=float), (N, len(centers), 2)).copy()
    K = centers.shape[1]
    cov = np.broadcast_to(sigma ** 2 * np.eye(2), (N, K, 2, 2)).copy()
    return ObstacleForecast(centers=centers, radii=np.full(K, radius), covariances=cov,
                            translation=translation)


def amb():
    return SimpleAmbiguity(residuals=np.zeros((10, 3)), radius=0.0, sigma=5e-4)


def budget_cfg(**kw):
    base = {"horizon": 6, "beta": 0.1, "body_radius": 0.2, "risk": "noise-quantile",
            "run_risk": 0.01, "run_instants": 200}
    base.update(kw)
    return MPCConfig(**base)


def test_the_moving_row_gets_the_ledger_s_level_under_one_quantile(model, edges):
    # the robot at rest: every stage's linearization point is the origin; the pedestrian's
    # disk (0.3 + body 0.2) is 0.05 m ahead (within reach), the rest 0.7 m or more away, so
    # at every stage the only constraint within reach is the moving row: k_j = 1 and every
    # level is the rate 0.01 / 200 (n_t = 200 >= reserve * n)
    sigma = 0.03
    ctrl = DRMPC(model, budget_cfg(), STATIC, edges, max_moving=1)
    sol = ctrl.solve(X0, ALPHA, amb(), GOAL, obstacles=forecast(6, [(0.55, 0.0)], sigma=sigma))
    level = 0.01 / 200
    assert sol.ledger["rate"] == pytest.approx(level)
    assert sol.ledger["in_reach"] == 1.0
    assert sol.ledger["beta_min"] == sol.ledger["beta_max"] == pytest.approx(level)
    moving = ctrl.moving_columns()
    s_robot = sol.tightening_parts["noise_std"][:, moving]
    expected = norm.isf(level) * np.sqrt(s_robot ** 2 + sigma ** 2)
    np.testing.assert_allclose(sol.tightening[:, moving], expected, rtol=1e-9)
    # the per-step controller at that beta has the same margins everywhere
    per_step = DRMPC(model, MPCConfig(horizon=6, beta=level, body_radius=0.2,
                                      risk="noise-quantile"), STATIC, edges, max_moving=1)
    ref = per_step.solve(X0, ALPHA, amb(), GOAL, obstacles=forecast(6, [(0.55, 0.0)], sigma=sigma))
    np.testing.assert_allclose(sol.tightening, ref.tightening, rtol=1e-9)
    # and the level is the budget's, not the per-step beta = 0.1: a wider margin
    plain = DRMPC(model, MPCConfig(horizon=6, beta=0.1, body_radius=0.2,
                                   risk="noise-quantile"), STATIC, edges, max_moving=1)
    wide = plain.solve(X0, ALPHA, amb(), GOAL, obstacles=forecast(6, [(0.55, 0.0)], sigma=sigma))
    assert np.all(sol.tightening[:, moving] > 2.0 * wide.tightening[:, moving])


def test_the_moving_row_is_charged_on_the_relative_position_by_hand(model, edges):
    """charge = sum_k (1 - Phi)((g_k - t_k) / s_k), s_k^2 = s_robot^2 + a^T Sigma a (moving)."""
    sigma, trans = 0.03, 0.004
    ctrl = DRMPC(model, budget_cfg(), STATIC, edges, max_moving=1)
    t = np.full((6, 1), trans)
    sol = ctrl.solve(X0, ALPHA, amb(), GOAL,
                     obstacles=forecast(6, [(0.55, 0.0)], sigma=sigma, translation=t))
    p1 = sol.plan_x[1, :2]
    gaps = sol.stage1_offsets + sol.tightening[0] - sol.stage1_normals @ p1
    s = sol.tightening_parts["noise_std"][0].copy()
    k = ctrl.moving_columns().start
    # the physical moving row is a . p <= a . c - 0.5 with c = (0.55, 0) at stage 1
    a = sol.stage1_normals[k]
    assert gaps[k] == pytest.approx(a @ np.array([0.55, 0.0]) - 0.5 - a @ p1, abs=1e-12)
    gaps[k] -= trans
    s[k] = np.hypot(s[k], sigma)
    hand = float(np.sum(norm.sf(gaps / s)))
    assert sol.ledger["charge"] == pytest.approx(hand, rel=1e-9)
    # the moving row dominates: without it the charge would be about nothing
    others = np.delete(np.arange(len(gaps)), k)
    assert float(np.sum(norm.sf(gaps[others] / s[others]))) < 1e-3 * hand
    # a plan that rides the tightened moving row is charged about its level
    if abs(sol.stage1_normals[k] @ p1 - sol.stage1_offsets[k]) < 1e-6:
        assert hand == pytest.approx(sol.ledger["beta_max"], rel=1e-3)
    assert sol.ledger["remaining"] == pytest.approx(0.01 - sol.ledger["charge"])


def test_a_pedestrian_crossing_in_front_never_makes_the_recursion_infeasible(model, edges):
    """60 instants riding a crosser: positive levels, geometric decay while charged <= rate."""
    cfg = budget_cfg(horizon=8, run_instants=20)
    ctrl = DRMPC(model, cfg, [], edges, max_moving=1)
    reserve_n = ctrl.ledger.reserve * ctrl.ledger.instants
    x, d = X0.copy(), None
    N = cfg.horizon
    for i in range(60):
        t = 0.05 * (i + np.arange(1, N + 1))
        centers = np.stack([np.full(N, 1.2), -0.8 + 0.4 * t], axis=-1)[:, None, :]
        cov = (0.02 ** 2 + 0.01 ** 2 * np.arange(1, N + 1))[:, None, None, None] * np.eye(2)
        f = ObstacleForecast(centers=centers, radii=np.array([0.3]), covariances=cov)
        before = ctrl.ledger_state
        sol = ctrl.solve(x, ALPHA, amb(), GOAL, d, obstacles=f)
        led = sol.ledger
        assert sol.status == "optimal", (i, sol.status, sol.message)
        assert np.isfinite(sol.tightening).all()
        assert ctrl.ledger.level_floor <= led["beta_min"] <= led["beta_max"] <= 0.5
        assert not led["exhausted"] and led["remaining"] > 0.0
        if led["charge"] <= led["rate"]:
            assert led["remaining"] >= (1.0 - 1.0 / reserve_n) * before.remaining - 1e-15
        x, d = sol.plan_x[1], sol.d
    # the crosser was within reach and was charged: the ledger counted those instants
    assert ctrl.ledger_state.instants_left < 20
    assert 0.0 < ctrl.ledger_state.spent < 0.01


def test_without_moving_obstacles_the_budgeted_controller_is_the_one_without_slots(
        model, obstacles, edges):
    """Empty slots are not covered: the static rows' levels, charges and plans are unchanged."""
    cfg = budget_cfg(horizon=8, run_instants=30, risk="split")
    plain = DRMPC(model, cfg, obstacles, edges)
    spare = DRMPC(model, cfg, obstacles, edges, max_moving=2)
    x, d = X0.copy(), None
    for _ in range(3):
        a = plain.solve(x, ALPHA, amb(), GOAL, d)
        b = spare.solve(x, ALPHA, amb(), GOAL, d,
                        obstacles=ObstacleForecast.empty(cfg.horizon))
        np.testing.assert_array_equal(b.tightening[:, spare.moving_columns()] > 0.0, True)
        keep = np.r_[0:len(obstacles), len(obstacles) + 2:spare.K]
        # the same levels and margins (to rounding: the rules see K + 2 columns)
        np.testing.assert_allclose(b.tightening[:, keep], a.tightening, rtol=1e-10)
        assert b.ledger == pytest.approx(a.ledger, rel=1e-9, abs=1e-15)
        np.testing.assert_allclose(b.plan_x, a.plan_x, rtol=0, atol=1e-6)
        x, d = a.plan_x[1], a.d
