import math

import numpy as np
import pytest
from scipy.stats import binomtest

from scenarios.analysis import metrics as m


def test_clearance_matches_hand_computation():
    p = np.array([[0.0, 0.0], [1.0, 0.5]])
    obstacles = np.array([[3.0, 0.0, 1.0]])
    edges = np.array([[0.0, 1.0, 1.0]])
    c = m.clearance(p, obstacles, edges, body_radius=0.2)
    # distance to centre 3 -> 3 - 1 - 0.2 = 1.8; second point: sqrt(4 + 0.25) - 1.2
    assert c[0, 0] == pytest.approx(1.8)
    assert c[1, 0] == pytest.approx(math.sqrt(4.25) - 1.2)
    # edge y <= 1: 1 - 0 - 0.2 and 1 - 0.5 - 0.2
    assert c[:, 1] == pytest.approx([0.8, 0.3])


def test_clearance_is_negative_exactly_when_body_penetrates():
    p = np.array([[0.0, 0.85], [0.0, 0.79]])
    c = m.clearance(p, np.zeros((0, 3)), np.array([[0.0, 1.0, 1.0]]), body_radius=0.2)
    assert c[0, 0] < 0 < c[1, 0]


def test_violation_counts_only_imposed_constraints():
    normals = np.array([[[1.0, 0.0], [0.0, 1.0]], [[1.0, 0.0], [0.0, 1.0]]])
    offsets = np.array([[1.0, np.nan], [0.5, 2.0]])
    p_next = np.array([[1.5, 5.0], [0.4, 2.5]])
    violated, imposed = m.constraint_violations(normals, offsets, p_next)
    assert imposed.tolist() == [[True, False], [True, True]]
    assert violated.tolist() == [[True, False], [False, True]]
    assert m.violation_rates(violated, imposed).tolist() == [0.5, 1.0]


def test_wilson_interval_matches_a_hand_computation():
    # Wilson (1927): centre (k + z^2/2) / (n + z^2), half-width
    # z sqrt(n) / (n + z^2) * sqrt(phat (1 - phat) + z^2 / (4 n)), z = Phi^-1(0.975)
    z = 1.959963984540054
    for k, n in [(0, 50), (3, 100), (50, 50), (17, 400)]:
        phat = k / n
        centre = (k + z * z / 2) / (n + z * z)
        half = z * math.sqrt(n) / (n + z * z) * math.sqrt(phat * (1 - phat) + z * z / (4 * n))
        lo, hi = m.wilson_interval(k, n)
        assert lo == pytest.approx(max(0.0, centre - half), abs=1e-12)
        assert hi == pytest.approx(min(1.0, centre + half), abs=1e-12)
    # one worked number: 3 of 100 -> [0.01025, 0.08452]
    assert m.wilson_interval(3, 100) == pytest.approx((0.010255, 0.084519), abs=1e-6)


def test_wilson_interval_is_scipys_and_honours_the_confidence_level():
    lo90, hi90 = m.wilson_interval(17, 400, confidence=0.90)
    ref = binomtest(17, 400).proportion_ci(confidence_level=0.90, method="wilson")
    assert (lo90, hi90) == (ref.low, ref.high)
    lo95, hi95 = m.wilson_interval(17, 400)
    assert lo95 < lo90 < 17 / 400 < hi90 < hi95


def test_wilson_interval_of_no_trials_is_nan():
    assert all(math.isnan(v) for v in m.wilson_interval(0, 0))


def test_time_to_goal_and_path_length():
    t = np.arange(5) * 0.5
    p = np.array([[0, 0], [3, 4], [3, 8], [6, 12], [6, 12.05]], dtype=float)
    assert m.path_length(p) == pytest.approx(5 + 4 + 5 + 0.05)
    assert m.time_to_goal(t, p, np.array([6.0, 12.0]), 0.1) == pytest.approx(1.5)
    assert m.time_to_goal(t, p, np.array([100.0, 0.0]), 0.1) is None


def test_summary_stats_ignores_nan():
    s = m.summary_stats(np.array([1.0, np.nan, 3.0, 2.0]), "q")
    assert s["q_median"] == 2.0 and s["q_max"] == 3.0 and s["q_mean"] == 2.0
    assert m.summary_stats(np.array([np.nan]), "q")["q_median"] is None
