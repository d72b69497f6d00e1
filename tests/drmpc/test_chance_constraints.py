"""Monte Carlo: the stage-1 violation probability of a road-edge chance constraint, closed loop.

The robot is asked to track a path beyond a road edge, so the edge constraint binds often.
Plant = the model plus i.i.d. Gaussian noise ``h w`` per plant step, ``w ~ N(0, 0.5^2 I)``.
Every period the controllers get T = 300 fresh one-step residuals drawn from the true noise
(an oracle feed: the empirical law is the only approximation).

Instead of counting rare violations, the tests compute for every period the exact
probability ``p_k`` that the realized stage-1 position violates the edge, given the plan:
the period noise on the position is Gaussian with a standard deviation ``s`` known in closed
form, and the mean is the noise-free period map of the applied input. So each test asserts
on averages of ``p_k`` (low variance), and it can fail both ways: too risky (above beta) and
too conservative (far below what the CVaR bound implies for a Gaussian, 0.040 at beta =
0.1). The realized violation counts are checked against ``sum p_k`` as well.

On the double integrator the period map is linear, so the plan's stage-1 mean is exact and
only the tightening decides ``p_k``; on the unicycle the linearization error of the single
convexification per period moves the realized mean (see the unicycle test).
"""

import numpy as np
import pytest
from double_integrator import DoubleIntegrator
from scipy.stats import norm

from drmpc import (
    DRMPC,
    HalfSpace,
    MPCConfig,
    NominalMPC,
    ParametricModel,
    SampleAverageMPC,
    SimpleAmbiguity,
    UnicycleModel,
)
from robots import PYMATH, Unicycle

SIGMA, BETA, STEPS, WARMUP, T = 0.5, 0.1, 110, 10, 300
H, Q = 1e-3, 50
CONTROLLERS = (NominalMPC, SampleAverageMPC, DRMPC)
#: CVaR_0.1 <= 0 for a Gaussian loss at equality: P(violation) = 1 - Phi(phi(z_0.9) / 0.1)
P_CVAR = float(norm.sf(norm.pdf(norm.ppf(1 - BETA)) / BETA))


def _closed_loop(ctrl, robot, x, seed, radius, pos_sd):
    """Per-period exact violation probabilities, activity of the stage-1 plan, realizations."""
    rng = np.random.default_rng(seed)
    n, d = robot.n, np.zeros(2) if robot.n == 4 else np.array([6.0, 6.0])
    alpha = np.ones(ctrl.model.p) / ctrl.model.p
    p, active, violated = [], [], []
    for k in range(STEPS):
        amb = SimpleAmbiguity(H * SIGMA * rng.standard_normal((T, n)), radius)
        N = ctrl.cfg.horizon
        path = np.column_stack([x[0] + 0.05 * np.arange(N + 1), np.full(N + 1, 1.5)])
        sol = ctrl.solve(x, alpha, amb, path, d)
        d = sol.d
        a, b = sol.stage1_normals[0], sol.stage1_offsets[0] + sol.tightening[0, 0]
        mean = ctrl.model.period_map(x, d, alpha)[:2]  # the noise-free outcome of d
        w = H * SIGMA * rng.standard_normal((Q, n))
        for i in range(Q):
            x = robot.step(x, d, (0.0, 0.0), PYMATH) + w[i]
        if k >= WARMUP:
            p.append(norm.sf((b - a @ mean) / pos_sd))
            active.append(a @ sol.plan_x[1, :2] >= sol.stage1_offsets[0] - 1e-7)
            violated.append(a @ x[:2] > b)
    return np.array(p), np.array(active), np.array(violated)


def _run_all(model, robot, x0, seeds, radius, pos_sd):
    cfg = MPCConfig(horizon=10, beta=BETA, w_heading=0.0, period_atoms="convolution",
                    risk="paper")
    edges = [HalfSpace((0, 1), 1.2)]
    out = {}
    for cls in CONTROLLERS:
        runs = [_closed_loop(cls(model, cfg, [], edges), robot, x0.copy(), s, radius, pos_sd)
                for s in seeds]
        out[cls.__name__] = tuple(np.concatenate(parts) for parts in zip(*runs, strict=True))
    return out


def _check_calibration(p, violated):
    # realized violations are Bernoulli(p_k): their count matches sum p_k (|z| < 4.5)
    z = (violated.sum() - p.sum()) / np.sqrt(np.sum(p * (1 - p)) + 1e-12)
    assert abs(z) < 4.5, z


@pytest.mark.statistical(false_alarm=1e-3)
def test_double_integrator_stage1_violation_is_at_the_cvar_level_not_above_not_far_below(
        seed_offset):
    robot = DoubleIntegrator(h=H)
    model = ParametricModel(robot, ((0.0, 0.0),), steps_per_period=Q)
    # exact sd of the position after one period: sum_k h w_p,k + sum_k h w_v,k h (Q - 1 - k)
    s = SIGMA * H * np.sqrt(np.sum(1 + (H * (Q - 1 - np.arange(Q))) ** 2))
    radius = 0.5 * s * BETA / Q  # the DR margin eps_1 / beta = Q radius / beta = 0.5 s
    seeds = [100 * seed_offset + i for i in range(6)]
    r = _run_all(model, robot, np.array([0.0, 0.9, 1.0, 0.0]), seeds, radius, s)
    mean_active = {k: v[0][v[1]].mean() for k, v in r.items()}
    for p, _, violated in r.values():
        _check_calibration(p, violated)
    # Measured with seed offsets 1-8 (six runs of 100 periods pooled, ~10 % of the periods
    # with the edge binding at stage 1): active-period means nominal 0.52-0.54, sample average
    # 0.049-0.067, DR 0.017-0.033; calibration |z| <= 2.1. (One run alone: sample average
    # 0.033-0.115.)
    # The nominal plans on the edge: whenever it binds, a coin flip (exactly 1/2, linear model).
    assert mean_active["NominalMPC"] == pytest.approx(0.5, abs=0.06)
    assert r["NominalMPC"][2].mean() > BETA + 0.05  # and it violates far more than beta
    # CVaR_beta <= 0 under the empirical law: at most beta, but not far below the Gaussian
    # CVaR level P_CVAR = 0.040 (a 2.33-sigma margin would give 0.01): no excess conservatism
    assert 0.02 <= mean_active["SampleAverageMPC"] <= BETA
    # the Wasserstein margin 0.5 s makes it strictly safer (Gaussian value 0.012, plus the
    # atoms' estimation error), but not degenerate
    assert 0.005 <= mean_active["DRMPC"] <= 0.05
    assert mean_active["DRMPC"] < mean_active["SampleAverageMPC"] - 0.01


@pytest.mark.statistical(false_alarm=1e-3)
def test_unicycle_violation_probabilities_order_nominal_sample_average_dr(seed_offset):
    robot = Unicycle(h=H)
    model = UnicycleModel(h=H, e_list=((0.0, 0.0),), steps_per_period=Q)
    # the period noise on the position is h sigma sqrt(Q) (the heading noise adds ~1e-4 m)
    s = SIGMA * H * np.sqrt(Q)
    radius = 0.5 * s * BETA / Q
    seeds = [100 * seed_offset + i for i in range(4)]
    r = _run_all(model, robot, np.array([0.0, 0.9, 0.0]), seeds, radius, s)
    means = {k: v[0].mean() for k, v in r.items()}
    for p, _, violated in r.values():
        _check_calibration(p, violated)
    # Measured with seed offsets 1-8 (four runs pooled): all-period means nominal 0.18-0.22,
    # sample average 0.004-0.009, DR 0.0014-0.0038; calibration |z| <= 2.1. At the periods
    # where the edge binds at stage 1 the sample average reaches 0.10-0.12, above beta: the
    # second-order error of the one linearization per period (a turn of up to 0.08 rad within
    # a period) moves the realized mean ~0.4 s outwards; several convexifications per period
    # would remove it.
    assert means["NominalMPC"] > 0.1
    assert means["SampleAverageMPC"] < means["NominalMPC"] / 5
    assert means["DRMPC"] < means["SampleAverageMPC"]
    assert means["DRMPC"] > 0.0  # it still uses its risk budget


def _closed_loop_split(ctrl, robot, x, seed, pos_sd):
    """As :func:`_closed_loop` with the true noise scale given to the set (``sigma``)."""
    rng = np.random.default_rng(seed)
    d = np.zeros(2)
    alpha = np.ones(ctrl.model.p) / ctrl.model.p
    p, kept = [], []
    for k in range(STEPS):
        amb = SimpleAmbiguity(H * SIGMA * rng.standard_normal((T, robot.n)), 1e-4,
                              sigma=H * SIGMA)
        N = ctrl.cfg.horizon
        path = np.column_stack([x[0] + 0.05 * np.arange(N + 1), np.full(N + 1, 1.5)])
        sol = ctrl.solve(x, alpha, amb, path, d)
        d = sol.d
        a, b = sol.stage1_normals[0], sol.stage1_offsets[0] + sol.tightening[0, 0]
        mean = ctrl.model.period_map(x, d, alpha)[:2]
        for w in H * SIGMA * rng.standard_normal((Q, robot.n)):
            x = robot.step(x, d, (0.0, 0.0), PYMATH) + w
        if k >= WARMUP:
            p.append(norm.sf((b - a @ mean) / pos_sd))
            gap = sol.stage1_offsets[0] - a @ sol.plan_x[1, :2]
            kept.append(abs(gap) <= 1e-6 and sol.stage1_level == "tightened")
    return np.array(p), np.array(kept)


@pytest.mark.parametrize("risk, expected", [
    ("split", BETA / 2), ("noise-quantile", BETA),
    ("subgaussian", float(norm.sf(np.sqrt(2 * np.log(2 / BETA))))),
    ("gelbrich", float(norm.sf(np.sqrt((1 - BETA / 2) / (BETA / 2)))))])
def test_double_integrator_violation_probability_when_binding_is_the_constructions_level(
        risk, expected):
    """Linear model, Gaussian noise of known scale, weights known (no parameter set): the
    period noise along the normal is exactly Gaussian with the standard deviation of
    ``drmpc.risk.noise`` (the interpolation is exact for a double integrator), the plan's
    stage-1 mean is exact, so at every binding instant the violation probability is exactly
    the construction's: ``beta / 2`` for ``split`` (``z_{1-beta/2}``, the other half of beta
    is the model error's), ``beta`` for ``noise-quantile``, the Gaussian tail beyond the
    sub-Gaussian and Chebyshev factors for the two distribution-free ones. Not statistical:
    the noise only decides at which instants the edge binds."""
    robot = DoubleIntegrator(h=H)
    model = ParametricModel(robot, ((0.0, 0.0),), steps_per_period=Q)
    s = SIGMA * H * np.sqrt(np.sum(1 + (H * (Q - 1 - np.arange(Q))) ** 2))
    # (stage_margins "period": the plan rides the bound at more instants; the stage-1
    # construction, which this test checks, is the same under both settings)
    cfg = MPCConfig(horizon=10, beta=BETA, w_heading=0.0, risk=risk, stage_margins="period")
    ctrl = DRMPC(model, cfg, [], [HalfSpace((0, 1), 1.2)])
    p, kept = _closed_loop_split(ctrl, robot, np.array([0.0, 0.9, 1.0, 0.0]), 5, s)
    assert kept.sum() >= 10
    # (the plan sits on the bound to the solver's 1e-6 m: 3e-4 standard deviations)
    assert np.allclose(p[kept], expected, rtol=2e-3)
