import numpy as np

from drmpc import HalfSpace, MPCConfig, NonlinearMPC, Obstacle

ALPHA = np.array([0.6, 0.4, 0.0])


def test_nonlinear_mpc_plans_outside_the_exact_obstacle_disk(model):
    cfg = MPCConfig(horizon=12)
    obs = [Obstacle(center=(0.9, 0.1), radius=0.3)]
    edges = [HalfSpace((0, 1), 1.5), HalfSpace((0, -1), 1.5)]
    ctrl = NonlinearMPC(model, cfg, obs, edges)
    sol = ctrl.solve(np.zeros(3), ALPHA, None, np.array([2.5, 0.0]), np.array([8.0, 8.0]))
    assert sol.status == "optimal" and sol.max_slack < 1e-6
    dist = np.linalg.norm(sol.plan_x[1:, :2] - np.array(obs[0].center), axis=1)
    assert np.all(dist >= 0.3 + cfg.body_radius - 1e-6)
    # the plan is a trajectory of the model (multiple shooting constraints satisfied)
    assert np.allclose(model.rollout(np.zeros(3), sol.plan_d, ALPHA), sol.plan_x, atol=1e-6)
    assert sol.iterations > 0 and sol.solve_time > 0 and not sol.tightening.any()


def test_nonlinear_mpc_falls_back_when_ipopt_hits_its_iteration_limit(model):
    cfg = MPCConfig(horizon=8, max_iter=1)
    ctrl = NonlinearMPC(model, cfg, [Obstacle(center=(0.6, 0.0), radius=0.3)])
    sol = ctrl.solve(np.zeros(3), ALPHA, None, np.array([2.0, 0.0]), np.array([10.0, 10.0]))
    assert sol.status == "fallback_brake" and sol.fallback == "brake"
    assert np.all(np.abs(sol.d) <= 10.0 - cfg.dv_max + 1e-12)
