import numpy as np
import pytest

from drmpc.ambiguity import AmbiguityLike, SimpleAmbiguity, read_ambiguity
from drmpc.errors import ConfigurationError, ShapeError


def test_simple_ambiguity_satisfies_the_protocol_and_is_read_as_given():
    res = np.arange(15.0).reshape(5, 3)
    amb = SimpleAmbiguity(residuals=res, radius=0.1)
    assert isinstance(amb, AmbiguityLike)
    rho, radius = read_ambiguity(amb, 3)
    assert np.array_equal(rho, res) and radius == 0.1  # no centre is subtracted


def test_a_learner_like_object_is_read_through_residuals_and_radius_only():
    class LearnerSet:  # what learning.AmbiguitySet offers, centre and atoms included
        center = np.full(3, 7.0)
        atoms = np.full((4, 3), 9.0)
        residuals = np.full((4, 3), 2.0)
        radius = 0.5

    rho, radius = read_ambiguity(LearnerSet(), 3)
    assert np.array_equal(rho, np.full((4, 3), 2.0)) and radius == 0.5


@pytest.mark.parametrize("radius", ["big", None, True, [0.1], np.array([0.1, 0.2])])
def test_a_non_numeric_radius_raises_a_configuration_error_naming_the_field(radius):
    class Amb:
        residuals = np.zeros((3, 3))

    Amb.radius = radius
    with pytest.raises(ConfigurationError, match="ambiguity.radius"):
        read_ambiguity(Amb(), 3)
    with pytest.raises(ConfigurationError, match="SimpleAmbiguity.radius"):
        SimpleAmbiguity(np.zeros((3, 3)), radius)


@pytest.mark.parametrize("residuals", [np.zeros((5, 2)), np.zeros((0, 3)), "abc",
                                       [[1, "x", 2]], np.zeros((2, 3, 1))])
def test_malformed_residuals_raise_a_shape_error_naming_the_field(residuals):
    class Amb:
        radius = 0.1

    Amb.residuals = residuals
    with pytest.raises(ShapeError, match="ambiguity.residuals"):
        read_ambiguity(Amb(), 3)


def test_an_object_without_the_protocol_attributes_is_refused():
    with pytest.raises(ShapeError, match="residuals"):
        read_ambiguity(object(), 3)
