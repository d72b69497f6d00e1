import casadi as ca
import numpy as np
import pytest

from drmpc import ParametricModel, UnicycleModel
from drmpc.errors import ConfigurationError, ShapeError
from drmpc.model import SUM_ALPHA_TOL
from robots import PYMATH, Unicycle

ROBOT = Unicycle(h=1e-3, r=0.15, R=0.4)
E = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]])


def _mixture_step(x, d, alpha):
    """sum_i alpha_i f^(i): the robot's one definition, mixed by hand."""
    return sum(a * ROBOT.step(x, d, e, PYMATH) for a, e in zip(alpha, E, strict=True))


def _composed_period(x, d, alpha, steps=50):
    for _ in range(steps):
        x = _mixture_step(x, d, alpha)
    return x


def test_one_step_is_the_alpha_mixture_of_the_robot(model):
    x = np.array([0.3, -0.2, 0.7])
    d = np.array([9.0, 11.0])
    for alpha in (np.array([0.6, 0.4, 0.0]), np.array([1.3, -0.2, 0.4])):
        assert np.allclose(model.step(x, d, alpha), _mixture_step(x, d, alpha), atol=1e-15)


@pytest.mark.parametrize("alpha", [[0.6, 0.4, 0.0], [1.6, -0.6, 0.0], [0.2, 0.3, 0.5],
                                   [1.0, 0.0, 0.0]])
@pytest.mark.parametrize("d", [(10.0, 12.0), (10.0, 10.0), (-5.0, 20.0), (0.0, 0.0)])
def test_closed_form_period_map_equals_the_composed_map_when_alpha_sums_to_one(model, alpha,
                                                                                 d):
    alpha, d = np.asarray(alpha), np.asarray(d)
    assert model.uses_closed_form(alpha)
    x = np.array([2.0, -1.0, 0.3])
    assert np.allclose(model.period_map(x, d, alpha), _composed_period(x, d, alpha),
                       rtol=0, atol=1e-12)
    # and its Jacobians equal those of the composed map (both forms' CasADi functions)
    xs, ds = ca.SX.sym("x", 3), ca.SX.sym("d", 2)
    jac = [ca.Function("J", [xs, ds], [ca.jacobian(
        model.casadi_period_map(closed_form=c)(xs, ds, alpha), ca.vertcat(xs, ds))])(x, d)
        for c in (True, False)]
    assert np.allclose(np.asarray(jac[0]), np.asarray(jac[1]), rtol=0, atol=1e-12)


def test_weights_that_do_not_sum_to_one_use_the_composed_map(model):
    # paper mode: sum(alpha) != 1, the mixture is not a unicycle; the closed form would be wrong
    alpha = np.array([0.7, 0.2, 0.05])
    assert not model.uses_closed_form(alpha)
    assert model.uses_closed_form(np.array([0.7, 0.3, SUM_ALPHA_TOL / 2]))
    x, d = np.array([2.0, -1.0, 0.3]), np.array([10.0, 12.0])
    ref = _composed_period(x, d, alpha)
    assert np.allclose(model.period_map(x, d, alpha), ref, rtol=0, atol=1e-12)
    closed = np.asarray(model.casadi_period_map(closed_form=True)(x, d, alpha)).ravel()
    assert np.abs(closed - ref).max() > 1e-3  # the two forms differ here


def test_period_map_holds_the_input_for_steps_per_period_steps():
    model = UnicycleModel(steps_per_period=7)
    x, d, alpha = np.array([0.0, 0.0, 0.3]), np.array([10.0, 12.0]), np.array([1.0, 0.0, 0.0])
    assert np.allclose(model.period_map(x, d, alpha), _composed_period(x, d, alpha, 7),
                       atol=1e-14)
    assert model.dt == pytest.approx(7e-3) and model.steps_per_period == 7
    assert not hasattr(model, "m")  # drmpc says steps_per_period


@pytest.mark.parametrize("alpha", [[0.7, 0.2, 0.1], [0.7, 0.2, 0.11]])
def test_jacobians_match_central_finite_differences(model, alpha):
    x = np.array([0.5, 0.1, 1.1])
    d = np.array([7.0, 13.0])
    alpha = np.asarray(alpha)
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


@pytest.mark.parametrize("alpha", [[0.6, 0.4, 0.0], [0.6, 0.5, 0.0]])
def test_linearization_along_a_plan_is_exact_on_the_nominal_trajectory(model, alpha):
    rng = np.random.default_rng(0)
    d_nom = 10 + rng.uniform(-3, 3, size=(6, 2))
    alpha = np.asarray(alpha)
    x0 = np.array([0.1, 0.2, 0.3])
    lin = model.linearize(x0, d_nom, alpha)
    assert lin.x_nom.shape == (7, 3) and lin.A.shape == (6, 3, 3) and lin.B.shape == (6, 3, 2)
    x = x0
    for j in range(6):
        x = _composed_period(x, d_nom[j], alpha)
        assert np.allclose(lin.x_nom[j + 1], x, atol=1e-12)
        xn, A, B = model.jacobians(lin.x_nom[j], d_nom[j], alpha)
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
    with pytest.raises(ShapeError):
        model.step(np.zeros(3), np.zeros(2), np.ones(2))
    with pytest.raises(ConfigurationError):
        UnicycleModel(steps_per_period=0)
    with pytest.raises(ShapeError):
        UnicycleModel(e_list=((0, 0, 0),))
    with pytest.raises(ConfigurationError):
        ParametricModel(object(), E)


def test_model_agrees_with_the_learners_predictor_mixture(model):
    # the controller's model and the learner's predictors are built from one robot model:
    # the learned model sum_i alpha_i f^(i) must be the same function in both packages
    from learning import unicycle_predictors

    pred = unicycle_predictors(h=model.h, r=model.r, R=model.R, e=model.e_list)
    rng = np.random.default_rng(8)
    for _ in range(20):
        x = rng.normal(size=3) * [3.0, 3.0, 2.0]
        d = rng.uniform(-20, 20, size=2)
        alpha = rng.normal(size=3)
        assert np.allclose(model.step(x, d, alpha), alpha @ pred(0, x, d), rtol=0, atol=1e-12)
