"""Small fixtures for the drmpc tests: a model, a config, obstacles and seeded residuals."""

import numpy as np
import pytest

from drmpc import HalfSpace, MPCConfig, Obstacle, SimpleAmbiguity, UnicycleModel


@pytest.fixture(scope="session")
def model():
    return UnicycleModel(h=1e-3, r=0.15, R=0.4, e_list=((0, 0), (10, 0), (0, 10)),
                         steps_per_period=50)


@pytest.fixture
def small_cfg():
    return MPCConfig(horizon=8, beta=0.1, body_radius=0.2, v_max=20.0, dv_max=4.0)


@pytest.fixture
def obstacles():
    return [Obstacle(center=(1.2, 0.35), radius=0.3), Obstacle(center=(2.2, -0.5), radius=0.3)]


@pytest.fixture
def edges():
    return [HalfSpace(normal=(0, 1), offset=1.0), HalfSpace(normal=(0, -1), offset=1.0)]


def make_ambiguity(seed=0, T=120, scale=5e-4, radius=1e-4, bias=(0.0, 0.0, 0.0)):
    """Residuals from a seeded RNG: one-step residuals of std ``scale`` plus a bias."""
    rng = np.random.default_rng(seed)
    residuals = np.asarray(bias) + scale * rng.standard_normal((T, 3))
    return SimpleAmbiguity(residuals=residuals, radius=radius)


@pytest.fixture
def ambiguity():
    return make_ambiguity()


@pytest.fixture
def ambiguity_factory():
    """The :func:`make_ambiguity` helper, for tests that need several seeded sets."""
    return make_ambiguity
