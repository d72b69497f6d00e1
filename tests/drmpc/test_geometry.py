import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drmpc import HalfSpace, Obstacle
from drmpc.errors import ConfigurationError
from drmpc.geometry import edge_constraints, linearize_obstacles

coord = st.floats(-5, 5, allow_nan=False)


@settings(max_examples=100, deadline=None)
@given(coord, coord, coord, coord, st.floats(0.05, 2.0), st.floats(0.0, 0.5),
       st.floats(0, 2 * np.pi))
def test_tangent_half_space_excludes_the_inflated_disk(qx, qy, cx, cy, radius, body, ang):
    obs = Obstacle(center=(cx, cy), radius=radius)
    normals, offsets = linearize_obstacles(np.array([[qx, qy]]), (obs,), body)
    a, b = normals[0, 0], offsets[0, 0]
    assert np.linalg.norm(a) == pytest.approx(1.0)
    rho = radius + body
    # every point of the inflated disk violates (or touches) the half-space
    p = np.array([cx, cy]) + rho * np.array([np.cos(ang), np.sin(ang)])
    assert a @ p >= b - 1e-9
    # the disk's centre is strictly outside the half-space
    assert a @ np.array([cx, cy]) > b


def test_tangent_point_is_the_disk_point_nearest_the_linearization_point():
    obs = Obstacle(center=(2.0, 0.0), radius=0.3)
    normals, offsets = linearize_obstacles(np.array([[0.0, 0.0]]), (obs,), 0.2)
    assert np.allclose(normals[0, 0], [1.0, 0.0])
    assert offsets[0, 0] == pytest.approx(1.5)  # tangent at x = 2 - 0.5


def test_half_space_normal_is_normalized_with_its_offset():
    e = HalfSpace(normal=(0.0, 2.0), offset=3.0)
    assert e.normal == (0.0, 1.0) and e.offset == pytest.approx(1.5)
    assert e.contains(np.array([[0.0, 1.4], [0.0, 1.6]])).tolist() == [True, False]


def test_edges_subtract_the_body_radius():
    normals, offsets = edge_constraints((HalfSpace((0, 1), 1.0),), 0.2, 4)
    assert normals.shape == (4, 1, 2) and np.allclose(offsets, 0.8)


def test_obstacle_rejects_non_positive_radius():
    with pytest.raises(ConfigurationError):
        Obstacle(center=(0, 0), radius=0.0)
