import numpy as np
import pytest

from drmpc.ambiguity import AmbiguityLike, SimpleAmbiguity, residuals
from drmpc.errors import DimensionError


def test_simple_ambiguity_satisfies_the_protocol_and_residuals_check_shapes():
    amb = SimpleAmbiguity(atoms=np.ones((5, 3)), center=np.zeros(3), radius=0.1)
    assert isinstance(amb, AmbiguityLike)
    assert np.allclose(residuals(amb), 1.0)
    with pytest.raises(DimensionError):
        residuals(SimpleAmbiguity(atoms=np.ones((5, 2)), center=np.zeros(3), radius=0.1))
