"""robots.Unicycle: the paper's eq. "unicycle", its namespaces and its exact held-input map."""

import math

import casadi as ca
import numpy as np
import pytest

from robots import (
    NUMPY,
    PYMATH,
    ConfigurationError,
    HeldInputMap,
    RobotModel,
    Unicycle,
    casadi_namespace,
)

CA = casadi_namespace()


def _casadi_fn(robot, kind, steps=50):
    x, d, e = ca.SX.sym("x", 3), ca.SX.sym("d", 2), ca.SX.sym("e", 2)
    if kind == "step":
        out = robot.step(x, d, e, CA)
    else:
        out = robot.held_input_map(x, d, e, steps, CA)
    return ca.Function(kind, [x, d, e], [out, ca.jacobian(out, ca.vertcat(x, d))])


def _composed(robot, x, d, e, steps):
    for _ in range(steps):
        x = robot.step(x, d, e, PYMATH)
    return x


def test_one_step_by_hand_along_both_axes():
    # r = 0.15, R = 0.4 (distance between the wheels), h = 1e-3; d = (9, 11), e = (4, 0):
    # u1 = 0.15 / 2 * (9 + 11 + 4) = 1.8 m/s, u2 = 0.15 / 0.8 * (9 - 11 + 0) = -0.375 rad/s
    u = Unicycle(h=1e-3, r=0.15, R=0.4)
    d, e = (9.0, 11.0), (4.0, 0.0)
    assert u.step((0.3, -0.2, 0.0), d, e, PYMATH).tolist() == pytest.approx(
        [0.3 + 1.8e-3, -0.2, 0.000375], abs=1e-16)
    assert u.step((0.3, -0.2, math.pi / 2), d, e, PYMATH).tolist() == pytest.approx(
        [0.3, -0.2 + 1.8e-3, math.pi / 2 + 0.000375], abs=1e-16)
    # R enters as in the paper's u2 = r/(2R)(v_l - v_r + e2), R = 0.4 m the distance between
    # the wheels: wheel speeds (1, -1) give u2 = 0.15 / 0.8 * 2 = 0.375 rad/s, x3+ = -h u2
    assert u.step((0.0, 0.0, 0.0), (1.0, -1.0), (0.0, 0.0), PYMATH).tolist() == pytest.approx(
        [0.0, 0.0, -3.75e-4], abs=1e-18)


def test_the_three_namespaces_compute_the_same_step():
    u = Unicycle()
    rng = np.random.default_rng(0)
    f = _casadi_fn(u, "step")
    X, D, E = rng.normal(size=(6, 3)), 10 * rng.normal(size=(6, 2)), rng.normal(size=(6, 2))
    batch = u.step(X.T, D.T, E.T, NUMPY)  # components along the first axis, batch last
    for k in range(6):
        ref = u.step(X[k], D[k], E[k], PYMATH)
        assert np.allclose(u.step(X[k], D[k], E[k], NUMPY), ref, rtol=0, atol=1e-15)
        assert np.allclose(np.asarray(f(X[k], D[k], E[k])[0]).ravel(), ref, rtol=0, atol=1e-15)
        assert np.allclose(batch[k], ref, rtol=0, atol=1e-15)


@pytest.mark.parametrize("d, e", [
    ((9.0, 11.0), (4.0, 0.0)),          # turning
    ((10.0, 10.0), (3.0, 0.0)),         # u2 = 0 exactly: straight
    ((10.0, 10.0 + 1e-9), (0.0, 0.0)),  # u2 ~ 1e-10 rad/s
    ((10.0, 10.0), (0.0, 1e-7)),        # u2 ~ 2e-8 rad/s through e2
    ((-20.0, 20.0), (-6.0, 10.0)),      # spinning fast backwards
    ((0.0, 0.0), (0.0, 0.0)),           # standing
])
@pytest.mark.parametrize("steps", [1, 2, 50, 200])
def test_held_input_map_equals_the_composed_steps(d, e, steps):
    u = Unicycle()
    x = np.array([1.3, -2.1, 0.7])
    ref = _composed(u, x, d, e, steps)
    for ns in (PYMATH, NUMPY):
        assert np.allclose(u.held_input_map(x, d, e, steps, ns), ref, rtol=0, atol=1e-12)
    f = _casadi_fn(u, "held", steps)
    val, jac = f(x, d, e)
    assert np.allclose(np.asarray(val).ravel(), ref, rtol=0, atol=1e-12)
    # the Jacobian too (it linearizes the MPC): against the composed map's own Jacobian
    xs, ds, es = ca.SX.sym("x", 3), ca.SX.sym("d", 2), ca.SX.sym("e", 2)
    comp = xs
    for _ in range(steps):
        comp = u.step(comp, ds, es, CA)
    jac_ref = ca.Function("J", [xs, ds, es], [ca.jacobian(comp, ca.vertcat(xs, ds))])(x, d, e)
    assert np.allclose(np.asarray(jac), np.asarray(jac_ref), rtol=0, atol=1e-12)


def test_step_is_affine_in_the_road_parameter():
    # the property that lets drmpc use the closed form for mixtures with sum(alpha) = 1
    u = Unicycle()
    rng = np.random.default_rng(3)
    E = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]])
    for _ in range(10):
        x, d = rng.normal(size=3), 10 * rng.normal(size=2)
        alpha = rng.normal(size=3)
        alpha /= alpha.sum()
        mix = sum(a * u.step(x, d, ei, PYMATH) for a, ei in zip(alpha, E, strict=True))
        assert np.allclose(mix, u.step(x, d, alpha @ E, PYMATH), rtol=0, atol=1e-12)


def test_unicycle_satisfies_the_protocols_and_validates_its_parameters():
    u = Unicycle()
    assert isinstance(u, RobotModel) and isinstance(u, HeldInputMap)
    assert (u.n, u.n_input, u.n_road) == (3, 2, 2)
    assert u.position_components == (0, 1) and u.heading_component == 2
    for kwargs in (dict(h=0.0), dict(r=-1.0), dict(R=float("nan")), dict(h="1e-3")):
        with pytest.raises(ConfigurationError):
            Unicycle(**kwargs)
    with pytest.raises(ConfigurationError):
        u.held_input_map(np.zeros(3), np.zeros(2), np.zeros(2), 0)
