import math

import numpy as np

from learning import unicycle_predictors
from robots import PYMATH, Unicycle
from scenarios.sim.noise import GaussianNoise, paper_noise
from scenarios.sim.plant import UnicycleParams, UnicyclePlant, paper_wheel_plan
from scenarios.sim.zones import ZoneMap, paper_zone_map


def _plant(seed=0, noise=None, zones=None, **kw):
    return UnicyclePlant(UnicycleParams(), zones or paper_zone_map(), noise or paper_noise(),
                         np.random.default_rng(seed), **kw)


def test_mean_step_is_the_papers_model_with_the_zone_parameter():
    # the model itself is robots.Unicycle (its formula is tested by hand in tests/robots):
    # here, that the plant applies it with the road parameter of the zone at the position
    plant = _plant()
    x, d = np.array([7.0, 0.1, 0.3]), np.array([9.0, 11.0])   # sandy: e = (-6, 0)
    expected = Unicycle(h=1e-3, r=0.15, R=0.4).step(x, d, (-6.0, 0.0), PYMATH)
    np.testing.assert_allclose(plant.mean_step(x, d), expected, rtol=0, atol=0)
    assert not np.allclose(plant.mean_step(x, d), Unicycle().step(x, d, (0.0, 0.0)))


def test_alpha_star_combination_of_predictors_reproduces_the_plant_in_each_zone():
    plant = _plant()
    pred = unicycle_predictors()
    rng = np.random.default_rng(3)
    for z in plant.zones.zones:
        a = pred.alpha_star(z.e)
        for _ in range(10):
            lo, hi = z.polygon.min(axis=0), np.minimum(z.polygon.max(axis=0), 20)
            x = np.array([*rng.uniform(lo, hi), rng.normal()])
            d = 10 + rng.normal(size=2)
            np.testing.assert_allclose(a @ pred(0, x, d), plant.mean_step(x, d), atol=1e-13)


def test_step_adds_h_times_the_noise_realization():
    a, b = _plant(seed=5), _plant(seed=5)
    x, d = np.zeros(3), np.array([10.0, 10.0])
    x1 = a.step(x, d)
    w = b.next_noise()
    np.testing.assert_allclose(x1, b.mean_step(x, d) + 1e-3 * w, rtol=0, atol=1e-16)


def test_same_seed_gives_the_same_noise_however_calls_are_interleaved():
    D = paper_wheel_plan(3000)
    X = _plant(seed=11).simulate(np.zeros(3), D)
    p2 = _plant(seed=11)
    x = np.zeros(3)
    Y = [x]
    for k in range(3000):
        x = p2.step(x, D[k]) if k % 2 else p2.simulate(x, D[k:k + 1])[1]
        Y.append(x)
    np.testing.assert_array_equal(X, np.array(Y))


def test_heading_is_not_wrapped():
    plant = _plant(noise=GaussianNoise(0.0), zones=ZoneMap(()))
    D = np.tile([0.0, 20.0], (40000, 1))       # spin: theta decreases... by r/(2R)*20 rad/s
    X = plant.simulate(np.zeros(3), D)
    assert X[-1, 2] > 2 * math.pi * 2         # -h u2 with v_l - v_r = -20: theta grows
    assert np.all(np.diff(X[:, 2]) > 0)


def test_paper_wheel_plan_values():
    D = paper_wheel_plan(100)
    np.testing.assert_allclose(D[25], [10 - 0.5 * math.sin(20e-3 * math.pi * 25),
                                       10 + 0.5 * math.sin(20e-3 * math.pi * 25)])
    np.testing.assert_allclose(D.sum(axis=1), 20.0)


def test_open_loop_run_visits_each_zone_for_at_least_three_seconds():
    X = _plant(seed=0).simulate(np.zeros(3), paper_wheel_plan(10000))
    zm = paper_zone_map()
    names = np.array([zm.zone_at(x[:2]).name for x in X[:-1]])
    for name in ("slippery", "sandy", "smooth"):
        assert np.sum(names == name) * 1e-3 >= 3.0


def _stepwise(plant, x0, D):
    """The definition: one ``step`` per input (what ``simulate`` must reproduce bit for bit)."""
    X = [np.asarray(x0, dtype=float)]
    for d in D:
        X.append(plant.step(X[-1], d))
    return np.array(X)


def _float32_noise():
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class Float32Noise:   # a user's law drawing float32: h * w then rounds in float32
        n: int = 3
        subgaussian_sigma: float = 0.5
        std: float = 0.5

        def sample(self, rng, size):
            return (0.5 * rng.standard_normal((size, self.n))).astype(np.float32)

    return Float32Noise()


def test_simulate_is_bit_identical_to_stepping_over_every_kind_of_zone_and_noise():
    from scenarios.sim.noise import MixtureNoise, UniformNoise
    from scenarios.sim.zones import Zone

    tri = Zone("tri", (4.0, 1.0), np.array([[0.5, -1.0], [3.0, -1.0], [1.8, 1.2]]))
    box = Zone.rectangle("box", (-6.0, 0.5), 2.0, 6.0, -2.0, 2.0)   # overlaps tri: tri wins
    zone_maps = [(paper_zone_map(), 8.0), (ZoneMap((tri, box), default_e=(0.5, -0.25)), 0.2),
                 (ZoneMap(()), 0.0)]
    noises = [paper_noise(), GaussianNoise(0.7), UniformNoise(0.3),
              MixtureNoise((GaussianNoise(0.2), GaussianNoise(1.5)), (0.9, 0.1)),
              _float32_noise()]
    rng = np.random.default_rng(0)
    D = np.column_stack([10 + 3 * rng.standard_normal(2600), 10 + 3 * rng.standard_normal(2600)])
    visited = set()
    for zones, start in zone_maps:
        for noise in noises:
            for block in ((1, 7, 1024) if noise is noises[0] else (1024,)):
                fast = _plant(seed=4, noise=noise, zones=zones, noise_block=block)
                slow = _plant(seed=4, noise=noise, zones=zones, noise_block=block)
                x0 = np.array([start, -0.4, 0.1])
                X = fast.simulate(x0, D)
                np.testing.assert_array_equal(X, _stepwise(slow, x0, D))
                assert fast.steps_taken == slow.steps_taken == len(D)
                np.testing.assert_array_equal(fast.next_noise(), slow.next_noise())
                visited |= {getattr(zones.zone_at(p), "name", None) for p in X[:, :2]}
    assert {"tri", "box", None, "sandy", "smooth"} <= visited


def test_simulate_in_pieces_equals_one_simulate_and_handles_empty_input():
    D = paper_wheel_plan(2500)
    whole = _plant(seed=2).simulate(np.zeros(3), D)
    p = _plant(seed=2)
    x, parts = np.zeros(3), [np.zeros((1, 3))]
    for k0 in range(0, 2500, 50):   # one MPC period at a time, as the closed loop does
        X = p.simulate(x, D[k0:k0 + 50])
        parts.append(X[1:])
        x = X[-1]
    np.testing.assert_array_equal(np.concatenate(parts), whole)
    empty = _plant(seed=2).simulate(np.ones(3), np.zeros((0, 2)))
    np.testing.assert_array_equal(empty, np.ones((1, 3)))


def test_zone_lookup_e_xy_agrees_with_zone_at_on_edges_vertices_and_outside():
    from scenarios.sim.zones import Zone

    tri = Zone("tri", (4.0, 1.0), np.array([[0.0, 0.0], [2.0, 0.0], [1.0, 1.0]]))
    box = Zone.rectangle("box", (-6.0, 0.0), 1.0, 3.0, -1.0, 0.5)
    zm = ZoneMap((tri, box), default_e=(0.25, 0.5))
    pts = [(0.0, 0.0), (2.0, 0.0), (1.0, 1.0), (0.5, 0.5), (1.5, 0.5), (1.0, 0.2), (3.0, 0.5),
           (3.0, -1.0), (2.5, 0.75), (-1.0, 0.0), (3.0000001, 0.0), (1.0, -1.0)]
    rng = np.random.default_rng(1)
    pts += [tuple(p) for p in rng.uniform(-0.5, 3.5, (400, 2))]
    for x, y in pts:
        z = zm.zone_at((x, y))
        assert zm.e_xy(x, y) == (z.e if z is not None else zm.default_e)
        np.testing.assert_array_equal(zm.e_at((x, y)), np.array(zm.e_xy(x, y)))
