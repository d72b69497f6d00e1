"""The kinematic bicycle: its step by hand, its namespaces, its inverse kinematics."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from robots import (
    BICYCLE_E,
    NUMPY,
    PYMATH,
    Bicycle,
    ConfigurationError,
    HeldInputMap,
    InputsForPath,
    RobotModel,
    casadi_namespace,
)


def test_one_step_by_hand():
    bike = Bicycle(h=0.01, wheelbase=0.5)
    x, d, e = (1.0, 2.0, 0.3), (2.0, 0.1), (-0.25, 0.05)
    v, delta = 0.75 * 2.0, 0.15
    want = (1.0 + 0.01 * v * math.cos(0.3), 2.0 + 0.01 * v * math.sin(0.3),
            0.3 + 0.01 * v * math.tan(delta) / 0.5)
    np.testing.assert_allclose(bike.step(x, d, e, PYMATH), want, rtol=0, atol=1e-15)


def test_the_namespaces_give_the_same_step():
    bike = Bicycle(h=1e-3, wheelbase=0.3)
    rng = np.random.default_rng(0)
    X = rng.normal(size=(20, 3))
    D = np.column_stack([rng.uniform(-1, 1, 20), rng.uniform(-0.6, 0.6, 20)])
    E = np.column_stack([rng.uniform(-0.5, 0, 20), rng.uniform(0, 0.2, 20)])
    batch = bike.step(X.T, D.T, E.T, NUMPY)
    xs, ds, es = ca.SX.sym("x", 3), ca.SX.sym("d", 2), ca.SX.sym("e", 2)
    fn = ca.Function("f", [xs, ds, es], [bike.step(xs, ds, es, casadi_namespace())])
    for k in range(20):
        one = bike.step(X[k].tolist(), D[k].tolist(), E[k].tolist(), PYMATH)
        np.testing.assert_allclose(batch[k], one, rtol=0, atol=1e-15)
        np.testing.assert_allclose(np.asarray(fn(X[k], D[k], E[k])).ravel(), one, rtol=0,
                                   atol=1e-15)


def test_protocols_and_parameters():
    bike = Bicycle()
    assert isinstance(bike, RobotModel) and isinstance(bike, InputsForPath)
    assert not isinstance(bike, HeldInputMap)      # not affine in e: drmpc composes steps
    assert len(BICYCLE_E) == 3 and all(len(e) == bike.n_road for e in BICYCLE_E)
    for bad in (dict(wheelbase=0.0), dict(h=-1.0), dict(wheelbase=math.nan)):
        with pytest.raises(ConfigurationError):
            Bicycle(**bad)


@pytest.mark.parametrize("e", [(0.0, 0.0), (-0.3, 0.1)])
def test_inputs_for_recover_the_inputs_that_drove_the_states(e):
    """Drive the bicycle with held inputs over periods of 50 steps, then invert: the inputs
    come back to the error of the chord (a period's turn of a few degrees: below 1e-3)."""
    bike = Bicycle(h=1e-3, wheelbase=0.3)
    D = np.array([[0.5, 0.1], [0.6, -0.2], [0.4, 0.3], [0.55, 0.0]])
    x = np.array([0.0, 0.0, 0.2])
    states = [x]
    for d in D:
        for _ in range(50):
            x = bike.step(x, d, e, NUMPY)
        states.append(x)
    got = bike.inputs_for(np.array(states), np.array(e), 0.05)
    np.testing.assert_allclose(got, D, atol=1e-3)
    assert not np.allclose(got, bike.inputs_for(np.array(states), np.zeros(2), 0.05),
                           atol=1e-3) or e == (0.0, 0.0)
