"""The run budget's risk ledger (drmpc.risk.ledger), against hand computations."""

import math

import numpy as np
import pytest
from scipy.stats import norm

from drmpc import DRMPC, HalfSpace, MPCConfig, Obstacle, SimpleAmbiguity, UnicycleModel
from drmpc.errors import ConfigurationError
from drmpc.risk import RiskContext, RiskInputs, get_rule
from drmpc.risk.ledger import RiskLedger, charge_split, tail_probability
from learning import ParameterConfidence

H, M, SIGMA = 1e-3, 50, 5e-4


def test_allocation_shares_the_rate_among_the_constraints_within_reach():
    ledger = RiskLedger(delta=0.05, instants=10, reach=0.1)
    state = ledger.start()
    assert (state.remaining, state.instants_left) == (0.05, 10)
    # stage 1: two of three constraints within 0.1 m (a gap of 0 and one of 0.05 m); stage 2:
    # none; stage 3: one violated at the linearization point (a negative gap is within reach)
    gaps = np.array([[0.05, 0.5, 0.0], [1.0, 1.0, 1.0], [-0.2, 0.3, 0.3]])
    alloc = ledger.allocate(state, gaps)
    assert alloc.rate == pytest.approx(0.05 / 10)
    assert np.allclose(alloc.beta[0], 0.005 / 2)      # shared by the two within reach
    assert np.allclose(alloc.beta[1], 0.005)          # nothing within reach: the whole rate
    assert np.allclose(alloc.beta[2], 0.005)
    assert alloc.stage1_in_reach == 2
    assert ledger.allocate(state, gaps).rate == alloc.rate    # allocating changes nothing


def test_unspent_risk_is_carried_forward_and_instants_out_of_reach_do_not_count():
    ledger = RiskLedger(delta=0.05, instants=10, reach=0.1)
    near, far = np.zeros((2, 1)), np.ones((2, 1))
    s = ledger.charge(ledger.start(), ledger.allocate(ledger.start(), near), 0.001)
    assert (s.remaining, s.instants_left, s.spent, s.instant) == pytest.approx(
        (0.049, 9, 0.001, 1))
    assert ledger.rate(s) == pytest.approx(0.049 / 9)          # what was not spent raises it
    s2 = ledger.charge(s, ledger.allocate(s, far), 1e-9)       # nothing within reach
    assert s2.instants_left == 9 and s2.remaining == pytest.approx(0.049 - 1e-9)
    # the reserve: the denominator never falls below reserve * instants = 2.5
    s3 = s
    for _ in range(20):
        s3 = ledger.charge(s3, ledger.allocate(s3, near), 0.0)
    assert s3.instants_left == 0
    assert ledger.rate(s3) == pytest.approx(0.049 / 2.5)


def test_charging_the_allocation_decays_the_budget_geometrically_and_never_exhausts_it():
    ledger = RiskLedger(delta=0.01, instants=20, reach=0.1)
    state = ledger.start()
    for _ in range(2000):
        alloc = ledger.allocate(state, np.zeros((3, 2)))     # both constraints always bind
        cost = float(alloc.beta[0].sum())                     # charged what was allocated
        new = ledger.charge(state, alloc, cost)
        # R_{t+1} >= (1 - 1 / (reserve n)) R_t, unless the floor holds the level up
        assert new.remaining >= state.remaining * (1 - 1 / (0.25 * 20)) - 1e-15 or \
            alloc.beta[0, 0] == ledger.floor
        state = new
        if state.exhausted:
            break
    assert state.spent <= ledger.delta + 1e-12


def test_exhaustion_gives_the_floor_everywhere_and_is_recorded():
    ledger = RiskLedger(delta=0.05, instants=10)
    assert ledger.floor == pytest.approx(5e-5)
    start = ledger.start()
    alloc = ledger.allocate(start, np.zeros((2, 2)))
    gone = ledger.charge(start, alloc, 0.06)          # a margin gave way: more than the budget
    assert gone.exhausted and gone.remaining == 0.0 and gone.spent == pytest.approx(0.06)
    assert ledger.overspent(gone) and not ledger.overspent(start)
    after = ledger.allocate(gone, np.zeros((3, 2)))
    assert after.exhausted and np.all(after.beta == ledger.floor)
    assert ledger.rate(gone) == ledger.floor
    # a non-finite charge counts as the stage-1 levels within reach
    again = ledger.charge(start, alloc, math.nan)
    assert again.spent == pytest.approx(alloc.beta[0].sum())
    # the cap: a large budget over few instants never gives a level above it
    big = RiskLedger(delta=0.9, instants=1, cap=0.3)
    assert np.all(big.allocate(big.start(), np.ones((1, 1))).beta <= 0.3)


@pytest.mark.parametrize("kwargs", [{"delta": 0.0}, {"delta": 1.0}, {"delta": math.nan},
                                    {"delta": True}, {"instants": 0}, {"instants": 2.5},
                                    {"floor": 0.2}, {"cap": 1.0}, {"reach": -1.0}])
def test_bad_ledger_settings_are_refused(kwargs):
    args = {"delta": 0.05, "instants": 10} | kwargs
    with pytest.raises(ConfigurationError):
        RiskLedger(**args)
    with pytest.raises(ConfigurationError):
        MPCConfig(run_risk=1.5)
    with pytest.raises(ConfigurationError):
        MPCConfig(run_risk=0.05, run_instants=0)


def test_tail_probabilities_invert_the_tail_factors():
    from drmpc.risk.split import tail_factor

    for tail in ("gaussian", "subgaussian", "chebyshev"):
        for level in (1e-4, 0.01, 0.2):
            assert tail_probability(tail, tail_factor(tail, level)) == pytest.approx(level)
    assert tail_probability("subgaussian", 2.0) == pytest.approx(math.exp(-2.0))
    assert tail_probability("chebyshev", 2.0) == pytest.approx(0.2)
    assert tail_probability("chebyshev", -1.0) == 1.0
    assert tail_probability("gaussian", 0.0) == pytest.approx(0.5)


def test_charge_split_by_hand():
    s, r = 1e-3, 2e-3
    # riding the constraint at level 0.02 with share 0.5: gap = r + z_{0.99} s; charge 0.02
    gap = r + norm.isf(0.01) * s
    assert charge_split([gap], [r], [s], 0.01, "gaussian") == pytest.approx(0.02)
    # no model-error term (the oracle's rule): the tail alone
    assert charge_split([3 * s], [0.0], [s], 0.0, "gaussian") == pytest.approx(norm.sf(3))
    # two constraints: one model event (the larger level), the tails add up
    c = charge_split([gap, 2 * r], [r, r], [s, s], 0.01, "gaussian")
    assert c == pytest.approx(0.01 + 0.01 + norm.sf(2.0))      # excess 2 r - r = 2 s
    # far away a smaller level covers it: candidates 0.01 and 1e-6 with margins 2 r and 4 r
    far = charge_split([1.0], [[r], [2 * r]], [s], [0.01, 1e-6], "gaussian")
    assert far == pytest.approx(1e-6)
    # the margin gave way: the plan at the physical bound is charged more than its level
    assert charge_split([0.0], [r], [s], 0.01, "gaussian") == pytest.approx(0.01 + norm.sf(-2))
    assert charge_split([], [], [], 0.01, "gaussian") == 0.0
    assert math.isnan(charge_split([math.nan], [r], [s], 0.01, "gaussian"))


def _ctx(levels, beta=0.05, pc=None):
    model = UnicycleModel(h=H, steps_per_period=M)
    lin = model.linearize(np.array([0.0, 0.0, 0.3]), np.tile([8.0, 7.0], (3, 1)),
                          np.array([0.6, 0.4, 0.0]))
    normals = np.array([[[0.0, 1.0], [1.0, 0.0]]] * 3)
    return RiskContext(lin=lin, normals=normals, cfg=MPCConfig(horizon=3, beta=beta),
                       steps_per_period=M, position_components=(0, 1), beta_levels=levels,
                       inputs=RiskInputs(residuals=None, eps_hat=0.0, sigma=SIGMA,
                                         parameter_confidence=pc))


def _pc():
    basis = np.vstack([-np.ones((1, 2)), np.eye(2)])
    return ParameterConfidence(alpha=np.array([0.6, 0.4, 0.0]), basis=basis,
                               shape=np.diag([4e4, 9e4]), radius=0.3, delta=0.05, T=300,
                               sigma=5e-4)


@pytest.mark.parametrize("name", ["split", "subgaussian", "gelbrich", "noise-quantile"])
def test_per_constraint_levels_equal_one_scalar_rule_per_level(name):
    rule = get_rule(name)
    levels = np.array([[0.01, 0.2], [0.05, 0.05], [0.001, 0.3]])
    tau = rule.tightening(_ctx(levels, pc=_pc())).tau
    for value in np.unique(levels):
        mask = levels == value
        scalar = rule.tightening(_ctx(None, beta=float(value), pc=_pc())).tau
        assert np.allclose(tau[mask], scalar[mask], rtol=1e-12), (name, value)
    # a (K,) array is the same at every stage
    assert np.allclose(rule.tightening(_ctx(np.array([0.01, 0.2]), pc=_pc())).tau,
                       rule.tightening(_ctx(np.tile([0.01, 0.2], (3, 1)), pc=_pc())).tau)
    with pytest.raises(ConfigurationError):
        _ctx(np.array([0.01, 0.2, 0.3]))
    with pytest.raises(ConfigurationError):
        _ctx(np.array([0.0, 0.2]))


@pytest.mark.parametrize("name", ["paper", "exact-w1"])
def test_atom_rules_take_per_constraint_levels(name):
    rng = np.random.default_rng(4)
    res = 5e-4 * rng.standard_normal((300, 3))
    levels = np.array([[0.01, 0.2], [0.05, 0.05], [0.001, 0.3]])

    def ctx(lv, beta=0.05):
        c = _ctx(lv, beta)
        inputs = RiskInputs(residuals=res, eps_hat=1e-5, sigma=SIGMA)
        return RiskContext(lin=c.lin, normals=c.normals, inputs=inputs, cfg=c.cfg,
                           steps_per_period=M, position_components=(0, 1), beta_levels=lv)

    tau = get_rule(name).tightening(ctx(levels)).tau
    for value in np.unique(levels):
        mask = levels == value
        assert np.allclose(tau[mask], get_rule(name).tightening(ctx(None, value)).tau[mask])


def test_the_dr_mpc_spends_its_run_budget_through_the_ledger():
    model = UnicycleModel(h=H, steps_per_period=M)
    cfg = MPCConfig(horizon=5, run_risk=0.05, run_instants=10)
    amb = SimpleAmbiguity(5e-4 * np.random.default_rng(2).standard_normal((300, 3)), 1e-4,
                          sigma=SIGMA, parameter_confidence=_pc())
    ctrl = DRMPC(model, cfg, [Obstacle((1.5, 0.9), 0.3)], [HalfSpace((0, 1), 0.45)])
    x, d = np.array([0.0, 0.0, 0.0]), np.array([6.0, 6.0])
    ref = np.array([3.0, 0.5])                               # beyond the edge: it binds
    sol = ctrl.solve(x, np.array([0.6, 0.4, 0.0]), amb, ref, d)
    led = sol.ledger
    assert led is not None and led["rate"] == pytest.approx(0.05 / 10)
    # the same margins as the per-step rule at the ledger's levels
    per_step = DRMPC(model, MPCConfig(horizon=5, beta=led["beta_max"]),
                     [Obstacle((1.5, 0.9), 0.3)], [HalfSpace((0, 1), 0.45)])
    ref_sol = per_step.solve(x, np.array([0.6, 0.4, 0.0]), amb, ref, d)
    if led["beta_min"] == led["beta_max"]:
        assert np.allclose(sol.tightening[0], ref_sol.tightening[0])
    assert led["remaining"] == pytest.approx(0.05 - led["charge"])
    assert 0.0 <= led["charge"] <= 1.0
    for _ in range(4):
        sol = ctrl.solve(sol.plan_x[1], np.array([0.6, 0.4, 0.0]), amb, ref, sol.d)
    assert ctrl.ledger_state.instant == 5
    assert ctrl.ledger_state.spent == pytest.approx(sol.ledger["spent"])
    ctrl.reset()
    assert ctrl.ledger_state == ctrl.ledger.start()
    # per-step mode: no ledger
    assert per_step.ledger is None and ref_sol.ledger is None
