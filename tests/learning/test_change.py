"""Opt-in change detection (learning.change): the Chow-type test and the window truncation."""

import math

import numpy as np
import pytest
from scipy.stats import binom

from learning import ChangeDetection, PLearner, unicycle_predictors
from learning.change import _quad_inv, chow_statistic, chow_threshold, locate_change
from learning.errors import ConfigurationError
from learning.estimators import default_normal_equations

H = 1e-3
SIGMA = H * 0.5


def _mixture(rng, size):
    """The paper's noise w: per component 1/2 N(0, 0.5^2) + 1/2 U(-0.5 sqrt 3, 0.5 sqrt 3)."""
    g = rng.normal(0.0, 0.5, size)
    u = rng.uniform(-0.5 * math.sqrt(3), 0.5 * math.sqrt(3), size)
    return np.where(rng.random(size) < 0.5, g, u)


def _run(K, seed, e_of_k, x0=None):
    """Open-loop unicycle with the paper's wheel plan (about 10 rad/s), noise h * mixture."""
    pred = unicycle_predictors()
    rng = np.random.default_rng(seed)
    W = _mixture(rng, (K, 3))
    X = np.zeros((K + 1, 3)) if x0 is None else np.tile(x0, (K + 1, 1))
    D = np.empty((K, 2))
    stars = {}
    for k in range(K):
        e = e_of_k(k)
        if e not in stars:
            stars[e] = pred.alpha_star(e)
        s = 0.5 * math.sin(20e-3 * math.pi * k)
        D[k] = (10 - s, 10 + s)
        X[k + 1] = stars[e] @ pred(k, X[k], D[k]) + H * W[k]
    return pred, X, D


def _feed(L, X, D, start=0, stop=None):
    stop = D.shape[0] if stop is None else stop
    for k in range(start, stop):
        L.update(X[k], D[k], X[k + 1], t=k)


def test_threshold_is_the_hsu_kakade_zhang_quantile_by_hand():
    L = math.log(1e3)
    assert chow_threshold(2, 1e-3) == pytest.approx(2 + 2 * math.sqrt(2 * L) + 2 * L,
                                                    rel=1e-15)
    assert chow_threshold(2, 1e-3) == pytest.approx(23.249, abs=1e-3)


@pytest.mark.parametrize("q", [1, 2, 3])
def test_plain_float_quadratic_form_matches_numpy_and_refuses_singular_matrices(q):
    rng = np.random.default_rng(q)
    iu = np.triu_indices(q)
    for _ in range(200):
        A = rng.normal(size=(q, q + 2))
        M = A @ A.T * 1e-6
        v = rng.normal(size=q) * 1e-3
        ref = float(v @ np.linalg.solve(M, v))
        assert _quad_inv(list(M[iu]), list(v), q) == pytest.approx(ref, rel=1e-9)
    u = rng.normal(size=q)
    assert _quad_inv(list(np.outer(u, u)[iu]), list(u), q) is None or q == 1
    assert _quad_inv([0.0] * (q * (q + 1) // 2), [1.0] * q, q) is None


def test_statistic_from_rolling_sums_equals_rss_reduction_by_lstsq_on_the_raw_data():
    pred, X, D = _run(350, 1, lambda k: (4.0, 0.0) if k < 300 else (-6.0, 0.0))
    L = PLearner(pred, T0=200, sigma=SIGMA)
    _feed(L, X, D)
    F, Xn = L.window()
    G = F[:, 1:, :] - F[:, :1, :]                     # (T, 2, 3)
    z = Xn - F[:, 0, :]
    T, r = F.shape[0], 50

    def rss(sl):
        A = G[sl].transpose(0, 2, 1).reshape(-1, 2)   # rows G_k[j, :], order (k, j)
        y = z[sl].reshape(-1)
        coef = np.linalg.lstsq(A, y, rcond=None)[0]
        return float(np.sum((y - A @ coef) ** 2))

    reduction = rss(slice(0, T)) - rss(slice(0, T - r)) - rss(slice(T - r, T))
    whole = list(np.concatenate([default_normal_equations(F, Xn)[0][np.triu_indices(2)],
                                 default_normal_equations(F, Xn)[1]]))
    Mr, vr = default_normal_equations(F[T - r:], Xn[T - r:])
    recent = list(np.concatenate([Mr[np.triu_indices(2)], vr]))
    stat = chow_statistic(whole, recent, 2)
    assert stat == pytest.approx(reduction, rel=1e-6)
    # old part: 150 slippery transitions, recent: 50 sandy ones (alpha_2 jumps by 1.0, the
    # standard deviation of the difference of the two fits is about 0.11)
    assert stat / SIGMA**2 > chow_threshold(2, 1e-3)


def test_false_alarm_rate_on_stationary_data_is_at_most_the_level():
    # 1500 independent stationary windows (fresh learner and noise each), one test each at
    # T = 100 (old 50, recent 50), level 0.05. If the per-test false-alarm probability is
    # <= 0.05, P(count > binom.ppf(1 - 1e-4, 1500, 0.05)) <= 1e-4.
    level, N = 0.05, 1500
    cfg = ChangeDetection(recent=50, level=level, every=100)
    pred, X, D = _run(100 * N, 11, lambda k: (4.0, 0.0))
    alarms = tests = 0
    for i in range(N):
        L = PLearner(pred, T0=120, sigma=SIGMA, change_detection=cfg)
        _feed(L, X, D, 100 * i, 100 * (i + 1))
        alarms += L.n_changes
        tests += L._cd.n_tests
    assert tests == N
    assert alarms <= binom.ppf(1 - 1e-4, N, level)


def test_statistic_over_sigma_squared_has_the_chi_square_mean_q_on_stationary_data():
    # Under the null the statistic is ||P w||^2, P a rank-2 projection: mean 2 sigma^2 for any
    # noise of variance sigma^2 per component (here the mixture, variance exactly 0.25 h^2).
    cfg = ChangeDetection(recent=50, level=0.5, every=100)
    pred, X, D = _run(100 * 800, 12, lambda k: (-6.0, 0.0))
    stats = []
    for i in range(800):
        L = PLearner(pred, T0=120, sigma=SIGMA, change_detection=cfg)
        _feed(L, X, D, 100 * i, 100 * (i + 1))
        stats.append(L._cd.last_statistic / SIGMA**2)
    stats = np.array(stats)
    # chi^2_2 has standard deviation 2: the mean of 800 is within 4 standard errors (0.28)
    assert abs(stats.mean() - 2.0) < 4 * 2.0 / math.sqrt(800)


def test_paper_sized_zone_change_is_detected_within_60_steps_in_at_least_19_of_20_runs():
    # e = (4, 0) -> (-6, 0) at step 400 (window full since step 300), default settings
    # (recent 50, level 1e-3, tested every 10 updates); no alarm before the change.
    c, delays = 400, []
    for seed in range(20):
        pred, X, D = _run(c + 200, 100 + seed, lambda k: (4.0, 0.0) if k < c else (-6.0, 0.0))
        L = PLearner(pred, T0=300, sigma=SIGMA, change_detection=ChangeDetection())
        _feed(L, X, D, 0, c)
        assert L.n_changes == 0
        first = None
        for k in range(c, c + 200):
            L.update(X[k], D[k], X[k + 1], t=k)
            if first is None and L.n_changes:
                first = L.last_change_t - c
        delays.append(math.inf if first is None else first)
    assert sum(dl <= 60 for dl in delays) >= 19, delays


@pytest.mark.parametrize("locate", [False, True])
def test_window_after_detection_holds_the_newest_transitions_and_exact_sums(locate):
    c = 400
    pred, X, D = _run(c + 500, 5, lambda k: (4.0, 0.0) if k < c else (-6.0, 0.0))
    cfg = ChangeDetection(locate=locate)
    L = PLearner(pred, T0=300, sigma=SIGMA, change_detection=cfg)
    k = 0
    while L.n_changes == 0:
        L.update(X[k], D[k], X[k + 1], t=k)
        k += 1
    assert L.last_change_t == k
    T = L.T
    if not locate:
        assert T == cfg.recent
    else:
        assert cfg.interval <= T < k - c + 2 * cfg.recent
    F, Xn = L.window()
    np.testing.assert_array_equal(Xn, X[k - T + 1: k + 1])      # the T newest, oldest first
    M, v = default_normal_equations(F, Xn)
    R1, r2 = L.normal_equations()
    assert np.linalg.norm(R1 - M) <= 1e-13 * np.linalg.norm(M)
    assert np.linalg.norm(r2 - v) <= 1e-13 * np.linalg.norm(v)
    np.testing.assert_allclose(L.alpha[1:], np.linalg.solve(M, v), rtol=1e-10)
    # T grows back to T0, one per update
    L.update(X[k], D[k], X[k + 1], t=k)
    assert L.T == T + 1 or L.n_changes > 1
    _feed(L, X, D, k + 1)
    assert L.T == 300


def test_locate_change_finds_a_planted_change_point():
    c = 400
    pred, X, D = _run(c + 80, 6, lambda k: (4.0, 0.0) if k < c else (-6.0, 0.0))
    L = PLearner(pred, T0=300, sigma=SIGMA)
    _feed(L, X, D)
    terms = np.array(L._window.terms())
    s = locate_change(terms, 2, 10)
    assert abs(s - (300 - 80)) <= 5


def _record(L, X, D):
    out = []
    for k in range(D.shape[0]):
        L.update(X[k], D[k], X[k + 1], t=k)
        amb = L.ambiguity_set(D[min(k + 1, D.shape[0] - 1)], t=k + 1)
        out.append(np.concatenate([amb.alpha, [amb.radius, amb.gamma]]))
    return np.array(out)


def test_default_off_and_a_detector_that_never_fires_leave_alpha_and_radius_bit_identical():
    pred, X, D = _run(1200, 7, lambda k: (4.0, 0.0) if k < 700 else (-6.0, 0.0))
    base = _record(PLearner(pred, T0=300, sigma=SIGMA), X, D)
    off = _record(PLearner(pred, T0=300, sigma=SIGMA, change_detection=None), X, D)
    np.testing.assert_array_equal(off, base)
    # on stationary data with a tiny level the detector runs its tests, never fires, and
    # must not perturb anything the learner computes
    pred, X, D = _run(1200, 8, lambda k: (4.0, 0.0))
    base = _record(PLearner(pred, T0=300, sigma=SIGMA), X, D)
    L = PLearner(pred, T0=300, sigma=SIGMA, change_detection=ChangeDetection(level=1e-12))
    on = _record(L, X, D)
    assert L.n_changes == 0 and L._cd.n_tests > 80
    np.testing.assert_array_equal(on, base)


@pytest.mark.parametrize("kwargs", [dict(recent=0), dict(recent=2.5), dict(level=0.0),
                                    dict(level=1.0), dict(every=0), dict(locate=1)])
def test_invalid_change_detection_settings_raise_configuration_error(kwargs):
    with pytest.raises(ConfigurationError):
        ChangeDetection(**kwargs)


def test_change_detection_is_refused_in_paper_mode_and_with_recent_at_least_T0():
    pred = unicycle_predictors()
    with pytest.raises(ConfigurationError, match="default"):
        PLearner(pred, mode="paper", change_detection=ChangeDetection())
    with pytest.raises(ConfigurationError, match="T0"):
        PLearner(pred, T0=50, change_detection=ChangeDetection(recent=50))
    with pytest.raises(ConfigurationError):
        PLearner(pred, change_detection={"recent": 50})


def test_reset_forgets_the_detector_state():
    pred, X, D = _run(200, 9, lambda k: (4.0, 0.0))
    L = PLearner(pred, T0=150, sigma=SIGMA, change_detection=ChangeDetection())
    _feed(L, X, D)
    L.reset()
    assert L.T == 0 and len(L._cd._buf) == 0
