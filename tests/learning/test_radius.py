import math

import numpy as np
import pytest

from learning.radius import (
    H_default,
    H_paper,
    c_proj,
    confidence_modgua,
    confidence_proj,
    eps_constant,
    eps_lemma,
    gamma_paper,
    gamma_selfnormalized,
    selfnormalized_radius,
    sigma_min_rule,
)


def test_eps_constant_n1_matches_the_appendix():
    # c = 3^3.5 * 2^10 * sigma^3 = 46.765... * 1024 * sigma^3
    assert eps_constant(0.5, 1) == pytest.approx(46.76537180435969 * 1024 * 0.125, rel=1e-14)


def test_eps_constant_n3_uses_the_n_greater_than_3_formula_at_n3():
    # (1+sqrt2)(1+sqrt3) * 3^(3.5 - 1/3) * 2^7 * sigma^3 * 3^1.5, by hand:
    # 2.41421356 * 2.73205081 = 6.59575411; 3^(19/6) = 32.44730...; 3^1.5 = 5.19615242
    hand = 6.595754112725151 * 3 ** (19 / 6) * 128 * 5.196152422706632
    assert eps_constant(1.0, 3) == pytest.approx(hand, rel=1e-13)
    assert eps_constant(2.0, 3) == pytest.approx(8 * hand, rel=1e-13)


def test_eps_lemma_hand_computation_for_the_paper():
    sigma, T, beta, n = 5e-4, 300, 0.05, 3
    first = math.sqrt(2 * 3 * 25e-8 / 300 * math.log(20))
    second = eps_constant(sigma, 3) * 300 ** (-1 / 3)
    assert eps_lemma(T, beta, sigma, n) == pytest.approx(first + second, rel=1e-14)
    assert first == pytest.approx(1.2238e-4, rel=1e-3)


def test_eps_lemma_n2_has_the_log_rate_and_no_data_gives_infinity():
    assert eps_lemma(0, 0.05, 1.0, 3) == math.inf
    assert eps_lemma(1, 0.05, 1.0, 2) == math.inf
    T = 100
    expected = math.sqrt(4 / T * math.log(20)) + eps_constant(1.0, 2) * (T / math.log(T)) ** -0.5
    assert eps_lemma(T, 0.05, 1.0, 2) == pytest.approx(expected, rel=1e-14)


def test_eps_decreases_with_T():
    vals = [eps_lemma(T, 0.05, 5e-4, 3) for T in (1, 10, 100, 1000)]
    assert all(a > b for a, b in zip(vals, vals[1:], strict=False))


def test_sigma_min_rule_skips_singular_values_below_sigma():
    A = np.diag([3.0, 0.2, 1e-4])
    smin, s = sigma_min_rule(A, 1e-3)
    assert smin == pytest.approx(0.2)
    np.testing.assert_allclose(s, [3.0, 0.2, 1e-4])
    assert math.isnan(sigma_min_rule(np.diag([1e-5, 1e-6]), 1e-3)[0])


def test_c_gamma_and_modgua_hand_computation():
    sigma, eta, n, p, smin, theta, T, beta = 5e-4, 0.6, 3, 3, 2.0, 0.01, 300, 0.05
    c = c_proj(sigma, eta, n, p, smin)
    assert c == pytest.approx(5e-4 * math.e * 0.6 * 3 / 2.0, rel=1e-14)
    g = gamma_paper(c, n, theta)
    assert g == pytest.approx(3 * c + 0.01, rel=1e-14)
    expo = 0.01**2 * 300**2 / (2 * (599 * c * g + 3 * c * c))
    assert confidence_proj(c, g, n, T) == pytest.approx(1 - math.exp(-expo), rel=1e-14)
    assert confidence_modgua(beta, c, g, n, T) == pytest.approx(0.95 * (1 - math.exp(-expo)))


def test_confidence_is_zero_below_nc_and_without_data():
    assert confidence_proj(1.0, 2.9, 3, 100) == 0.0
    assert confidence_proj(1.0, 4.0, 3, 0) == 0.0
    assert confidence_proj(math.inf, 4.0, 3, 10) == 0.0


def test_H_paper_and_H_default_hand_computation():
    F = np.array([[[0.0, 0.0], [1.0, 0.0]],
                  [[1.0, 1.0], [3.0, 1.0]]])          # (T=2, p=2, n=2)
    Ft = np.array([[0.0, 1.0], [0.0, 0.0]])
    # paper: k=0: ||(0,-1)|| + ||(1,0)|| = 2 ; k=1: ||(1,0)|| + ||(3,1)|| = 1 + sqrt10
    assert H_paper(F, Ft) == pytest.approx((2 + 1 + math.sqrt(10)) / 2)
    # default: G_k = f2 - f1: (1,0), (2,0); G_t = (0,-1): ||(1,1)|| + ||(2,1)||
    assert H_default(F, Ft) == pytest.approx((math.sqrt(2) + math.sqrt(5)) / 2)
    assert H_paper(F[:0], Ft) == 0.0


def test_H_default_vanishes_when_predictor_differences_are_constant():
    rng = np.random.default_rng(0)
    base = rng.normal(size=(50, 1, 3))
    offsets = np.array([[0, 0, 0], [1.0, 2.0, 0.5], [0.3, 0, 0]])
    F = base + offsets[None]
    Ft = rng.normal(size=(1, 3)) + offsets
    assert H_default(F, Ft) == pytest.approx(0.0, abs=1e-14)
    assert H_paper(F, Ft) > 0.1


def test_selfnormalized_radius_scalar_hand_computation():
    M, sigma, lam, delta = np.array([[4.0]]), 0.5, 1.0, 0.1
    expected = 0.5 * math.sqrt(2 * (0.5 * math.log(5.0) + math.log(10.0)))
    assert selfnormalized_radius(M, sigma, lam, delta) == pytest.approx(expected)
    # q = 1: directions e_1 and 1 coincide; scale sqrt(1/4 + 1/16)
    assert gamma_selfnormalized(M, sigma, lam, delta) == pytest.approx(
        math.sqrt(0.25 + 1 / 16) * expected)


def test_gamma_selfnormalized_is_infinite_for_singular_M():
    assert gamma_selfnormalized(np.zeros((2, 2)), 1.0, 1.0, 0.1) == math.inf
    assert gamma_selfnormalized(np.array([[1.0, 1.0], [1.0, 1.0]]), 1.0, 1.0, 0.1) == math.inf


def test_gamma_selfnormalized_covers_the_least_squares_error_monte_carlo():
    # 400 independent least-squares problems with sigma-subGaussian (uniform) noise.
    # Claim: ||e||_inf <= gamma with prob >= 1 - delta = 0.9. One-sided binomial test: if the
    # failure rate is at most 0.1, P(failures > 60) <= 1e-3 (scipy.stats.binom.ppf(0.999,
    # 400, 0.1) = 60), while a rate of 0.2 would exceed 60 failures with prob 0.994.
    # Measured with this seed: 0 failures, largest ||e||_inf / gamma = 0.68 (conservative).
    rng = np.random.default_rng(123)
    sigma, delta, lam = 0.3, 0.1, 1e-2
    fails = 0
    for _ in range(400):
        G = rng.normal(size=(60, 2))
        a_star = np.array([0.3, -1.2])
        noise = rng.uniform(-sigma * math.sqrt(3), sigma * math.sqrt(3), 60)
        z = G @ a_star + noise
        M = G.T @ G
        a = np.linalg.solve(M, G.T @ z)
        err = np.abs(np.concatenate([a - a_star, [np.sum(a - a_star)]])).max()
        fails += err > gamma_selfnormalized(M, sigma, lam, delta)
    assert fails <= 60


def test_split_sample_w1_hand_computation_and_degenerate_sizes():
    from learning.radius import split_sample_w1

    # halves (0), (2) and (1), (3) on the line: optimal matching 0-1, 2-3, cost 1
    R = np.array([[0.0], [1.0], [2.0], [3.0]])
    assert split_sample_w1(R) == pytest.approx(1.0)
    assert math.isnan(split_sample_w1(R[:1]))


def test_split_sample_w1_is_of_the_order_of_the_empirical_error_monte_carlo():
    # Gaussian in R^3, T = 300: the split estimate must exceed a fresh-sample W1 distance
    # on average (it is meant to over-estimate), and stay within a factor 4.
    from scipy.optimize import linear_sum_assignment

    from learning.radius import split_sample_w1

    rng = np.random.default_rng(5)
    ratios = []
    for _ in range(10):
        A = rng.normal(size=(300, 3))
        B = rng.normal(size=(300, 3))
        C = np.linalg.norm(A[:, None] - B[None], axis=-1)
        r, c = linear_sum_assignment(C)
        ratios.append(split_sample_w1(A) / C[r, c].mean())
    assert 1.0 < np.mean(ratios) < 4.0
