import math

import numpy as np

from learning import unicycle_predictors
from robots import PYMATH, Unicycle
from scenarios.noise import GaussianNoise, paper_noise
from scenarios.plant import UnicycleParams, UnicyclePlant, paper_wheel_plan
from scenarios.zones import ZoneMap, paper_zone_map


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
