"""The learned motion of an obstacle (learning.motion): moments, conformal quantile, coverage."""

import math

import numpy as np
import pytest

from learning.errors import ConfigurationError, ShapeError
from learning.motion import MotionTracker, conformal_quantile, moment_levels


def simulate(seed, periods, dt, q, r, v0=(0.5, 0.0)):
    """True and measured positions of the white-noise-acceleration model, exact at dt."""
    rng = np.random.default_rng(seed)
    eye = np.eye(2)
    F = np.block([[eye, dt * eye], [0 * eye, eye]])
    Q = q * np.block([[dt ** 3 / 3 * eye, dt ** 2 / 2 * eye], [dt ** 2 / 2 * eye, dt * eye]])
    L = np.linalg.cholesky(Q + 1e-18 * np.eye(4))
    x = np.array([0.0, 0.0, *v0])
    true, measured = [], []
    for _ in range(periods):
        true.append(x[:2].copy())
        measured.append(x[:2] + r * rng.standard_normal(2))
        x = F @ x + L @ rng.standard_normal(4)
    return np.array(true), np.array(measured)


def test_conformal_quantile_is_the_order_statistic_of_the_hand_rule():
    scores = np.array([5.0, 1.0, 4.0, 2.0, 3.0, 9.0, 8.0, 7.0, 6.0])   # n = 9
    # ceil(10 * 0.9) = 9: the largest; ceil(10 * 0.5) = 5: the fifth smallest
    assert conformal_quantile(scores, 0.9) == 9.0
    assert conformal_quantile(scores, 0.5) == 5.0
    assert conformal_quantile(scores[:8], 0.9) == math.inf        # ceil(9 * 0.9) = 9 > 8


def test_moment_levels_recover_the_noise_levels_on_a_long_record():
    # 20 000 periods: the moments' relative error is a few percent
    _, y = simulate(3, 20_000, 0.05, q=0.16, r=0.02)
    q, r = moment_levels(y, 0.05, lag=10)
    assert r == pytest.approx(0.02, rel=0.05)
    assert q == pytest.approx(0.16, rel=0.2)


def test_moment_levels_of_a_constant_velocity_exactly_measured_are_the_floors():
    y = np.column_stack([0.05 * np.arange(50) * 0.7, np.full(50, 1.0)])
    q, r = moment_levels(y, 0.05, lag=10, q_floor=1e-6, r_floor=1e-4)
    assert q == 1e-6 and r == pytest.approx(1e-4)


def test_a_constant_velocity_is_predicted_exactly_over_the_horizon():
    tracker = MotionTracker(0.05, 10)
    for k in range(60):
        tracker.update(np.array([1.0 + 0.6 * 0.05 * k, -2.0]))
    f = tracker.forecast()
    expected = np.column_stack([1.0 + 0.6 * 0.05 * (59 + np.arange(1, 11)), np.full(10, -2.0)])
    np.testing.assert_allclose(f.means, expected, atol=1e-3)
    # the spread grows with the stage
    spread = np.trace(f.covariances, axis1=1, axis2=2)
    assert np.all(np.diff(spread) > 0)


def test_the_tracker_refuses_bad_input():
    with pytest.raises(ConfigurationError):
        MotionTracker(0.0, 10)
    with pytest.raises(ConfigurationError):
        MotionTracker(0.05, 10, level=1.0)
    tracker = MotionTracker(0.05, 10)
    with pytest.raises(ConfigurationError):
        tracker.forecast()
    with pytest.raises(ShapeError):
        tracker.update(np.array([np.nan, 0.0]))


@pytest.mark.slow
@pytest.mark.statistical(false_alarm=2e-3)
@pytest.mark.parametrize("q, r", [(0.09, 0.03), (1.0, 0.1)])
def test_one_period_prediction_sets_cover_at_least_their_level(q, r, seed_offset):
    """Coverage of the learned one-period sets against the true law, 400 seeds.

    At level 0.9 the coverage of 400 independent runs has a standard deviation of 0.015;
    the lower bound 0.9 - 0.046 (3.1 sd) fails with probability about 1e-3 per setting if
    the sets hold their level (2e-3 for both). The upper bound 0.99 (the sets are not
    vacuous) is 3.5 sd above the 0.93-0.94 measured before this test was fixed.
    """
    level, n, check = 0.9, 400, 80
    hit_measured = hit_true = 0
    for i in range(n):
        true, y = simulate(10_000 * seed_offset + i, check + 2, 0.05, q, r)
        tracker = MotionTracker(0.05, 20, level=level)
        for k in range(check + 1):
            tracker.update(y[k])
        f = tracker.forecast()
        assert f.calibrated
        hit_measured += tracker.contains(f, y[check + 1])
        hit_true += tracker.contains(f, true[check + 1])
    assert hit_measured / n >= level - 0.046
    assert hit_true / n >= level - 0.046
    assert hit_measured / n <= 0.99
