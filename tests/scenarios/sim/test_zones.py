import numpy as np
import pytest

from scenarios.errors import ScenarioError
from scenarios.sim.zones import Zone, ZoneMap, paper_zone_map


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


# ------------------------------------------------------------------ the boundary convention
def _grid_with_boundaries(lo, hi, n=9):
    """A grid over [lo, hi]^2 whose lines run through vertices and edges (exact floats)."""
    g = np.linspace(lo, hi, n)
    return np.array([(a, b) for a in g for b in g])


def test_rectangle_boundary_points_belong_to_the_zone_and_their_neighbours_outside_do_not():
    z = Zone.rectangle("r", (1.0, 0.0), 0.0, 2.0, -1.0, 1.0)
    zm = ZoneMap((z,))
    boundary = [(0.0, -1.0), (2.0, 1.0), (0.0, 0.3), (2.0, -0.7), (1.1, 1.0), (0.4, -1.0)]
    outside = [(np.nextafter(0.0, -1), 0.3), (np.nextafter(2.0, 3), 0.0),
               (1.1, np.nextafter(1.0, 2)), (0.4, np.nextafter(-1.0, -2))]
    assert all(z.contains(p) for p in boundary)
    assert not any(z.contains(p) for p in outside)
    np.testing.assert_array_equal(zm.index_at(np.array(boundary)), 0)
    np.testing.assert_array_equal(zm.index_at(np.array(outside)), -1)


def test_slanted_and_reflex_edges_follow_the_same_convention():
    tri = Zone("tri", (0.0, 0.0), np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]]))
    # (2, 2) is exactly on the hypotenuse: (b - a) x (p - a) = (-4)(2) - (4)(-2) = 0
    assert tri.contains((2.0, 2.0)) and tri.contains((1.0, 3.0)) and tri.contains((4.0, 0.0))
    assert not tri.contains((2.0, np.nextafter(2.0, 3.0)))
    assert tri.contains((1.0, 1.0)) and not tri.contains((3.0, 3.0))
    L = Zone("L", (0.0, 0.0), np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]]))
    # the two edges of the notch, and its reflex vertex, are boundary
    assert L.contains((1.5, 1.0)) and L.contains((1.0, 1.5)) and L.contains((1.0, 1.0))
    assert not L.contains((1.5, np.nextafter(1.0, 2.0)))


def test_scalar_and_vectorized_lookups_agree_everywhere_including_boundaries():
    """contains (the plant's lookup) and index_at (the figures') give the same zone."""
    L = Zone("L", (1.0, 0.0), np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]]))
    box = Zone.rectangle("box", (2.0, 0.0), 1.0, 3.0, 0.5, 1.5)   # overlaps L; L listed first
    # the same rectangle with a collinear extra vertex: not a box, so the polygon test runs
    five = Zone("five", (2.0, 0.0), np.array([[1, 0.5], [2, 0.5], [3, 0.5], [3, 1.5],
                                              [1, 1.5]]))
    P = _grid_with_boundaries(-0.5, 3.5, 17)
    for zm in (ZoneMap((L, box)), ZoneMap((L, five))):
        scalar = [next((i for i, z in enumerate(zm.zones) if z.contains(p)), -1) for p in P]
        np.testing.assert_array_equal(zm.index_at(P), scalar)
    np.testing.assert_array_equal([box.contains(p) for p in P], five.contains_points(P))
    np.testing.assert_array_equal([box.contains(p) for p in P], box.contains_points(P))


def test_interior_and_exterior_points_agree_with_matplotlib():
    """An independent implementation, on random points away from the boundary."""
    from matplotlib.path import Path

    rng = np.random.default_rng(5)
    poly = np.array([[0, 0], [3, 0.5], [2.2, 1.4], [3.1, 3], [0.4, 2.2], [1.1, 1.2]])
    P = rng.uniform(-0.5, 3.5, (4000, 2))
    mine = Zone("star", (0.0, 0.0), poly).contains_points(P)
    ref = Path(poly).contains_points(P)
    # points within 1e-9 m of an edge are left out: matplotlib leaves the boundary undefined
    a, b = poly, np.roll(poly, -1, axis=0)
    u = np.clip(np.einsum("kvi,vi->kv", P[:, None] - a, b - a) / np.sum((b - a) ** 2, 1), 0, 1)
    dist = np.linalg.norm(P[:, None] - (a + u[..., None] * (b - a)), axis=2).min(axis=1)
    far = dist > 1e-9
    assert far.sum() > 3990 and 0.2 < mine.mean() < 0.8
    np.testing.assert_array_equal(mine[far], ref[far])


def test_zone_index_of_a_scenario_is_the_plants_lookup():
    from scenarios.loop.build import build_zone_map, zone_index
    from scenarios.schema.config import load_scenario

    sc = load_scenario("three_zones")
    zm = build_zone_map(sc)
    edges = [z.vertices() for z in sc.zones]
    P = np.concatenate([np.concatenate(edges), [[2.9, 0.0], [6.3, 0.1], [9.0, -2.0]],
                        np.random.default_rng(0).uniform([0, -2], [12, 2], (200, 2))])
    expected = [next((i for i, z in enumerate(zm.zones) if z.contains(p)), -1) for p in P]
    np.testing.assert_array_equal(zone_index(sc, P), expected)
    assert zone_index(sc, np.array([[6.3, 0.0]]))[0] == 0   # shared edge: first zone wins


def test_e_at_many_is_e_at_row_by_row_with_the_default_outside():
    a = Zone.rectangle("a", (1.0, 2.0), 0, 2, 0, 2)
    b = Zone("b", (3.0, 4.0), np.array([[1.0, 0.0], [3.0, 0.0], [3.0, 2.0]]))
    zm = ZoneMap((a, b), default_e=(9.0, 8.0))
    P = _grid_with_boundaries(-0.5, 3.5, 9)
    np.testing.assert_array_equal(zm.e_at_many(P), [zm.e_at(p) for p in P])
    assert {tuple(e) for e in zm.e_at_many(P)} == {(1.0, 2.0), (3.0, 4.0), (9.0, 8.0)}
