"""Stage margins under the ancillary feedback of re-planning (``stage_margins = "feedback"``)."""

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are
from stage_margin_cases import Ellipsoid as _Ellipsoid
from stage_margin_cases import plan as _plan

from drmpc import DRMPC, HalfSpace, MPCConfig, SimpleAmbiguity, UnicycleModel
from drmpc.errors import ConfigurationError
from drmpc.risk import RiskContext, RiskInputs, get_rule
from drmpc.risk.feedback import ancillary_gains, closed_loop_dynamics, doubling_steps, lqr_weights
from drmpc.risk.model_error import stage_sensitivities
from drmpc.risk.noise import period_covariance, stage_covariances, std_along

H, M = 1e-3, 50
SIGMA = 5e-4
MODES = ("period", "feedback", "propagated")


@pytest.fixture(scope="module")
def unicycle():
    return UnicycleModel(h=H, r=0.15, R=0.4, steps_per_period=M)


def _frozen_riccati(A, B, Q, r, steps):
    P = Q.copy()
    R = r * np.eye(B.shape[1])
    for _ in range(steps):
        P = Q + A.T @ P @ A - A.T @ P @ B @ np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    return -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


def test_doubling_gains_equal_the_riccati_recursion_and_the_dare():
    rng = np.random.default_rng(3)
    N, n, nu = 4, 3, 2
    A = np.eye(n) + 0.2 * rng.standard_normal((N, n, n))
    B = 0.3 * rng.standard_normal((N, n, nu))
    Q = np.diag([10.0, 10.0, 1.0])
    for k in (1, 2, 3, 4):
        K = ancillary_gains(A, B, Q, 0.05, k)
        for j in range(N):   # horizon 2^k: the recursion applied 2^k - 1 times to Q
            ref = _frozen_riccati(A[j], B[j], Q, 0.05, 2 ** k - 1)
            assert np.allclose(K[j], ref, rtol=1e-9, atol=1e-12), (k, j)
    K = ancillary_gains(A, B, Q, 0.05, 12)     # 4096 stages: the infinite horizon
    for j in range(N):
        P = solve_discrete_are(A[j], B[j], Q, 0.05 * np.eye(nu))
        ref = -np.linalg.solve(0.05 * np.eye(nu) + B[j].T @ P @ B[j], B[j].T @ P @ A[j])
        assert np.allclose(K[j], ref, rtol=1e-7, atol=1e-10), j
    assert [doubling_steps(N) for N in (1, 2, 3, 10, 16, 17, 20)] == [1, 1, 2, 4, 4, 5, 5]


def test_the_weights_are_the_mpc_cost():
    cfg = MPCConfig(w_track=7.0, w_heading=2.0, w_effort=1e-3, w_smooth=2e-2, w_trust=3e-2)
    Qx, r = lqr_weights(cfg, 3, (0, 1), 2)
    assert np.array_equal(Qx, np.diag([7.0, 7.0, 2.0]))
    assert r == pytest.approx(1e-3 + 2e-2 + 3e-2, rel=1e-15)
    assert np.array_equal(lqr_weights(cfg, 3, (0, 1), None)[0], np.diag([7.0, 7.0, 0.0]))


@pytest.mark.statistical(false_alarm=1e-5)
def test_feedback_covariance_matches_a_monte_carlo_of_the_closed_loop_error(unicycle):
    """e_1 = nu_0, e_{j+1} = (A_j + B_j K_j) e_j + nu_j, nu_j ~ N(0, Q(A_j)) i.i.d.: the
    sample variance along the normal of 40,000 paths matches the recursion (relative sd of a
    sample variance sqrt(2/n) = 0.7 %; tolerance 4 %, over 6 sd for each of the 8 x 2
    checks)."""
    N = 8
    lin = _plan(unicycle, N, turning=True)
    cfg = MPCConfig(horizon=N, w_track=1000.0)
    A_cl = closed_loop_dynamics(lin.A, lin.B, cfg, (0, 1), 2)
    cov = stage_covariances(lin.A, SIGMA, M, "feedback", A_cl)
    Q = period_covariance(lin.A, SIGMA, M)
    rng = np.random.default_rng(20260101)
    n_paths = 40_000
    e = rng.multivariate_normal(np.zeros(3), Q[0], size=n_paths)
    for j in range(N):
        if j:
            e = e @ A_cl[j].T + rng.multivariate_normal(np.zeros(3), Q[j], size=n_paths)
        for a in ((0.0, 1.0), (0.6, 0.8)):
            a3 = np.array([a[0], a[1], 0.0])
            mc = np.var(e @ a3)
            assert mc == pytest.approx(a3 @ cov[j] @ a3, rel=0.04), (j, a)


def _ctx(lin, mode, sigma=SIGMA, pc=None, N=None):
    N = lin.A.shape[0] if N is None else N
    normals = np.stack([np.tile([0.0, 1.0], (N, 1)), np.tile([0.6, -0.8], (N, 1))], axis=1)
    cfg = MPCConfig(horizon=N, beta=0.05, stage_margins=mode, w_track=1000.0)
    return RiskContext(lin=lin, normals=normals, cfg=cfg, steps_per_period=M,
                       position_components=(0, 1), heading_component=2,
                       inputs=RiskInputs(residuals=None, eps_hat=0.0, sigma=sigma,
                                         parameter_confidence=pc))


@pytest.mark.parametrize("rule", ["split", "subgaussian", "gelbrich", "noise-quantile"])
def test_stage_one_margin_is_the_same_bits_in_every_mode(unicycle, rule):
    pc = _Ellipsoid(np.diag([0.02, 0.03, 0.01]))
    for turning in (False, True):
        lin = _plan(unicycle, 10, turning)
        taus = {mode: get_rule(rule).tightening(_ctx(lin, mode, pc=pc)).tau for mode in MODES}
        for mode in MODES:
            assert np.array_equal(taus[mode][0], taus["propagated"][0]), (mode, turning)
        assert not np.allclose(taus["feedback"][1:], taus["propagated"][1:])


def test_stage_one_margin_of_the_controller_is_the_same_bits(unicycle):
    """The DR-MPC's first solve from a state near the edge: the stage-1 margins recorded in
    the solution are identical in the three modes (later stages differ)."""
    res = np.random.default_rng(0).normal(0.0, SIGMA, (300, 3))
    amb = SimpleAmbiguity(res, 0.0, sigma=SIGMA,
                          parameter_confidence=_Ellipsoid(np.diag([0.02, 0.03, 0.01])))
    x0 = np.array([0.0, 0.27, 0.0])
    ref = np.column_stack([np.linspace(0.0, 1.5, 11), np.full(11, 0.7)])
    tau = {}
    for mode in MODES:
        cfg = MPCConfig(horizon=10, beta=0.05, stage_margins=mode, dv_max=10.0, w_track=1e3,
                        cruise_speed=1.5)
        mpc = DRMPC(unicycle, cfg, edges=[HalfSpace(normal=(0.0, 1.0), offset=0.5)])
        sol = mpc.solve(x0, np.array([0.6, 0.4, 0.0]), reference=ref, ambiguity=amb,
                        d_prev=np.array([8.0, 8.0]))
        tau[mode] = sol.tightening
    for mode in MODES:
        assert np.array_equal(tau[mode][0], tau["propagated"][0]), mode
    assert tau["feedback"][-1, 0] < tau["propagated"][-1, 0]


def test_noise_margin_lies_between_period_and_propagated(unicycle):
    """Theorem: Sigma_j^feedback - Q(A_{j-1}) is positive semidefinite (a PSD term is added),
    so the feedback noise margin is never below the period one. Measured, not a theorem:
    on the unicycle's straight and turning plans it is also below the open-loop one."""
    for turning in (False, True):
        lin = _plan(unicycle, 10, turning)
        std = {mode: get_rule("split").tightening(_ctx(lin, mode)).parts["noise"]
               for mode in MODES}
        assert np.all(std["feedback"] >= std["period"] * (1 - 1e-12))
        assert np.all(std["feedback"] <= std["propagated"] * (1 + 1e-12))
        assert np.all(std["feedback"][2:] < std["propagated"][2:])
        cfg = _ctx(lin, "feedback").cfg
        A_cl = closed_loop_dynamics(lin.A, lin.B, cfg, (0, 1), 2)
        cov = stage_covariances(lin.A, SIGMA, M, "feedback", A_cl)
        per = period_covariance(lin.A, SIGMA, M)
        for j in range(1, 10):
            assert np.linalg.eigvalsh(cov[j] - per[j]).min() >= -1e-18


def test_model_error_sensitivity_follows_the_closed_loop_recursion(unicycle):
    lin = _plan(unicycle, 6, turning=True)
    cfg = MPCConfig(horizon=6, w_track=1000.0)
    A_cl = closed_loop_dynamics(lin.A, lin.B, cfg, (0, 1), 2)
    S = stage_sensitivities(lin.G, lin.A, "feedback", A_cl)
    manual = lin.G[0]
    assert np.array_equal(S[0], lin.G[0])
    for j in range(1, 6):
        manual = A_cl[j] @ manual + lin.G[j]
        assert np.allclose(S[j], manual, rtol=1e-12, atol=1e-15)
    pc = _Ellipsoid(np.diag([0.02, 0.03, 0.01]))
    r = {mode: get_rule("split").tightening(_ctx(lin, mode, pc=pc)).parts["model"]
         for mode in MODES}
    assert np.all(r["feedback"][2:] < r["propagated"][2:])
    with pytest.raises(ValueError):
        stage_sensitivities(lin.G, lin.A, "feedback")


def test_feedback_is_a_valid_setting_and_others_are_rejected():
    assert MPCConfig(stage_margins="feedback").stage_margins == "feedback"
    with pytest.raises(ConfigurationError, match="feedback"):
        MPCConfig(stage_margins="closed-loop")
    assert std_along(np.zeros((1, 3, 3)), np.zeros((1, 1, 2)), (0, 1)).shape == (1, 1)
