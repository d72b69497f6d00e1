"""Moving obstacles as solve-time data (drmpc.obstacles and the controllers' obstacles=)."""

import numpy as np
import pytest
from scipy.stats import norm

from drmpc import (
    DRMPC,
    MPCConfig,
    NominalMPC,
    Obstacle,
    ObstacleForecast,
    SampleAverageMPC,
    SimpleAmbiguity,
)
from drmpc.errors import ConfigurationError, ShapeError
from drmpc.geometry import linearize_obstacles
from drmpc.obstacles import INACTIVE_GAP, moving_halfspaces

GOAL = np.array([3.0, 0.0])


def forecast(N, centers, radius=0.3, sigma=0.0, translation=None):
    centers = np.broadcast_to(np.asarray(centers, dtype=float), (N, len(centers), 2)).copy()
    K = centers.shape[1]
    cov = np.broadcast_to(sigma ** 2 * np.eye(2), (N, K, 2, 2)).copy()
    return ObstacleForecast(centers=centers, radii=np.full(K, radius), covariances=cov,
                            translation=translation)


def test_halfspaces_at_each_stage_are_linearize_obstacles_at_that_stage_s_centre():
    # a plan that does not move: no normal is turned aside
    rng = np.random.default_rng(0)
    q = np.tile(rng.normal(size=(1, 2)), (6, 1))
    centers = rng.normal(size=(6, 3, 2)) + 2.0
    f = ObstacleForecast(centers=centers, radii=np.array([0.3, 0.5, 0.2]))
    normals, offsets = moving_halfspaces(q, f, 0.2, 3)
    for j in range(6):
        obs = tuple(Obstacle(center=tuple(c), radius=r) for c, r in zip(centers[j], f.radii,
                                                                        strict=True))
        n_ref, b_ref = linearize_obstacles(q[j:j + 1], obs, 0.2)
        np.testing.assert_allclose(normals[j], n_ref[0], rtol=0, atol=1e-14)
        np.testing.assert_allclose(offsets[j], b_ref[0], rtol=0, atol=1e-13)


def test_a_normal_met_head_on_is_turned_aside_and_the_half_space_stays_clear_of_the_disk():
    q = np.column_stack([np.linspace(0.0, 1.0, 5), np.zeros(5)])   # moving along +x
    centre = np.array([3.0, 0.05])                                  # ahead, a little left
    f = ObstacleForecast(centers=np.tile(centre, (5, 1, 1)), radii=np.array([0.3]))
    normals, offsets = moving_halfspaces(q, f, 0.2, 1)
    angle = np.degrees(np.arctan2(normals[:, 0, 1], normals[:, 0, 0]))
    np.testing.assert_allclose(angle, 30.0, atol=1e-9)             # turned to the left
    # every point of the inflated disk violates the half-space (or touches it)
    t = np.linspace(0, 2 * np.pi, 400)
    disk = centre + 0.5 * np.column_stack([np.cos(t), np.sin(t)])
    assert np.all(disk @ normals[0, 0] >= offsets[0, 0] - 1e-12)
    # the robot's line of motion below the obstacle stays admissible
    assert np.all(q @ normals[0, 0] <= offsets[0, 0])
    # an obstacle to the side is left alone
    side = ObstacleForecast(centers=np.tile([1.0, 2.0], (5, 1, 1)), radii=np.array([0.3]))
    n_side, _ = moving_halfspaces(q, side, 0.2, 1)
    d = np.array([1.0, 2.0]) - q
    np.testing.assert_allclose(n_side[:, 0], d / np.linalg.norm(d, axis=1)[:, None])


def test_inactive_slots_are_half_spaces_far_beyond_the_linearization_point():
    q = np.array([[1.0, 2.0], [3.0, -1.0]])
    f = ObstacleForecast(centers=np.ones((2, 1, 2)), radii=np.array([0.3])).checked(2, 3)
    normals, offsets = moving_halfspaces(q, f, 0.2, 3)
    np.testing.assert_array_equal(normals[:, 1:], np.tile([1.0, 0.0], (2, 2, 1)))
    np.testing.assert_array_equal(offsets[:, 1:], np.tile(q[:, :1] + INACTIVE_GAP, (1, 2)))


def test_a_standing_moving_obstacle_gives_the_plan_of_the_same_static_obstacle(model,
                                                                              small_cfg,
                                                                              edges):
    x0 = np.array([0.0, 0.0, 0.0])
    alpha = np.array([1.0, 0.0, 0.0])
    centre = (1.2, 0.1)
    static = NominalMPC(model, small_cfg, [Obstacle(center=centre, radius=0.3)], edges)
    moving = NominalMPC(model, small_cfg, [], edges, max_moving=1)
    f = forecast(small_cfg.horizon, [centre])
    for _ in range(5):   # several calls: the previous plans are shifted alike
        a = static.solve(x0, alpha, None, GOAL)
        b = moving.solve(x0, alpha, None, GOAL, obstacles=f)
        np.testing.assert_allclose(b.plan_x, a.plan_x, rtol=0, atol=1e-9)
        x0 = a.plan_x[1]


def test_free_slots_do_not_change_the_plan(model, small_cfg, obstacles, edges, ambiguity):
    x0 = np.array([0.0, 0.0, 0.0])
    alpha = np.array([1.0, 0.0, 0.0])
    plain = DRMPC(model, small_cfg, obstacles, edges)
    spare = DRMPC(model, small_cfg, obstacles, edges, max_moving=3)
    a = plain.solve(x0, alpha, ambiguity, GOAL)
    b = spare.solve(x0, alpha, ambiguity, GOAL, obstacles=ObstacleForecast.empty(
        small_cfg.horizon))
    spare.reset()
    c = spare.solve(x0, alpha, ambiguity, GOAL)
    assert a.status == b.status == "optimal"
    np.testing.assert_allclose(b.plan_x, a.plan_x, rtol=0, atol=1e-6)
    np.testing.assert_allclose(c.plan_x, a.plan_x, rtol=0, atol=1e-6)


def test_the_problem_is_built_once_and_only_its_values_change(model, small_cfg, edges):
    ctrl = DRMPC(model, small_cfg, [], edges, max_moving=2)
    backend, solver = ctrl._backend, ctrl._backend.two.solver
    pattern = (ctrl._backend.two.A.indices.copy(), ctrl._backend.two.A.indptr.copy())
    x0, alpha = np.zeros(3), np.array([1.0, 0.0, 0.0])
    amb = SimpleAmbiguity(residuals=np.zeros((10, 3)), radius=0.0, sigma=5e-4)
    plans = []
    for shift in (0.0, 0.3, -0.3):
        f = forecast(small_cfg.horizon, [(1.5, shift), (2.5, -shift)], sigma=0.05)
        plans.append(ctrl.solve(x0, alpha, amb, GOAL, obstacles=f).plan_x)
    assert ctrl._backend is backend and ctrl._backend.two.solver is solver
    np.testing.assert_array_equal(ctrl._backend.two.A.indices, pattern[0])
    np.testing.assert_array_equal(ctrl._backend.two.A.indptr, pattern[1])
    assert not np.allclose(plans[1], plans[2])       # the data did reach the solver


def test_split_margins_add_the_obstacle_variance_under_one_quantile(model, edges):
    cfg = MPCConfig(horizon=6, beta=0.1, body_radius=0.2, risk="noise-quantile")
    ctrl = DRMPC(model, cfg, [], edges, max_moving=1)
    x0, alpha = np.zeros(3), np.array([1.0, 0.0, 0.0])
    amb = SimpleAmbiguity(residuals=np.zeros((10, 3)), radius=0.0, sigma=5e-4)
    sigma, trans = 0.04, 0.01
    known = ctrl.solve(x0, alpha, amb, GOAL, obstacles=forecast(6, [(2.0, 0.4)]))
    ctrl.reset()
    t = np.full((6, 1), trans)
    unsure = ctrl.solve(x0, alpha, amb, GOAL,
                        obstacles=forecast(6, [(2.0, 0.4)], sigma=sigma, translation=t))
    z = norm.ppf(1 - cfg.beta)
    robot = known.tightening[:, 0]                   # z * s_robot along the row
    expected = z * np.sqrt((robot / z) ** 2 + sigma ** 2) + trans
    np.testing.assert_allclose(unsure.tightening[:, 0], expected, rtol=1e-9)
    np.testing.assert_allclose(unsure.tightening_parts["obstacle"][:, 0], expected - robot,
                               rtol=1e-9)
    np.testing.assert_array_equal(unsure.tightening[:, 1:], known.tightening[:, 1:])


def test_the_sample_average_margin_is_the_empirical_cvar_of_the_samples(model, edges):
    cfg = MPCConfig(horizon=4, beta=0.1, body_radius=0.2)
    ctrl = SampleAverageMPC(model, cfg, [], edges, max_moving=1)
    x0, alpha = np.zeros(3), np.array([1.0, 0.0, 0.0])
    amb = SimpleAmbiguity(residuals=np.zeros((10, 3)), radius=0.0)
    sigma = 0.05
    sol = ctrl.solve(x0, alpha, amb, GOAL, obstacles=forecast(4, [(2.0, 0.4)], sigma=sigma))
    margin = sol.tightening_parts["obstacle"][:, 0]
    # CVaR_0.1 of N(0, sigma^2) is sigma phi(z_0.9) / 0.1 = 1.755 sigma; 200 samples:
    # the mean of the 20 worst lies within 12 % of it
    exact = sigma * norm.pdf(norm.ppf(0.9)) / 0.1
    np.testing.assert_allclose(margin, exact, rtol=0.12)


def test_the_nominal_mpc_uses_the_mean_prediction_only(model, small_cfg, edges):
    ctrl = NominalMPC(model, small_cfg, [], edges, max_moving=1)
    x0, alpha = np.zeros(3), np.array([1.0, 0.0, 0.0])
    a = ctrl.solve(x0, alpha, None, GOAL, obstacles=forecast(8, [(1.5, 0.2)], sigma=0.0))
    ctrl.reset()
    b = ctrl.solve(x0, alpha, None, GOAL, obstacles=forecast(8, [(1.5, 0.2)], sigma=0.3))
    np.testing.assert_array_equal(a.plan_x, b.plan_x)
    assert np.all(b.tightening == 0.0)


@pytest.mark.parametrize("kwargs, error, text", [
    ({"centers": np.zeros((3, 2)), "radii": np.ones(2)}, ShapeError, "centers"),
    ({"centers": np.zeros((3, 1, 2)), "radii": np.zeros(1)}, ConfigurationError, "radii"),
    ({"centers": np.zeros((3, 1, 2)), "radii": np.ones(1),
      "covariances": -np.ones((3, 1, 2, 2)) * np.eye(2)}, ConfigurationError, "semi-definite"),
    ({"centers": np.full((3, 1, 2), np.nan), "radii": np.ones(1)}, ShapeError, "non-finite"),
    ({"centers": np.zeros((3, 1, 2)), "radii": np.ones(1),
      "translation": -np.ones((3, 1))}, ConfigurationError, "translation"),
])
def test_bad_forecasts_are_refused_naming_the_field(kwargs, error, text):
    with pytest.raises(error, match=text):
        ObstacleForecast(**kwargs)


def test_a_forecast_must_fit_the_controller(model, small_cfg):
    ctrl = NominalMPC(model, small_cfg, max_moving=1)
    x0, alpha = np.zeros(3), np.array([1.0, 0.0, 0.0])
    with pytest.raises(ConfigurationError, match="at most 1"):
        ctrl.solve(x0, alpha, None, GOAL, obstacles=forecast(8, [(1, 1), (2, 2)]))
    with pytest.raises(ConfigurationError, match="horizon"):
        ctrl.solve(x0, alpha, None, GOAL, obstacles=forecast(5, [(1, 1)]))
    with pytest.raises(ConfigurationError, match="ObstacleForecast"):
        ctrl.solve(x0, alpha, None, GOAL, obstacles=[(1, 1)])
    with pytest.raises(ConfigurationError, match="max_moving"):
        NominalMPC(model, small_cfg, max_moving=-1)
