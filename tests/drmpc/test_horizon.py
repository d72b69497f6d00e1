import numpy as np
import pytest

from drmpc.horizon import _radius_gain, convolution_atoms, period_atoms, stage_ambiguity


def test_period_atoms_are_overlapping_block_sums():
    rho = np.arange(12, dtype=float).reshape(6, 2)
    omega = period_atoms(rho, 3)
    expected = np.array([rho[s:s + 3].sum(axis=0) for s in range(4)])
    assert np.allclose(omega, expected)


def test_warm_up_atoms_scale_the_mean_by_m_and_the_spread_by_sqrt_m():
    rho = np.array([[1.0, 0.0, 0.0], [3.0, 2.0, 0.0]])
    omega = period_atoms(rho, 50)
    assert omega.shape == (2, 3)
    assert np.allclose(omega.mean(axis=0), 50 * rho.mean(axis=0))
    assert np.allclose(omega - omega.mean(axis=0), np.sqrt(50) * (rho - rho.mean(axis=0)))


def test_stage_one_atoms_are_the_period_atoms_and_radius_is_m_eps_hat():
    rng = np.random.default_rng(0)
    rho = rng.standard_normal((80, 3))
    A = np.tile(np.eye(3), (5, 1, 1))
    sa = stage_ambiguity(rho, 0.01, A, 10, radius_growth="sqrt")
    assert np.allclose(sa.atoms[0], period_atoms(rho, 10))
    assert sa.eps[0] == pytest.approx(0.1)


def test_identity_dynamics_give_sqrt_and_linear_radius_growth():
    A = np.tile(np.eye(3), (6, 1, 1))
    assert np.allclose(_radius_gain(A, "sqrt"), np.sqrt(np.arange(1, 7)))
    assert np.allclose(_radius_gain(A, "linear"), np.arange(1, 7))


def test_radius_gain_matches_a_naive_product_of_jacobians():
    rng = np.random.default_rng(1)
    A = np.eye(3) + 0.2 * rng.standard_normal((7, 3, 3))
    naive = []
    for j in range(7):
        norms = []
        for k in range(j + 1):
            P = np.eye(3)
            for i in range(k + 1, j + 1):
                P = A[i] @ P
            norms.append(np.linalg.norm(P, 2))
        naive.append(np.sum(norms))
    assert np.allclose(_radius_gain(A, "linear"), naive)


def test_stage_atoms_follow_the_linearized_error_recursion():
    rng = np.random.default_rng(2)
    rho = rng.standard_normal((40, 3))
    A = np.eye(3) + 0.1 * rng.standard_normal((4, 3, 3))
    sa = stage_ambiguity(rho, 0.0, A, 5, seed=3)
    omega = period_atoms(rho, 5)
    # every stage-j atom minus A_{j-1} times the stage-(j-1) atom is some period atom
    for j in range(1, 4):
        innov = sa.atoms[j] - sa.atoms[j - 1] @ A[j].T
        d = np.linalg.norm(innov[:, None, :] - omega[None, :, :], axis=-1).min(axis=1)
        assert np.all(d < 1e-12)


def test_bootstrap_is_reproducible_for_a_seed():
    rng = np.random.default_rng(2)
    rho = rng.standard_normal((40, 3))
    A = np.tile(np.eye(3), (4, 1, 1))
    a1 = stage_ambiguity(rho, 0.0, A, 5, seed=9).atoms
    a2 = stage_ambiguity(rho, 0.0, A, 5, seed=9).atoms
    a3 = stage_ambiguity(rho, 0.0, A, 5, seed=10).atoms
    assert np.array_equal(a1, a2) and not np.array_equal(a1, a3)


def test_bootstrap_spread_matches_a_sum_of_independent_period_noises_monte_carlo():
    # iid N(0, 1) one-step residuals, m = 4, identity dynamics: the stage-j error is a sum of
    # j independent period noises of variance m, so its variance is j m. With S = 997 atoms the
    # sample variance has relative standard error sqrt(2/S) ~ 4.5 %; we allow 20 % (> 4 sigma).
    rng = np.random.default_rng(12345)
    m, N = 4, 6
    rho = rng.standard_normal((1000, 3))
    sa = stage_ambiguity(rho, 0.0, np.tile(np.eye(3), (N, 1, 1)), m, seed=1)
    var = sa.atoms[:, :, 0].var(axis=1)
    assert np.allclose(var / (m * np.arange(1, N + 1)), 1.0, rtol=0.2)


def test_none_means_a_single_zero_atom():
    sa = stage_ambiguity(None, 0.0, np.tile(np.eye(3), (3, 1, 1)), 50)
    assert sa.atoms.shape == (3, 1, 3) and not sa.atoms.any() and not sa.eps.any()


def test_convolution_atoms_are_sums_of_m_residuals_with_the_right_moments_monte_carlo():
    # residuals with mean mu and std 1 per axis; a sum of m = 5 independent draws has mean 5 mu
    # and variance 5 (the empirical law's moments). With S = 4000 atoms the standard error of
    # the mean is sqrt(5/4000) ~ 0.035 and of the variance ~ 5 sqrt(2/4000) ~ 0.11; we allow
    # 0.15 and 0.5 (> 4 standard errors).
    rng = np.random.default_rng(77)
    mu = np.array([0.3, -0.2, 0.0])
    rho = mu + rng.standard_normal((500, 3))
    omega = convolution_atoms(rho, 5, n_atoms=4000, seed=1)
    emp_mean, emp_var = rho.mean(axis=0), rho.var(axis=0)
    assert omega.shape == (4000, 3)
    assert np.allclose(omega.mean(axis=0), 5 * emp_mean, atol=0.15)
    assert np.allclose(omega.var(axis=0), 5 * emp_var, atol=0.5)


def test_convolution_period_rule_works_with_fewer_residuals_than_steps():
    rho = np.array([[1.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    sa = stage_ambiguity(rho, 0.0, np.tile(np.eye(3), (2, 1, 1)), 50, period="convolution")
    # each atom is a sum of 50 residuals, each 1 or 3: the x-component lies in [50, 150]
    assert np.all((sa.atoms[0, :, 0] >= 50) & (sa.atoms[0, :, 0] <= 150))
