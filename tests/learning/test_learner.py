import math

import numpy as np
import pytest

from learning import AmbiguitySet, FunctionPredictors, PLearner, unicycle_predictors
from learning.errors import ConfigurationError, LearningError, ShapeError

# eps of Lemma "perfectenv" for n = 3, by hand: sqrt(2 n sigma^2 ln(1/beta) / T) + c T^(-1/3),
# c = (1 + sqrt 2)(1 + sqrt 3) 3^(3.5 - 1/3) 2^7 sigma^3 3^1.5 (the n > 3 formula at n = 3)
C_EPS_UNIT = 6.595754112725151 * 3 ** (19 / 6) * 128 * 5.196152422706632   # times sigma^3


def eps_by_hand(T, beta=0.05, sigma=5e-4):
    return (math.sqrt(2 * 3 * sigma**2 * math.log(1 / beta) / T)
            + C_EPS_UNIT * sigma**3 * T ** (-1 / 3))


def _lstsq_alpha(F, Xn):
    """Sum-to-one least squares written out: rows G_k[j, :] and targets z_k[j], lstsq."""
    G = F[:, 1:, :] - F[:, :1, :]                       # (T, p - 1, n)
    A = G.transpose(0, 2, 1).reshape(-1, G.shape[1])    # (T n, p - 1), order (k, j)
    z = (Xn - F[:, 0, :]).reshape(-1)
    tail = np.linalg.lstsq(A, z, rcond=None)[0]
    return np.concatenate([[1 - tail.sum()], tail]), A.T @ A, A.T @ z


def _paper_A_b_by_hand(F, Xn, angle=(2,)):
    T, p, n = F.shape
    A = np.zeros((p, p))
    b = np.zeros(p)
    for k in range(T):
        mx = np.abs(F[k]).max(axis=0)
        # P_k(j) = 1 / (sqrt(p) max_i |f^(i)_k(j)|); 1 on the heading; 0 if every f is 0
        P = np.array([1.0 if j in angle else (1.0 / (math.sqrt(p) * mx[j]) if mx[j] else 0.0)
                      for j in range(n)])
        for i in range(p):
            b[i] += np.sum(Xn[k] * P * F[k, i]) / T
            for j in range(p):
                A[i, j] += np.sum(F[k, j] * P * F[k, i]) / T
    return A, b


@pytest.mark.parametrize("mode", ["default", "paper"])
def test_rolling_statistics_agree_with_an_independent_recomputation_after_20000_updates(
        mode, sim):
    pred, X, D = sim.open_loop(20000, 0, noise="gauss")
    L = PLearner(pred, T0=300, mode=mode)
    for k in range(20000):
        L.update(X[k], D[k], X[k + 1])
        if k in (150, 7777, 19999):
            F, Xn = L.window()
            R1, r2 = L.normal_equations()
            if mode == "default":
                alpha_ref, S1, s2 = _lstsq_alpha(F, Xn)
                np.testing.assert_allclose(L.alpha, alpha_ref, rtol=1e-9, atol=0)
            else:
                S1, s2 = _paper_A_b_by_hand(F, Xn)
                ev, Q = np.linalg.eigh(S1)
                keep = np.abs(ev) > L.sigma
                alpha_ref = Q[:, keep] @ ((Q[:, keep].T @ s2) / ev[keep])
                np.testing.assert_allclose(L.alpha, alpha_ref, rtol=1e-9, atol=0)
            assert np.linalg.norm(R1 - S1) <= 1e-12 * np.linalg.norm(S1)
            assert np.linalg.norm(r2 - s2) <= 1e-12 * np.linalg.norm(s2)
    # the window holds exactly the last T0 transitions, oldest first
    F, Xn = L.window()
    np.testing.assert_array_equal(Xn, X[-300:])
    np.testing.assert_allclose(F, pred.batch(np.arange(19700, 20000), X[-301:-1], D[-300:]),
                               rtol=1e-15, atol=1e-15)


@pytest.mark.statistical(false_alarm=1e-3)
def test_default_mode_tracks_alpha_star_in_one_zone_over_40_runs(sim, seed_offset):
    # The targets of the paper's Simulations section, pooled over 40 independent runs (1000
    # steps each after a full window, T0 = 300, the paper's noise, the three zones in turn):
    # mean error <= 0.05 and 95th percentile <= 0.10. The floor is the Cramer-Rao bound:
    # std(alpha_2) >= 1/sqrt(2.25 T0) = 0.0385, and ||.||_inf is dominated by alpha_1, so the
    # expected error is ~0.035 and its p95 ~0.08. Measured with 20 runs at offsets 0-4: pooled
    # mean 0.035-0.041 (one run's mean has a standard deviation of ~0.01), pooled p95
    # 0.079-0.092 (standard deviation ~0.0055 over 20 runs, so ~0.004 over 40). 0.10 is then
    # ~3.8 standard deviations above the p95's mean and 0.05 ~8 above the mean's: a right
    # implementation fails with probability < 1e-3 (normal approximation), while a bias of
    # 0.03 or a standard deviation 1.3 times the floor would fail.
    errs = []
    for i in range(40):
        e = [(4.0, 0.0), (-6.0, 0.0), (0.0, 0.0)][i % 3]
        pred, X, D = sim.open_loop(1300, seed_offset * 100 + i, lambda k, e=e: e)
        a_star = pred.alpha_star(e)
        L = PLearner(pred, T0=300, sigma=sim.SIGMA)
        for k in range(1300):
            L.update(X[k], D[k], X[k + 1])
            if k >= 300:
                errs.append(np.abs(L.alpha - a_star).max())
    errs = np.array(errs)
    assert errs.mean() <= 0.05, errs.mean()
    assert np.percentile(errs, 95) <= 0.10, np.percentile(errs, 95)
    # ... and the errors are those of an estimator near the floor, not of a lucky constant
    assert errs.mean() >= 0.02, errs.mean()


def test_warm_up_t0_and_t1_never_crash(sim):
    pred, X, D = sim.open_loop(3, 0, noise="gauss")
    for mode in ("default", "paper"):
        L = PLearner(pred, mode=mode)
        with pytest.raises(LearningError):
            L.ambiguity_set(D[0])          # no state known: the caller must pass x
        A0 = L.ambiguity_set(D[0], x=X[0])
        assert A0.T == 0 and A0.residuals.shape == (1, 3) and A0.radius == math.inf
        assert not A0.residuals.any() and A0.claimed_confidence == 0.0
        assert A0.gamma_confidence == 0.0
        np.testing.assert_allclose(A0.alpha, L.alpha0)
        np.testing.assert_allclose(A0.center, pred(0, X[0], D[0])[0])
        L.update(X[0], D[0], X[1])
        A1 = L.ambiguity_set(D[1])
        assert A1.T == 1 and A1.residuals.shape == (1, 3)
        assert A1.eps == pytest.approx(eps_by_hand(1), rel=1e-13)
        assert np.all(np.isfinite(A1.atoms))


def test_T_is_min_of_t_and_T0(sim):
    pred, X, D = sim.open_loop(30, 0)
    L = PLearner(pred, T0=10)
    for k in range(30):
        L.update(X[k], D[k], X[k + 1])
        assert L.T == min(k + 1, 10)
        assert L.ambiguity_set(D[k]).residuals.shape == (min(k + 1, 10), 3)


def test_robot_at_rest_at_origin_is_rank_deficient_in_paper_mode_and_handled():
    # x = 0, d = 0, smooth road, no noise: f^(1)_k = 0, A is singular, P divides by zero
    pred = unicycle_predictors()
    L = PLearner(pred, mode="paper")
    for _ in range(20):
        assert L.update(np.zeros(3), np.zeros(2), np.zeros(3))
    A = L.ambiguity_set(np.zeros(2))
    assert np.all(np.isfinite(A.residuals)) and np.all(np.isfinite(A.alpha))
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
    # the unknown direction is irrelevant for d = 0: the H bound is down to its rounding guard
    assert A0.H < 1e-12 and math.isfinite(A0.radius)
    A1 = L.ambiguity_set(np.array([1.0, 0.0]))
    assert A1.radius == math.inf and not A1.identifiable


def test_non_finite_measurements_are_rejected_and_leave_the_learner_unchanged(sim):
    pred, X, D = sim.open_loop(50, 0)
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
    assert np.all(np.isfinite(L.ambiguity_set(D[40]).residuals))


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
def test_ambiguity_set_fields_follow_the_formulas(mode, sim):
    pred, X, D = sim.open_loop(400, 0, noise="gauss")
    L = PLearner(pred, T0=300, mode=mode)
    for k in range(400):
        L.update(X[k], D[k], X[k + 1])
    d = np.array([9.0, 11.0])
    A = L.ambiguity_set(d)
    assert isinstance(A, AmbiguitySet) and A.mode == mode and A.T == 300 and A.t == 400
    np.testing.assert_array_equal(A.d, d)
    F, Xn = L.window()
    a = A.alpha
    center = sum(a[i] * pred(400, X[400], d)[i] for i in range(3))
    np.testing.assert_allclose(A.center, center, rtol=1e-14)
    res = np.array([Xn[k] - sum(a[i] * F[k, i] for i in range(3)) for k in range(300)])
    # x ~ 10 m: the residuals (~5e-4 m) are differences of ~10 m numbers, rounding ~1e-14 m
    np.testing.assert_allclose(A.residuals, res, rtol=0, atol=1e-13)
    np.testing.assert_allclose(A.atoms, center + res, rtol=0, atol=1e-13)
    assert A.radius == pytest.approx(A.eps + A.gamma * A.H, rel=1e-14)
    assert A.eps == pytest.approx(eps_by_hand(300), rel=1e-13)
    for arr in (A.residuals, A.atoms, A.center, A.d, A.alpha):
        with pytest.raises(ValueError):
            arr[0] = 1.0                  # read-only
    if mode == "default":
        assert A.claimed_confidence == pytest.approx(0.9) and A.gamma_confidence == 0.95
    else:
        assert 0.0 <= A.claimed_confidence <= 0.95 and A.gamma_confidence == 0.0
    assert not hasattr(A, "confidence")     # the transitional alias is gone


def test_residuals_do_not_depend_on_d_and_the_set_is_a_snapshot(sim):
    pred, X, D = sim.open_loop(400, 1)
    L = PLearner(pred, T0=300)
    sim.feed(L, X, D, 0, 350)
    a = L.ambiguity_set(np.array([9.0, 11.0]))
    b = L.ambiguity_set(np.array([0.0, 20.0]))
    np.testing.assert_array_equal(a.residuals, b.residuals)
    assert not np.allclose(a.center, b.center)
    kept = a.residuals.copy()
    sim.feed(L, X, D, 350, 400)                # later updates do not touch an existing set
    np.testing.assert_array_equal(a.residuals, kept)
    assert a.t == 350 and L.ambiguity_set(D[0]).t == 400


def test_default_mode_radius_does_not_depend_on_d_for_the_unicycle(sim):
    # f^(i) - f^(1) depends on the heading only: H (hence the radius) is the same for every
    # d, so building the set for the previously applied input (the closed loop's lag) costs
    # nothing in the radius; in paper mode it does
    pred, X, D = sim.open_loop(400, 2)
    for mode, same in (("default", True), ("paper", False)):
        L = PLearner(pred, T0=300, mode=mode)
        sim.feed(L, X, D)
        r1 = L.ambiguity_set(np.array([9.0, 11.0])).radius
        r2 = L.ambiguity_set(np.array([0.0, 20.0])).radius
        assert (r1 == pytest.approx(r2, rel=1e-12)) is same


def test_paper_atoms_equal_the_papers_xi_construction(sim):
    # eq. "empdistn": atom_k = sum_i alpha_i [f^(i)(t, x_t, d) + x_{k+1}/(alpha^T 1) - f^(i)_k]
    pred, X, D = sim.open_loop(100, 0, noise="gauss")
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


def test_alpha_is_cached_until_the_next_update_and_estimate_likewise(sim):
    pred, X, D = sim.open_loop(20, 0)
    L = PLearner(pred)
    L.update(X[0], D[0], X[1])
    L.update(X[1], D[1], X[2])
    e1 = L.estimate()
    assert L.estimate() is e1
    np.testing.assert_array_equal(L.alpha, e1.alpha)
    a = L.alpha
    a[0] = 99.0                                     # a copy: the learner is not changed
    assert L.alpha[0] != 99.0
    L.update(X[2], D[2], X[3])
    assert L.estimate() is not e1


def test_data_driven_radius_rule_replaces_only_the_radius(sim):
    pred, X, D = sim.open_loop(400, 0)
    La = PLearner(pred, T0=300)
    Lb = PLearner(pred, T0=300, radius_rule="data")
    for k in range(400):
        La.update(X[k], D[k], X[k + 1])
        Lb.update(X[k], D[k], X[k + 1])
    a, b = La.ambiguity_set(D[-1]), Lb.ambiguity_set(D[-1])
    np.testing.assert_array_equal(a.residuals, b.residuals)
    assert a.eps == b.eps and b.radius_rule == "data" and a.radius_rule == "theorem"
    assert math.isfinite(b.radius) and b.radius > a.model_term
    # no theorem claims anything for the data-driven radius; gamma's guarantee is unchanged
    assert math.isnan(b.claimed_confidence) and b.gamma_confidence == a.gamma_confidence


def test_default_alpha_always_sums_to_one(sim):
    pred, X, D = sim.open_loop(700, 9)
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


def test_overflowing_measurements_are_rejected_like_non_finite_ones(sim):
    pred, X, D = sim.open_loop(30, 0)
    L = PLearner(pred, T0=20)
    for k in range(25):
        L.update(X[k], D[k], X[k + 1])
    before = L.alpha
    # finite numbers whose predictions overflow to inf
    assert not L.update(np.array([1e308, 0.0, 0.0]), np.array([1e308, 1e308]), X[26])
    assert L.n_rejected == 1 and L.T == 20
    np.testing.assert_array_equal(L.alpha, before)


def test_ambiguity_set_rejects_a_non_finite_candidate_input_or_state(sim):
    from learning import NonFiniteError

    pred, X, D = sim.open_loop(10, 0)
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


def test_paper_mode_gamma_c_H_and_confidence_follow_from_the_window_by_hand(sim):
    # Independent recomputation from the raw window: P_k, eta = max ||P_k f^(i)_k||,
    # A = (1/T) sum <f^(j), P f^(i)>, sigma_min the smallest singular value above sigma,
    # c = sigma e eta sqrt(n p) / sigma_min, gamma = n c + theta (Simulations section),
    # H = (1/T) sum_i sum_k ||f^(i)_k - f^(i)_t|| (Theorem "ambiguityP"), and eq. "modgua".
    pred, X, D = sim.open_loop(500, 4, noise="gauss")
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
    assert amb.claimed_confidence == pytest.approx((1 - beta) * (1 - math.exp(-expo)),
                                                   rel=1e-9)


def test_default_mode_H_bounds_the_predictor_difference_sum_by_hand(sim):
    # H of the default mode is the root mean square of ||(f^(i)_k - f^(1)_k) - (f^(i)_t -
    # f^(1)_t)|| over the window, summed over i (Cauchy-Schwarz bound of the mean, from
    # rolling sums): above the mean by hand, equal to the RMS by hand up to the rounding
    # guard, sqrt(16 n eps (a + 2|b| + c)) per i with a ~ c ~ ||f^(3) - f^(1)||^2 = (1.875 h)^2
    # ~ 3.5e-6: sqrt(48 * 2.2e-16 * 4 * 3.5e-6) = 3.9e-10 (the i = 3 term is exactly 0 here)
    pred, X, D = sim.open_loop(300, 6)
    L = PLearner(pred, T0=100)
    for k in range(300):
        L.update(X[k], D[k], X[k + 1])
    d = np.array([9.0, 11.0])
    amb = L.ambiguity_set(d)
    Fw = pred.batch(np.arange(200, 300), X[200:300], D[200:300])
    Ft = pred(300, X[300], d)
    dist = np.array([[np.linalg.norm((Fw[k, i] - Fw[k, 0]) - (Ft[i] - Ft[0]))
                      for i in (1, 2)] for k in range(100)])            # (T, 2)
    mean = dist.mean(axis=0).sum()
    rms = np.sqrt((dist**2).mean(axis=0)).sum()
    assert amb.H >= mean
    assert 0.0 <= amb.H - rms <= 1e-9
    assert amb.claimed_confidence == pytest.approx(1 - 0.05 - 0.05)


def test_finiteness_checks_accept_huge_finite_values_whose_sum_overflows():
    # update() first checks that a sum is finite and only then looks at the entries: a
    # non-finite sum of finite entries (overflow) must still be accepted, as entry by entry
    L = PLearner(unicycle_predictors(), T0=20)
    big = [1e308, 1e308, 0.0]
    assert math.isinf(sum(big))
    assert L.update(big, [1.0, 1.0], big) and L.n_rejected == 0 and L.T == 1
    for bad in ([math.inf, -math.inf, 0.0], [math.nan, 0.0, 0.0], [1e308, 0.0, math.inf]):
        assert not L.update(bad, [1.0, 1.0], [0.0, 0.0, 0.0])
        assert not L.update([0.0, 0.0, 0.0], [1.0, 1.0], bad)
    assert L.n_rejected == 6 and L.T == 1


def _state(L):
    """Everything an update changes, for bit-for-bit comparisons."""
    w = L._window
    return (L.t, L.T, L.n_rejected, w._s, w._c, w._next, w._pushes_since_resum,
            w.terms(), w.rows().tobytes(), L.alpha.tobytes(), L._x_t, L.n_changes)


def _plant_transitions(K, seed):
    """A noisy unicycle trajectory over the paper's zones, wheel speeds held for 50 steps."""
    from scenarios.sim.noise import paper_noise
    from scenarios.sim.plant import UnicycleParams, UnicyclePlant
    from scenarios.sim.zones import paper_zone_map

    rng = np.random.default_rng(seed)
    plant = UnicyclePlant(UnicycleParams(), paper_zone_map(), paper_noise(), rng)
    D = np.repeat(10 + 3 * rng.standard_normal((K // 50 + 1, 2)), 50, axis=0)[:K]
    return plant.simulate(np.array([4.0, 0.2, 0.1]), D), D


@pytest.mark.parametrize("T0, block, cd", [
    *((T0, block, False) for T0, block in ((300, 50), (37, 50), (50, 50), (7, 3), (1000, 1),
                                           (300, 73))),
    # change detection (the scenarios' default; T0 above its longest recent length): its
    # tests fall inside blocks
    (300, 50, True), (300, 73, True), (1000, 1, True)])
def test_update_many_is_update_after_update_bit_for_bit(T0, block, cd):
    # window wrap-around, blocks longer than the window, the exact re-sum every T0 pushes
    from learning import ChangeDetection

    kw = {"change_detection": ChangeDetection()} if cd else {}
    X, D = _plant_transitions(2400, seed=T0)
    A = PLearner(unicycle_predictors(), T0=T0, **kw)
    B = PLearner(unicycle_predictors(), T0=T0, **kw)
    for k0 in range(0, len(D), block):
        k1 = min(k0 + block, len(D))
        for k in range(k0, k1):
            A.update(X[k], D[k], X[k + 1])
        assert B.update_many(X[k0:k1 + 1], D[k0:k1]) == k1 - k0
        assert _state(A) == _state(B)
        assert A.last_change_t == B.last_change_t
    assert A.ambiguity_set(D[-1]).radius == B.ambiguity_set(D[-1]).radius
    if cd and T0 == 300:
        assert A.n_changes > 0        # the zones' changes were detected: the path was tested


def test_update_many_falls_back_to_update_for_rejections_change_detection_and_paper_mode():
    from learning import ChangeDetection

    X, D = _plant_transitions(1500, seed=3)
    X, D = X.copy(), D.copy()
    X[700, 1] = np.nan                   # rejected twice (as x_next, then as x)
    D[900] = 1e308                       # finite, but the predictors overflow
    for kw in ({}, {"change_detection": ChangeDetection()}, {"mode": "paper"}):
        A = PLearner(unicycle_predictors(), T0=200, **kw)
        B = PLearner(unicycle_predictors(), T0=200, **kw)
        for k0 in range(0, len(D), 50):
            accepted = sum(A.update(X[k], D[k], X[k + 1]) for k in range(k0, k0 + 50))
            assert B.update_many(X[k0:k0 + 51], D[k0:k0 + 50]) == accepted
            assert _state(A) == _state(B), kw
        assert A.n_rejected >= 3 and A.n_rejected == B.n_rejected


def test_update_many_checks_shapes_and_leaves_the_learner_unchanged():
    L = PLearner(unicycle_predictors(), T0=20)
    X, D = _plant_transitions(10, seed=1)
    L.update_many(X, D)
    before = _state(L)
    for bad_X, bad_D in ((X[:, :2], D), (X, D[:, :1]), (X[:-1], D), (X.astype(complex), D),
                         (X > 0, D), (X.ravel(), D)):
        with pytest.raises(ShapeError):
            L.update_many(bad_X, bad_D)
    assert _state(L) == before
    assert L.update_many(X[:1], D[:0]) == 0 and _state(L) == before


def test_batch_forms_of_the_predictors_and_terms_equal_the_single_forms_bit_for_bit():
    from learning.estimators import DefaultEstimator

    pred = unicycle_predictors()
    est = DefaultEstimator(3, 3, 5e-4, 0.05, 0.05, 1e-8, np.array([1.0, 0.0, 0.0]))
    rng = np.random.default_rng(0)
    X = np.column_stack([rng.uniform(-50, 50, 500), rng.uniform(-50, 50, 500),
                         rng.uniform(-1e3, 1e3, 500)])
    D = rng.uniform(-40, 40, (500, 2))
    Xn = X + 1e-3 * rng.standard_normal((500, 3))
    F = pred.flat_many(X, D)
    for k in range(500):
        assert F[k].tolist() == pred.flat(0.0, X[k].tolist(), D[k].tolist())
    # the unicycle's predictor differences have zeros that hide the order of the sums:
    # the terms are compared on arbitrary values too
    G = rng.standard_normal((500, 9)) * 10.0 ** rng.integers(-8, 8, (500, 9))
    for FF in (F, G):
        T = est.terms_many(FF, Xn)
        for k in range(500):
            assert tuple(T[k].tolist()) == est.terms(FF[k].tolist(), Xn[k].tolist())[0]
