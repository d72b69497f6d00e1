import numpy as np
import pytest
from scipy.stats import wasserstein_distance

from learning.errors import ShapeError
from learning.wasserstein import w1_1d, w1_exact


@pytest.mark.parametrize("sizes", [(60, 20), (20, 60), (7, 7), (1, 5)])
def test_assignment_equals_scipy_in_one_dimension(sizes):
    # an identity for every pair of samples (not a statistical claim): exact OT in 1-D
    rng = np.random.default_rng(sum(sizes))
    x, y = rng.normal(size=sizes[0]), rng.standard_t(3, size=sizes[1])
    assert w1_exact(x[:, None], y[:, None]) == pytest.approx(wasserstein_distance(x, y),
                                                             rel=1e-12)
    assert w1_1d(x, y) == wasserstein_distance(x, y)


def test_w1_1d_accepts_sizes_that_are_not_multiples():
    # {0, 1, 2} vs {0, 3}: the quantile functions differ by 0 on [0, 1/3), 1 on [1/3, 1/2),
    # 2 on [1/2, 2/3), 1 on [2/3, 1): W1 = 1/6 + 2/6 + 1/3 = 5/6
    assert w1_1d([0.0, 1.0, 2.0], [0.0, 3.0]) == pytest.approx(5 / 6, rel=1e-14)


def test_a_translate_is_at_the_length_of_the_shift():
    # every coupling moves each point by at least the shift on average (Jensen), and the
    # identity coupling moves it by exactly that
    x = np.random.default_rng(4).normal(size=(40, 3))
    v = np.array([0.3, -0.4, 1.2])
    assert w1_exact(x, x + v) == pytest.approx(np.linalg.norm(v), rel=1e-12)


def test_hand_computed_two_point_example():
    # {0, 1} vs {0.5, 3} (1-D): optimal plan 0 -> 0.5, 1 -> 3: (0.5 + 2) / 2
    assert w1_exact([[0.0], [1.0]], [[3.0], [0.5]]) == pytest.approx(1.25)
    assert w1_1d([0.0, 1.0], [3.0, 0.5]) == pytest.approx(1.25)


def test_replication_does_not_change_the_distance_and_order_of_arguments_does_not_matter():
    rng = np.random.default_rng(5)
    x, y = rng.normal(size=(12, 2)), rng.normal(size=(4, 2))
    d = w1_exact(x, y)
    assert w1_exact(y, x) == pytest.approx(d, rel=1e-12)
    assert w1_exact(x, np.repeat(y, 3, axis=0)) == pytest.approx(d, rel=1e-12)


def test_sizes_that_are_not_multiples_are_rejected():
    with pytest.raises(ShapeError, match="multiple"):
        w1_exact(np.zeros((5, 3)), np.zeros((3, 3)))
    with pytest.raises(ShapeError, match="shapes"):
        w1_exact(np.zeros((4, 3)), np.zeros((2, 2)))
