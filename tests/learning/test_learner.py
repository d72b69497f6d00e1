import math

import numpy as np
import pytest

from learning import AmbiguitySet, FunctionPredictors, PLearner, unicycle_predictors
from learning.errors import ConfigurationError, LearningError, ShapeError
from learning.estimators import default_normal_equations, paper_normal_equations
from learning.radius import eps_lemma


def _paper_like_data(K, seed=0, e=(4.0, 0.0)):
    """Open-loop unicycle data with the paper's plan, noise h * N(0, 0.5^2), one zone."""
    pred = unicycle_predictors()
    a_star = pred.alpha_star(e)
    rng = np.random.default_rng(seed)
    X = np.zeros((K + 1, 3))
    D = np.empty((K, 2))
    for k in range(K):
        s = 0.5 * math.sin(20e-3 * math.pi * k)
        D[k] = (10 - s, 10 + s)
        X[k + 1] = a_star @ pred(k, X[k], D[k]) + 1e-3 * 0.5 * rng.normal(size=3)
    return pred, a_star, X, D


def _naive_alpha(L, mode):
    F, Xn = L.window()
    if mode == "default":
        M, v = default_normal_equations(F, Xn)
        tail = np.linalg.solve(M, v)
        return np.concatenate([[1 - tail.sum()], tail]), (M, v)
    A, b = paper_normal_equations(F, Xn, (2,))
    U, s, Vt = np.linalg.svd(A)
    keep = s > L.sigma
    return Vt[keep].T @ ((U[:, keep].T @ b) / s[keep]), (A, b)


@pytest.mark.parametrize("mode", ["default", "paper"])
def test_rolling_statistics_agree_with_naive_recomputation_after_20000_updates(mode):
    pred, _, X, D = _paper_like_data(20000)
    L = PLearner(pred, T0=300, mode=mode)
    for k in range(20000):
        L.update(X[k], D[k], X[k + 1])
        if k in (150, 7777, 19999):
            alpha_naive, (S1, s2) = _naive_alpha(L, mode)
            R1, r2 = L.normal_equations()
            assert np.linalg.norm(R1 - S1) <= 1e-12 * np.linalg.norm(S1)
            assert np.linalg.norm(r2 - s2) <= 1e-12 * np.linalg.norm(s2)
            np.testing.assert_allclose(L.alpha, alpha_naive, rtol=1e-9, atol=0)
    # the window holds exactly the last T0 transitions, oldest first
    F, Xn = L.window()
    np.testing.assert_allclose(Xn, X[-300:], rtol=0, atol=0)
    np.testing.assert_allclose(F, pred.batch(np.arange(19700, 20000), X[-301:-1], D[-300:]),
                               rtol=1e-15, atol=1e-15)


def test_default_mode_tracks_alpha_star_in_one_zone():
    pred, a_star, X, D = _paper_like_data(2000, seed=3)
    L = PLearner(pred, T0=300)
    errs = []
    for k in range(2000):
        L.update(X[k], D[k], X[k + 1])
        if k >= 1000:
            errs.append(np.abs(L.alpha - a_star).max())
    errs = np.array(errs)
    # OLS std of alpha_2 is ~0.04 at T0 = 300: mean |error| ~0.03
    assert errs.mean() <= 0.05
    assert np.percentile(errs, 95) <= 0.10


def test_warm_up_t0_and_t1_never_crash():
    pred, _, X, D = _paper_like_data(3)
    for mode in ("default", "paper"):
        L = PLearner(pred, mode=mode)
        with pytest.raises(LearningError):
            L.ambiguity_set(D[0])          # no state known: the caller must pass x
        A0 = L.ambiguity_set(D[0], x=X[0])
        assert A0.T == 0 and A0.atoms.shape == (1, 3) and A0.radius == math.inf
        np.testing.assert_allclose(A0.alpha, L.alpha0)
        np.testing.assert_allclose(A0.center, pred(0, X[0], D[0])[0])
        L.update(X[0], D[0], X[1])
        A1 = L.ambiguity_set(D[1])
        assert A1.T == 1 and A1.atoms.shape == (1, 3)
        assert A1.eps == pytest.approx(eps_lemma(1, 0.05, 5e-4, 3))
        assert np.all(np.isfinite(A1.atoms))


def test_T_is_min_of_t_and_T0():
    pred, _, X, D = _paper_like_data(30)
    L = PLearner(pred, T0=10)
    for k in range(30):
        L.update(X[k], D[k], X[k + 1])
        assert L.T == min(k + 1, 10)
        assert L.ambiguity_set(D[k]).atoms.shape == (min(k + 1, 10), 3)


def test_robot_at_rest_at_origin_is_rank_deficient_in_paper_mode_and_handled():
    # x = 0, d = 0, smooth road, no noise: f^(1)_k = 0, A is singular, P divides by zero
    pred = unicycle_predictors()
    L = PLearner(pred, mode="paper")
    for _ in range(20):
        assert L.update(np.zeros(3), np.zeros(2), np.zeros(3))
    A = L.ambiguity_set(np.zeros(2))
    assert np.all(np.isfinite(A.atoms)) and np.all(np.isfinite(A.alpha))
    assert not A.identifiable


def test_unexcited_window_is_flagged_in_default_mode_and_alpha_stays_finite():
    # predictors that differ only through d: at rest (d = 0) the differences vanish
    fs = (lambda t, x, d: x, lambda t, x, d: x + 1e-3 * d[0], lambda t, x, d: x + 1e-3 * d[1])
    pred = FunctionPredictors(fs, n=2, m=2)
    L = PLearner(pred, T0=50, sigma=1e-3)
    rng = np.random.default_rng(0)
    x = np.zeros(2)
    for _ in range(60):
        xn = x + 1e-3 * rng.normal(size=2)
        L.update(x, np.zeros(2), xn)
        x = xn
    np.testing.assert_allclose(L.alpha, [1.0, 0.0, 0.0])
    assert L.gamma == math.inf
    A0 = L.ambiguity_set(np.zeros(2))
    assert A0.H == 0.0 and math.isfinite(A0.radius)   # the unknown direction is irrelevant
    A1 = L.ambiguity_set(np.array([1.0, 0.0]))
    assert A1.radius == math.inf and not A1.identifiable


def test_non_finite_measurements_are_rejected_and_leave_the_learner_unchanged():
    pred, _, X, D = _paper_like_data(50)
    L = PLearner(pred, T0=20)
    for k in range(40):
        L.update(X[k], D[k], X[k + 1])
    before = L.alpha
    for bad in (np.nan, np.inf, -np.inf):
        assert not L.update(X[40], D[40], np.array([bad, 0.0, 0.0]))
        assert not L.update(np.array([0.0, bad, 0.0]), D[40], X[41])
        assert not L.update(X[40], np.array([bad, 1.0]), X[41])
    assert L.n_rejected == 9 and L.T == 20
    np.testing.assert_array_equal(L.alpha, before)
    assert np.all(np.isfinite(L.ambiguity_set(D[40]).atoms))


def test_wrong_shapes_raise_shape_error():
    L = PLearner(unicycle_predictors())
    with pytest.raises(ShapeError):
        L.update(np.zeros(2), np.zeros(2), np.zeros(3))
    with pytest.raises(ShapeError):
        L.update(np.zeros((3, 1)), np.zeros(2), np.zeros(3))


@pytest.mark.parametrize("kwargs", [dict(T0=0), dict(beta=1.0), dict(sigma=0.0),
                                    dict(mode="other"), dict(alpha0=[0.5, 0.0, 0.0]),
                                    dict(theta=-1.0)])
def test_invalid_configuration_raises(kwargs):
    with pytest.raises(ConfigurationError):
        PLearner(unicycle_predictors(), **kwargs)


@pytest.mark.parametrize("mode", ["default", "paper"])
def test_ambiguity_set_fields_follow_the_formulas(mode):
    pred, _, X, D = _paper_like_data(400)
    L = PLearner(pred, T0=300, mode=mode)
    for k in range(400):
        L.update(X[k], D[k], X[k + 1])
    d = np.array([9.0, 11.0])
    A = L.ambiguity_set(d)
    assert isinstance(A, AmbiguitySet) and A.mode == mode and A.T == 300 and A.t == 400
    F, Xn = L.window()
    center = A.alpha @ pred(400, X[400], d)
    np.testing.assert_allclose(A.center, center, rtol=1e-14)
    np.testing.assert_allclose(A.residuals, Xn - np.einsum("kin,i->kn", F, A.alpha),
                               rtol=1e-12, atol=1e-15)
    assert A.radius == pytest.approx(A.eps + A.gamma * A.H, rel=1e-14)
    assert A.eps == pytest.approx(eps_lemma(300, 0.05, 5e-4, 3), rel=1e-14)
    assert 0.0 <= A.confidence <= 0.95 + 1e-12
    with pytest.raises(ValueError):
        A.atoms[0, 0] = 1.0          # read-only


def test_paper_atoms_equal_the_papers_xi_construction():
    # eq. "empdistn": atom_k = sum_i alpha_i [f^(i)(t, x_t, d) + x_{k+1}/(alpha^T 1) - f^(i)_k]
    pred, _, X, D = _paper_like_data(100)
    L = PLearner(pred, T0=50, mode="paper")
    for k in range(100):
        L.update(X[k], D[k], X[k + 1])
    d = np.array([10.0, 10.0])
    A = L.ambiguity_set(d)
    F, Xn = L.window()
    Ft = pred(100, X[100], d)
    a = A.alpha
    xi = Ft[None] + Xn[:, None, :] / a.sum() - F                  # (T, p, n)
    np.testing.assert_allclose(A.atoms, np.einsum("i,kin->kn", a, xi), rtol=1e-12)


def test_alpha_is_cached_until_the_next_update():
    pred, _, X, D = _paper_like_data(20)
    L = PLearner(pred)
    L.update(X[0], D[0], X[1])
    e1 = L.estimate()
    assert L.estimate() is e1
    L.update(X[1], D[1], X[2])
    assert L.estimate() is not e1


def test_data_driven_radius_rule_replaces_only_the_radius():
    pred, _, X, D = _paper_like_data(400)
    La = PLearner(pred, T0=300)
    Lb = PLearner(pred, T0=300, radius_rule="data")
    for k in range(400):
        La.update(X[k], D[k], X[k + 1])
        Lb.update(X[k], D[k], X[k + 1])
    a, b = La.ambiguity_set(D[-1]), Lb.ambiguity_set(D[-1])
    np.testing.assert_array_equal(a.atoms, b.atoms)
    assert a.eps == b.eps and b.radius_rule == "data" and a.radius_rule == "theorem"
    assert math.isfinite(b.radius) and b.radius > a.model_term


def test_default_alpha_always_sums_to_one():
    pred, _, X, D = _paper_like_data(700, seed=9)
    L = PLearner(pred, T0=100)
    for k in range(700):
        L.update(X[k], D[k], X[k + 1])
        if k % 50 == 0:
            assert L.alpha.sum() == pytest.approx(1.0, abs=1e-12)


def test_invalid_radius_rule_raises():
    with pytest.raises(ConfigurationError):
        PLearner(unicycle_predictors(), radius_rule="magic")


@pytest.mark.parametrize("kwargs", [dict(T0=True), dict(T0=2.5), dict(beta=float("nan")),
                                    dict(delta=0.0), dict(sigma=float("inf")),
                                    dict(sigma="0.5"), dict(theta=float("nan")),
                                    dict(theta=float("inf")), dict(lam=0.0),
                                    dict(lam=float("inf")), dict(alpha0=[np.nan, 0.0, 1.0]),
                                    dict(alpha0=[1.0, np.inf, 0.0], mode="paper")])
def test_non_finite_or_mistyped_configuration_raises_configuration_error(kwargs):
    with pytest.raises(ConfigurationError) as err:
        PLearner(unicycle_predictors(), **kwargs)
    assert next(k for k in kwargs if k != "mode") in str(err.value)


def test_predictors_must_be_a_predictor_set():
    with pytest.raises(ConfigurationError):
        PLearner(None)
    with pytest.raises(ConfigurationError):
        PLearner(lambda t, x, d: x)


def test_malformed_measurements_raise_shape_error_not_a_numpy_error():
    L = PLearner(unicycle_predictors())
    for bad in (["a", 0.0, 0.0], 1.0, [[0.0, 0.0, 0.0]], None):
        with pytest.raises(ShapeError):
            L.update(bad, np.zeros(2), np.zeros(3))
    assert L.T == 0


def test_overflowing_measurements_are_rejected_like_non_finite_ones():
    pred, _, X, D = _paper_like_data(30)
    L = PLearner(pred, T0=20)
    for k in range(25):
        L.update(X[k], D[k], X[k + 1])
    before = L.alpha
    # finite numbers whose predictions overflow to inf
    assert not L.update(np.array([1e308, 0.0, 0.0]), np.array([1e308, 1e308]), X[26])
    assert L.n_rejected == 1 and L.T == 20
    np.testing.assert_array_equal(L.alpha, before)


def test_ambiguity_set_rejects_a_non_finite_candidate_input_or_state():
    from learning import NonFiniteError

    pred, _, X, D = _paper_like_data(10)
    L = PLearner(pred)
    for k in range(10):
        L.update(X[k], D[k], X[k + 1])
    with pytest.raises(NonFiniteError):
        L.ambiguity_set(np.array([np.nan, 10.0]))
    with pytest.raises(NonFiniteError):
        L.ambiguity_set(D[0], x=np.array([0.0, np.inf, 0.0]))
    with pytest.raises(ShapeError):
        L.ambiguity_set(np.zeros(3))
    assert issubclass(NonFiniteError, LearningError)


def test_paper_mode_gamma_c_H_and_confidence_follow_from_the_window_by_hand():
    # Independent recomputation from the raw window: P_k, eta = max ||P_k f^(i)_k||,
    # A = (1/T) sum <f^(j), P f^(i)>, sigma_min the smallest singular value above sigma,
    # c = sigma e eta sqrt(n p) / sigma_min, gamma = n c + theta (Simulations section),
    # H = (1/T) sum_i sum_k ||f^(i)_k - f^(i)_t|| (Theorem "ambiguityP"), and eq. "modgua".
    pred, _, X, D = _paper_like_data(500, seed=4)
    sigma, theta, beta, n, p = 5e-4, 0.01, 0.05, 3, 3
    L = PLearner(pred, T0=200, mode="paper", sigma=sigma, theta=theta, beta=beta)
    for k in range(500):
        L.update(X[k], D[k], X[k + 1])
    F, Xn = L.window()
    Fw = pred.batch(np.arange(300, 500), X[300:500], D[300:500])   # the window, recomputed
    np.testing.assert_allclose(F, Fw, rtol=0, atol=1e-15)
    T = 200
    mx = np.abs(Fw).max(axis=1)                                   # (T, n)
    P = 1.0 / (math.sqrt(p) * mx)
    P[:, 2] = 1.0
    PF = Fw * P[:, None, :]
    eta = np.linalg.norm(PF, axis=-1).max()
    A = np.array([[np.sum(Fw[:, j] * PF[:, i]) / T for j in range(p)] for i in range(p)])
    s = np.linalg.svd(A, compute_uv=False)
    smin = s[s > sigma].min()
    c = sigma * math.e * eta * math.sqrt(n * p) / smin
    gamma = n * c + theta
    d = np.array([10.5, 9.5])
    amb = L.ambiguity_set(d)
    est = L.estimate()
    assert est.eta == pytest.approx(eta, rel=1e-12)
    assert est.sigma_min == pytest.approx(smin, rel=1e-9)
    assert est.c == pytest.approx(c, rel=1e-9)
    assert amb.gamma == pytest.approx(gamma, rel=1e-9)
    Ft = pred(500, X[500], d)
    H = sum(np.linalg.norm(Fw[k, i] - Ft[i]) for k in range(T) for i in range(p)) / T
    assert amb.H == pytest.approx(H, rel=1e-12)
    expo = (n * c - gamma) ** 2 * T**2 / (2 * ((2 * T - 1) * c * gamma + n * c**2))
    assert amb.confidence == pytest.approx((1 - beta) * (1 - math.exp(-expo)), rel=1e-9)


def test_default_mode_H_is_the_predictor_difference_sum_by_hand():
    pred, _, X, D = _paper_like_data(300, seed=6)
    L = PLearner(pred, T0=100)
    for k in range(300):
        L.update(X[k], D[k], X[k + 1])
    d = np.array([9.0, 11.0])
    amb = L.ambiguity_set(d)
    Fw = pred.batch(np.arange(200, 300), X[200:300], D[200:300])
    Ft = pred(300, X[300], d)
    H = sum(np.linalg.norm((Fw[k, i] - Fw[k, 0]) - (Ft[i] - Ft[0]))
            for k in range(100) for i in (1, 2)) / 100
    assert amb.H == pytest.approx(H, rel=1e-12)
    assert amb.confidence == pytest.approx(1 - 0.05 - 0.05)
