"""The calibrated risk constructions of drmpc.risk, each against an independent computation."""

import math

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import linprog
from scipy.stats import norm

from drmpc import DRMPC, HalfSpace, MPCConfig, SimpleAmbiguity, UnicycleModel
from drmpc.cvar import empirical_cvar, empirical_cvar_weighted
from drmpc.errors import ConfigurationError
from drmpc.risk import RULES, RiskContext, RiskInputs, get_rule, read_risk_inputs
from drmpc.risk.exact_w1 import exact_w1_threshold
from drmpc.risk.model_error import model_error_margin, stage_sensitivities
from drmpc.risk.noise import period_covariance, stage_covariances, std_along
from drmpc.risk.split import tail_factor
from drmpc.risk.wasserstein_cvar import worst_case_cvar
from learning import ParameterConfidence, PLearner, unicycle_predictors
from robots import NUMPY, Unicycle, casadi_namespace

H, M = 1e-3, 50
SIGMA = 5e-4


@pytest.fixture(scope="module")
def unicycle():
    return UnicycleModel(h=H, steps_per_period=M)


def _one_step_jacobian(robot, x, d, e):
    xs, ds = ca.SX.sym("x", 3), ca.SX.sym("d", 2)
    f = robot.step(xs, ds, ca.DM(e), casadi_namespace())
    return np.asarray(ca.Function("J", [xs, ds], [ca.jacobian(f, xs)])(x, d))


def _exact_period_covariance(robot, x0, d, e, sigma, m):
    """Sum over the injection steps of the product of the one-step Jacobians (linear theory)."""
    xs = [np.asarray(x0, dtype=float)]
    for _ in range(m):
        xs.append(np.asarray(robot.step(xs[-1], d, e, NUMPY), dtype=float).reshape(3))
    J = [_one_step_jacobian(robot, xs[k], d, e) for k in range(m)]
    cov = np.zeros((3, 3))
    for k in range(m):                # w_k enters after step k: propagated by steps k+1..m-1
        P = np.eye(3)
        for i in range(k + 1, m):
            P = J[i] @ P
        cov += P @ P.T
    return sigma ** 2 * cov


def test_period_covariance_is_exact_for_straight_driving_and_close_when_turning(unicycle):
    robot = Unicycle(h=H)
    for d, tol in (((8.0, 8.0), 1e-10), ((9.0, 7.0), 2e-3)):
        x0 = np.array([0.3, -0.2, 0.4])
        lin = unicycle.linearize(x0, np.array([d]), np.array([1.0, 0.0, 0.0]))
        approx = period_covariance(lin.A[0], SIGMA, M)
        exact = _exact_period_covariance(robot, x0, np.array(d), (0.0, 0.0), SIGMA, M)
        assert np.allclose(approx, exact, rtol=tol, atol=tol * np.abs(exact).max()), d
    # at rest the position noise is m sigma^2 per component: sqrt(50) * 0.5 mm = 3.54 mm
    lin = unicycle.linearize(np.zeros(3), np.zeros((1, 2)), np.array([1.0, 0.0, 0.0]))
    s = std_along(period_covariance(lin.A, SIGMA, M), np.array([[[0.0, 1.0]]]), (0, 1))
    assert s[0, 0] == pytest.approx(math.sqrt(M) * SIGMA, rel=1e-12)


def test_propagated_covariance_follows_the_linear_recursion(unicycle):
    lin = unicycle.linearize(np.array([0.0, 0.0, 0.2]), np.tile([9.0, 8.0], (4, 1)),
                             np.array([0.6, 0.4, 0.0]))
    prop = stage_covariances(lin.A, SIGMA, M, "propagated")
    per = stage_covariances(lin.A, SIGMA, M, "period")
    assert np.allclose(per, period_covariance(lin.A, SIGMA, M))
    manual = per[0]
    for j in range(1, 4):
        manual = lin.A[j] @ manual @ lin.A[j].T + per[j]
        assert np.allclose(prop[j], manual, rtol=1e-12)
    assert np.all(np.linalg.eigvalsh(prop[3] - per[3]) > 0)   # it grows


def test_tail_factors_by_hand():
    assert tail_factor("gaussian", 0.025) == pytest.approx(1.959964, abs=1e-6)
    assert tail_factor("subgaussian", 0.025) == pytest.approx(math.sqrt(2 * math.log(40)))
    assert tail_factor("chebyshev", 0.05) == pytest.approx(math.sqrt(19))
    with pytest.raises(ConfigurationError):
        tail_factor("gaussian", 0.0)
    with pytest.raises(ConfigurationError):
        tail_factor("cauchy", 0.1)


def test_the_chebyshev_factor_is_the_worst_case_cvar_over_a_mean_and_a_variance():
    # the two-point law of mean 0 and variance 1 that puts mass beta at sqrt((1-beta)/beta)
    for beta in (0.02, 0.05, 0.2):
        hi, lo = math.sqrt((1 - beta) / beta), -math.sqrt(beta / (1 - beta))
        losses, w = np.array([hi, lo]), np.array([beta, 1 - beta])
        assert w @ losses == pytest.approx(0.0, abs=1e-12)
        assert w @ losses ** 2 == pytest.approx(1.0, rel=1e-12)
        assert empirical_cvar_weighted(losses, w, beta) == pytest.approx(
            tail_factor("chebyshev", beta), rel=1e-12)
        # and no law of these moments does worse: the CVaR of a standard normal is below it
        assert norm.pdf(norm.isf(beta)) / beta < tail_factor("chebyshev", beta)


def test_model_error_margin_is_the_support_of_the_ellipsoid_by_brute_force():
    rng = np.random.default_rng(3)
    A = rng.standard_normal((2, 2))
    shape = A @ A.T + 0.5 * np.eye(2)
    basis = np.vstack([-np.ones((1, 2)), np.eye(2)])
    pc = ParameterConfidence(alpha=np.array([0.6, 0.4, 0.0]), basis=basis, shape=shape,
                             radius=0.3, delta=0.05, T=300)
    S = rng.standard_normal((3, 3, 3))                       # (N, n, p)
    normals = rng.standard_normal((3, 2, 2))
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    r = model_error_margin(S, normals, pc, (0, 1))
    # brute force: boundary points u = r L^{-T} (cos t, sin t) with W = L L^T
    L = np.linalg.cholesky(shape)
    t = np.linspace(0, 2 * np.pi, 20001)
    U = 0.3 * np.linalg.solve(L.T, np.vstack([np.cos(t), np.sin(t)]))     # (2, K)
    for j in range(3):
        for k in range(2):
            g = S[j, :2].T @ normals[j, k]                   # (p,)
            brute = np.max((basis.T @ g) @ U)
            assert r[j, k] == pytest.approx(brute, rel=1e-6)
    assert np.all(model_error_margin(S, normals, None, (0, 1)) == 0.0)


def test_the_sensitivities_are_the_derivative_of_the_period_map_along_the_plan(unicycle):
    alpha = np.array([0.6, 0.4, 0.0])
    D = np.array([[9.0, 8.0], [9.5, 8.5], [10.0, 8.0]])
    lin = unicycle.linearize(np.array([0.1, 0.2, 0.3]), D, alpha)
    eps = 1e-6
    for v in (np.array([-1.0, 1.0, 0.0]), np.array([-1.0, 0.0, 1.0])):   # sum-zero directions
        for j in range(3):
            fp = unicycle.period_map(lin.x_nom[j], D[j], alpha + eps * v)
            fm = unicycle.period_map(lin.x_nom[j], D[j], alpha - eps * v)
            assert np.allclose(lin.G[j] @ v, (fp - fm) / (2 * eps), atol=1e-8)
    # propagated: the derivative of the roll-out's stage states
    S = stage_sensitivities(lin.G, lin.A, "propagated")
    v = np.array([-1.0, 1.0, 0.0])
    xp = unicycle.rollout(lin.x_nom[0], D, alpha + eps * v)
    xm = unicycle.rollout(lin.x_nom[0], D, alpha - eps * v)
    assert np.allclose(S @ v, (xp[1:] - xm[1:]) / (2 * eps), atol=1e-7)


def _exact_w1_sup_probability(losses, s, budget):
    """Worst-case P(l > s) over the W1 ball by linear programming (1-D transport to s)."""
    S = len(losses)
    already = np.sum(losses > s) / S
    cost = np.maximum(s - losses, 0.0)
    free = losses <= s
    if not free.any():
        return already
    res = linprog(-np.ones(free.sum()), A_ub=cost[free][None, :], b_ub=[budget],
                  bounds=[(0, 1.0 / S)] * free.sum(), method="highs")
    return already - res.fun


@pytest.mark.parametrize("budget", [1e-4, 1e-3, 2e-2])
def test_exact_w1_threshold_is_where_the_worst_case_probability_reaches_beta(budget):
    rng = np.random.default_rng(11)
    losses = rng.standard_normal(60) * 3e-3
    beta = 0.1
    s = float(exact_w1_threshold(losses, budget, beta))
    assert _exact_w1_sup_probability(losses, s + 1e-9, budget) <= beta + 1e-7
    assert _exact_w1_sup_probability(losses, s - 1e-6, budget) > beta
    # never above the CVaR margin, equal to it once eps / beta exceeds the tail's spread
    cvar = float(worst_case_cvar(losses, budget, 1.0, beta))
    assert s <= cvar + 1e-12
    if budget / beta > np.ptp(losses):
        assert s == pytest.approx(cvar, rel=1e-12)


def test_with_delta_equals_a_fresh_ellipsoid_at_that_confidence():
    pred = unicycle_predictors()
    learner = PLearner(pred, T0=200, sigma=SIGMA)
    rng = np.random.default_rng(0)
    x = np.zeros(3)
    for k in range(250):
        d = np.array([8.0 + np.sin(k / 9), 7.0])
        x_next = pred.alpha_star((4.0, 1.0)) @ pred.batch(np.array([k]), x[None], d[None])[0]
        x_next = x_next + SIGMA * rng.standard_normal(3)
        learner.update(x, d, x_next)
        x = x_next
    pc = learner.parameter_confidence(0.1)
    for delta in (0.025, 0.005):
        fresh, moved = learner.parameter_confidence(delta), pc.with_delta(delta)
        assert moved.radius == pytest.approx(fresh.radius, rel=1e-12)
        assert np.array_equal(moved.shape, fresh.shape) and moved.delta == delta
    assert learner.ambiguity_set(np.array([8.0, 7.0])).parameter_confidence.radius == \
        pytest.approx(learner.parameter_confidence().radius)


def test_read_risk_inputs_and_the_plug_in_noise_scale():
    res = 2e-3 * np.random.default_rng(1).standard_normal((400, 3))
    inp = read_risk_inputs(SimpleAmbiguity(res, 1e-4), 3)
    assert inp.sigma is None and inp.parameter_confidence is None
    assert inp.noise_scale() == pytest.approx(np.max(np.std(res, axis=0, ddof=1)))
    assert read_risk_inputs(SimpleAmbiguity(res, 1e-4, sigma=5e-4), 3).noise_scale() == 5e-4
    assert read_risk_inputs(None, 3).noise_scale() == 0.0
    with pytest.raises(ConfigurationError):
        read_risk_inputs(SimpleAmbiguity(res, 1e-4, sigma=-1.0), 3)
    with pytest.raises(ConfigurationError):
        read_risk_inputs(SimpleAmbiguity(res, 1e-4, parameter_confidence=object()), 3)


def test_split_margin_by_hand_at_rest(unicycle):
    """Robot at rest, edge y <= 1: A = I, so the stage-1 noise margin is z_{1-beta/2} sqrt(m)
    sigma; with "period" stage margins every stage has it, with "propagated" (the default)
    stage j has sqrt(j) times it (j independent periods of noise)."""
    cfg = MPCConfig(horizon=3, beta=0.1, stage_margins="period")
    lin = unicycle.linearize(np.zeros(3), np.zeros((3, 2)), np.array([1.0, 0.0, 0.0]))
    normals = np.tile([0.0, 1.0], (3, 1, 1))
    ctx = RiskContext(lin=lin, normals=normals, cfg=cfg, steps_per_period=M,
                      position_components=(0, 1),
                      inputs=RiskInputs(residuals=None, eps_hat=0.0, sigma=SIGMA))
    for name, factor in (("split", norm.isf(0.05)), ("subgaussian", math.sqrt(2 * math.log(20))),
                         ("gelbrich", math.sqrt(0.95 / 0.05)), ("noise-quantile", norm.isf(0.1))):
        tau = get_rule(name).tightening(ctx).tau
        assert np.allclose(tau, factor * math.sqrt(M) * SIGMA, rtol=1e-12), name
    ctx = RiskContext(lin=lin, normals=normals, cfg=MPCConfig(horizon=3, beta=0.1),
                      steps_per_period=M, position_components=(0, 1),
                      inputs=RiskInputs(residuals=None, eps_hat=0.0, sigma=SIGMA))
    tau = get_rule("split").tightening(ctx).tau[:, 0]
    assert np.allclose(tau, norm.isf(0.05) * math.sqrt(M) * SIGMA * np.sqrt([1, 2, 3]))


def test_every_construction_is_registered_and_selectable(unicycle):
    assert list(RULES) == ["split", "subgaussian", "gelbrich", "noise-quantile", "paper",
                           "exact-w1"]
    assert all(rule.name == name for name, rule in RULES.items())
    with pytest.raises(TypeError):
        RULES["mine"] = RULES["split"]      # read-only: built once, at import
    amb = SimpleAmbiguity(5e-4 * np.random.default_rng(2).standard_normal((300, 3)), 1e-4,
                          sigma=SIGMA)
    taus = {}
    for name in ("split", "subgaussian", "gelbrich", "noise-quantile", "paper", "exact-w1"):
        ctrl = DRMPC(unicycle, MPCConfig(horizon=5, beta=0.05, risk=name), [],
                     [HalfSpace((0, 1), 1.0)])
        sol = ctrl.solve(np.zeros(3), np.array([1.0, 0, 0]), amb, np.array([2.0, 0.0]),
                         np.array([6.0, 6.0]))
        assert sol.solved and np.all(np.isfinite(sol.tightening)), name
        taus[name] = sol.tightening[0, 0]
    # the ordering the constructions imply (no model error here: no parameter set)
    assert taus["noise-quantile"] < taus["split"] < taus["subgaussian"] < taus["gelbrich"]
    assert taus["gelbrich"] < taus["paper"]
    assert taus["exact-w1"] == pytest.approx(taus["paper"], rel=1e-9)  # eps / beta >> spread
    with pytest.raises(ConfigurationError):
        get_rule("nope")
    with pytest.raises(ConfigurationError, match="risk must be one of split, subgaussian"):
        MPCConfig(risk="nope")
    with pytest.raises(ConfigurationError, match="risk must be one of"):
        MPCConfig(risk=["split"])
    with pytest.raises(ConfigurationError):
        MPCConfig(risk_share=1.0)
    with pytest.raises(ConfigurationError):
        MPCConfig(physical_penalty=1e3)


def test_empirical_cvar_reference_still_agrees():  # the paper's construction is unchanged
    losses = np.arange(1.0, 11.0)
    assert float(empirical_cvar(losses, 0.25)) == pytest.approx(9.2)


def test_a_new_rule_is_one_registry_line(unicycle, monkeypatch):
    """The recipe of docs/architecture.md: a RiskRule plus its line in RULES is selectable by
    MPCConfig.risk and runs in DRMPC with no other change (here a constant 5 cm margin)."""
    from dataclasses import dataclass
    from types import MappingProxyType

    import drmpc.risk
    from drmpc.backend import Tightening

    @dataclass(frozen=True)
    class ConstantRule:
        name: str = "constant"
        uses_atoms: bool = False

        def tightening(self, ctx):
            return Tightening(tau=np.full(ctx.normals.shape[:2], 0.05))

    with pytest.raises(ConfigurationError):
        MPCConfig(risk="constant")
    monkeypatch.setattr(drmpc.risk, "RULES",
                        MappingProxyType({**drmpc.risk.RULES, "constant": ConstantRule()}))
    ctrl = DRMPC(unicycle, MPCConfig(horizon=5, risk="constant"), [], [HalfSpace((0, 1), 1.0)])
    sol = ctrl.solve(np.zeros(3), np.array([1.0, 0, 0]), None, np.array([2.0, 0.0]),
                     np.array([6.0, 6.0]))
    assert sol.solved
    assert np.allclose(sol.tightening, 0.05)


def test_the_calibrated_seam_is_declared_and_unknown_sigma_is_none(unicycle):
    """learning's sets satisfy drmpc's CalibratedAmbiguity and ParameterSet Protocols; None is
    the one spelling of an unknown sigma, and a NaN sigma is a faulty source (fallback)."""
    from drmpc import CalibratedAmbiguity, ParameterSet

    learner = PLearner(unicycle_predictors(), T0=50)
    amb = learner.ambiguity_set(np.zeros(2), x=np.zeros(3))
    assert isinstance(amb, CalibratedAmbiguity)
    assert isinstance(amb.parameter_confidence, ParameterSet)
    res = 5e-4 * np.random.default_rng(4).standard_normal((200, 3))
    assert isinstance(SimpleAmbiguity(res, 1e-4), CalibratedAmbiguity)
    assert read_risk_inputs(SimpleAmbiguity(res, 1e-4), 3).sigma is None

    class Plain:             # an AmbiguityLike only: no sigma, no parameter set
        residuals, radius = res, 1e-4

    inputs = read_risk_inputs(Plain(), 3)
    assert inputs.sigma is None and inputs.parameter_confidence is None

    class SupportOnly:       # a set without with_delta is not a ParameterSet
        def support(self, g):
            return 0.0

    with pytest.raises(ConfigurationError, match="ParameterSet"):
        read_risk_inputs(SimpleAmbiguity(res, 1e-4, parameter_confidence=SupportOnly()), 3)
    ctrl = DRMPC(unicycle, MPCConfig(horizon=5), [], [HalfSpace((0, 1), 1.0)])
    args = (np.zeros(3), np.array([1.0, 0, 0]))
    goal = (np.array([2.0, 0.0]), np.array([6.0, 6.0]))
    assert ctrl.solve(*args, SimpleAmbiguity(res, 1e-4, sigma=5e-4), *goal).fallback is None
    sol = ctrl.solve(*args, SimpleAmbiguity(res, 1e-4, sigma=math.nan), *goal)
    assert sol.fallback is not None and np.all(np.isnan(sol.tightening))
