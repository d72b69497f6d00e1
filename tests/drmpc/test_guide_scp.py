"""A guide path for the obstacle half-spaces, SCP iterations, and the planner's warm start."""

import dataclasses

import numpy as np
import pytest

from drmpc import DRMPC, MPCConfig, NominalMPC, NonlinearMPC, Obstacle, WarmStart
from drmpc.controllers.base import GUIDE_REACH
from drmpc.errors import ConfigurationError, ShapeError
from drmpc.geometry import linearize_obstacles
from drmpc.planning import Planner, PlanningMap, side_halfspaces

ALPHA = np.array([1.0, 0.0, 0.0])
X0 = np.array([0.0, 0.0, 0.0])
D_MOVING = np.array([10.0, 10.0])          # 1.5 m/s straight ahead
HEAD_ON = [Obstacle(center=(1.0, 0.0), radius=0.3)]
ABOVE = np.array([[0.0, 0.0], [1.0, 0.7], [2.4, 0.0]])
BELOW = ABOVE * [1.0, -1.0]
STRAIGHT = np.column_stack([np.linspace(0.0, 2.4, 13), np.zeros(13)])   # through it


def _cfg(**kw):
    return MPCConfig(horizon=12, beta=0.1, body_radius=0.2, v_max=20.0, dv_max=4.0, **kw)


def test_guided_geometry_is_side_halfspaces_and_unguided_the_plain_tangents(model, obstacles,
                                                                         edges):
    ctrl = NominalMPC(model, _cfg(), obstacles, edges)
    q = np.column_stack([np.linspace(0.2, 2.6, 12), np.full(12, 0.1)])
    guide = np.array([[0.0, 0.0], [1.2, -0.4], [2.2, 0.4], [3.0, 0.0]])
    n, b = ctrl.constraint_geometry(q, guide)
    n0, b0 = side_halfspaces(q, guide, obstacles, 0.2, reach=GUIDE_REACH)
    # the controller's hot path (guided_halfspaces on checked arrays) agrees to rounding
    np.testing.assert_allclose(n[:, :2], n0, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(b[:, :2], b0, rtol=0.0, atol=1e-12)
    np.testing.assert_array_equal(n[:, 2:], np.broadcast_to([[0, 1], [0, -1]], (12, 2, 2)))
    plain = ctrl.constraint_geometry(q)
    np.testing.assert_array_equal(plain[0][:, :2], linearize_obstacles(q, tuple(obstacles),
                                                                       0.2)[0])
    assert not np.allclose(plain[0][:, :2], n0)


def test_reach_keeps_the_plain_tangent_of_far_obstacles_and_sides_the_near_ones():
    rng = np.random.default_rng(3)
    centers = np.array([[1.0, 0.2], [3.0, -0.3], [6.0, 0.0]])
    obstacles = [(c, 0.3) for c in centers]
    guide = np.array([[0.0, 0.0], [1.0, -0.6], [3.0, 0.4], [6.0, -0.6], [7.0, 0.0]])
    for _ in range(50):
        q = np.column_stack([np.sort(rng.uniform(0.0, 2.5, 10)), rng.uniform(-0.8, 0.8, 10)])
        sided = side_halfspaces(q, guide, obstacles, 0.2)
        plain = linearize_obstacles(q, tuple(Obstacle(tuple(c), 0.3) for c in centers), 0.2)
        n, b = side_halfspaces(q, guide, obstacles, 0.2, reach=0.5)
        gap = np.hypot(*(q[:, None, :] - centers).transpose(2, 0, 1)).min(axis=0) - 0.5
        for k in range(3):
            want = sided if gap[k] < 0.5 else plain
            np.testing.assert_allclose(n[:, k], want[0][:, k], atol=1e-12)
            np.testing.assert_allclose(b[:, k], want[1][:, k], atol=1e-12)
        assert gap[2] >= 0.5                        # the third obstacle is always far here


@pytest.mark.parametrize("cls", [NominalMPC, DRMPC])
def test_a_head_on_approach_goes_round_on_the_side_of_the_guide(model, cls):
    """The deadlock of issue 8: a straight reference through an obstacle met head on."""
    y = {}
    for name, guide in (("none", None), ("above", ABOVE), ("below", BELOW)):
        sol = cls(model, _cfg(), HEAD_ON).solve(X0, ALPHA, None, STRAIGHT, D_MOVING,
                                                guide=guide)
        assert sol.fallback is None
        past = sol.plan_x[:, 0] >= 0.9                  # stages beside or past the obstacle
        y[name] = sol.plan_x[past, 1] if past.any() else np.array([])
        clear = np.hypot(sol.plan_x[:, 0] - 1.0, sol.plan_x[:, 1]) - 0.5
        assert clear.min() >= -1e-6                        # the plan keeps its body out
    assert y["none"].size == 0           # unguided: the plan stops in front (the deadlock)
    assert y["above"].size and np.all(y["above"] > 0.2)
    assert y["below"].size and np.all(y["below"] < -0.2)


def test_a_planners_plan_is_a_guide_and_a_plan_without_path_is_refused(model):
    world = PlanningMap(obstacles=[(o.center, o.radius) for o in HEAD_ON], body_radius=0.2)
    planner = Planner(world)
    plan = planner.plan(X0, np.array([2.4, 0.0]))
    ctrl = NominalMPC(model, _cfg(), HEAD_ON)
    a = ctrl.solve(X0, ALPHA, None, STRAIGHT, D_MOVING, guide=plan)
    b = ctrl.__class__(model, _cfg(), HEAD_ON).solve(X0, ALPHA, None, STRAIGHT, D_MOVING,
                                                      guide=plan.path)
    np.testing.assert_allclose(a.plan_x, b.plan_x, atol=1e-9)
    inside = planner.plan(np.array([1.0, 0.05]), np.array([2.4, 0.0]))
    assert not inside.ok
    with pytest.raises(ConfigurationError, match="guide: the plan has no path"):
        ctrl.solve(X0, ALPHA, None, STRAIGHT, D_MOVING, guide=inside)
    with pytest.raises(ShapeError, match="guide"):
        ctrl.solve(X0, ALPHA, None, STRAIGHT, D_MOVING, guide=np.array([1.0, 2.0, 3.0]))


def test_the_guide_changes_nothing_without_obstacles(model, edges):
    a = NominalMPC(model, _cfg(), (), edges).solve(X0, ALPHA, None, STRAIGHT, D_MOVING)
    b = NominalMPC(model, _cfg(), (), edges).solve(X0, ALPHA, None, STRAIGHT, D_MOVING,
                                                  guide=ABOVE)
    np.testing.assert_array_equal(a.plan_d, b.plan_d)


# ------------------------------------------------------------------ SCP iterations
def _turn_away(model, **cfg):
    """From rest facing away from the goal: the first linearization (d = 0 held) is poor."""
    x0 = np.array([0.0, 0.0, 2.5])
    sol = NominalMPC(model, _cfg(**cfg)).solve(x0, ALPHA, None, np.array([2.0, 0.0]),
                                               np.zeros(2))
    linearization_error = np.abs(model.rollout(x0, sol.plan_d, ALPHA)[:, :2]
                                 - sol.plan_x[:, :2]).max()
    return sol, linearization_error


def test_scp_iterations_relinearize_and_shrink_the_linearization_error(model):
    one, err1 = _turn_away(model)
    assert one.scp_solves == 1 and err1 > 0.1          # 23 cm between plan and roll-out
    five, err5 = _turn_away(model, scp_iterations=5, scp_tol=0.0)
    assert five.scp_solves == 5 and err5 < err1 / 5
    assert five.iterations > one.iterations and five.solver_cpu_time > one.solver_cpu_time


def test_scp_stops_once_the_plan_stays_within_scp_tol_of_its_linearization(model):
    sol, _ = _turn_away(model, scp_iterations=4, scp_tol=1e3)
    assert sol.scp_solves == 1
    # cruising at 1.5 m/s along a reference that moves at 1.5 m/s: the held input is the
    # plan, which stays within 5 cm of its linearization: one solve, as without iterations
    cruise = np.column_stack([0.075 * np.arange(13), np.zeros(13)])
    a = NominalMPC(model, _cfg(scp_iterations=4, scp_tol=0.05)).solve(
        X0, ALPHA, None, cruise, D_MOVING)
    b = NominalMPC(model, _cfg()).solve(X0, ALPHA, None, cruise, D_MOVING)
    assert a.scp_solves == 1
    np.testing.assert_array_equal(a.plan_d, b.plan_d)


def test_the_nonlinear_controller_does_not_iterate(model):
    ctrl = NonlinearMPC(model, _cfg(scp_iterations=3, scp_tol=0.0), HEAD_ON)
    sol = ctrl.solve(np.array([0.0, 0.0, 2.5]), ALPHA, None, np.array([2.0, 0.0]),
                     np.zeros(2))
    assert sol.scp_solves == 1 and sol.fallback is None


@pytest.mark.parametrize("bad", [{"scp_iterations": 0}, {"scp_iterations": 1.5},
                                 {"scp_tol": -0.01}])
def test_scp_settings_are_validated(bad):
    with pytest.raises(ConfigurationError):
        _cfg(**bad)


# ------------------------------------------------------------------ nonlinear warm start
@pytest.mark.parametrize("alpha", [np.array([1.0, 0.0, 0.0]), np.array([0.5, 0.3, 0.2])])
def test_path_warm_start_inverts_the_unicycle_along_a_rolled_out_plan(model, alpha):
    """Held inputs rolled out give poses; the warm start recovers those inputs."""
    ctrl = NonlinearMPC(model, _cfg(), HEAD_ON)
    d = np.array([12.0, 8.0])
    X = model.rollout(X0, np.tile(d, (12, 1)), alpha)
    ws = ctrl.path_warm_start(X0, X[1:], alpha)
    assert isinstance(ws, WarmStart)
    np.testing.assert_array_equal(ws.states, X)
    # a chord for an arc over each period: relative error phi^2 / 24 ~ 1e-4
    np.testing.assert_allclose(ws.inputs, np.tile(d, (12, 1)), rtol=1e-3)
    if alpha[2] == 0.0:     # no turn: the chord is the arc, the inverse exact
        straight = model.rollout(X0, np.tile([9.0, 9.0], (12, 1)), alpha)
        np.testing.assert_allclose(ctrl.path_warm_start(X0, straight[1:], alpha).inputs,
                                   9.0, rtol=1e-9)


def test_path_warm_start_clips_to_the_wheel_limits_and_checks_shapes(model):
    ctrl = NonlinearMPC(model, dataclasses.replace(_cfg(), v_min=0.0), HEAD_ON)
    poses = np.column_stack([np.zeros(12), np.zeros(12), -np.pi / 2 * np.ones(12)])
    ws = ctrl.path_warm_start(X0, poses)            # a quarter turn on the spot at stage 1
    assert ws.inputs.min() >= 0.0 and ws.inputs.max() <= 20.0
    with pytest.raises(ShapeError, match="poses"):
        ctrl.path_warm_start(X0, poses[:5])


def test_a_path_warm_start_changes_where_ipopt_starts_not_what_it_solves(model):
    from drmpc.planning import reference_states

    poses = reference_states(ABOVE, X0, 12, 0.05, 1.5)
    ref = np.vstack([X0[:2], poses[:, :2]])
    cold = NonlinearMPC(model, _cfg(), HEAD_ON).solve(X0, ALPHA, None, ref, D_MOVING)
    ctrl = NonlinearMPC(model, _cfg(), HEAD_ON)
    warm = ctrl.solve(X0, ALPHA, None, ref, D_MOVING,
                      warm_start=ctrl.path_warm_start(X0, poses, ALPHA))
    assert warm.fallback is None and cold.fallback is None
    assert warm.iterations != cold.iterations          # another starting point
    assert warm.cost == pytest.approx(cold.cost, rel=1e-5)     # IPOPT tol 1e-6
    np.testing.assert_allclose(warm.plan_x, cold.plan_x, atol=1e-4)
