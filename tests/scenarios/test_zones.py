import numpy as np
import pytest

from scenarios.errors import ScenarioError
from scenarios.zones import Zone, ZoneMap, paper_zone_map


def test_rectangle_contains_interior_and_boundary_but_not_outside():
    z = Zone.rectangle("r", (1.0, 0.0), 0.0, 2.0, -1.0, 1.0)
    assert z.contains((1.0, 0.0)) and z.contains((0.0, 0.0)) and z.contains((2.0, 1.0))
    assert not z.contains((2.01, 0.0)) and not z.contains((1.0, -1.5))


def test_non_convex_polygon_contains():
    # an L shape: the notch (1.5, 1.5) is outside
    L = Zone("L", (0.0, 0.0), np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]]))
    assert L.contains((0.5, 1.5)) and L.contains((1.5, 0.5))
    assert not L.contains((1.5, 1.5))


def test_first_zone_wins_and_default_applies_outside():
    a = Zone.rectangle("a", (1.0, 2.0), 0, 2, 0, 2)
    b = Zone.rectangle("b", (3.0, 4.0), 1, 3, 0, 2)
    zm = ZoneMap((a, b), default_e=(9.0, 9.0))
    np.testing.assert_array_equal(zm.e_at((1.5, 1.0)), [1.0, 2.0])
    np.testing.assert_array_equal(zm.e_at((2.5, 1.0)), [3.0, 4.0])
    np.testing.assert_array_equal(zm.e_at((5.0, 1.0)), [9.0, 9.0])
    assert zm.zone_at((5.0, 1.0)) is None


def test_paper_zone_map_lays_slippery_sandy_smooth_along_x():
    zm = paper_zone_map()
    assert [z.name for z in zm.zones] == ["slippery", "sandy", "smooth"]
    assert zm.zone_at((0.0, 0.0)).name == "slippery"
    np.testing.assert_array_equal(zm.e_at((0.0, 0.0)), [4.0, 0.0])
    np.testing.assert_array_equal(zm.e_at((7.0, 0.1)), [-6.0, 0.0])
    np.testing.assert_array_equal(zm.e_at((12.0, -0.1)), [0.0, 0.0])


def test_invalid_zones_raise():
    with pytest.raises(ScenarioError):
        Zone("bad", (0.0, 0.0), np.zeros((2, 2)))
    with pytest.raises(ScenarioError):
        Zone.rectangle("bad", (0.0, 0.0), 1.0, 0.0, 0.0, 1.0)
