import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from learning import PLearner, unicycle_predictors
from learning.estimators import (
    DefaultEstimator,
    default_normal_equations,
    paper_normal_equations,
    paper_regularization,
)


def test_paper_regularization_hand_computation():
    F = np.array([[1.0, -2.0, 0.1], [3.0, 0.5, 0.2], [-4.0, 1.0, 0.3]])   # (p=3, n=3)
    P = paper_regularization(F, angle_components=(2,))
    np.testing.assert_allclose(P, [1 / (math.sqrt(3) * 4), 1 / (math.sqrt(3) * 2), 1.0])
    # a component where every predictor is zero gets P = 0 instead of a division by zero
    F[:, 1] = 0.0
    assert paper_regularization(F)[1] == 0.0


def test_paper_regularization_bounds_eta_by_one_when_n_equals_p():
    # Remark "select_eps": with P_jj = 1 / (sqrt(p) max_i |f^(i)(j)|), ||P f^(i)|| <= sqrt(n/p)
    rng = np.random.default_rng(0)
    F = rng.normal(size=(100, 3, 3)) * 10
    P = paper_regularization(F)
    assert np.linalg.norm(F * P[:, None, :], axis=-1).max() <= 1.0 + 1e-12


def test_paper_A_b_hand_computation_on_one_sample():
    F = np.array([[[1.0, 2.0], [3.0, 4.0]]])    # T=1, p=2, n=2
    Xn = np.array([[5.0, 6.0]])
    A, b = paper_normal_equations(F, Xn)
    P = np.array([1 / (math.sqrt(2) * 3), 1 / (math.sqrt(2) * 4)])
    A_hand = np.array([[P @ (F[0, 0] * F[0, 0]), P @ (F[0, 0] * F[0, 1])],
                       [P @ (F[0, 1] * F[0, 0]), P @ (F[0, 1] * F[0, 1])]])
    b_hand = np.array([P @ (Xn[0] * F[0, 0]), P @ (Xn[0] * F[0, 1])])
    np.testing.assert_allclose(A, A_hand, rtol=1e-15)
    np.testing.assert_allclose(b, b_hand, rtol=1e-15)


def test_default_M_v_hand_computation():
    F = np.array([[[1.0, 2.0], [2.0, 2.0], [1.0, 5.0]]])   # T=1, p=3, n=2
    Xn = np.array([[1.5, 3.0]])
    M, v = default_normal_equations(F, Xn)
    G = np.array([[1.0, 0.0], [0.0, 3.0]])     # rows: f2 - f1, f3 - f1
    z = np.array([0.5, 1.0])
    np.testing.assert_allclose(M, G @ G.T)
    np.testing.assert_allclose(v, G @ z)


@pytest.mark.parametrize("e", [(4.0, 0.0), (-6.0, 0.0), (0.0, 0.0)])
def test_default_estimator_recovers_alpha_star_exactly_without_noise(e):
    pred = unicycle_predictors()
    a_star = pred.alpha_star(e)
    L = PLearner(pred, T0=50)
    rng = np.random.default_rng(0)
    x = np.zeros(3)
    for _ in range(60):
        d = 10 + rng.normal(size=2)
        xn = a_star @ pred(0, x, d)
        L.update(x, d, xn)
        x = xn
    np.testing.assert_allclose(L.alpha, a_star, atol=1e-8)


def test_paper_estimator_satisfies_its_normal_equations():
    # alpha = pinv(A) b solves A alpha = b whenever b lies in the kept range of A
    pred = unicycle_predictors()
    a_star = pred.alpha_star((4.0, 0.0))
    L = PLearner(pred, T0=80, mode="paper", sigma=1e-12)
    rng = np.random.default_rng(1)
    x = np.array([0.5, 0.3, 0.4])
    for _ in range(100):
        d = 10 + 5 * rng.normal(size=2)
        xn = a_star @ pred(0, x, d)
        L.update(x, d, xn)
        x = xn
    A, b = L.normal_equations()
    np.testing.assert_allclose(A @ L.alpha, b, rtol=1e-6, atol=1e-12)


@settings(max_examples=300, deadline=None)
@given(F=st.lists(st.floats(-1e150, 1e150), min_size=9, max_size=9),
       xn=st.lists(st.floats(-1e150, 1e150), min_size=3, max_size=3))
def test_unrolled_terms_for_the_unicycle_shape_are_bit_identical_to_the_general_loop(F, xn):
    est = DefaultEstimator(3, 3, 5e-4, 0.05, 0.05, 1e-8, np.array([1.0, 0.0, 0.0]))
    assert est.terms.__name__ == "_terms_q2_n3"
    fast = est.terms(F, xn)[0]
    general = DefaultEstimator.terms(est, F, xn)[0]
    assert len(fast) == est.n_sums == 11
    np.testing.assert_array_equal(fast, general)      # NaN (inf - inf) counts as equal
