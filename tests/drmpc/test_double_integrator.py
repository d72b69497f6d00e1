"""A robot other than the unicycle runs through every controller (BaseMPC is model-agnostic)."""

import numpy as np
import pytest
from double_integrator import DoubleIntegrator

from drmpc import (
    DRMPC,
    HalfSpace,
    MPCConfig,
    NominalMPC,
    NonlinearMPC,
    Obstacle,
    ParametricModel,
    SampleAverageMPC,
    SimpleAmbiguity,
)
from learning import PLearner
from learning.predictors import RobotPredictors
from robots import PYMATH, HeldInputMap, RobotModel

E_LIST = ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0))
ALPHA = np.array([0.5, 0.3, 0.2])  # sums to 1: the closed-form period map
X0 = np.array([0.0, 0.0, 1.0, 0.0])
GOAL = np.array([3.0, 0.0])
OBS = [Obstacle((1.2, 0.15), 0.3)]
EDGES = [HalfSpace((0, 1), 1.0), HalfSpace((0, -1), 1.0)]


@pytest.fixture(scope="module")
def di_model():
    return ParametricModel(DoubleIntegrator(), E_LIST, steps_per_period=50)


def test_the_double_integrator_satisfies_the_robot_protocols():
    robot = DoubleIntegrator()
    assert isinstance(robot, RobotModel) and isinstance(robot, HeldInputMap)


def test_its_period_map_is_the_composed_mixture_step(di_model):
    robot = DoubleIntegrator()
    x, d = np.array([0.3, -0.2, 1.0, 0.5]), np.array([2.0, -1.0])
    for alpha in (ALPHA, np.array([0.5, 0.3, 0.4])):  # closed form, then composition
        xs = x
        for _ in range(50):
            xs = sum(a * robot.step(xs, d, e, PYMATH) for a, e in zip(alpha, E_LIST,
                                                                      strict=True))
        assert np.allclose(di_model.period_map(x, d, alpha), xs, rtol=0, atol=1e-12)


@pytest.mark.parametrize("cls", [NominalMPC, SampleAverageMPC, DRMPC, NonlinearMPC])
def test_every_controller_drives_the_double_integrator_around_the_obstacle(di_model, cls):
    cfg = MPCConfig(horizon=15, beta=0.1, v_max=5.0, dv_max=2.0, w_heading=1.0)
    ctrl = cls(di_model, cfg, OBS, EDGES)
    rng = np.random.default_rng(0)
    amb = SimpleAmbiguity(1e-4 * rng.standard_normal((200, 4)), 1e-5)
    x, d = X0.copy(), np.zeros(2)
    clearance = []
    for _ in range(70):
        sol = ctrl.solve(x, ALPHA, amb, GOAL, d)
        assert sol.solved, sol.message
        assert sol.plan_x.shape == (16, 4) and sol.plan_d.shape == (15, 2)
        assert np.all(np.abs(np.diff(np.vstack([d, sol.plan_d]), axis=0)) <= 2.0 + 1e-6)
        d = sol.d
        x = di_model.period_map(x, d, ALPHA)
        clearance.append(np.linalg.norm(x[:2] - OBS[0].center) - 0.3 - cfg.body_radius)
    assert min(clearance) > 0.0  # the obstacle constraints act on the stated positions
    assert np.linalg.norm(x[:2] - GOAL) < 0.1


def test_the_stage_constraints_act_on_the_position_components_the_robot_states(di_model):
    # an edge y <= 0.5: the DR margin is computed from the position part (0, 1) of the
    # 4-d stage atoms; atoms with a large velocity spread and none on y give no margin
    cfg = MPCConfig(horizon=5, beta=0.1, risk="paper")
    res = np.zeros((3000, 4))
    res[:, 2:] = np.random.default_rng(1).standard_normal((3000, 2))  # velocity noise only
    sol = DRMPC(di_model, cfg, [], [HalfSpace((0, 1), 0.7)]).solve(
        X0, ALPHA, SimpleAmbiguity(res, 0.0), GOAL, np.zeros(2))
    assert sol.solved and sol.tightening[0, 0] == pytest.approx(0.0, abs=1e-12)
    assert np.all(sol.tightening[1:, 0] > 0)  # later stages: velocity errors move positions


def test_the_learner_learns_the_double_integrators_road_from_the_same_definition():
    robot = DoubleIntegrator()
    pred = RobotPredictors(robot, E_LIST)
    assert (pred.n, pred.m, pred.p) == (4, 2, 3)
    e_true = np.array([0.4, -0.3])
    learner = PLearner(pred, T0=300)
    rng = np.random.default_rng(2)
    x = X0.copy()
    for k in range(400):
        d = np.array([np.sin(0.01 * k), np.cos(0.013 * k)])
        x_next = robot.step(x, d, e_true, PYMATH) + 1e-5 * rng.standard_normal(4)
        learner.update(x, d, x_next)
        x = x_next
    assert np.allclose(learner.alpha, pred.alpha_star(e_true), atol=0.05)
