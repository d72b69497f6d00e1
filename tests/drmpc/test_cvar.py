import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.optimize import linprog

from drmpc.cvar import empirical_cvar, empirical_cvar_weighted
from drmpc.errors import ConfigurationError

finite = st.floats(-100, 100, allow_nan=False, allow_infinity=False)


def cvar_by_lp(losses, beta):
    """Rockafellar-Uryasev: min t + 1/(beta S) sum u_i, u_i >= l_i - t, u >= 0 (LP)."""
    S = losses.size
    c = np.concatenate([[1.0], np.full(S, 1.0 / (beta * S))])
    A = np.hstack([-np.ones((S, 1)), -np.eye(S)])
    res = linprog(c, A_ub=A, b_ub=-losses, bounds=[(None, None)] + [(0, None)] * S,
                  method="highs")
    assert res.status == 0
    return res.fun


def test_cvar_hand_computation_with_fractional_quantile_atom():
    # S = 10, beta = 0.25: tail mass 2.5 atoms -> (10 + 9 + 0.5 * 8) / 2.5 = 9.2
    losses = np.arange(1.0, 11.0)
    assert empirical_cvar(losses, 0.25) == pytest.approx(9.2)
    # the mean of the top ceil(beta S) = 3 atoms would give 9.0: wrong
    assert np.mean(np.sort(losses)[-3:]) == pytest.approx(9.0)


def test_cvar_at_integer_tail_is_mean_of_top_atoms():
    losses = np.array([3.0, -1.0, 7.0, 2.0])
    assert empirical_cvar(losses, 0.5) == pytest.approx(5.0)


def test_cvar_with_beta_one_is_the_mean():
    losses = np.array([3.0, -1.0, 7.0, 2.0])
    assert empirical_cvar(losses, 1.0) == pytest.approx(losses.mean())


def test_cvar_below_one_atom_is_the_maximum():
    losses = np.array([3.0, -1.0, 7.0, 2.0])
    assert empirical_cvar(losses, 0.1) == pytest.approx(7.0)


@settings(max_examples=60, deadline=None)
@given(arrays(float, st.integers(1, 40), elements=finite), st.floats(0.01, 1.0))
def test_cvar_equals_rockafellar_uryasev_lp(losses, beta):
    assert empirical_cvar(losses, beta) == pytest.approx(cvar_by_lp(losses, beta), abs=1e-6)


@settings(max_examples=60, deadline=None)
@given(arrays(float, st.integers(1, 40), elements=finite), st.floats(0.01, 1.0))
def test_cvar_equals_weighted_reference_with_uniform_weights(losses, beta):
    w = np.full(losses.size, 1.0 / losses.size)
    assert empirical_cvar(losses, beta) == pytest.approx(
        empirical_cvar_weighted(losses, w, beta), abs=1e-9)


def test_cvar_is_vectorized_over_leading_axes():
    rng = np.random.default_rng(3)
    z = rng.standard_normal((4, 5, 37))
    out = empirical_cvar(z, 0.07)
    assert out.shape == (4, 5)
    assert out[2, 3] == pytest.approx(empirical_cvar(z[2, 3], 0.07))


def test_cvar_is_translation_equivariant_and_positively_homogeneous():
    rng = np.random.default_rng(4)
    z = rng.standard_normal(53)
    assert empirical_cvar(2.5 * z + 1.0, 0.05) == pytest.approx(
        2.5 * empirical_cvar(z, 0.05) + 1.0)


def test_cvar_rejects_beta_outside_unit_interval():
    with pytest.raises(ConfigurationError):
        empirical_cvar(np.ones(3), 0.0)


def test_a_single_nan_loss_makes_the_cvar_nan_not_silently_dropped():
    # the controllers rely on it: a NaN atom must give a non-finite tightening (fallback)
    losses = np.arange(1.0, 101.0)
    losses[37] = np.nan
    for beta in (0.05, 0.1, 0.5, 1.0):
        assert np.isnan(empirical_cvar(losses, beta))
    z = np.zeros((3, 50))
    z[1, 4] = np.nan
    out = empirical_cvar(z, 0.1)
    assert np.isnan(out[1]) and np.all(out[[0, 2]] == 0.0)
