"""Stage margins that reserve only what re-planning cannot undo (``stage_margins = "recovery"``)."""

import math

import numpy as np
import pytest
from scipy.stats import norm
from stage_margin_cases import Ellipsoid as _Ellipsoid
from stage_margin_cases import plan as _plan

from drmpc import DRMPC, HalfSpace, MPCConfig, SimpleAmbiguity, UnicycleModel
from drmpc.risk import RiskContext, RiskInputs, get_rule
from drmpc.risk.noise import period_covariance
from drmpc.risk.recovery import (
    RECOVERY_EXCESS,
    RHO_STEP,
    correction_authority,
    excess_tail,
    grid_threshold,
    recovery_reserve,
    recovery_threshold,
)
from drmpc.risk.split import tail_factor

H, M = 1e-3, 50
SIGMA = 5e-4
MODES = ("period", "feedback", "propagated", "recovery")


@pytest.fixture(scope="module")
def unicycle():
    return UnicycleModel(h=H, r=0.15, R=0.4, steps_per_period=M)


def _ctx(lin, mode, beta=0.05, pc=None, dv_max=10.0, levels=None):
    N = lin.A.shape[0]
    normals = np.stack([np.tile([0.0, 1.0], (N, 1)), np.tile([0.6, -0.8], (N, 1))], axis=1)
    cfg = MPCConfig(horizon=N, beta=beta, stage_margins=mode, w_track=1000.0, dv_max=dv_max)
    return RiskContext(lin=lin, normals=normals, cfg=cfg, steps_per_period=M,
                       position_components=(0, 1), heading_component=2,
                       inputs=RiskInputs(residuals=None, eps_hat=0.0, sigma=SIGMA,
                                         parameter_confidence=pc), beta_levels=levels)


@pytest.mark.parametrize("rule", ["split", "subgaussian", "gelbrich", "noise-quantile"])
def test_stage_one_margin_is_the_same_bits_as_in_every_other_mode(unicycle, rule):
    pc = _Ellipsoid(np.diag([0.02, 0.03, 0.01]))
    for turning in (False, True):
        lin = _plan(unicycle, 10, turning)
        tight = {mode: get_rule(rule).tightening(_ctx(lin, mode, pc=pc)) for mode in MODES}
        for mode in MODES:
            assert np.array_equal(tight[mode].tau[0], tight["propagated"].tau[0]), (mode, turning)
        rec = tight["recovery"]
        # stages 2..N: the one-period margin plus the reserve, the reserve zero at stage 1
        assert np.array_equal(rec.parts["recovery"][0], np.zeros(2))
        assert np.allclose(rec.tau, tight["period"].tau + rec.parts["recovery"], rtol=0,
                           atol=1e-15)
        assert np.all(rec.parts["recovery"] >= 0.0)
        # the Cantelli tail is so flat at its large factor that a give-way of a few mm
        # barely raises it: Gelbrich's reserve is zero here (its margin is ~20 mm)
        assert np.any(rec.parts["recovery"][1:] > 1e-4) or rule == "gelbrich"


def test_stage_one_margin_of_the_controller_is_the_same_bits(unicycle):
    """The DR-MPC's solve near the edge: the recorded stage-1 margins are those of the other
    modes bit for bit, later stages are between the one-period and the open-loop ones."""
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
    assert np.all(tau["recovery"][1:, 0] > tau["period"][1:, 0])
    assert np.all(tau["recovery"][1:, 0] < tau["propagated"][1:, 0])


def test_excess_tail_matches_a_direct_integral_and_its_limits():
    """E[T(q - rho (Z - t)_+)] against scipy's quadrature of the Gaussian case, and its
    limits: T(q) for t -> inf, T(q - rho (Z - t)) -> 1 for t -> -inf."""
    from scipy.integrate import quad

    def integrand(z, q, rho, t):
        return norm.sf(q - rho * max(z - t, 0.0)) * norm.pdf(z)

    for q, rho, t in ((2.326, 1.0, 1.2), (1.645, 1.4, 0.3), (2.0, 0.5, -0.5)):
        ref = (quad(integrand, -12.0, t, args=(q, rho, t))[0]
               + quad(integrand, t, 12.0 + t, args=(q, rho, t))[0])
        assert excess_tail(t, q, rho, "gaussian") == pytest.approx(ref, rel=1e-5)   # trapezoid
    assert excess_tail(11.0, 2.0, 1.0, "gaussian") == pytest.approx(norm.sf(2.0), rel=1e-12)
    assert excess_tail(-11.0, 2.0, 1.0, "gaussian") > 0.99
    # Cantelli and Chernoff tails: T(q) at the level, 1 below zero
    for tail, level in (("chebyshev", 0.05), ("subgaussian", 0.05)):
        q = tail_factor(tail, level)
        assert excess_tail(12.0, q, 1.0, tail) == pytest.approx(level, rel=1e-9)


@pytest.mark.statistical(false_alarm=1e-6)
def test_threshold_keeps_the_expected_excess_in_a_monte_carlo(seed_offset):
    """At t*, a Monte Carlo of E[T(q - rho (Z - t*)_+)] (400,000 draws) equals (1 + kappa)
    T(q); its standard error is below 1 % of the value, the test allows 5 standard errors
    (false alarm < 1e-6)."""
    rng = np.random.default_rng(1000 + seed_offset)
    for beta_w, rho in ((0.01, 1.0), (0.025, 1.1), (0.1, 0.8)):
        q = tail_factor("gaussian", beta_w)
        t = recovery_threshold("gaussian", q, rho)
        z = rng.standard_normal(400_000)
        vals = norm.sf(q - rho * np.maximum(z - t, 0.0))
        se = vals.std(ddof=1) / math.sqrt(z.size)
        assert abs(vals.mean() - (1 + RECOVERY_EXCESS) * beta_w) <= 5 * se, (beta_w, rho)
        # the smallest such t: a little lower gives more
        assert excess_tail(t - 1e-3, q, rho, "gaussian") > (1 + RECOVERY_EXCESS) * beta_w


def test_grid_threshold_is_the_larger_of_its_neighbours_and_close_to_the_exact_one():
    for q in (2.0537, 2.3263, 1.6449):
        exact = recovery_threshold("gaussian", q, 1.04)
        grid = grid_threshold("gaussian", q, 52)
        lo = recovery_threshold("gaussian", math.floor(q * 100) / 100, 1.04)
        hi = recovery_threshold("gaussian", math.floor(q * 100) / 100 + 0.01, 1.04)
        assert grid == max(lo, hi)
        assert abs(grid - exact) < 0.01


def test_correction_authority_by_hand():
    """One stage pair, normal (0, 1), lateral input gains -b and +b per wheel: the helpful
    direction lowers the right wheel and raises the left, each by half the rate limit less
    what the plan already changes, capped by the speed bounds."""
    N = 3
    B = np.zeros((N, 3, 2))
    B[:, 1] = [-3e-4, 3e-4]
    normals = np.tile([0.0, 1.0], (N, 1, 1))
    d = np.array([[8.0, 8.0], [9.0, 7.0], [9.0, 7.0]])   # stage 1's inputs change by +1, -1
    c = correction_authority(normals, B, d, dv_max=10.0, v_min=-20.0, v_max=20.0,
                             position_components=(0, 1))
    assert c.shape == (N, 1) and c[0, 0] == 0.0
    # stage 2 (row 1): left wheel up by 5 - 1 = 4, right down by 5 - 1 = 4 (the plan used 1)
    assert c[1, 0] == pytest.approx(3e-4 * 4 + 3e-4 * 4, rel=1e-12)
    # stage 3 (row 2): no change in the plan, 5 each
    assert c[2, 0] == pytest.approx(3e-4 * 10, rel=1e-12)
    # the speed bound: the left wheel at 19.5 can rise by 0.5 only
    d2 = np.array([[19.5, 8.0]] * N)
    c2 = correction_authority(normals, B, d2, 10.0, -20.0, 20.0, (0, 1))
    assert c2[1, 0] == pytest.approx(3e-4 * 0.5 + 3e-4 * 5, rel=1e-12)


def test_reserve_by_hand_and_its_monotonicity(unicycle):
    """R_j = (r_Y + t* s_Y - c_j)_+ with s_Y, r_Y computed here from the matrices."""
    L = np.diag([0.02, 0.03, 0.01])
    lin = _plan(unicycle, 6, True)
    ctx = _ctx(lin, "recovery", beta=0.02, pc=_Ellipsoid(L))
    share = ctx.cfg.risk_share
    q = tail_factor("gaussian", (1 - share) * 0.02)
    Q = period_covariance(lin.A, SIGMA, M)
    a = np.array([0.0, 1.0, 0.0])
    j = 3                                          # stage 4, row 3
    s = math.sqrt(a @ Q[j] @ a)
    s_Y = math.sqrt(a @ lin.A[j] @ Q[j - 1] @ lin.A[j].T @ a)
    r_Y = float(np.linalg.norm((a @ lin.A[j] @ lin.G[j - 1]) @ L))
    g = a @ lin.B[j]
    change = lin.d_nom[j] - lin.d_nom[j - 1]
    h = [5.0 - change[i] if g[i] < 0 else 5.0 + change[i] for i in range(2)]
    c = sum(abs(g[i]) * h[i] for i in range(2))
    t = grid_threshold("gaussian", q, math.ceil(round(s_Y / s / RHO_STEP, 9)))
    ref = max(r_Y + t * s_Y - c, 0.0)
    std = np.sqrt(np.einsum("jka,jab,jkb->jk", ctx.normals, Q[:, :2, :2], ctx.normals))
    got = recovery_reserve(ctx, "gaussian", q, std, share)
    assert got[j, 0] == pytest.approx(ref, rel=1e-9)
    assert ref > 0
    # more rate authority, less reserve; enough of it, none
    smaller = recovery_reserve(_ctx(lin, "recovery", 0.02, _Ellipsoid(L), dv_max=20.0),
                               "gaussian", q, std, share)
    assert np.all(smaller <= got) and np.any(smaller < got)
    none = recovery_reserve(_ctx(lin, "recovery", 0.02, _Ellipsoid(L), dv_max=1e4),
                            "gaussian", q, std, share)
    assert np.array_equal(none, np.zeros_like(none))


def test_per_constraint_levels_give_each_its_own_reserve(unicycle):
    """A run budget's (N, K) levels: each entry's reserve is the one at its own level."""
    lin = _plan(unicycle, 5, False)
    levels = np.full((5, 2), 0.05)
    levels[:, 0] = 0.01
    both = get_rule("split").tightening(_ctx(lin, "recovery", levels=levels))
    at01 = get_rule("split").tightening(_ctx(lin, "recovery", beta=0.01))
    at05 = get_rule("split").tightening(_ctx(lin, "recovery", beta=0.05))
    assert np.allclose(both.tau[:, 0], at01.tau[:, 0], rtol=1e-12, atol=0)
    assert np.allclose(both.tau[:, 1], at05.tau[:, 1], rtol=1e-12, atol=0)


def test_recovery_is_a_valid_setting():
    assert MPCConfig(stage_margins="recovery").stage_margins == "recovery"
