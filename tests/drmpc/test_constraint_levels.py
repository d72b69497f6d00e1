"""Constraint priorities in every controller: the margin gives way first, then the physical bound.

The exactness of each level (slacks zero whenever the level is feasible) is tested in
``test_controllers.py`` (``test_slacks_are_zero_whenever_the_hard_problem_is_feasible``,
``test_the_margin_gives_way_before_the_physical_constraint``); here: what a controller does
when neither level fits, and what it records.
"""

import numpy as np
import pytest

from drmpc import (
    DRMPC,
    HalfSpace,
    MPCConfig,
    NominalMPC,
    NonlinearMPC,
    SampleAverageMPC,
    SimpleAmbiguity,
    UnicycleModel,
)
from drmpc.solution import CONSTRAINT_LEVELS, constraint_level

ALPHA = np.array([1.0, 0.0, 0.0])
WALL = [HalfSpace((1.0, 0.0), 0.5)]          # x <= 0.5: the body's centre x <= 0.3
GOAL = np.array([2.0, 0.0])


@pytest.fixture(scope="module")
def model():
    return UnicycleModel()


def _amb():
    rng = np.random.default_rng(0)
    return SimpleAmbiguity(5e-4 * rng.standard_normal((300, 3)), 1e-4, sigma=5e-4)


@pytest.mark.parametrize("cls", [NominalMPC, SampleAverageMPC, DRMPC, NonlinearMPC])
def test_when_no_level_fits_the_controller_brakes_as_hard_as_it_can(model, cls):
    """A wall 0.3 m ahead at 2.25 m/s, braking limited to 1 rad/s per period: a collision is
    unavoidable. The least-violation plan brakes at the rate limit from the first period on
    (it never speeds up to shorten anything) and the solution says the physical level was
    violated."""
    cfg = MPCConfig(horizon=15, dv_max=1.0)
    ctrl = cls(model, cfg, [], WALL)
    d_prev = np.array([15.0, 15.0])
    sol = ctrl.solve(np.zeros(3), ALPHA, _amb(), GOAL, d_prev)
    assert sol.solved and sol.constraint_level == "violated"
    assert sol.slack_physical.max() > 1e-2
    assert np.allclose(sol.plan_d[0], d_prev - cfg.dv_max, atol=1e-4)
    steps = np.diff(np.vstack([d_prev, sol.plan_d]), axis=0)
    assert np.all(steps <= 1e-6), steps          # never accelerates
    # stage 1 (0.11 m ahead) still fits: the level of the constraints tested next is kept
    assert sol.stage1_level in ("tightened", "physical")


def test_a_margin_that_cannot_fit_leaves_the_physical_bound_intact(model):
    """Standing 2 mm before the bound, unable to reverse (v_min = 0), with a margin of the
    split rule (about 7 mm): the tightened level gives way, the physical one holds, the robot
    stays behind the wall (it stops)."""
    cfg = MPCConfig(horizon=10, v_min=0.0)
    ctrl = DRMPC(model, cfg, [], WALL)
    x0 = np.array([0.298, 0.0, 0.0])
    sol = ctrl.solve(x0, ALPHA, _amb(), GOAL, np.zeros(2))
    assert sol.solved and sol.constraint_level == "physical"
    assert sol.slack.max() > 1e-3 and sol.slack_physical.max() <= cfg.slack_tol
    assert np.all(sol.plan_x[1:, 0] <= 0.3 + 1e-6)


def test_levels_are_recorded_by_every_controller_and_a_fallback_has_none(model):
    cfg = MPCConfig(horizon=6)
    for cls in (NominalMPC, DRMPC, NonlinearMPC):
        sol = cls(model, cfg, [], WALL).solve(np.zeros(3), ALPHA, _amb(), GOAL, np.zeros(2))
        assert sol.constraint_level == "tightened" and sol.stage1_level == "tightened"
        assert sol.slack.shape == sol.slack_physical.shape == (6, 1)
    bad = DRMPC(model, cfg, [], WALL).solve(np.zeros(3), ALPHA,
                                           SimpleAmbiguity(np.zeros((5, 3)), float("nan")),
                                           GOAL, np.zeros(2))
    assert bad.constraint_level == bad.stage1_level == "none" and bad.fallback is not None
    assert np.all(np.isnan(bad.slack))


def test_constraint_level_by_hand():
    z = np.zeros((2, 3))
    assert constraint_level(z, z, 1e-6) == "tightened"
    assert constraint_level(z + np.eye(2, 3) * 1e-3, z, 1e-6) == "physical"
    assert constraint_level(z + 1e-3, z + np.eye(2, 3) * 1e-3, 1e-6) == "violated"
    assert constraint_level(np.zeros((0, 0)), np.zeros((0, 0)), 1e-6) == "tightened"
    assert CONSTRAINT_LEVELS == ("tightened", "physical", "violated", "none")
