"""Round trip: a run written as a bag, read back by ``drmpc learn``, gives the run's own alpha.

The closed loop's learner sees, at every plant step ``k``, the transition ``(x_k, d_k,
x_{k+1})`` of the plant's states and the applied wheel speeds. The bag carries exactly those
on ``/drmpc/state`` and ``/drmpc/wheel_speeds`` at h = 1 ms, so the learner fed from the bag
must follow the run's learner step for step: its alpha at every MPC instant equals the alpha
the run recorded, and its radius the radius the controller was given (target: 1e-12; what
holds is equality to the last bit, asserted to 1e-12). Through ``/odom`` (the yaw through a
quaternion and back, then unwrapped) the headings lose their last bits; measured on these 5
seeds, alpha then differs by at most 9e-16 at the instants (benchmarks/logs_roundtrip.py),
asserted to 1e-12 too.
"""

import numpy as np
import pytest

from scenarios.bags import write_run_bag
from scenarios.logs import learn_from_log
from scenarios.loop.build import build_learner
from scenarios.loop.closed_loop import run_scenario
from scenarios.schema.config import load_scenario
from scenarios.schema.library import library_path

SEEDS = (0, 1, 2, 3, 4)
SCENARIO = "three_zones"


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(SCENARIO)


@pytest.fixture(scope="module", params=SEEDS)
def exported(request, scenario, tmp_path_factory):
    seed = request.param
    result = run_scenario(scenario, "drmpc", seed)
    bag = write_run_bag(result, tmp_path_factory.mktemp(f"seed{seed}") / "bag")
    learned = learn_from_log(bag, library_path(SCENARIO))
    return result, bag, learned


def test_bag_alpha_equals_the_runs_alpha_at_every_instant(exported):
    result, _, learned = exported
    m = result.steps_per_period
    J = len(result.d)
    assert learned.alpha.shape == (len(result.t) - 1, 3)
    assert learned.segments[0]["resampled"] is False and len(learned.segments) == 1
    # alpha recorded at instant j >= 1 is the learner's after j m updates: row j m - 1
    rows = np.arange(1, J) * m - 1
    assert np.max(np.abs(learned.alpha[rows] - result.alpha[1:])) <= 1e-12
    np.testing.assert_allclose(learned.t[rows], result.t_mpc[1:], rtol=0, atol=1e-9)


def test_bag_radius_equals_the_radius_the_controller_was_given(exported):
    result, _, learned = exported
    J = len(result.d)
    given = result.eps_hat[1:J]
    ok = np.isfinite(given)
    assert ok.sum() >= J - 2
    assert np.max(np.abs(learned.radius[: J - 1][ok] - given[ok])) <= 1e-12


def test_bag_alpha_equals_a_replay_of_the_runs_learner_at_every_step(exported, scenario):
    result, _, learned = exported
    m = result.steps_per_period
    X = result.x
    D = np.repeat(result.d, m, axis=0)[: len(X) - 1]
    learner = build_learner(scenario)
    alpha = np.empty((len(D), 3))
    for k in range(len(D)):
        learner.update(X[k], D[k], X[k + 1])
        alpha[k] = learner.alpha
    assert np.max(np.abs(learned.alpha - alpha)) <= 1e-12
    assert learned.change_t.size == learner.n_changes


def test_odometry_topic_gives_nearly_the_same_alpha(exported):
    result, bag, learned = exported
    from_odom = learn_from_log(bag, library_path(SCENARIO), pose_topic="/odom")
    assert from_odom.alpha.shape == learned.alpha.shape
    rows = np.arange(1, len(result.d)) * result.steps_per_period - 1
    assert np.max(np.abs(from_odom.alpha[rows] - result.alpha[1:])) <= 1e-12
