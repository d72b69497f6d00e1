import numpy as np
import pytest

from drmpc import UnicycleModel
from drmpc.errors import ConfigurationError, DimensionError


def numpy_step(x, d, e, h=1e-3, r=0.15, R=0.4):
    """The paper's unicycle (Simulations section), one plant step, w = 0."""
    u1 = r / 2 * (d[0] + d[1] + e[0])
    u2 = r / (2 * R) * (d[0] - d[1] + e[1])
    return np.array([x[0] + h * np.cos(x[2]) * u1, x[1] + h * np.sin(x[2]) * u1, x[2] - h * u2])


def test_one_step_matches_the_papers_equations(model):
    x = np.array([0.3, -0.2, 0.7])
    d = np.array([9.0, 11.0])
    alpha = np.array([0.6, 0.4, 0.0])
    expected = sum(a * numpy_step(x, d, e) for a, e in zip(alpha, model.e_list, strict=True))
    assert np.allclose(model.step(x, d, alpha), expected, atol=1e-14)


def test_mixture_equals_the_model_with_the_mixed_road_parameter(model):
    # sum alpha_i = 1 and sum alpha_i e^(i) = e: the slippery zone e = (4, 0), alpha* = (.6,.4,0)
    x = np.array([1.0, 2.0, -0.4])
    d = np.array([10.0, 10.5])
    assert np.allclose(model.step(x, d, np.array([0.6, 0.4, 0.0])),
                       numpy_step(x, d, (4.0, 0.0)), atol=1e-14)
    assert np.allclose(model.step(x, d, np.array([1.6, -0.6, 0.0])),
                       numpy_step(x, d, (-6.0, 0.0)), atol=1e-14)


def test_period_map_is_m_plant_steps_with_the_input_held(model):
    x = np.array([0.0, 0.0, 0.3])
    d = np.array([10.0, 12.0])
    alpha = np.array([1.0, 0.0, 0.0])
    xs = x.copy()
    for _ in range(model.m):
        xs = numpy_step(xs, d, (0.0, 0.0))
    assert np.allclose(model.period_map(x, d, alpha), xs, atol=1e-13)
    assert model.dt == pytest.approx(0.05)


def test_jacobians_match_central_finite_differences(model):
    x = np.array([0.5, 0.1, 1.1])
    d = np.array([7.0, 13.0])
    alpha = np.array([0.7, 0.2, 0.1])
    _, A, B = model.jacobians(x, d, alpha)
    h = 1e-6
    A_fd = np.column_stack([(model.period_map(x + h * e, d, alpha)
                             - model.period_map(x - h * e, d, alpha)) / (2 * h)
                            for e in np.eye(3)])
    B_fd = np.column_stack([(model.period_map(x, d + h * e, alpha)
                             - model.period_map(x, d - h * e, alpha)) / (2 * h)
                            for e in np.eye(2)])
    assert np.allclose(A, A_fd, atol=1e-7)
    assert np.allclose(B, B_fd, atol=1e-7)


def test_linearization_along_a_plan_is_exact_on_the_nominal_trajectory(model):
    rng = np.random.default_rng(0)
    d_nom = 10 + rng.uniform(-3, 3, size=(6, 2))
    alpha = np.array([0.6, 0.4, 0.0])
    x0 = np.array([0.1, 0.2, 0.3])
    lin = model.linearize(x0, d_nom, alpha)
    assert lin.x_nom.shape == (7, 3) and lin.A.shape == (6, 3, 3) and lin.B.shape == (6, 3, 2)
    for j in range(6):
        xn, A, B = model.jacobians(lin.x_nom[j], d_nom[j], alpha)
        assert np.allclose(lin.x_nom[j + 1], xn, atol=1e-13)
        assert np.allclose(lin.A[j], A) and np.allclose(lin.B[j], B)
        assert np.allclose(A @ lin.x_nom[j] + B @ d_nom[j] + lin.c[j], lin.x_nom[j + 1])


def test_linearization_error_is_second_order_in_the_perturbation(model):
    alpha = np.array([1.0, 0.0, 0.0])
    x, d = np.array([0.0, 0.0, 0.2]), np.array([10.0, 11.0])
    xn, A, B = model.jacobians(x, d, alpha)
    errs = []
    for s in (1e-1, 1e-2):
        dx, dd = s * np.array([0.1, -0.1, 1.0]), s * np.array([5.0, -5.0])
        errs.append(np.linalg.norm(model.period_map(x + dx, d + dd, alpha)
                                   - (xn + A @ dx + B @ dd)))
    assert errs[1] < errs[0] / 50  # quadratic: a factor ~100 for a factor 10 in s


def test_model_rejects_bad_inputs(model):
    with pytest.raises(DimensionError):
        model.step(np.zeros(3), np.zeros(2), np.ones(2))
    with pytest.raises(ConfigurationError):
        UnicycleModel(steps_per_period=0)
    with pytest.raises(DimensionError):
        UnicycleModel(e_list=((0, 0, 0),))


def test_model_agrees_with_the_learners_predictor_mixture(model):
    # two independent implementations of eq. "unicycle" (CasADi here, plain floats in
    # learning): the learned model sum_i alpha_i f^(i) must be the same function
    from learning import unicycle_predictors

    pred = unicycle_predictors(h=model.h, r=model.r, R=model.R, e=model.e_list)
    rng = np.random.default_rng(8)
    for _ in range(20):
        x = rng.normal(size=3) * [3.0, 3.0, 2.0]
        d = rng.uniform(-20, 20, size=2)
        alpha = rng.normal(size=3)
        assert np.allclose(model.step(x, d, alpha), alpha @ pred(0, x, d), rtol=0, atol=1e-12)
