"""PLearner.parameter_confidence: the self-normalized ellipsoid for alpha* (default mode)."""

import math

import numpy as np
import pytest
from scipy.stats import binom

from learning import ParameterConfidence, PLearner
from learning.errors import ConfigurationError, ShapeError


def test_support_and_distance_by_hand_on_a_diagonal_example():
    # M = diag(4, 1), lam = 1: W = M (M + I)^{-1} M = diag(16/5, 1/2), W^{-1} = diag(5/16, 2)
    sigma, delta = 0.5, 0.1
    r = sigma * math.sqrt(2 * (0.5 * math.log(5 * 2) + math.log(10)))
    B = np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
    pc = ParameterConfidence(alpha=np.array([0.2, 0.5, 0.3]), basis=B,
                             shape=np.diag([16 / 5, 0.5]), radius=r, delta=delta, T=10)
    g = np.array([1.0, 3.0, -2.0])
    h = np.array([3.0 - 1.0, -2.0 - 1.0])                       # B^T g
    assert pc.support(g) == pytest.approx(r * math.sqrt(5 / 16 * h[0] ** 2 + 2 * h[1] ** 2),
                                          rel=1e-12)
    np.testing.assert_allclose(pc.support(np.vstack([g, -g, 2 * g])),
                               [pc.support(g)] * 2 + [2 * pc.support(g)], rtol=1e-12)
    assert pc.support(np.ones(3)) == pytest.approx(0.0, abs=1e-15)   # sum-to-one: no freedom
    # a point on the boundary along the first tail axis: u = (r / sqrt(16/5), 0)
    a = pc.alpha + B @ np.array([r / math.sqrt(16 / 5), 0.0])
    assert pc.distance(a) == pytest.approx(1.0, rel=1e-12)
    assert pc.contains(pc.alpha + 0.999 * (a - pc.alpha))
    assert not pc.contains(pc.alpha + B @ np.array([1.01 * r / math.sqrt(16 / 5), 0.0]))
    assert pc.distance(np.array([1.0, 1.0, 0.0])) == math.inf      # does not sum to one
    with pytest.raises(ShapeError):
        pc.support(np.ones(2))


def _fed(sim, K=400, seed=0, **kw):
    pred, X, D = sim.open_loop(K, seed)
    L = PLearner(pred, T0=300, sigma=sim.SIGMA, **kw)
    sim.feed(L, X, D)
    return L, pred


def test_ellipsoid_follows_from_the_gram_matrix_by_hand(sim):
    L, _ = _fed(sim)
    M, _ = L.normal_equations()
    pc = L.parameter_confidence(0.05)
    lam = L.lam
    np.testing.assert_allclose(pc.shape, M @ np.linalg.solve(M + lam * np.eye(2), M),
                               rtol=1e-10)
    logdet = np.linalg.slogdet(np.eye(2) + M / lam)[1]
    assert pc.radius == pytest.approx(sim.SIGMA * math.sqrt(2 * (0.5 * logdet + math.log(20))),
                                      rel=1e-12)
    np.testing.assert_array_equal(pc.alpha, L.alpha)
    np.testing.assert_array_equal(pc.basis, [[-1, -1], [1, 0], [0, 1]])
    assert pc.T == 300 and pc.delta == 0.05 and pc.identifiable


def test_support_is_the_maximum_over_the_boundary_brute_force(sim):
    # max of g . (a - alpha) over 20,000 boundary points of the ellipsoid, against support(g)
    L, _ = _fed(sim, seed=3)
    pc = L.parameter_confidence()
    ev, Q = np.linalg.eigh(pc.shape)
    phi = np.linspace(0, 2 * np.pi, 20000, endpoint=False)
    U = (Q @ (np.vstack([np.cos(phi), np.sin(phi)]) * (pc.radius / np.sqrt(ev))[:, None])).T
    pts = pc.basis @ U.T                                         # (p, N): alpha* - alpha
    rng = np.random.default_rng(1)
    for g in rng.normal(size=(5, 3)):
        assert (g @ pts).max() == pytest.approx(pc.support(g), rel=1e-6)


def test_gamma_is_the_largest_support_along_the_coordinate_axes(sim):
    L, _ = _fed(sim, seed=4)
    pc = L.parameter_confidence(L.delta)
    s = pc.support(np.vstack([np.eye(3), -np.eye(3)]))
    assert L.gamma == pytest.approx(s.max(), rel=1e-9)


def test_paper_mode_offers_no_set_and_an_unidentified_window_the_whole_plane(sim):
    L, _ = _fed(sim, mode="paper")
    assert L.parameter_confidence() is None
    pred, _, _ = sim.open_loop(1, 0)
    L0 = PLearner(pred)
    pc = L0.parameter_confidence()
    assert not pc.identifiable and pc.radius == math.inf and pc.T == 0
    assert pc.support(np.array([1.0, 0.0, 0.0])) == math.inf
    assert pc.support(np.ones(3)) == 0.0
    assert pc.contains(np.array([5.0, -2.0, -2.0]))
    with pytest.raises(ConfigurationError, match="delta"):
        L0.parameter_confidence(1.5)


@pytest.mark.statistical(false_alarm=2e-3)
def test_the_ellipsoid_covers_alpha_star_and_is_not_inflated_monte_carlo(sim, seed_offset):
    # N independent windows of the paper's open loop (T0 = 300, mixture noise, slippery road),
    # delta = 0.1. Coverage claim: P(alpha* outside) <= delta, so the number of misses is
    # <= binom.ppf(1 - 1e-3, N, delta) except with probability <= 1e-3.
    # Conservatism: with sigma equal to the noise's standard deviation, u^T W u / sigma^2 is
    # close to chi-square(2) and the radius is r ~ 5.1 sigma, so distance = sqrt(u^T W u) / r
    # has a 90 % quantile near sqrt(4.6) / 5.1 = 0.42 (measured 0.40-0.43 at offsets 0-2).
    # Asserting >= 0.25 fails only if >= 90 % of the N windows fall below 0.25, each with
    # probability ~0.57 (chi-square(2) below (0.25 * 5.1)^2 = 1.6): P(Binom(N, 0.57) >= 0.9 N)
    # < 1e-3.
    # A radius inflated by 1.7x or more would fail it.
    N, delta, stride = 200, 0.1, 1000
    dist = []
    for i in range(N):
        seed = seed_offset * stride + i
        e = [(4.0, 0.0), (-6.0, 0.0), (0.0, 0.0)][i % 3]
        pred, X, D = sim.open_loop(300, seed, lambda k, e=e: e)
        L = PLearner(pred, T0=300, sigma=sim.SIGMA)
        sim.feed(L, X, D)
        dist.append(L.parameter_confidence(delta).distance(pred.alpha_star(e)))
    dist = np.array(dist)
    misses = int(np.sum(dist > 1.0))
    assert misses <= binom.ppf(1 - 1e-3, N, delta), (misses, np.sort(dist)[-5:])
    assert np.quantile(dist, 0.9) >= 0.25, np.quantile(dist, [0.5, 0.9])


def test_a_single_predictor_gives_a_point():
    from learning import FunctionPredictors

    pred = FunctionPredictors((lambda t, x, d: x,), n=2, m=1)
    L = PLearner(pred, T0=5)
    for k in range(6):
        L.update(np.array([k, 0.0]), np.zeros(1), np.array([k + 1e-3, 0.0]))
    pc = L.parameter_confidence()
    assert pc.support(np.array([3.0])) == 0.0 and pc.contains(np.array([1.0]))
    assert pc.distance(np.array([1.0])) == 0.0 and not pc.contains(np.array([0.5]))


def test_inputs_are_copied_and_with_delta_shares_its_frozen_arrays():
    """A caller's arrays are copied (and frozen); ``with_delta`` reuses the frozen copies."""
    alpha, basis = np.array([0.5, 0.3, 0.2]), np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
    shape = np.array([[2.0, 0.1], [0.1, 3.0]])
    pc = ParameterConfidence(alpha=alpha, basis=basis, shape=shape, radius=0.1, delta=0.05,
                             T=10, sigma=1e-3)
    alpha[0], shape[0, 0] = 9.0, 9.0        # the caller's arrays change, the set does not
    assert pc.alpha[0] == 0.5 and pc.shape[0, 0] == 2.0
    assert not pc.alpha.flags.writeable
    view = np.array([0.5, 0.3, 0.2])
    view.setflags(write=False)
    ro_view = view[:]                        # read-only, but a view: copied
    assert ParameterConfidence(alpha=ro_view, basis=basis, shape=shape, radius=0.1,
                               delta=0.05, T=10).alpha is not ro_view
    moved = pc.with_delta(0.01)
    assert moved.alpha is pc.alpha and moved.basis is pc.basis and moved.shape is pc.shape
    assert moved.radius > pc.radius
    assert moved.support(np.array([0.0, 1.0, 0.0])) == pytest.approx(
        pc.support(np.array([0.0, 1.0, 0.0])) * moved.radius / pc.radius, rel=1e-12)


def test_radius_at_is_with_deltas_radius_and_the_formula_by_hand():
    """``radius_at(d)``: ``sqrt(r^2 + 2 sigma^2 log(delta / d))``, the float ``with_delta``
    builds its set with; the same refusals and the same fixed points."""
    basis = np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
    pc = ParameterConfidence(alpha=np.array([0.5, 0.3, 0.2]), basis=basis,
                             shape=np.array([[2.0, 0.1], [0.1, 3.0]]), radius=0.1,
                             delta=0.05, T=10, sigma=1e-2)
    for d in (0.5, 0.05, 0.01, 1e-5, 0.049999):
        assert pc.radius_at(d) == pc.with_delta(d).radius
    # by hand: r^2 = 0.01 + 2e-4 log(0.05 / 0.001) = 0.01 + 2e-4 * 3.912023005428146
    assert pc.radius_at(0.001) == pytest.approx(math.sqrt(0.01 + 2e-4 * 3.912023005428146),
                                                rel=1e-14)
    big = ParameterConfidence(alpha=pc.alpha, basis=basis, shape=pc.shape, radius=0.01,
                              delta=0.05, T=10, sigma=1.0)
    assert big.radius_at(0.9) == 0.0 == big.with_delta(0.9).radius   # r^2 < 0: clipped
    for bad in (0.0, 1.0, -0.1, math.nan):
        with pytest.raises(ValueError, match="delta"):
            pc.radius_at(bad)
    no_sigma = ParameterConfidence(alpha=pc.alpha, basis=basis, shape=pc.shape, radius=0.1,
                                   delta=0.05, T=10)
    assert no_sigma.radius_at(0.05) == 0.1                          # unchanged: no sigma needed
    with pytest.raises(ValueError, match="sigma"):
        no_sigma.radius_at(0.01)
    infinite = ParameterConfidence(alpha=pc.alpha, basis=basis, shape=pc.shape,
                                   radius=math.inf, delta=0.05, T=10)
    assert infinite.radius_at(0.01) == math.inf
