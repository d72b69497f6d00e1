"""The run budget's ledger covers the moving obstacles' rows (issue 18; formulation 4.9, 11)."""

import math

import numpy as np
import pytest
from scipy.stats import norm

from drmpc import DRMPC, MPCConfig, Obstacle, ObstacleForecast, SimpleAmbiguity
from drmpc.risk.ledger import RiskLedger, charge_split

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


STRIDE = 10_000


@pytest.mark.statistical(false_alarm=2e-3)
def test_a_toy_pursuit_of_a_moving_obstacle_keeps_its_run_budget(seed_offset):
    """Monte Carlo of the run promise with a moving row charged on the relative position.

    1-D: the robot x_{t+1} = x_t + u_t + w_t, w ~ N(0, s_r^2), follows an obstacle
    o_{t+1} = o_t + v + e_t, e ~ N(0, s_o^2) (its mean motion known, its error not), under
    x <= o - rho, |u - v| <= 0.05. It starts 0.2 behind the row and rides it at the ledger's
    level: the gap to the predicted row z_{1-beta} s, s = sqrt(s_r^2 + s_o^2), the charge
    charge_split at that joint s (the DR-MPC's moving-row charge). A violation at t + 1 is
    w - e > gap, of probability exactly the charge, so per run E[violated] <= E[spent] (the
    union bound). 20 instants, delta = 0.05, 2000 runs; V_i, S_i the run's violation
    indicator and spent budget. Claims: the mean of V - S is at most 3.1 standard errors
    above 0 (one-sided, false alarm <= 1e-3 by the central limit theorem); the mean of
    V - 0.6 S at least 3.1 below 0 (its true mean is >= 0.3 E[S] > 0: violations at distinct
    instants are nearly disjoint, P(some) >= 0.9 E[S]; <= 1e-3); the budget is spent
    (E[S] >= delta / 2; measured 0.033). Charged with the robot's s_r alone, the first
    claim failed at 8 standard errors (1000 runs: rate 0.06, spent 8e-6)."""
    rng = np.random.default_rng(seed_offset * STRIDE + 29)
    delta, s_r, s_o, v, rho, T, runs = 0.05, 0.01, 0.02, 0.03, 0.5, 20, 2000
    s = math.hypot(s_r, s_o)
    ledger = RiskLedger(delta=delta, instants=T, reach=0.05)
    violated, spent = np.zeros(runs), np.zeros(runs)
    for i in range(runs):
        state, x, o = ledger.start(), -0.2 - rho, 0.0
        for _ in range(T):
            row = o + v - rho                          # the predicted row at t + 1
            alloc = ledger.allocate(state, np.array([[row - (x + v)]]))
            target = row - norm.isf(float(alloc.beta[0, 0])) * s
            plan = x + v + float(np.clip(target - (x + v), -0.05, 0.05))
            state = ledger.charge(state, alloc, charge_split([row - plan], [0.0], [s], 0.0,
                                                             "gaussian"))
            x = plan + s_r * rng.standard_normal()
            o = o + v + s_o * rng.standard_normal()
            violated[i] = max(violated[i], float(x > o - rho))
        spent[i] = state.spent

    def z(d):
        return d.mean() / (d.std(ddof=1) / math.sqrt(runs))

    # (a run can overspend: an obstacle stepping back more than the rate limit lets the plan
    # follow gives way a margin; the union bound E[V] <= E[S] holds all the same)
    assert z(violated - spent) <= 3.1, (violated.mean(), spent.mean())
    assert z(violated - 0.6 * spent) >= -3.1, (violated.mean(), spent.mean())
    assert spent.mean() >= 0.5 * delta             # it rides: most of the budget is spent
