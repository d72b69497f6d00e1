"""Opt-in change detection (learning.change): the Chow-type test and the window truncation."""

import math

import numpy as np
import pytest
from scipy.stats import binom, chi2

from learning import ChangeDetection, PLearner, unicycle_predictors
from learning.change import _quad_inv, chow_statistic, chow_threshold, locate_change
from learning.errors import ConfigurationError

SLIPPERY, SANDY, SMOOTH = (4.0, 0.0), (-6.0, 0.0), (0.0, 0.0)
#: the recommended opt-in settings measured in docs/learning.md
RECOMMENDED = ChangeDetection(longer=(150,), bound="chernoff")


def _window_terms(L):
    """Per-sample statistics (upper triangle of G^T G, G^T z) from the public window data."""
    F, Xn = L.window()
    G = F[:, 1:, :] - F[:, :1, :]
    z = Xn - F[:, 0, :]
    iu = np.triu_indices(G.shape[1])
    M = np.einsum("kan,kbn->kab", G, G)[:, iu[0], iu[1]]
    return np.hstack([M, np.einsum("kan,kn->ka", G, z)])


def test_threshold_is_the_hsu_kakade_zhang_quantile_by_hand():
    L = math.log(1e3)
    assert chow_threshold(2, 1e-3) == pytest.approx(2 + 2 * math.sqrt(2 * L) + 2 * L,
                                                    rel=1e-15)
    assert chow_threshold(2, 1e-3) == pytest.approx(23.249, abs=1e-3)


@pytest.mark.parametrize("q", [1, 2, 3, 5])
@pytest.mark.parametrize("level", [0.2, 0.05, 1e-3, 1e-9])
def test_chernoff_threshold_solves_its_bound_and_lies_between_the_chi_square_and_hkz(q, level):
    y = chow_threshold(q, level, "chernoff")
    # (y/q)^{q/2} exp(-(y - q)/2) = level, with y > q
    assert y > q
    assert (q / 2) * math.log(y / q) - (y - q) / 2 == pytest.approx(math.log(level), rel=1e-10)
    # a valid bound for every sigma-subGaussian law is at least the Gaussian quantile and,
    # being the optimized Chernoff bound of the same moment generating function, below HKZ's
    assert chow_threshold(q, level, "gaussian") < y < chow_threshold(q, level, "hkz")
    assert chi2.sf(chow_threshold(q, level, "gaussian"), q) == pytest.approx(level, rel=1e-9)
    assert chi2.sf(y, q) <= level


def test_chernoff_threshold_hand_value_for_the_default_level():
    # q = 2, level 1e-3: u - 1 - ln u = ln(1000), u = 10.2356..., y = 2 u
    y = chow_threshold(2, 1e-3, "chernoff")
    u = y / 2
    assert u - 1 - math.log(u) == pytest.approx(math.log(1000), rel=1e-12)
    assert y == pytest.approx(20.47, abs=0.01)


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
    rank_one = list(np.outer(u, u)[iu])
    if q == 1:       # a 1 x 1 "rank one" matrix u^2 is invertible: u (u^2)^{-1} u = 1
        assert _quad_inv(rank_one, list(u), q) == pytest.approx(1.0, rel=1e-12)
    else:            # singular for q >= 2: refused
        assert _quad_inv(rank_one, list(u), q) is None
    assert _quad_inv([0.0] * (q * (q + 1) // 2), [1.0] * q, q) is None


@pytest.mark.statistical(false_alarm=1e-4)
def test_statistic_from_rolling_sums_equals_rss_reduction_by_lstsq_on_the_raw_data(
        sim, seed_offset):
    pred, X, D = sim.open_loop(350, 50_000 + seed_offset,
                               lambda k: SLIPPERY if k < 300 else SANDY)
    L = PLearner(pred, T0=200, sigma=sim.SIGMA)
    sim.feed(L, X, D)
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
    terms = _window_terms(L)
    stat = chow_statistic(list(terms.sum(axis=0)), list(terms[T - r:].sum(axis=0)), 2)
    assert stat == pytest.approx(reduction, rel=1e-6)
    # old part: 150 slippery transitions, recent: 50 sandy ones; alpha_2 jumps by 1.0, the
    # difference of the two fits has standard deviation sqrt(1/112.5 + 1/337.5) = 0.109, so
    # the noncentrality is ~84 against a threshold of 23.2: P(miss) < 1e-4 (noncentral
    # chi-square(2, 84) below 23.2 is ~1e-6)
    assert stat / sim.SIGMA**2 > chow_threshold(2, 1e-3)


def _false_alarms(sim, cfg, N, seed, T=200):
    pred, X, D = sim.open_loop(T * N, seed, lambda k: SLIPPERY)
    alarms = tests = 0
    for i in range(N):
        L = PLearner(pred, T0=T + 1, sigma=sim.SIGMA, change_detection=cfg)
        sim.feed(L, X, D, T * i, T * (i + 1))
        alarms += L.n_changes
        tests += L.n_change_tests
    return alarms, tests


@pytest.mark.statistical(false_alarm=2e-4)
@pytest.mark.parametrize("cfg", [ChangeDetection(recent=50, level=0.05, every=200),
                                 ChangeDetection(recent=50, longer=(150,), bound="chernoff",
                                                 level=0.05, every=200)],
                         ids=["r50-hkz", "r50+150-chernoff"])
def test_false_alarm_rate_on_stationary_data_is_at_most_the_level(sim, seed_offset, cfg):
    # 1000 independent stationary windows (fresh learner and noise each), exactly one test
    # each at T = 200, level 0.05 (where a rate is measurable). If the per-test false-alarm
    # probability is <= 0.05, P(alarms > binom.ppf(1 - 1e-4, 1000, 0.05)) <= 1e-4 (per
    # variant). Measured: 1-5 alarms in 2000 windows of T = 300
    # (benchmarks/change_detection_power.py):
    # the bounds are valid for every subGaussian law, hence conservative for this one.
    N = 1000
    alarms, tests = _false_alarms(sim, cfg, N, 60_000 + seed_offset)
    assert tests == N
    assert alarms <= binom.ppf(1 - 1e-4, N, cfg.level)


@pytest.mark.statistical(false_alarm=1e-3)
def test_statistic_over_sigma_squared_has_the_chi_square_mean_q_on_stationary_data(
        sim, seed_offset):
    # Under the null the statistic is ||P w||^2, P a rank-2 projection: mean 2 sigma^2 for any
    # noise of variance sigma^2 per component (here the mixture, variance exactly 0.25 h^2).
    # The statistic's standard deviation is <= 2 (chi-square(2)'s; the mixture's lighter
    # tails make it smaller), so the mean of 800 is within 4 standard errors (0.28) except
    # with probability ~6e-5 (normal approximation), stated as 1e-3.
    cfg = ChangeDetection(recent=50, level=0.5, every=100)
    pred, X, D = sim.open_loop(100 * 800, 70_000 + seed_offset, lambda k: SANDY)
    stats = []
    for i in range(800):
        L = PLearner(pred, T0=120, sigma=sim.SIGMA, change_detection=cfg)
        sim.feed(L, X, D, 100 * i, 100 * (i + 1))
        assert L.n_change_tests == 1
        stats.append(L.last_change_statistic)
    stats = np.array(stats)
    assert abs(stats.mean() - 2.0) < 4 * 2.0 / math.sqrt(800)


def _first_detection(L, X, D, c, stop):
    for k in range(c, stop):
        L.update(X[k], D[k], X[k + 1], t=k)
        if L.n_changes:
            return L.last_change_t - c
    return math.inf


@pytest.mark.statistical(false_alarm=2e-3)
def test_paper_sized_zone_change_is_detected_within_60_steps(sim, seed_offset):
    # slippery -> sandy (alpha_2 jumps by 1.0) at step 400, default settings (recent 50,
    # level 1e-3, a test every 10 updates). Claims: (a) a run alarms before the change with
    # probability <= 35 tests x 1e-3 = 0.035; (b) the delay exceeds 60 steps with probability
    # <= 0.05 (measured: 0 of 200 runs; median delay 30, p99 40). Over 30 runs each count
    # exceeds its binom.ppf(1 - 1e-3, 30, p) except with probability <= 1e-3.
    c, N = 400, 30
    pre = late = 0
    for i in range(N):
        pred, X, D = sim.open_loop(c + 200, 80_000 + seed_offset * 100 + i,
                                   lambda k: SLIPPERY if k < c else SANDY)
        L = PLearner(pred, T0=300, sigma=sim.SIGMA, change_detection=ChangeDetection())
        sim.feed(L, X, D, 0, c)
        if L.n_changes:
            pre += 1
            continue
        late += _first_detection(L, X, D, c, c + 200) > 60
    assert pre <= binom.ppf(1 - 1e-3, N, 0.035)
    assert late <= binom.ppf(1 - 1e-3, N, 0.05), late


@pytest.mark.statistical(false_alarm=1e-3)
def test_the_recommended_settings_see_the_smallest_zone_change_most_of_the_time(
        sim, seed_offset):
    # smooth -> slippery (alpha_2 jumps by 0.4), change at step 400, T0 = 300: the old default
    # (recent 50, HKZ threshold) detects it within 300 steps in 34 % of the runs, the
    # recommended settings (recent 50 and 150, Chernoff threshold) in 75 % (100 runs each,
    # benchmarks/change_detection_power.py). Claim: P(detected within 300) >= 0.6. Over 100
    # runs the count is >= binom.ppf(1e-3, 100, 0.6) except with probability <= 1e-3; the
    # old default would pass this with probability ~0.015.
    c, N = 400, 100
    hits = 0
    for i in range(N):
        pred, X, D = sim.open_loop(c + 300, 90_000 + seed_offset * 1000 + i,
                                   lambda k: SMOOTH if k < c else SLIPPERY)
        L = PLearner(pred, T0=300, sigma=sim.SIGMA, change_detection=RECOMMENDED)
        sim.feed(L, X, D, 0, c)
        before = L.n_changes
        sim.feed(L, X, D, c, c + 300)
        hits += L.n_changes > before
    assert hits >= binom.ppf(1e-3, N, 0.6), hits


@pytest.mark.parametrize("locate", [False, True])
def test_window_after_detection_holds_the_newest_transitions_and_exact_sums(sim, locate):
    # noise-free piecewise data: both regimes fit exactly, so the statistic is 0 (to rounding)
    # until the recent part straddles the change, then grows with the number of new-regime
    # transitions in it (deterministically: detection 30 steps after the change here); the
    # located change point is the true one and no second detection can happen
    c = 400
    pred, X, D = sim.open_loop(c + 400, 5, lambda k: SLIPPERY if k < c else SANDY,
                               noise="none")
    cfg = ChangeDetection(locate=locate)
    L = PLearner(pred, T0=300, sigma=sim.SIGMA, change_detection=cfg)
    k = 0
    while L.n_changes == 0:
        L.update(X[k], D[k], X[k + 1], t=k)
        k += 1
    assert L.last_change_t == k and c + cfg.interval <= k <= c + cfg.recent
    T = L.T
    assert T == (cfg.recent if not locate else k - c)
    F, Xn = L.window()
    np.testing.assert_array_equal(Xn, X[k - T + 1: k + 1])      # the T newest, oldest first
    terms = _window_terms(L)
    M = np.array([[terms[:, 0].sum(), terms[:, 1].sum()], [terms[:, 1].sum(),
                                                            terms[:, 2].sum()]])
    R1, r2 = L.normal_equations()
    assert np.linalg.norm(R1 - M) <= 1e-13 * np.linalg.norm(M)
    assert np.linalg.norm(r2 - terms[:, 3:].sum(axis=0)) <= 1e-13 * np.linalg.norm(r2)
    if locate:     # only new-regime transitions kept: alpha is alpha* of sandy to rounding
        np.testing.assert_allclose(L.alpha, pred.alpha_star(SANDY), atol=1e-9)
    # T grows back to T0, one per update, except at a further detection (which can happen
    # only with locate=False: the last 50 kept then hold old-regime transitions)
    for j in range(k, c + 400):
        before, n = L.T, L.n_changes
        L.update(X[j], D[j], X[j + 1], t=j)
        if L.n_changes == n:
            assert L.T == min(before + 1, 300)
        else:
            assert not locate and L.T == cfg.recent
    assert L.T == 300
    if locate:
        assert L.n_changes == 1


@pytest.mark.statistical(false_alarm=1e-3)
def test_locate_change_finds_a_planted_change_point(sim, seed_offset):
    # 220 slippery then 80 sandy transitions in the window. Claim: |located - true| > 10
    # with probability <= 0.02 (measured over 300 runs: median 1, p95 5, p99 7, 1 run in 300
    # beyond 10). Over 50 runs the count exceeds binom.ppf(1 - 1e-3, 50, 0.02) with
    # probability <= 1e-3.
    N, far = 50, 0
    for i in range(N):
        pred, X, D = sim.open_loop(480, 100_000 + seed_offset * 100 + i,
                                   lambda k: SLIPPERY if k < 400 else SANDY)
        L = PLearner(pred, T0=300, sigma=sim.SIGMA)
        sim.feed(L, X, D)
        far += abs(locate_change(_window_terms(L), 2, 10) - 220) > 10
    assert far <= binom.ppf(1 - 1e-3, N, 0.02)


def _record(L, X, D):
    out = []
    for k in range(D.shape[0]):
        L.update(X[k], D[k], X[k + 1], t=k)
        amb = L.ambiguity_set(D[min(k + 1, D.shape[0] - 1)], t=k + 1)
        out.append(np.concatenate([amb.alpha, [amb.radius, amb.gamma]]))
    return np.array(out)


@pytest.mark.statistical(false_alarm=1e-9)
def test_default_off_and_a_detector_that_never_fires_leave_alpha_and_radius_bit_identical(
        sim, seed_offset):
    pred, X, D = sim.open_loop(1200, 110_000 + seed_offset,
                               lambda k: SLIPPERY if k < 700 else SANDY)
    base = _record(PLearner(pred, T0=300, sigma=sim.SIGMA), X, D)
    off = _record(PLearner(pred, T0=300, sigma=sim.SIGMA, change_detection=None), X, D)
    np.testing.assert_array_equal(off, base)
    # on stationary data with a tiny level the detector runs its tests, never fires (false
    # alarm <= 115 tests x 1e-12), and must not perturb anything the learner computes
    pred, X, D = sim.open_loop(1200, 120_000 + seed_offset, lambda k: SLIPPERY)
    base = _record(PLearner(pred, T0=300, sigma=sim.SIGMA), X, D)
    L = PLearner(pred, T0=300, sigma=sim.SIGMA,
                 change_detection=ChangeDetection(level=1e-12, longer=(150,)))
    on = _record(L, X, D)
    assert L.n_changes == 0 and L.n_change_tests > 80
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


def test_lengths_are_sorted_and_the_level_is_shared(sim):
    cfg = ChangeDetection(recent=20, longer=(80, 40))
    assert cfg.lengths == (20, 40, 80) and cfg.longest == 80
    pred, X, D = sim.open_loop(200, 0)
    L = PLearner(pred, T0=100, sigma=sim.SIGMA, change_detection=cfg)
    assert L.change_threshold == pytest.approx(chow_threshold(2, 1e-3 / 3), rel=1e-14)


@pytest.mark.statistical(false_alarm=1e-8)
def test_reset_forgets_the_detector_state(sim, seed_offset):
    # Before the reset the detector holds 50 slippery transitions; after it, 60 sandy ones
    # are fed. A detector that kept its old recent sums would compare sandy data with a
    # "recent" part made of slippery sums and fire at once (the jump is 1.0); a clean one
    # runs tests (T = 60 > 50) that only a false alarm (<= 2 tests x 1e-9) would fire.
    pred, X, D = sim.open_loop(400, 130_000 + seed_offset,
                               lambda k: SLIPPERY if k < 200 else SANDY)
    L = PLearner(pred, T0=150, sigma=sim.SIGMA,
                 change_detection=ChangeDetection(level=1e-9))
    sim.feed(L, X, D, 0, 200)
    L.reset()
    tests = L.n_change_tests
    assert L.T == 0
    sim.feed(L, X, D, 200, 260)
    assert L.n_change_tests > tests and L.n_changes == 0
