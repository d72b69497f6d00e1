import dataclasses

import cvxpy as cp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drmpc import (
    DRMPC,
    Goal,
    HalfSpace,
    MPCConfig,
    MPCSolution,
    NominalMPC,
    Obstacle,
    SampleAverageMPC,
    SimpleAmbiguity,
    WarmStart,
)
from drmpc.backend import StepData, Tightening
from drmpc.backends import ClarabelQP, CvxpyLTVProblem
from drmpc.cost import MPCCost
from drmpc.errors import ConfigurationError, ShapeError
from drmpc.reference import reference_headings, reference_positions
from drmpc.risk import RiskContext, closed_form_tightening, get_rule, read_risk_inputs

X0 = np.array([0.0, 0.0, 0.05])
D0 = np.array([8.0, 8.0])
GOAL = np.array([3.0, 0.0])
ALPHA = np.array([0.6, 0.4, 0.0])


def _same_plan(s1: MPCSolution, s2: MPCSolution, atol=1e-6):
    assert s1.status == s2.status
    assert np.allclose(s1.plan_d, s2.plan_d, atol=atol)
    assert np.allclose(s1.plan_x, s2.plan_x, atol=atol)
    assert s1.cost == pytest.approx(s2.cost, rel=1e-6, abs=1e-6)


def test_solution_reports_every_contract_field(model, small_cfg, obstacles, edges, ambiguity):
    sol = DRMPC(model, small_cfg, obstacles, edges).solve(X0, ALPHA, ambiguity, GOAL, D0)
    N, K = small_cfg.horizon, len(obstacles) + len(edges)
    assert sol.status in ("optimal", "optimal_inaccurate", "soft")
    assert sol.d.shape == (2,) and sol.plan_x.shape == (N + 1, 3) and sol.plan_d.shape == (N, 2)
    assert sol.tightening.shape == (N, K)
    assert sol.stage1_normals.shape == (K, 2) and sol.stage1_offsets.shape == (K,)
    assert sol.iterations > 0 and sol.solve_time >= 0 and sol.wall_time >= sol.solve_time
    assert np.isfinite(sol.cost) and sol.fallback is None
    assert np.allclose(sol.plan_x[0], X0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        sol.status = "x"


def test_zero_radius_equals_sample_average_mpc(ambiguity_factory, model, small_cfg, obstacles,
                                               edges):
    amb = ambiguity_factory(seed=1, scale=2e-3, radius=2e-4)
    amb0 = SimpleAmbiguity(residuals=amb.residuals, radius=0.0)
    paper = dataclasses.replace(small_cfg, risk="paper")
    s_dr = DRMPC(model, paper, obstacles, edges).solve(X0, ALPHA, amb0, GOAL, D0)
    s_sa = SampleAverageMPC(model, small_cfg, obstacles, edges).solve(X0, ALPHA, amb, GOAL, D0)
    assert np.array_equal(s_dr.tightening, s_sa.tightening)
    _same_plan(s_dr, s_sa, atol=1e-9)


def test_single_zero_atom_with_zero_radius_equals_nominal_mpc(model, small_cfg, obstacles,
                                                               edges):
    amb = SimpleAmbiguity(residuals=np.zeros((1, 3)), radius=0.0)
    s_dr = DRMPC(model, small_cfg, obstacles, edges).solve(X0, ALPHA, amb, GOAL, D0)
    s_nom = NominalMPC(model, small_cfg, obstacles, edges).solve(X0, ALPHA, None, GOAL, D0)
    assert not s_dr.tightening.any()
    _same_plan(s_dr, s_nom, atol=1e-9)


def test_positive_radius_tightens_every_constraint_by_eps_over_beta(ambiguity_factory, model,
                                                                   small_cfg, obstacles, edges):
    amb = ambiguity_factory(seed=2, radius=1e-4)
    paper = dataclasses.replace(small_cfg, risk="paper")
    sol = DRMPC(model, paper, obstacles, edges).solve(X0, ALPHA, amb, GOAL, D0)
    sa_tau = SampleAverageMPC(model, small_cfg, obstacles, edges).solve(
        X0, ALPHA, amb, GOAL, D0).tightening
    # by hand: eps_1 = 50 steps * 1e-4 m, kept constant over the horizon (the default), unit
    # normals, beta = 0.1: every margin grows by 5e-3 / 0.1 = 0.05 m
    assert np.allclose(sol.tightening - sa_tau, 0.05, rtol=0, atol=1e-12)


def test_stage1_constraints_are_the_tightened_tangent_half_spaces(model, small_cfg, obstacles,
                                                                  edges, ambiguity):
    ctrl = DRMPC(model, small_cfg, obstacles, edges)
    sol = ctrl.solve(X0, ALPHA, ambiguity, GOAL, D0)
    # the first call linearizes around D0 held: stage 1 is the period map from X0 under D0
    q = model.period_map(X0, D0, ALPHA)[:2]
    expected = []
    for o in obstacles:  # tangent to the inflated disk at its point nearest q
        c = np.array(o.center)
        a = (c - q) / np.linalg.norm(c - q)
        expected.append((a, a @ c - o.radius - small_cfg.body_radius))
    for e in edges:
        expected.append((np.array(e.normal), e.offset - small_cfg.body_radius))
    normals = np.array([a for a, _ in expected])
    offsets = np.array([b for _, b in expected])
    assert np.allclose(sol.stage1_normals, normals, atol=1e-12)
    assert np.allclose(sol.stage1_offsets + sol.tightening[0], offsets, atol=1e-12)
    assert np.all(sol.tightening[0] > 0)  # imposed on the planned centre: tightened
    # the planned stage-1 position satisfies them (no slack needed here)
    assert sol.max_slack <= 1e-6
    assert np.all(sol.stage1_normals @ sol.plan_x[1, :2] <= sol.stage1_offsets + 1e-6)


@pytest.mark.parametrize("cls", [NominalMPC, SampleAverageMPC, DRMPC])
def test_direct_clarabel_path_gives_the_cvxpy_solution(model, small_cfg, obstacles, edges,
                                                       ambiguity, cls):
    assert small_cfg.backend == "clarabel"  # the default
    c_cp = cls(model, dataclasses.replace(small_cfg, backend="cvxpy"), obstacles, edges)
    c_cl = cls(model, small_cfg, obstacles, edges)
    x, d = X0, D0
    for _ in range(4):  # several re-solves with changing data
        s1 = c_cp.solve(x, ALPHA, ambiguity, GOAL, d)
        s2 = c_cl.solve(x, ALPHA, ambiguity, GOAL, d)
        _same_plan(s1, s2, atol=1e-5)
        d = s1.d
        x = model.period_map(x, d, ALPHA) + np.array([2e-3, -1e-3, 1e-3])


def test_conic_reformulation_gives_the_closed_form_solution(ambiguity_factory, model, obstacles,
                                                            edges):
    cfg = MPCConfig(horizon=5, beta=0.1, backend="cvxpy", risk="paper")
    amb = ambiguity_factory(seed=3, T=70, scale=1e-3, radius=2e-4)
    s_cf = DRMPC(model, cfg, obstacles, edges).solve(X0, ALPHA, amb, GOAL, D0)
    s_co = DRMPC(model, cfg, obstacles, edges, reformulation="conic").solve(
        X0, ALPHA, amb, GOAL, D0)
    assert s_co.status in ("optimal", "soft", "optimal_inaccurate")
    assert np.allclose(s_cf.plan_d, s_co.plan_d, atol=1e-4)
    assert s_cf.cost == pytest.approx(s_co.cost, rel=1e-5)


def test_re_solve_after_parameter_update_equals_a_fresh_build(ambiguity_factory, model, small_cfg,
                                                              obstacles, edges, ambiguity):
    warm = DRMPC(model, small_cfg, obstacles, edges)
    warm.solve(X0, ALPHA, ambiguity, GOAL, D0)
    x1 = np.array([0.3, 0.05, 0.1])
    amb2 = ambiguity_factory(seed=7)
    warm.reset()
    s_warm = warm.solve(x1, ALPHA, amb2, GOAL, D0)
    s_fresh = DRMPC(model, small_cfg, obstacles, edges).solve(x1, ALPHA, amb2, GOAL, D0)
    _same_plan(s_warm, s_fresh, atol=1e-6)


def _first_step_data(ctrl, x0, amb, goal, d_prev):
    """The data of a controller's first solve, rebuilt from public functions.

    The first call linearizes around ``d_prev`` held; the geometry comes from the public
    ``constraint_geometry`` and the margins from the controller's risk construction
    (``drmpc.risk.get_rule(cfg.risk)``; for the paper's, ``stage_ambiguity`` and
    ``closed_form_tightening``).
    """
    cfg, model = ctrl.cfg, ctrl.model
    lin = model.linearize(x0, np.tile(d_prev, (cfg.horizon, 1)), ALPHA)
    normals, offsets = ctrl.constraint_geometry(lin.x_nom[1:, :2])
    if cfg.risk == "paper":
        sa = ctrl.stage_ambiguity(lin, amb)
        tau = closed_form_tightening(normals, sa.atoms, sa.eps, cfg.beta)
    else:
        ctx = RiskContext(lin=lin, normals=normals, inputs=read_risk_inputs(amb, 3), cfg=cfg,
                          steps_per_period=model.steps_per_period, position_components=(0, 1))
        tau = get_rule(cfg.risk).tightening(ctx).tau
    ref = reference_positions(goal, x0[:2], cfg.horizon, model.dt, cfg.cruise_speed)
    return StepData(x0=x0, alpha=ALPHA, lin=lin, reference=ref,
                    heading=reference_headings(ref, x0[:2], x0[2]), d_prev=d_prev,
                    normals=normals, offsets=offsets, tightening=Tightening(tau=tau))


def _cost(ctrl):
    return MPCCost(ctrl.cfg, ctrl.layout, (0, 1), 2, trust=True)


def _hard_problem(ctrl, data, level="tightened"):
    """The same problem with slacks forced to zero, and the constraints made hard.

    ``level="tightened"``: both slack levels zero (the tightened problem). ``"physical"``:
    only the physical slacks zero, the tightened constraints soft with their penalty (the
    problem the second level of the exact penalty must reproduce).
    """
    backend = CvxpyLTVProblem(ctrl.cfg, _cost(ctrl))
    backend.solve(data)  # sets every parameter
    fixed = [backend.slack_physical == 0]
    if level == "tightened":
        fixed.append(backend.slack == 0)
    hard = cp.Problem(backend.problem.objective, backend.problem.constraints + fixed)
    hard.solve(solver=cp.CLARABEL)
    return hard, backend.state_constraints


@pytest.mark.parametrize("risk", ["split", "paper"])
@pytest.mark.parametrize("scale", [1e-3, 3e-3])
def test_slacks_are_zero_whenever_the_hard_problem_is_feasible(ambiguity_factory, model, obstacles,
                                                               edges, scale, risk):
    cfg = MPCConfig(horizon=8, beta=0.1, risk=risk)
    amb = ambiguity_factory(seed=4, scale=scale, radius=1e-4)
    ctrl = DRMPC(model, cfg, obstacles, edges)
    data = _first_step_data(ctrl, X0, amb, GOAL, D0)
    hard, state_cons = _hard_problem(ctrl, data)
    assert hard.status == cp.OPTIMAL  # the hard problem is feasible in these cases
    # the premise of the exact-penalty theorem: the penalty weight exceeds the largest
    # multiplier of the hard state constraints
    duals = np.concatenate([np.atleast_1d(c.dual_value) for c in state_cons])
    # (measured, paper: ~1e-10 at scale 1e-3, nothing active; 12.6 at scale 3e-3, against 1e4)
    assert duals.max() < cfg.slack_penalty
    sol = ctrl.solve(X0, ALPHA, amb, GOAL, D0)
    assert np.array_equal(sol.tightening, data.tau)  # the rebuilt data are the controller's
    assert sol.status == "optimal" and sol.max_slack <= 1e-7
    assert sol.constraint_level == sol.stage1_level == "tightened"
    assert sol.slack_physical.max() <= 1e-7
    assert sol.cost == pytest.approx(hard.value, rel=1e-6)
    # and the direct Clarabel backend gives the same optimum on the same data, from its
    # one-level problem alone (no margin gives way) and from the two-level one
    direct = ClarabelQP(cfg, _cost(ctrl))
    raw = direct.solve(data)
    assert direct.last_levels_solved == 1
    assert raw.cost == pytest.approx(hard.value, rel=1e-6)
    assert direct.two.solve(data).cost == pytest.approx(hard.value, rel=1e-6)


@pytest.mark.parametrize("backend", ["clarabel", "cvxpy"])
def test_the_margin_gives_way_before_the_physical_constraint(model, backend):
    """Second level of the exact penalty: a margin too large to fit, a physical bound that fits.

    The robot rides beyond a road edge (reference at y = 0.6 above the edge y <= 0.5) with a
    margin of 0.8 m, more than the whole road: the tightened problem is infeasible, the
    problem with hard physical constraints (tightened ones soft) is feasible, and its
    multipliers are below ``physical_penalty``. The controller must then return that
    problem's solution: physical slacks zero, level "physical".
    """
    cfg = MPCConfig(horizon=6, beta=0.1, backend=backend)
    edges = [HalfSpace((0, 1), 0.5), HalfSpace((0, -1), 0.5)]
    ctrl = NominalMPC(model, cfg, [], edges)
    path = np.column_stack([np.linspace(0, 0.6, 7), np.full(7, 0.6)])
    d0 = np.array([6.0, 6.0])
    lin = model.linearize(X0, np.tile(d0, (6, 1)), ALPHA)
    normals, offsets = ctrl.constraint_geometry(lin.x_nom[1:, :2])
    tau = np.zeros(normals.shape[:2])
    tau[:, 0] = 0.8  # the upper edge: y <= 0.3 - 0.8 = -0.5 on the centre, below the lower edge
    data = StepData(x0=X0, alpha=ALPHA, lin=lin, reference=path[1:],
                    heading=reference_headings(path[1:], X0[:2], X0[2]), d_prev=d0,
                    normals=normals, offsets=offsets, tightening=Tightening(tau=tau))
    tight, _ = _hard_problem(ctrl, data, "tightened")
    assert tight.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE)
    phys, phys_cons = _hard_problem(ctrl, data, "physical")
    assert phys.status == cp.OPTIMAL
    # the premise of the second level: the multipliers of the stage constraints with the
    # physical slacks fixed at zero (s^t at its cap tau: P1 plus the cap's multiplier)
    duals = np.concatenate([np.atleast_1d(c.dual_value) for c in phys_cons])
    assert cfg.slack_penalty < duals.max() < cfg.physical_penalty
    raw = ctrl._backend.solve(data)
    assert raw.ok and 1e-3 < raw.slack.max() <= 0.8 + 1e-7   # the margin gave way, capped
    assert raw.slack_physical.max() <= 1e-7
    assert raw.cost == pytest.approx(phys.value, rel=1e-6)
    # the physical bound holds along the whole plan: y <= 0.3 (edge 0.5 minus the body)
    assert np.all(raw.X[1:, 1] <= 0.3 + 1e-6)
    if backend == "clarabel":   # the one-level first solve gave way: the two-level answer
        assert ctrl._backend.last_levels_solved == 2
        two = ctrl._backend.two.solve(data)
        assert np.allclose(two.D, raw.D, atol=1e-9) and two.cost == pytest.approx(raw.cost)


def test_infeasible_hard_problem_is_reported_as_soft_not_raised(model):
    # an obstacle right in front of the robot at speed: the rate limits forbid stopping
    cfg = MPCConfig(horizon=6, beta=0.1, dv_max=0.5)
    obs = [Obstacle(center=(0.9, 0.0), radius=0.4)]
    edges = [HalfSpace((0, 1), 0.3), HalfSpace((0, -1), 0.3)]
    ctrl = DRMPC(model, cfg, obs, edges)
    d_fast = np.array([15.0, 15.0])
    hard, _ = _hard_problem(ctrl, _first_step_data(ctrl, X0, None, GOAL, d_fast))
    assert hard.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE)
    sol = ctrl.solve(X0, ALPHA, None, GOAL, d_fast)
    assert sol.status == "soft" and sol.max_slack > 1e-3 and sol.fallback is None


def _admissible(plan_d, d_prev, cfg, tol=1e-9):
    steps = np.diff(np.vstack([d_prev, plan_d]), axis=0)
    return bool(np.all(plan_d <= cfg.v_max + tol) and np.all(plan_d >= cfg.v_min - tol)
                and np.all(np.abs(steps) <= cfg.dv_max + tol))


@pytest.mark.parametrize("backend", ["cvxpy", "clarabel"])
def test_solver_failure_brakes_then_follows_the_shifted_plan_then_brakes(model, obstacles,
                                                                          edges, ambiguity,
                                                                          backend):
    # an iteration limit of 1 makes every solve fail
    cfg = MPCConfig(horizon=6, backend=backend, max_iter=1)
    bad = DRMPC(model, cfg, obstacles, edges)
    sols, d = [], D0
    for _ in range(8):
        sols.append(bad.solve(X0, ALPHA, ambiguity, GOAL, d))
        assert _admissible(sols[-1].plan_d, d, cfg)
        d = sols[-1].d
    statuses = [s.status for s in sols]
    # no previous plan: brake; then the brake plan is followed for N - 1 periods; then brake
    assert statuses == ["fallback_brake"] + ["fallback_shift"] * 5 + ["fallback_brake"] * 2
    assert all("solver returned" in s.message and s.solver_status for s in sols)
    assert np.allclose(sols[0].d, D0 - cfg.dv_max)  # braking at the rate limit: 8 -> 4
    for prev, cur in zip(sols[:5], sols[1:6], strict=True):
        assert np.allclose(cur.plan_d[:-1], prev.plan_d[1:])  # the shifted plan


@pytest.mark.parametrize("backend", ["cvxpy", "clarabel"])
def test_every_fallback_plan_respects_the_bounds_and_the_rate_limit_from_d_prev(model,
                                                                                 ambiguity,
                                                                                 backend):
    # issue 9: the shifted plan ignored d_prev and could jump 24.5 rad/s against dv_max = 4
    cfg = MPCConfig(horizon=6, backend=backend, v_max=20.0, v_min=-5.0, dv_max=4.0)
    ctrl = DRMPC(model, cfg, [Obstacle((1.5, 0.6), 0.3)])
    first = ctrl.solve(X0, ALPHA, ambiguity, GOAL, np.array([16.0, 16.0]))
    assert first.solved and np.all(first.plan_d[1] > 8.0)
    nan_set = SimpleAmbiguity(ambiguity.residuals, float("nan"))  # no solve: fallback
    for d_prev in (np.array([-5.0, -5.0]), np.array([20.0, -5.0]), np.array([-30.0, 50.0])):
        sol = ctrl.solve(X0, ALPHA, nan_set, GOAL, d_prev)
        assert sol.status == "fallback_shift"
        clipped = np.clip(d_prev, cfg.v_min, cfg.v_max)
        assert _admissible(sol.plan_d, clipped, cfg)
        # it follows the previous plan as closely as the limits allow
        lo, hi = np.maximum(clipped - 4.0, cfg.v_min), np.minimum(clipped + 4.0, cfg.v_max)
        assert np.allclose(sol.plan_d[0], np.clip(first.plan_d[1], lo, hi))
    # braking towards zero respects a lower bound above zero
    cfg_pos = MPCConfig(horizon=6, backend=backend, v_min=2.0, max_iter=1)
    sol = DRMPC(model, cfg_pos).solve(X0, ALPHA, None, GOAL, np.array([15.0, 3.0]))
    assert sol.status == "fallback_brake" and _admissible(sol.plan_d, [15.0, 3.0], cfg_pos)
    assert np.allclose(sol.plan_d[-1], [2.0, 2.0])


def test_inputs_respect_speed_bounds_and_rate_limits(model, small_cfg, obstacles, edges,
                                                     ambiguity):
    sol = DRMPC(model, small_cfg, obstacles, edges).solve(X0, ALPHA, ambiguity, GOAL, D0)
    tol = 1e-6
    assert np.all(sol.plan_d <= small_cfg.v_max + tol)
    assert np.all(sol.plan_d >= small_cfg.v_min - tol)
    steps = np.diff(np.vstack([D0, sol.plan_d]), axis=0)
    assert np.all(np.abs(steps) <= small_cfg.dv_max + tol)


def test_fixed_alpha_nominal_ignores_the_learned_weights(model, small_cfg, obstacles, edges):
    fixed = NominalMPC(model, small_cfg, obstacles, edges, fixed_alpha=(1.0, 0.0, 0.0))
    s1 = fixed.solve(X0, ALPHA, None, GOAL, D0)
    s2 = NominalMPC(model, small_cfg, obstacles, edges).solve(X0, (1.0, 0, 0), None, GOAL, D0)
    _same_plan(s1, s2, atol=1e-9)


def test_reference_may_be_a_goal_object_a_point_or_a_path(model, small_cfg):
    ctrl = NominalMPC(model, small_cfg)
    s_goal = ctrl.solve(X0, ALPHA, None, Goal(position=(3.0, 0.0)), D0)
    ctrl.reset()
    s_point = ctrl.solve(X0, ALPHA, None, GOAL, D0)
    _same_plan(s_goal, s_point, atol=1e-9)
    ctrl.reset()
    path = np.column_stack([np.linspace(0, 1, small_cfg.horizon + 1),
                            np.zeros(small_cfg.horizon + 1)])
    assert ctrl.solve(X0, ALPHA, None, path, D0).solved


def test_bad_user_input_raises_library_errors(model, small_cfg):
    ctrl = NominalMPC(model, small_cfg)
    with pytest.raises(ShapeError):
        ctrl.solve(np.zeros(2), ALPHA, None, GOAL, D0)
    with pytest.raises(ShapeError):
        ctrl.solve(X0, ALPHA, None, np.zeros((3, 3)), D0)
    with pytest.raises(ConfigurationError):
        MPCConfig(beta=1.5)
    with pytest.raises(ConfigurationError):
        DRMPC(model, dataclasses.replace(small_cfg, backend="clarabel"), reformulation="conic")


def test_closed_loop_reaches_the_goal_without_collision(model, ambiguity):
    cfg = MPCConfig(horizon=15, beta=0.05, backend="clarabel")
    obs = [Obstacle(center=(1.5, 0.3), radius=0.3)]  # intrudes 0.2 m into the straight line
    edges = [HalfSpace((0, 1), 2.0), HalfSpace((0, -1), 2.0)]
    ctrl = DRMPC(model, cfg, obs, edges)
    rng = np.random.default_rng(0)
    x, d = np.zeros(3), np.zeros(2)
    clearance = []
    for _ in range(120):
        if np.linalg.norm(x[:2] - np.array([3.0, 0.0])) < 0.05:
            break
        sol = ctrl.solve(x, ALPHA, ambiguity, np.array([3.0, 0.0]), d)
        d = sol.d
        x = model.period_map(x, d, ALPHA) + 1e-3 * rng.standard_normal(3)
        clearance.append(np.linalg.norm(x[:2] - obs[0].center) - obs[0].radius
                         - cfg.body_radius)
    assert min(clearance) > 0.0
    assert np.linalg.norm(x[:2] - np.array([3.0, 0.0])) < 0.05
    assert abs(x[2]) < 0.5  # it arrives driving forwards, not after a U-turn


def test_heading_reference_points_along_the_path_within_pi_of_the_robot():
    # segments: 1 m along +x, 1 m along +y, then 1 mm (too short: inherits the previous one)
    ref = np.array([[1.0, 0.0], [1.0, 1.0], [1.0, 1.001]])
    th = reference_headings(ref, np.zeros(2), 2 * np.pi)
    assert np.allclose(th, [2 * np.pi, 2 * np.pi + np.pi / 2, 2 * np.pi + np.pi / 2])


# ---------------------------------------------------------------- property tests (hypothesis)

_PROP = {}


def _prop_controllers(model):
    if not _PROP:
        cfg = MPCConfig(horizon=6, beta=0.1, backend="clarabel", risk="paper")
        obs = [Obstacle(center=(0.9, 0.2), radius=0.3), Obstacle(center=(1.4, -0.4), radius=0.2)]
        edges = [HalfSpace((0, 1), 1.0), HalfSpace((0, -1), 1.0)]
        _PROP.update(dr=DRMPC(model, cfg, obs, edges), sa=SampleAverageMPC(model, cfg, obs, edges),
                     nom=NominalMPC(model, cfg, obs, edges))
    for c in _PROP.values():
        c.reset()
    return _PROP


_state = st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-0.5, 0.5))
_speeds = st.tuples(st.floats(0.0, 12.0), st.floats(0.0, 12.0))


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000), _state, _speeds, st.floats(1e-4, 5e-3))
def test_property_zero_radius_dr_equals_sample_average(model, seed, x0, d0, scale):
    c = _prop_controllers(model)
    rng = np.random.default_rng(seed)
    atoms = scale * rng.standard_normal((80, 3))
    amb0 = SimpleAmbiguity(residuals=atoms, radius=0.0)
    amb1 = SimpleAmbiguity(residuals=atoms, radius=1e-3)
    s_dr = c["dr"].solve(np.array(x0), ALPHA, amb0, GOAL, np.array(d0))
    s_sa = c["sa"].solve(np.array(x0), ALPHA, amb1, GOAL, np.array(d0))
    assert np.array_equal(s_dr.tightening, s_sa.tightening)
    assert s_dr.status == s_sa.status
    assert np.allclose(s_dr.plan_d, s_sa.plan_d, atol=1e-9)


@settings(max_examples=15, deadline=None)
@given(_state, _speeds)
def test_property_single_zero_atom_dr_equals_nominal(model, x0, d0):
    c = _prop_controllers(model)
    amb = SimpleAmbiguity(residuals=np.zeros((1, 3)), radius=0.0)
    s_dr = c["dr"].solve(np.array(x0), ALPHA, amb, GOAL, np.array(d0))
    s_nom = c["nom"].solve(np.array(x0), ALPHA, None, GOAL, np.array(d0))
    assert not s_dr.tightening.any()
    assert np.allclose(s_dr.plan_d, s_nom.plan_d, atol=1e-9)


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.0, 2e-4), st.floats(0.0, 2e-4))
def test_property_tightening_is_non_decreasing_in_the_radius(model, seed, r1, r2):
    c = _prop_controllers(model)
    rng = np.random.default_rng(seed)
    atoms = 1e-3 * rng.standard_normal((80, 3))
    lo, hi = sorted((r1, r2))
    t_lo = c["dr"].solve(X0, ALPHA, SimpleAmbiguity(atoms, lo), GOAL, D0).tightening
    c["dr"].reset()
    t_hi = c["dr"].solve(X0, ALPHA, SimpleAmbiguity(atoms, hi), GOAL, D0).tightening
    assert np.all(t_hi >= t_lo - 1e-12)


@pytest.mark.parametrize("backend", ["cvxpy", "clarabel"])
def test_non_finite_ambiguity_falls_back_instead_of_raising(model, small_cfg, obstacles, edges,
                                                            backend):
    ctrl = DRMPC(model, dataclasses.replace(small_cfg, backend=backend), obstacles, edges)
    for amb in (SimpleAmbiguity(np.zeros((5, 3)), float("inf")),
                SimpleAmbiguity(np.full((5, 3), np.nan), 1e-4)):
        ctrl.reset()
        sol = ctrl.solve(X0, ALPHA, amb, GOAL, D0)
        assert sol.status == "fallback_brake" and "non-finite" in sol.message
        assert sol.solver_status == ""  # no solver ran: no solver status


@pytest.mark.parametrize("backend", ["cvxpy", "clarabel"])
def test_nan_radius_falls_back_to_the_shifted_plan_and_says_why(model, small_cfg, obstacles,
                                                                edges, ambiguity, backend):
    ctrl = DRMPC(model, dataclasses.replace(small_cfg, backend=backend), obstacles, edges)
    first = ctrl.solve(X0, ALPHA, ambiguity, GOAL, D0)
    assert first.solved
    bad = SimpleAmbiguity(ambiguity.residuals, float("nan"))
    sol = ctrl.solve(X0, ALPHA, bad, GOAL, first.d)
    assert sol.status == "fallback_shift" and np.allclose(sol.d, first.plan_d[1])
    assert sol.message.startswith("solver not called") and "tightening" in sol.message
    assert np.isnan(sol.cost) and np.isnan(sol.max_slack)


@pytest.mark.parametrize("cls", [NominalMPC, DRMPC])
def test_weights_that_overflow_the_model_fall_back_without_calling_the_solver(model, small_cfg,
                                                                              obstacles, edges,
                                                                              ambiguity, cls):
    ctrl = cls(model, small_cfg, obstacles, edges)
    sol = ctrl.solve(X0, np.array([1e300, 0.4, 0.0]), ambiguity, GOAL, D0)
    assert sol.status == "fallback_brake" and "linearization" in sol.message
    assert sol.iterations == -1 and np.all(np.isfinite(sol.d))
    assert np.allclose(sol.d, D0 - small_cfg.dv_max)  # braking at the rate limit: 8 -> 4
    # the next, sane call solves normally
    assert ctrl.solve(X0, ALPHA, ambiguity, GOAL, sol.d).solved


def test_nonlinear_mpc_falls_back_on_weights_that_overflow_the_model(model, small_cfg):
    from drmpc import NonlinearMPC

    ctrl = NonlinearMPC(model, small_cfg, [Obstacle((1.0, 0.5), 0.2)])
    sol = ctrl.solve(X0, np.array([1e300, 0.4, 0.0]), None, GOAL, D0)
    assert sol.status == "fallback_brake" and "linearization" in sol.message


@pytest.mark.parametrize("backend", ["cvxpy", "clarabel"])
def test_one_nan_atom_among_many_still_falls_back(model, small_cfg, obstacles, edges, ambiguity,
                                                  backend):
    atoms = np.array(ambiguity.residuals)
    atoms[17, 1] = np.nan
    ctrl = DRMPC(model, dataclasses.replace(small_cfg, backend=backend), obstacles, edges)
    sol = ctrl.solve(X0, ALPHA, SimpleAmbiguity(atoms, 1e-4), GOAL, D0)
    assert sol.status == "fallback_brake" and "tightening" in sol.message


def test_convex_controllers_linearize_around_the_warm_start_inputs(model, small_cfg):
    # with a dominant trust-region weight the plan stays at the linearization inputs, so it
    # reveals them: the warm start's inputs, not d_prev held
    cfg = dataclasses.replace(small_cfg, w_trust=1e4)
    inputs = np.column_stack([np.linspace(9.0, 12.0, cfg.horizon),
                              np.linspace(7.0, 10.0, cfg.horizon)])
    sol = NominalMPC(model, cfg).solve(X0, ALPHA, None, GOAL, D0,
                                       warm_start=WarmStart(inputs=inputs))
    assert np.allclose(sol.plan_d, inputs, atol=1e-2)
    cold = NominalMPC(model, cfg).solve(X0, ALPHA, None, GOAL, D0)
    assert np.allclose(cold.plan_d, D0, atol=1e-2)
