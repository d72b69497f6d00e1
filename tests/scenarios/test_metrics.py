import math

import numpy as np
import pytest
from scipy.stats import binomtest

from scenarios import metrics as m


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


def test_wilson_interval_matches_scipy():
    for k, n in [(0, 50), (3, 100), (50, 50), (17, 400)]:
        lo, hi = m.wilson_interval(k, n)
        ref = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
        assert lo == pytest.approx(ref.low, abs=1e-12)
        assert hi == pytest.approx(ref.high, abs=1e-12)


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
