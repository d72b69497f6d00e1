import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drmpc.backends import conic_worst_case_cvar
from drmpc.cvar import empirical_cvar, empirical_cvar_weighted
from drmpc.risk import closed_form_tightening, worst_case_cvar

seeds = st.integers(0, 2**31 - 1)


def _case(seed, S):
    rng = np.random.default_rng(seed)
    atoms = rng.standard_normal((S, 3)) * rng.uniform(0.1, 2.0)
    a = rng.standard_normal(3)
    c = rng.uniform(-1, 1)
    return atoms, a, c


@settings(max_examples=25, deadline=None)
@given(seeds, st.integers(1, 60), st.floats(0.0, 0.5), st.floats(0.02, 0.9))
def test_closed_form_equals_mohajerin_esfahani_kuhn_conic_form(seed, S, eps, beta):
    atoms, a, c = _case(seed, S)
    closed = worst_case_cvar(atoms @ a + c, eps, np.linalg.norm(a), beta)
    conic = conic_worst_case_cvar(atoms, a, c, eps, beta)
    assert closed == pytest.approx(conic, abs=1e-5 * max(1.0, abs(closed)))


@settings(max_examples=40, deadline=None)
@given(seeds, st.integers(1, 80), st.floats(0.0, 1.0), st.floats(0.0, 1.0),
       st.floats(0.01, 0.99))
def test_worst_case_cvar_is_non_decreasing_in_eps(seed, S, e1, e2, beta):
    atoms, a, c = _case(seed, S)
    lo, hi = sorted((e1, e2))
    losses = atoms @ a + c
    na = np.linalg.norm(a)
    assert worst_case_cvar(losses, lo, na, beta) <= worst_case_cvar(losses, hi, na, beta)


def test_conic_form_is_non_decreasing_in_eps():
    atoms, a, c = _case(11, 30)
    vals = [conic_worst_case_cvar(atoms, a, c, eps, 0.1) for eps in (0.0, 0.05, 0.2, 0.6)]
    assert np.all(np.diff(vals) >= -1e-7)


def test_zero_radius_gives_the_empirical_cvar():
    atoms, a, c = _case(5, 40)
    losses = atoms @ a + c
    assert worst_case_cvar(losses, 0.0, np.linalg.norm(a), 0.05) == empirical_cvar(losses, 0.05)


def test_worst_case_bound_is_approached_by_moving_mass_far_along_a():
    # The proof's lower bound: move mass delta = eps / L of one atom a distance L along
    # a/||a||; the transport cost is eps and the CVaR tends to the closed form as L grows.
    atoms, a, c = _case(7, 50)
    eps, beta = 0.3, 0.1
    target = worst_case_cvar(atoms @ a + c, eps, np.linalg.norm(a), beta)
    u = a / np.linalg.norm(a)
    S = atoms.shape[0]
    losses = atoms @ a + c
    spread = losses.max() - losses.min()
    for L in (1e2, 1e3, 1e4):
        delta = eps / L
        assert delta <= min(1.0 / S, beta)  # the proof's condition on the moved mass
        pts = np.vstack([atoms, atoms[0] + L * u])
        w = np.full(S + 1, 1.0 / S)
        w[0] -= delta
        w[-1] = delta
        val = empirical_cvar_weighted(pts @ a + c, w, beta)
        assert val <= target + 1e-9  # never above the supremum
        # the proof's lower bound: CVaR^{Q_L} >= closed form - delta (l_max - l_min) / beta
        assert target - val <= delta * spread / beta + 1e-9


def test_chance_constraint_holds_for_distributions_in_the_ball_monte_carlo():
    # Atoms from N(0, I); eps = 0.05. A distribution in the ball: the empirical one with every
    # atom shifted by eps along a (W1 distance exactly eps). If the worst-case CVaR <= 0, the
    # violation probability under the shifted distribution must be <= beta. The loss offset c
    # is chosen so the closed form is exactly 0 (the tightest admissible constraint).
    rng = np.random.default_rng(2024)
    atoms = rng.standard_normal((400, 3))
    a = np.array([0.6, -0.8, 0.0])
    beta, eps = 0.05, 0.05
    c = -worst_case_cvar(atoms @ a, eps, 1.0, beta)
    shifted = atoms + eps * a
    viol = np.mean(shifted @ a + c > 0)
    assert viol <= beta
    # the near-worst-case laws of the proof (mass eps / L moved a distance L along a) are in
    # the ball too: their violation probability must also stay <= beta
    for L in (0.5, 10.0, 1e3):
        delta = eps / L
        pts = np.vstack([atoms, atoms[0] + L * a])
        w = np.full(401, 1.0 / 400)
        w[0] -= delta
        w[-1] = delta
        assert w[(pts @ a + c) > 0].sum() <= beta + 1e-12
    # and the robust constraint is not vacuous: without the tightening it would be violated
    assert np.mean(shifted @ a - np.quantile(atoms @ a, 0.95) > 0) > beta / 2


def test_tightening_by_hand_uses_only_the_position_components():
    # stage 1: atoms whose x-components are 1..10 (y = 0), normal (1, 0), beta = 0.25: the
    # tail mass 2.5 atoms gives CVaR = (10 + 9 + 0.5 * 8) / 2.5 = 9.2; eps = 0.1 adds
    # eps ||a|| / beta = 0.4. Stage 2: normal (0, -1) on y-components 1..10: CVaR of -y = -1.8
    # (tail: -1, -2, half of -3), plus 0.2 / 0.25 = 0.8.
    vals = np.arange(1.0, 11.0)
    atoms = np.zeros((2, 10, 3))
    atoms[0, :, 0] = vals
    atoms[1, :, 1] = vals
    atoms[..., 2] = np.linspace(-5, 5, 10)  # heading errors: must not matter
    normals = np.array([[[1.0, 0.0]], [[0.0, -1.0]]])
    tau = closed_form_tightening(normals, atoms, np.array([0.1, 0.2]), 0.25)
    assert tau.shape == (2, 1)
    assert np.allclose(tau[:, 0], [9.2 + 0.4, -(1 + 2 + 0.5 * 3) / 2.5 + 0.8])
    # the same atoms with the position stored in components (1, 2) of a larger state
    moved = np.concatenate([atoms[..., 2:], atoms[..., :2]], axis=-1)  # (heading, x, y)
    assert np.allclose(closed_form_tightening(normals, moved, np.array([0.1, 0.2]), 0.25,
                                              position_components=(1, 2)), tau)
