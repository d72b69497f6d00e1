import numpy as np
import pytest

from drmpc import HalfSpace, MPCConfig, NonlinearMPC, Obstacle, WarmStart
from drmpc.backend import StepData, Tightening
from drmpc.backends import IpoptNLP
from drmpc.cost import MPCCost
from drmpc.reference import reference_headings, reference_positions

ALPHA = np.array([0.6, 0.4, 0.0])
OBS = [Obstacle(center=(0.9, 0.1), radius=0.3)]
EDGES = [HalfSpace((0, 1), 1.5), HalfSpace((0, -1), 1.5)]
GOAL = np.array([2.5, 0.0])
D0 = np.array([8.0, 8.0])


def test_nonlinear_mpc_plans_outside_the_exact_obstacle_disk(model):
    cfg = MPCConfig(horizon=12)
    ctrl = NonlinearMPC(model, cfg, OBS, EDGES)
    sol = ctrl.solve(np.zeros(3), ALPHA, None, GOAL, D0)
    assert sol.status == "optimal" and sol.max_slack < 1e-6
    dist = np.linalg.norm(sol.plan_x[1:, :2] - np.array(OBS[0].center), axis=1)
    assert np.all(dist >= 0.3 + cfg.body_radius - 1e-6)
    assert dist.min() < 0.3 + cfg.body_radius + 1e-3  # the disk is active: not conservative
    # the plan is a trajectory of the model (multiple shooting constraints satisfied)
    assert np.allclose(model.rollout(np.zeros(3), sol.plan_d, ALPHA), sol.plan_x, atol=1e-6)
    assert sol.iterations > 0 and sol.solve_time > 0 and not sol.tightening.any()
    # the stage-1 half-space reported is tangent to the disk at the planned stage-1 position
    c, q = np.array(OBS[0].center), sol.plan_x[1, :2]
    a = (c - q) / np.linalg.norm(c - q)
    assert np.allclose(sol.stage1_normals[0], a)
    assert sol.stage1_offsets[0] == pytest.approx(a @ c - 0.3 - cfg.body_radius)


def _first_data(model, cfg, alpha):
    x0 = np.zeros(3)
    lin = model.linearize(x0, np.tile(D0, (cfg.horizon, 1)), alpha)
    ref = reference_positions(GOAL, x0[:2], cfg.horizon, model.dt, cfg.cruise_speed)
    K = len(OBS) + len(EDGES)
    zeros = np.zeros((cfg.horizon, K))
    return StepData(x0=x0, alpha=alpha, lin=lin, reference=ref,
                    heading=reference_headings(ref, x0[:2], x0[2]), d_prev=D0,
                    normals=np.zeros((cfg.horizon, K, 2)), offsets=zeros,
                    tightening=Tightening(tau=zeros))


def _nlp(model, cfg, closed_form):
    from drmpc.layout import DecisionLayout

    cost = MPCCost(cfg, DecisionLayout(cfg.horizon, 3, 2, len(OBS) + len(EDGES)), (0, 1), 2,
                   trust=False)
    return IpoptNLP(model, cfg, cost, OBS, EDGES, closed_form=closed_form), cost


def test_the_closed_form_nlp_has_the_optimum_of_the_composed_nlp(model):
    cfg = MPCConfig(horizon=12)
    data = _first_data(model, cfg, ALPHA)
    (closed, cost), (composed, _) = _nlp(model, cfg, None), _nlp(model, cfg, False)
    r1, r2 = closed.solve(data), composed.solve(data)
    assert r1.ok and r2.ok
    assert np.allclose(r1.D, r2.D, atol=1e-6) and np.allclose(r1.X, r2.X, atol=1e-8)
    assert r1.cost == pytest.approx(r2.cost, rel=1e-7)
    # the cost reported is that of the one description, evaluated at the plan
    z = cost.layout.stack(r1.X[1:], r1.D, r1.slack)
    g = cost.targets(reference=data.reference, heading=data.heading, d_prev=data.d_prev,
                     d_nom=data.lin.d_nom)
    assert cost.value(z, g) == pytest.approx(r1.cost, rel=1e-12)


def test_paper_mode_weights_use_the_composed_map_and_plan_a_model_trajectory(model):
    alpha = np.array([0.62, 0.4, 0.0])  # sum 1.02: not a unicycle
    ctrl = NonlinearMPC(model, MPCConfig(horizon=8), OBS, EDGES)
    sol = ctrl.solve(np.zeros(3), alpha, None, GOAL, D0)
    assert sol.solved
    assert np.allclose(model.rollout(np.zeros(3), sol.plan_d, alpha), sol.plan_x, atol=1e-6)


def test_a_warm_start_from_the_optimum_gives_the_optimum_in_fewer_iterations(model):
    cfg = MPCConfig(horizon=12)
    cold = NonlinearMPC(model, cfg, OBS, EDGES).solve(np.zeros(3), ALPHA, None, GOAL, D0)
    full = WarmStart(states=cold.plan_x, inputs=cold.plan_d)
    warm = NonlinearMPC(model, cfg, OBS, EDGES).solve(np.zeros(3), ALPHA, None, GOAL, D0,
                                                      warm_start=full)
    # (IPOPT's tol = 1e-6 on the scaled KKT conditions leaves ~1e-5 rad/s on the inputs)
    assert warm.solved and np.allclose(warm.plan_d, cold.plan_d, atol=1e-4)
    assert warm.cost == pytest.approx(cold.cost, rel=1e-6)
    assert warm.iterations < cold.iterations
    # a planner's path alone (positions; headings taken along it) reaches the same optimum
    path = WarmStart(positions=cold.plan_x[:, :2])
    sol = NonlinearMPC(model, cfg, OBS, EDGES).solve(np.zeros(3), ALPHA, None, GOAL, D0,
                                                     warm_start=path)
    assert sol.solved and np.allclose(sol.plan_d, cold.plan_d, atol=1e-4)
    assert sol.cost == pytest.approx(cold.cost, rel=1e-6)


def test_nonlinear_mpc_falls_back_when_ipopt_hits_its_iteration_limit(model):
    cfg = MPCConfig(horizon=8, max_iter=1)
    ctrl = NonlinearMPC(model, cfg, [Obstacle(center=(0.6, 0.0), radius=0.3)])
    sol = ctrl.solve(np.zeros(3), ALPHA, None, np.array([2.0, 0.0]), np.array([10.0, 10.0]))
    assert sol.status == "fallback_brake" and sol.fallback == "brake"
    assert sol.solver_status == "Maximum_Iterations_Exceeded"
    assert np.allclose(sol.d, 10.0 - cfg.dv_max)


def test_the_shifted_multipliers_warm_start_reaches_the_cold_optimum_in_fewer_iterations(model):
    cfg = MPCConfig(horizon=12)
    warm = NonlinearMPC(model, cfg, OBS, EDGES)
    cold = NonlinearMPC(model, cfg, OBS, EDGES, warm_start_duals=False)
    x, d = np.zeros(3), D0
    it_warm, it_cold = [], []
    for _ in range(8):
        sw = warm.solve(x, ALPHA, None, GOAL, d)
        sc = cold.solve(x, ALPHA, None, GOAL, d)
        assert sw.solved and sc.solved
        assert sw.cost == pytest.approx(sc.cost, rel=1e-5)
        it_warm.append(sw.iterations)
        it_cold.append(sc.iterations)
        d = sc.d
        x = model.period_map(x, d, ALPHA)
    assert it_warm[0] == it_cold[0]  # nothing to start from on the first call
    assert sum(it_warm[1:]) < 0.7 * sum(it_cold[1:])
    # after reset the next solve starts cold again
    warm.reset()
    again = warm.solve(x, ALPHA, None, GOAL, d)
    fresh = NonlinearMPC(model, cfg, OBS, EDGES).solve(x, ALPHA, None, GOAL, d)
    assert again.iterations == fresh.iterations
