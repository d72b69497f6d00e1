import numpy as np
import pytest

from drmpc.horizon import convolution_atoms, period_atoms, stage_ambiguity


def _block_sums(rho, q):
    return np.array([rho[s:s + q].sum(axis=0) for s in range(rho.shape[0] - q + 1)])


def test_period_atoms_are_overlapping_block_sums():
    rho = np.arange(12, dtype=float).reshape(6, 2)
    # by hand: rows (0,1) (2,3) (4,5) -> (6, 9); then (12, 15), (18, 21), (24, 27)
    assert np.array_equal(period_atoms(rho, 3), [[6, 9], [12, 15], [18, 21], [24, 27]])


def test_warm_up_atoms_scale_the_mean_by_steps_and_the_spread_by_its_root():
    rho = np.array([[1.0, 0.0, 0.0], [3.0, 2.0, 0.0]])
    omega = period_atoms(rho, 50)
    # mean (2, 1, 0), deviations -/+(1, 1, 0): atoms 50 mean -/+ sqrt(50) (1, 1, 0)
    r = np.sqrt(50.0)
    assert np.allclose(omega, [[100 - r, 50 - r, 0.0], [100 + r, 50 + r, 0.0]])


def test_stage_one_atoms_are_the_block_sums_and_radius_is_steps_times_eps_hat():
    rng = np.random.default_rng(0)
    rho = rng.standard_normal((80, 3))
    A = np.tile(np.eye(3), (5, 1, 1))
    sa = stage_ambiguity(rho, 0.01, A, 10, radius_growth="sqrt")
    assert np.allclose(sa.atoms[0], _block_sums(rho, 10))
    assert sa.eps[0] == pytest.approx(0.1)


def test_identity_dynamics_give_sqrt_and_linear_radius_growth():
    A = np.tile(np.eye(3), (6, 1, 1))
    rho = np.zeros((4, 3))
    eps_sqrt = stage_ambiguity(rho, 0.5, A, 2, radius_growth="sqrt").eps
    eps_lin = stage_ambiguity(rho, 0.5, A, 2, radius_growth="linear").eps
    eps_const = stage_ambiguity(rho, 0.5, A, 2).eps
    assert np.allclose(eps_sqrt, np.sqrt(np.arange(1, 7)))
    assert np.allclose(eps_lin, np.arange(1, 7))
    assert np.allclose(eps_const, 1.0)


def test_radius_growth_matches_a_naive_product_of_jacobians():
    rng = np.random.default_rng(1)
    A = np.eye(3) + 0.2 * rng.standard_normal((7, 3, 3))
    naive_lin, naive_sqrt = [], []
    for j in range(7):
        norms = []
        for k in range(j + 1):
            P = np.eye(3)
            for i in range(k + 1, j + 1):
                P = A[i] @ P
            norms.append(np.linalg.norm(P, 2))
        naive_lin.append(np.sum(norms))
        naive_sqrt.append(np.sqrt(np.sum(np.square(norms))))
    rho = np.zeros((3, 3))
    assert np.allclose(stage_ambiguity(rho, 1.0, A, 1, radius_growth="linear").eps, naive_lin)
    assert np.allclose(stage_ambiguity(rho, 1.0, A, 1, radius_growth="sqrt").eps, naive_sqrt)


def test_stage_atoms_follow_the_linearized_error_recursion():
    rng = np.random.default_rng(2)
    rho = rng.standard_normal((40, 3))
    A = np.eye(3) + 0.1 * rng.standard_normal((4, 3, 3))
    sa = stage_ambiguity(rho, 0.0, A, 5, seed=3)
    omega = _block_sums(rho, 5)
    # every stage-j atom minus A_{j-1} times the stage-(j-1) atom is some period atom
    for j in range(1, 4):
        innov = sa.atoms[j] - sa.atoms[j - 1] @ A[j].T
        d = np.linalg.norm(innov[:, None, :] - omega[None, :, :], axis=-1).min(axis=1)
        assert np.all(d < 1e-12)
    # and the innovations of a stage are a resampling, not the identity, beyond stage 1
    assert not np.allclose(sa.atoms[1] - sa.atoms[0] @ A[1].T, omega)


def test_bootstrap_is_reproducible_for_a_seed():
    rng = np.random.default_rng(2)
    rho = rng.standard_normal((40, 3))
    A = np.tile(np.eye(3), (4, 1, 1))
    a1 = stage_ambiguity(rho, 0.0, A, 5, seed=9).atoms
    a2 = stage_ambiguity(rho, 0.0, A, 5, seed=9).atoms
    a3 = stage_ambiguity(rho, 0.0, A, 5, seed=10).atoms
    assert np.array_equal(a1, a2) and not np.array_equal(a1, a3)


@pytest.mark.statistical(false_alarm=1e-3)
def test_bootstrap_spread_matches_a_sum_of_independent_period_noises_monte_carlo(seed_offset):
    # iid N(0, 1) one-step residuals, 4 steps per period, identity dynamics: the stage-j error
    # is a sum of j independent period noises of variance 4, so its variance is 4 j. The
    # estimate varies with the residuals (overlapping block sums are correlated) and the
    # bootstrap: over 400 seed pairs the largest relative error over the 6 stages had median
    # 0.04, sd 0.023, maximum 0.148 (T = 5000); 0.2 is > 6 sd above the median.
    rng = np.random.default_rng(12345 + 1000 * seed_offset)
    q, N = 4, 6
    rho = rng.standard_normal((5000, 3))
    sa = stage_ambiguity(rho, 0.0, np.tile(np.eye(3), (N, 1, 1)), q, seed=1 + seed_offset)
    var = sa.atoms[:, :, 0].var(axis=1)
    assert np.allclose(var / (q * np.arange(1, N + 1)), 1.0, rtol=0.2)


def test_none_means_a_single_zero_atom():
    sa = stage_ambiguity(None, 0.0, np.tile(np.eye(3), (3, 1, 1)), 50)
    assert sa.atoms.shape == (3, 1, 3) and not sa.atoms.any() and not sa.eps.any()


@pytest.mark.statistical(false_alarm=1e-3)
def test_convolution_atoms_are_sums_of_independent_residuals_monte_carlo(seed_offset):
    # residuals with mean mu and std 1 per axis; a sum of 5 independent draws from their
    # empirical law has mean 5 mean(rho) and variance 5 var(rho). With S = 4000 atoms the
    # standard error of the mean is sqrt(5/4000) ~ 0.035 and of the variance 5 sqrt(2/S) ~ 0.11;
    # 0.15 and 0.8 are 4.2 and 7 standard errors on each of 3 axes (false alarm ~ 3 * 3e-5;
    # over 300 seed pairs the largest errors seen were 0.136 and 0.32).
    rng = np.random.default_rng(77 + 1000 * seed_offset)
    mu = np.array([0.3, -0.2, 0.0])
    rho = mu + rng.standard_normal((500, 3))
    omega = convolution_atoms(rho, 5, n_atoms=4000, seed=1 + seed_offset)
    emp_mean, emp_var = rho.mean(axis=0), rho.var(axis=0)
    assert omega.shape == (4000, 3)
    assert np.allclose(omega.mean(axis=0), 5 * emp_mean, atol=0.15)
    assert np.allclose(omega.var(axis=0), 5 * emp_var, atol=0.8)
    # and they are not the overlapping block sums (which would keep the serial order)
    assert not np.allclose(omega[:496], _block_sums(rho, 5))


def test_convolution_period_rule_works_with_fewer_residuals_than_steps():
    rho = np.array([[1.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    sa = stage_ambiguity(rho, 0.0, np.tile(np.eye(3), (2, 1, 1)), 50, period="convolution")
    # each atom is a sum of 50 residuals, each 1 or 3: the x-component lies in [50, 150]
    x = sa.atoms[0, :, 0]
    assert np.all((x >= 50) & (x <= 150))
    assert np.all(np.isclose((x - 50) % 2, 0.0) | np.isclose((x - 50) % 2, 2.0))  # 50 + 2 k
