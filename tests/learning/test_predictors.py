import numpy as np
import pytest

from learning import FunctionPredictors, UnicyclePredictors, unicycle_predictors
from learning.errors import ConfigurationError
from learning.predictors import RobotPredictors
from robots import PYMATH, Unicycle


def _model(x, d, e):
    """Eq. "unicycle" with w = 0: the project's one definition (tested in tests/robots)."""
    return Unicycle(h=1e-3, r=0.15, R=0.4).step(x, d, e, PYMATH)


def test_unicycle_predictors_match_the_papers_model_for_each_road_parameter():
    pred = unicycle_predictors()
    x = np.array([1.0, -2.0, 0.7])
    d = np.array([9.5, 10.5])
    F = pred(0, x, d)
    for i, e in enumerate([(0, 0), (10, 0), (0, 10)]):
        np.testing.assert_allclose(F[i], _model(x, d, e), rtol=0, atol=1e-15)


@pytest.mark.parametrize("e", [(4.0, 0.0), (-6.0, 0.0), (0.0, 0.0), (2.5, -3.0)])
def test_alpha_star_reproduces_the_true_model_exactly(e):
    pred = unicycle_predictors()
    a = pred.alpha_star(e)
    assert a.sum() == pytest.approx(1.0, abs=1e-14)
    rng = np.random.default_rng(1)
    for _ in range(20):
        x = rng.normal(size=3) * [5, 5, 3]
        d = rng.normal(size=2) * 10
        np.testing.assert_allclose(a @ pred(0, x, d), _model(x, d, e), rtol=0, atol=1e-12)


def test_alpha_star_of_the_papers_zones():
    pred = unicycle_predictors()
    np.testing.assert_allclose(pred.alpha_star((4, 0)), [0.6, 0.4, 0.0], atol=1e-14)
    np.testing.assert_allclose(pred.alpha_star((-6, 0)), [1.6, -0.6, 0.0], atol=1e-14)
    np.testing.assert_allclose(pred.alpha_star((0, 0)), [1.0, 0.0, 0.0], atol=1e-14)


def test_flat_call_and_batch_agree():
    pred = unicycle_predictors()
    rng = np.random.default_rng(2)
    X = rng.normal(size=(7, 3))
    D = rng.normal(size=(7, 2)) * 10
    B = pred.batch(np.arange(7), X, D)
    assert B.shape == (7, 3, 3)
    for k in range(7):
        np.testing.assert_allclose(pred(k, X[k], D[k]), B[k], rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(np.array(pred.flat(k, X[k].tolist(), D[k].tolist())),
                                   B[k].ravel(), rtol=1e-15, atol=1e-15)


def test_function_predictors_support_any_n_and_p():
    fs = (lambda t, x, d: x, lambda t, x, d: x + d[0], lambda t, x, d: 2 * x,
          lambda t, x, d: x * t)
    pred = FunctionPredictors(fs, n=2, m=1)
    assert pred.p == 4
    F = pred(3.0, np.array([1.0, 2.0]), np.array([0.5]))
    np.testing.assert_allclose(F, [[1, 2], [1.5, 2.5], [2, 4], [3, 6]])
    assert pred.flat(3.0, [1.0, 2.0], [0.5]) == [1, 2, 1.5, 2.5, 2, 4, 3, 6]


def test_invalid_unicycle_parameters_raise_configuration_error():
    with pytest.raises(ConfigurationError):
        UnicyclePredictors(h=-1.0)
    with pytest.raises(ConfigurationError):
        UnicyclePredictors(e=())


def test_function_predictor_of_the_wrong_output_shape_raises_shape_error():
    from learning.errors import ShapeError

    pred = FunctionPredictors((lambda t, x, d: x, lambda t, x, d: np.zeros(3)), n=2, m=1)
    with pytest.raises(ShapeError):
        pred(0.0, np.zeros(2), np.zeros(1))


def test_the_hot_path_flat_equals_the_generic_robot_definition():
    # UnicyclePredictors.flat is a deliberate hot-path copy of robots.Unicycle.step (one
    # cos/sin for all predictors): it must equal the generic RobotPredictors path
    fast = unicycle_predictors(h=2e-3, r=0.2, R=0.5, e=((0, 0), (3, -1), (-2, 4), (1, 1)))
    generic = RobotPredictors(Unicycle(h=2e-3, r=0.2, R=0.5), fast.e)
    rng = np.random.default_rng(5)
    for _ in range(50):
        x = (rng.normal(size=3) * [10, 10, 7]).tolist()
        d = (rng.normal(size=2) * 20).tolist()
        np.testing.assert_allclose(fast.flat(0, x, d), generic.flat(0, x, d), rtol=1e-15,
                                   atol=1e-15)
    X, D = rng.normal(size=(6, 3)), rng.normal(size=(6, 2))
    np.testing.assert_array_equal(fast.batch(np.arange(6), X, D),
                                  generic.batch(np.arange(6), X, D))
    assert (generic.n, generic.m, generic.p, generic.angle_components) == (3, 2, 4, (2,))
