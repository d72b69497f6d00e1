import math

import numpy as np
import pytest

from scenarios.errors import ScenarioError
from scenarios.sim.noise import GaussianNoise, MixtureNoise, Noise, UniformNoise, paper_noise


def test_paper_noise_is_half_gaussian_half_uniform_with_sigma_one_half():
    w = paper_noise()
    assert isinstance(w, Noise)
    assert w.weights == (0.5, 0.5)
    assert w.components[0] == GaussianNoise(0.5, 3)
    assert w.components[1].half_width == pytest.approx(0.5 * math.sqrt(3))
    assert w.subgaussian_sigma == pytest.approx(0.5)
    assert w.std == pytest.approx(0.5)


def test_uniform_mgf_is_below_the_subgaussian_bound_with_proxy_a2_over_3():
    # E exp(l X) = sinh(l a) / (l a) <= exp(l^2 a^2 / 6), checked on a grid
    a = 0.5 * math.sqrt(3)
    s = UniformNoise(a).subgaussian_sigma
    for lam in np.linspace(0.01, 40, 400):
        assert math.sinh(lam * a) / (lam * a) <= math.exp(lam**2 * s**2 / 2) * (1 + 1e-12)


def test_mixture_mgf_is_below_the_subgaussian_bound():
    a, sigma = 0.5 * math.sqrt(3), 0.5
    for lam in np.linspace(0.01, 40, 400):
        mgf = 0.5 * math.exp(lam**2 * sigma**2 / 2) + 0.5 * math.sinh(lam * a) / (lam * a)
        assert mgf <= math.exp(lam**2 * paper_noise().subgaussian_sigma**2 / 2) * (1 + 1e-12)


def test_paper_noise_moments_monte_carlo():
    # 400,000 draws per component: the standard error of the mean is 0.5/632 = 8e-4, of the
    # variance ~ 0.25 * sqrt(kurtosis-1)/632 < 6e-4; tolerances are > 5 standard errors.
    w = paper_noise().sample(np.random.default_rng(0), 400_000)
    assert w.shape == (400_000, 3)
    np.testing.assert_allclose(w.mean(axis=0), 0.0, atol=5e-3)
    np.testing.assert_allclose(w.std(axis=0), 0.5, atol=4e-3)
    # component-wise independence: empirical correlations ~ N(0, 1/400000)
    C = np.corrcoef(w.T)
    assert np.abs(C - np.eye(3)).max() < 0.01
    # half the mass from the uniform: P(|w| > a) = 0.5 * P(|N(0, 0.25)| > a)
    a = 0.5 * math.sqrt(3)
    expected = 0.5 * math.erfc(a / (0.5 * math.sqrt(2)))
    assert np.mean(np.abs(w) > a) == pytest.approx(expected, abs=2e-3)


def test_same_seed_same_draws():
    a = paper_noise().sample(np.random.default_rng(7), 50)
    b = paper_noise().sample(np.random.default_rng(7), 50)
    np.testing.assert_array_equal(a, b)


def test_invalid_noise_parameters_raise():
    with pytest.raises(ScenarioError):
        GaussianNoise(-1.0)
    with pytest.raises(ScenarioError):
        UniformNoise(float("nan"))
    with pytest.raises(ScenarioError):
        MixtureNoise((GaussianNoise(1.0),), (0.5, 0.5))
    with pytest.raises(ScenarioError):
        MixtureNoise((GaussianNoise(1.0), GaussianNoise(1.0, n=2)), (0.5, 0.5))
