import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import binom

from learning.radius import (
    H_default,
    H_default_bound,
    H_paper,
    c_proj,
    confidence_modgua,
    confidence_proj,
    eps_constant,
    eps_lemma,
    gamma_paper,
    gamma_selfnormalized,
    selfnormalized_radius,
    selfnormalized_shape_inverse,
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


# (1 + sqrt 2)(1 + sqrt 3) 3^(3.5 - 1/3) 2^7 3^1.5 (the n > 3 constant at n = 3, sigma = 1)
C3 = 6.595754112725151 * 3 ** (19 / 6) * 128 * 5.196152422706632
# the n = 2 case uses the same expression at n = 2: 3^(3.5 - 1/2) 2^7 2^1.5
C2 = 6.595754112725151 * 27.0 * 128 * 2 ** 1.5


def test_eps_lemma_hand_computation_for_the_paper():
    sigma, T, beta, n = 5e-4, 300, 0.05, 3
    first = math.sqrt(2 * 3 * 25e-8 / 300 * math.log(20))
    second = C3 * sigma**3 * 300 ** (-1 / 3)
    assert eps_lemma(T, beta, sigma, n) == pytest.approx(first + second, rel=1e-14)
    assert first == pytest.approx(1.2238e-4, rel=1e-3)
    assert second == pytest.approx(2.66e-6, rel=1e-2)         # docs/learning.md: 2.6e-6


def test_eps_lemma_n2_has_the_log_rate_and_no_data_gives_infinity():
    assert eps_lemma(0, 0.05, 1.0, 3) == math.inf
    assert eps_lemma(1, 0.05, 1.0, 2) == math.inf
    T = 100
    expected = math.sqrt(4 / T * math.log(20)) + C2 * (T / math.log(T)) ** -0.5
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


@pytest.mark.statistical(false_alarm=1e-3)
def test_gamma_selfnormalized_covers_the_least_squares_error_monte_carlo(seed_offset):
    # 400 independent least-squares problems with sigma-subGaussian (uniform) noise.
    # Claim: ||e||_inf <= gamma with prob >= 1 - delta = 0.9. One-sided binomial test: if the
    # failure rate is at most 0.1, P(failures > 60) <= 1e-3 (scipy.stats.binom.ppf(0.999,
    # 400, 0.1) = 60), while a rate of 0.2 would exceed 60 failures with prob 0.994.
    # Measured at offset 0: 0 failures, largest ||e||_inf / gamma = 0.68 (conservative).
    rng = np.random.default_rng(1_000 + seed_offset)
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
    assert fails <= binom.ppf(0.999, 400, 0.1) == 60


def _gamma_general(M, sigma, lam, delta):
    # the eigh path, forced (the 2 x 2 closed form is skipped when eig is given)
    return gamma_selfnormalized(M, sigma, lam, delta, eig=np.linalg.eigh(M))


@settings(max_examples=200, deadline=None)
@given(a=st.floats(1e-8, 1e3), c=st.floats(1e-8, 1e3), rho=st.floats(-0.999, 0.999),
       lam=st.floats(1e-10, 1e2), sigma=st.floats(1e-6, 10.0), delta=st.floats(1e-6, 0.5))
def test_gamma_closed_form_2x2_equals_the_eigh_path(a, c, rho, lam, sigma, delta):
    b = rho * math.sqrt(a * c)
    M = np.array([[a, b], [b, c]])
    ref = _gamma_general(M, sigma, lam, delta)
    got = gamma_selfnormalized(M, sigma, lam, delta)
    if math.isinf(ref) or math.isinf(got):   # both paths call M singular near the same place
        cond = np.linalg.cond(M)
        assert cond > 1e11, (got, ref, cond)
    else:
        assert got == pytest.approx(ref, rel=1e-6)


def test_selfnormalized_shape_inverse_by_hand():
    # M = diag(4, 1), lam = 1: M^{-1} + lam M^{-2} = diag(1/4 + 1/16, 1 + 1)
    np.testing.assert_allclose(selfnormalized_shape_inverse(np.diag([4.0, 1.0]), 1.0),
                               np.diag([0.3125, 2.0]), rtol=1e-14)
    assert selfnormalized_shape_inverse(np.zeros((2, 2)), 1.0) is None


def test_H_default_bound_by_hand():
    # one predictor difference, T = 2: a_1 = (1, 0), a_2 = (3, 0), b = (0, 0): mean 2,
    # RMS sqrt((1 + 9) / 2) = sqrt 5; the bound is the RMS (plus a 1e-7-relative guard)
    M_diag, G_sum, G_t = [1.0 + 9.0], [[4.0, 0.0]], [[0.0, 0.0]]
    assert H_default_bound(M_diag, G_sum, 2, G_t) == pytest.approx(math.sqrt(5), rel=1e-7)
    # equal distances: b = (2, 0): both at distance 1, mean = RMS = 1
    assert H_default_bound(M_diag, G_sum, 2, [[2.0, 0.0]]) == pytest.approx(1.0, rel=1e-7)
    assert H_default_bound([], [], 5, []) == 0.0 and H_default_bound([1.0], [[1.0]], 0,
                                                                        [[0.0]]) == 0.0


@settings(max_examples=200, deadline=None)
@given(data=st.data(), T=st.integers(1, 30), q=st.integers(1, 3), n=st.integers(1, 3),
       scale=st.floats(1e-6, 1e3), offset=st.floats(-1e3, 1e3))
def test_H_default_bound_is_never_below_H_default(data, T, q, n, scale, offset):
    vals = data.draw(st.lists(st.floats(-1.0, 1.0), min_size=T * (q + 1) * n + (q + 1) * n,
                              max_size=T * (q + 1) * n + (q + 1) * n))
    arr = offset + scale * np.array(vals)
    F = arr[: T * (q + 1) * n].reshape(T, q + 1, n)
    F_t = arr[T * (q + 1) * n:].reshape(q + 1, n)
    G = F[:, 1:, :] - F[:, :1, :]
    bound = H_default_bound(np.einsum("kin,kin->i", G, G), G.sum(axis=0), T,
                            F_t[1:] - F_t[:1])
    exact = H_default(F, F_t)
    assert bound >= exact
    rms = np.sqrt((np.linalg.norm(G - (F_t[1:] - F_t[:1])[None], axis=-1) ** 2).mean(axis=0))
    # the bound is the RMS up to rounding of the expanded square, absolute sqrt(guard)
    assert bound <= rms.sum() + 1e-6 * (np.abs(G).max() + np.abs(F_t).max() + 1.0)


def test_split_sample_w1_hand_computation_and_degenerate_sizes():
    from learning.radius import split_sample_w1

    # halves (0), (2) and (1), (3) on the line: optimal matching 0-1, 2-3, cost 1
    R = np.array([[0.0], [1.0], [2.0], [3.0]])
    assert split_sample_w1(R) == pytest.approx(1.0)
    assert math.isnan(split_sample_w1(R[:1]))


@pytest.mark.statistical(false_alarm=1e-4)
def test_split_sample_w1_is_of_the_order_of_the_empirical_error_monte_carlo(seed_offset):
    # Gaussian in R^3, T = 300: the split estimate (two halves of 150) must exceed the W1
    # distance between two fresh 300-samples on average (it is meant to over-estimate), and
    # stay within a factor 4. Measured at offset 0 over 30 draws: ratio 1.24, standard
    # deviation 0.08, so 0.025 for the mean of 10: the bounds 1 and 4 are > 9 of those away.
    from scipy.optimize import linear_sum_assignment

    from learning.radius import split_sample_w1

    rng = np.random.default_rng(2_000 + seed_offset)
    ratios = []
    for _ in range(10):
        A = rng.normal(size=(300, 3))
        B = rng.normal(size=(300, 3))
        C = np.linalg.norm(A[:, None] - B[None], axis=-1)
        r, c = linear_sum_assignment(C)
        ratios.append(split_sample_w1(A) / C[r, c].mean())
    assert 1.0 < np.mean(ratios) < 4.0
