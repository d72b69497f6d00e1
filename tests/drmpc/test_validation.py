"""Bad user input fails early with the package's own exceptions, naming the argument."""

import numpy as np
import pytest

from drmpc import (
    DRMPC,
    Goal,
    HalfSpace,
    MPCConfig,
    NominalMPC,
    NonlinearMPC,
    Obstacle,
    SimpleAmbiguity,
    UnicycleModel,
)
from drmpc.errors import ConfigurationError, DRMPCError, ShapeError

NAN, INF = float("nan"), float("inf")


@pytest.mark.parametrize("kwargs", [
    dict(horizon=0), dict(horizon=True), dict(horizon=2.0), dict(beta=0.0), dict(beta=1.0),
    dict(beta=NAN), dict(beta="0.1"), dict(body_radius=-0.1), dict(body_radius=NAN),
    dict(v_max=0.0), dict(v_max=NAN), dict(v_max=INF), dict(v_min=20.0), dict(v_min=NAN),
    dict(dv_max=0.0), dict(dv_max=NAN), dict(w_track=-1.0), dict(w_heading=NAN),
    dict(w_trust=INF), dict(slack_penalty=0.0), dict(slack_penalty=INF),
    dict(cruise_speed=NAN), dict(radius_growth="cubic"), dict(period_atoms="x"),
    dict(backend="osqp"), dict(seed=-1), dict(seed=1.5), dict(max_iter=0),
    dict(max_iter=2.5), dict(slack_tol=-1e-9), dict(slack_tol=NAN),
])
def test_mpc_config_rejects_invalid_values(kwargs):
    with pytest.raises(ConfigurationError) as err:
        MPCConfig(**kwargs)
    name = next(iter(kwargs))
    assert name in str(err.value)  # the message names the field


@pytest.mark.parametrize("kwargs, exc", [
    (dict(h=NAN), ConfigurationError), (dict(h=0.0), ConfigurationError),
    (dict(r=INF), ConfigurationError), (dict(R=-0.4), ConfigurationError),
    (dict(steps_per_period=0), ConfigurationError), (dict(steps_per_period=2.0),
                                                      ConfigurationError),
    (dict(e_list=((NAN, 0.0),)), ShapeError), (dict(e_list=((0, 0, 0),)), ShapeError),
    (dict(e_list=5), ShapeError), (dict(e_list=(("a", 0),)), ShapeError),
])
def test_unicycle_model_rejects_invalid_parameters(kwargs, exc):
    with pytest.raises(exc):
        UnicycleModel(**kwargs)


@pytest.mark.parametrize("center, radius, exc", [
    ((0.0, 0.0), 0.0, ConfigurationError), ((0.0, 0.0), INF, ConfigurationError),
    ((0.0, 0.0), NAN, ConfigurationError), ((0.0, 0.0), "big", ConfigurationError),
    ((0.0, 0.0, 1.0), 1.0, ShapeError), ((NAN, 0.0), 1.0, ShapeError),
    ("ab", 1.0, ShapeError),
])
def test_obstacle_rejects_invalid_geometry(center, radius, exc):
    with pytest.raises(exc):
        Obstacle(center=center, radius=radius)


@pytest.mark.parametrize("normal, offset, exc", [
    ((0.0, 0.0), 1.0, ConfigurationError), ((0.0, 1.0), NAN, ConfigurationError),
    ((0.0, 1.0), INF, ConfigurationError), ((0.0, 1.0), "x", ConfigurationError),
    ((1.0, INF), 1.0, ShapeError), (None, 1.0, ShapeError),
    ((1.0, 0.0, 0.0), 1.0, ShapeError),
])
def test_half_space_rejects_invalid_edges(normal, offset, exc):
    with pytest.raises(exc):
        HalfSpace(normal=normal, offset=offset)


def test_simple_ambiguity_checks_shapes_but_accepts_non_finite_values():
    with pytest.raises(ShapeError):
        SimpleAmbiguity(residuals=np.zeros((0, 3)), radius=0.1)
    with pytest.raises(ShapeError):
        SimpleAmbiguity(residuals=np.zeros((4, 3, 2)), radius=0.1)
    with pytest.raises(ConfigurationError):
        SimpleAmbiguity(residuals=np.zeros((4, 3)), radius=-0.1)
    # a faulty source is representable: the controllers answer it with their fallback
    amb = SimpleAmbiguity(residuals=np.full((4, 3), np.nan), radius=NAN)
    assert np.isnan(amb.radius) and amb.residuals.shape == (4, 3)


X0, ALPHA, GOAL, D0 = np.zeros(3), np.array([0.6, 0.4, 0.0]), np.array([3.0, 0.0]), np.ones(2)


@pytest.mark.parametrize("cls", [NominalMPC, DRMPC, NonlinearMPC])
@pytest.mark.parametrize("arg, value", [
    ("x0", np.zeros(2)), ("x0", [0.0, NAN, 0.0]), ("x0", "abc"), ("alpha", np.ones(2)),
    ("alpha", [INF, 0.0, 0.0]), ("reference", np.zeros((3, 3))), ("reference", [NAN, 0.0]),
    ("reference", "goal"), ("d_prev", [NAN, 1.0]), ("d_prev", np.zeros(3)),
])
def test_solve_rejects_malformed_arguments_with_dimension_error(model, small_cfg, cls, arg,
                                                                 value):
    ctrl = cls(model, small_cfg)
    args = dict(x0=X0, alpha=ALPHA, ambiguity=None, reference=GOAL, d_prev=D0)
    args[arg] = value
    with pytest.raises(ShapeError):
        ctrl.solve(**args)


def test_solve_rejects_a_path_with_a_non_finite_point(model, small_cfg):
    path = np.zeros((small_cfg.horizon + 1, 2))
    path[3, 0] = np.nan
    with pytest.raises(ShapeError):
        DRMPC(model, small_cfg).solve(X0, ALPHA, None, path, D0)


def test_solve_rejects_an_object_that_is_not_an_ambiguity_set(model, small_cfg):
    with pytest.raises(ShapeError):
        DRMPC(model, small_cfg, [Obstacle((1.0, 0.5), 0.2)]).solve(X0, ALPHA, object(), GOAL,
                                                                    D0)


@pytest.mark.parametrize("radius", ["big", None, True, np.zeros(2)])
def test_solve_with_a_non_numeric_radius_raises_a_configuration_error_naming_it(model,
                                                                              small_cfg, radius):
    # issue 9: DRMPC.solve(radius="big") raised a bare ValueError from float()
    class Amb:
        residuals = np.zeros((5, 3))

    Amb.radius = radius
    ctrl = DRMPC(model, small_cfg, [Obstacle((1.0, 0.5), 0.2)])
    with pytest.raises(ConfigurationError, match="ambiguity.radius"):
        ctrl.solve(X0, ALPHA, Amb(), GOAL, D0)
    # also when the weights would give a non-finite roll-out (checked before the fallback)
    with pytest.raises(ConfigurationError, match="ambiguity.radius"):
        ctrl.solve(X0, np.array([1e300, 0.0, 0.0]), Amb(), GOAL, D0)


def test_solve_rejects_a_warm_start_of_the_wrong_shape(model, small_cfg):
    from drmpc import WarmStart

    ctrl = NonlinearMPC(model, small_cfg)
    with pytest.raises(ShapeError, match="warm_start.inputs"):
        ctrl.solve(X0, ALPHA, None, GOAL, D0, warm_start=WarmStart(inputs=np.zeros((3, 2))))
    with pytest.raises(ConfigurationError):
        ctrl.solve(X0, ALPHA, None, GOAL, D0, warm_start=np.zeros((3, 2)))
    with pytest.raises(ConfigurationError):
        WarmStart()


def test_argument_errors_are_the_projects_single_classes():
    import drmpc
    import learning.errors
    import robots.errors

    assert ConfigurationError is robots.errors.ConfigurationError
    assert ConfigurationError is learning.errors.ConfigurationError
    assert ShapeError is robots.errors.ShapeError is learning.errors.ShapeError
    assert not hasattr(drmpc.errors, "DimensionError")  # one class for one thing
    for exc in (ConfigurationError, ShapeError):
        assert issubclass(exc, ValueError) and not issubclass(exc, DRMPCError)
    with pytest.raises(robots.errors.ShapeError):
        Goal(position=(1.0, 2.0, 3.0))


@pytest.mark.parametrize("speed", [0.0, -1.0, NAN, INF, "fast"])
def test_goal_rejects_a_non_positive_or_non_finite_speed(speed):
    with pytest.raises(ConfigurationError):
        Goal(position=(1.0, 2.0), speed=speed)
