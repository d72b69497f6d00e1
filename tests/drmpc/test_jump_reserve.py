"""The reserve for jumps of the road (``MPCConfig.jump_reserve``, drmpc.risk.jumps)."""

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.stats import binom
from stage_margin_cases import Ellipsoid as _Ellipsoid
from stage_margin_cases import plan as _plan

from drmpc import DRMPC, HalfSpace, MPCConfig, UnicycleModel
from drmpc.errors import ConfigurationError
from drmpc.risk import RiskContext, RiskInputs, get_rule
from drmpc.risk.jumps import (
    JUMP_SHARE,
    RATE_PERIODS,
    jump_kicks,
    jump_levels,
    jump_rate,
    jump_reserve,
    jump_tightening,
    read_change_history,
)

H, M = 1e-3, 50
SIGMA = 5e-4
JUMPS = np.array([[1.9, -0.1, -1.8], [-1.85, 0.05, 1.9], [0.4, 0.0, -0.4]])


@pytest.fixture(scope="module")
def unicycle():
    return UnicycleModel(h=H, r=0.15, R=0.4, steps_per_period=M)


def _history(t, times, jumps=JUMPS):
    return SimpleNamespace(t=t, times=np.asarray(times), jumps=np.asarray(jumps))


def _ctx(lin, mode="recovery", beta=0.05, history=None, levels=None):
    N = lin.A.shape[0]
    normals = np.stack([np.tile([0.0, 1.0], (N, 1)), np.tile([0.6, -0.8], (N, 1))], axis=1)
    cfg = MPCConfig(horizon=N, beta=beta, stage_margins=mode, w_track=1000.0, dv_max=10.0,
                    jump_reserve=True)
    inputs = RiskInputs(residuals=None, eps_hat=0.0, sigma=SIGMA,
                        parameter_confidence=_Ellipsoid(np.diag([0.02, 0.03, 0.01])),
                        change_history=history)
    return RiskContext(lin=lin, normals=normals, cfg=cfg, steps_per_period=M,
                       position_components=(0, 1), heading_component=2, inputs=inputs,
                       beta_levels=levels)


def test_reserve_by_hand():
    """|y| = (4, 2, 1) mm, f(J) = mean (1 - J/|y|)_+ <= t = 2 beta_J / lambda = 0.5.

    On [0, 1] all three terms are positive: (3 - J (1/4 + 1/2 + 1)) / 3 = 0.5 gives J = 6/7;
    the max formula's candidates are (1 - 1.5) 4 = -2, (2 - 1.5) / 0.75 = 2/3 and 6/7.
    """
    kicks = np.array([[[4.0, -2.0, 1.0]]]) * 1e-3
    J = jump_reserve(kicks, np.array([[0.05]]), rate=0.2)          # t = 0.1 / 0.2 = 0.5
    assert J[0, 0] == pytest.approx(6 / 7 * 1e-3, rel=1e-12)
    # t = 0.1: (1 - 0.3) 4 = 2.8, (2 - 0.3) / 0.75 = 2.267, (3 - 0.3) / 1.75 = 1.543 -> 2.8 mm,
    # where only the largest kick exceeds J: (1 - 2.8/4) / 3 = 0.1
    J = jump_reserve(kicks, np.array([[0.01]]), rate=0.2)
    assert J[0, 0] == pytest.approx(2.8e-3, rel=1e-12)
    # beta_J >= lambda / 2: no room needed; a rate of 0 or no jump: none either
    assert jump_reserve(kicks, np.array([[0.1]]), rate=0.2)[0, 0] == 0.0
    assert jump_reserve(kicks, np.array([[0.01]]), rate=0.0)[0, 0] == 0.0
    assert jump_reserve(np.zeros((1, 1, 0)), np.array([[0.01]]), rate=0.2)[0, 0] == 0.0
    # zero kicks count as jumps that move nothing
    J = jump_reserve(np.array([[[4e-3, 0.0]]]), np.array([[0.025]]), rate=0.2)   # t = 0.25
    assert J[0, 0] == pytest.approx((1 - 2 * 0.25) * 4e-3, rel=1e-12)


@pytest.mark.statistical(false_alarm=1e-4)
def test_reserve_keeps_the_jump_risk_in_a_monte_carlo(seed_offset):
    """Draw a recorded jump, a sign (1/2 each) and a moment u ~ U(0, 1) of the period; the
    kick (1 - u) s |y| exceeds J with probability t / 2 = beta_J / lambda exactly (the
    reserve is the smallest such J). 400,000 draws: binomial two-sided bounds at 5e-5 each."""
    rng = np.random.default_rng([seed_offset, 11])
    y = np.array([7.0, 3.0, 2.5, 1.0, 0.2]) * 1e-3
    for beta_j, rate in ((0.01, 0.125), (0.02, 0.3), (0.004, 0.05)):
        J = jump_reserve(y[None, None, :], np.array([[beta_j]]), rate)[0, 0]
        n = 400_000
        i = rng.integers(0, y.size, n)
        kick = (1.0 - rng.random(n)) * np.where(rng.random(n) < 0.5, 1.0, -1.0) * y[i]
        p = beta_j / rate
        hits = int(np.count_nonzero(kick > J))
        assert binom.ppf(5e-5, n, p) <= hits <= binom.ppf(1 - 5e-5, n, p), (beta_j, rate, hits)


def test_rate_by_hand():
    rec = read_change_history(_history(4000, [300, 1500, 3200, 3900], JUMPS[[0, 1, 2, 0]]))
    # the last 40 periods (2000 steps): detections at 3200 and 3900 -> 2 / 40
    assert jump_rate(rec, M) == pytest.approx(2 / RATE_PERIODS)
    # early in a run the periods so far: 1 detection in 1000 steps = 20 periods
    rec = read_change_history(_history(1000, [300], JUMPS[:1]))
    assert jump_rate(rec, M) == pytest.approx(1 / 20)
    assert jump_rate(read_change_history(_history(0, [], np.zeros((0, 3)))), M) == 0.0


def test_levels_split_at_most_half_of_beta_and_leave_stage_one():
    lv = jump_levels(np.full((3, 2), 0.02), rate=0.125)
    assert np.array_equal(lv[0], [0.0, 0.0])
    assert np.allclose(lv[1:], JUMP_SHARE * 0.02)
    lv = jump_levels(np.full((3, 2), 0.2), rate=0.125)
    assert np.allclose(lv[1:], 0.0625)       # lambda / 2 < share beta


def test_kicks_against_a_loop_over_the_matrices(unicycle):
    lin = _plan(unicycle, 6, turning=True)
    ctx = _ctx(lin)
    y = jump_kicks(lin, ctx.normals, JUMPS, (0, 1))
    assert np.array_equal(y[0], np.zeros((2, 3)))
    for j in range(1, 6):
        for k in range(2):
            for i in range(3):
                hand = ctx.normals[j, k] @ (lin.A[j] @ lin.G[j - 1] @ JUMPS[i])[:2]
                assert y[j, k, i] == pytest.approx(hand, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("rule", ["split", "subgaussian", "gelbrich", "noise-quantile"])
@pytest.mark.parametrize("mode", ["recovery", "period", "propagated"])
def test_stage_one_is_the_same_bits_and_later_stages_are_the_rule_at_the_lower_level(
        unicycle, rule, mode):
    history = _history(3000, [1200, 1600, 2000, 2400, 2800], JUMPS[[0, 1, 0, 1, 2]])
    for turning in (False, True):
        for levels in (None, np.full((8, 2), 0.03)):
            lin = _plan(unicycle, 8, turning)
            ctx = _ctx(lin, mode, history=history, levels=levels)
            plain = get_rule(rule).tightening(ctx)
            jumped = jump_tightening(get_rule(rule), ctx)
            assert np.array_equal(jumped.tau[0], plain.tau[0]), (turning, levels)
            reserve = jumped.parts["jump"]
            assert np.array_equal(reserve[0], np.zeros(2))
            rate = 5 / 40
            beta = 0.05 if levels is None else 0.03
            lower = np.full((8, 2), beta)
            lower[1:] -= min(rate / 2, JUMP_SHARE * beta)
            at_lower = get_rule(rule).tightening(_ctx(lin, mode, levels=lower))
            assert np.allclose(jumped.tau, at_lower.tau + reserve, rtol=0, atol=1e-15)
            assert np.all(reserve[1:] > 1e-3)     # these jumps kick by millimetres


def test_no_history_or_no_recent_jump_changes_nothing(unicycle):
    lin = _plan(unicycle, 8, False)
    rule = get_rule("split")
    for history in (None, _history(3000, [], np.zeros((0, 3))),
                    _history(9000, [300], JUMPS[:1])):          # 174 periods ago
        ctx = _ctx(lin, history=history)
        assert np.array_equal(jump_tightening(rule, ctx).tau, rule.tightening(ctx).tau)


def test_rare_jumps_cost_level_not_room(unicycle):
    """One detection in the last 40 periods at beta = 0.2: lambda / 2 = 0.0125 < 0.1, no room."""
    lin = _plan(unicycle, 8, False)
    ctx = _ctx(lin, beta=0.2, history=_history(3000, [2500], JUMPS[:1]))
    tight = jump_tightening(get_rule("split"), ctx)
    assert np.array_equal(tight.parts["jump"], np.zeros((8, 2)))


def test_malformed_histories_are_refused():
    with pytest.raises(ConfigurationError, match="change_history"):
        read_change_history(SimpleNamespace(t=3, times=np.zeros(2)))
    with pytest.raises(ConfigurationError, match="times must be"):
        read_change_history(_history(3, [1, 2], JUMPS[:1]))
    with pytest.raises(ConfigurationError, match="NaN"):
        read_change_history(_history(3, [1], [[np.nan, 0.0, 0.0]]))
    with pytest.raises(ConfigurationError, match="t must be"):
        read_change_history(_history(-1, [], np.zeros((0, 3))))
    with pytest.raises(ConfigurationError, match="jump_reserve"):
        MPCConfig(jump_reserve="yes")


class _Set:
    """A calibrated ambiguity set with a change history (as learning.AmbiguitySet)."""

    def __init__(self, history):
        self.residuals = np.random.default_rng(0).normal(0.0, SIGMA, (300, 3))
        self.radius = 0.0
        self.sigma = SIGMA
        self.parameter_confidence = _Ellipsoid(np.diag([0.02, 0.03, 0.01]))
        self.change_history = history


def test_the_controller_reads_the_history_and_keeps_stage_one(unicycle):
    x0 = np.array([0.0, 0.27, 0.0])
    ref = np.column_stack([np.linspace(0.0, 1.5, 11), np.full(11, 0.7)])
    history = _history(3000, [1200, 1600, 2000, 2400, 2800], JUMPS[[0, 1, 0, 1, 2]])
    tau = {}
    for on in (False, True):
        cfg = MPCConfig(horizon=10, beta=0.05, stage_margins="recovery", dv_max=10.0,
                        w_track=1e3, cruise_speed=1.5, jump_reserve=on)
        mpc = DRMPC(unicycle, cfg, edges=[HalfSpace(normal=(0.0, 1.0), offset=0.5)])
        sol = mpc.solve(x0, np.array([0.6, 0.4, 0.0]), reference=ref, ambiguity=_Set(history),
                        d_prev=np.array([8.0, 8.0]))
        tau[on] = sol.tightening
    assert np.array_equal(tau[True][0], tau[False][0])
    assert np.all(tau[True][1:, 0] > tau[False][1:, 0] + 1e-3)
