"""The reference planner: clearance, optimality, failures, finish lines, zones, homotopy
half-spaces, replanning criteria and the time-parametrized reference."""

import math

import cvxpy as cp
import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import ndimage

from drmpc.geometry import Obstacle, linearize_obstacles
from drmpc.planning import (
    Circles,
    FinishLine,
    Plan,
    Planner,
    PlanningMap,
    PlanStatus,
    ReplanCriteria,
    check_replan,
    obstacle_sides,
    path_progress,
    plan_path,
    plan_reference,
    project_onto_path,
    reference_states,
    side_halfspaces,
)
from drmpc.reference import reference_positions
from robots.errors import ConfigurationError, ShapeError

ROAD = [((0.0, 1.0), 2.0), ((0.0, -1.0), 2.0)]
SETTINGS = settings(max_examples=30, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


def around_disk(a, R):
    """Shortest path length from (-a, 0) to (a, 0) around a disk of radius R at the origin."""
    return 2.0 * math.sqrt(a * a - R * R) + R * (math.pi - 2.0 * math.acos(R / a))


def min_clearance(path, centers):
    """Smallest distance (m) from the polyline to each centre: shapely, segment by segment."""
    segs = [shapely.LineString(path[i:i + 2]) for i in range(len(path) - 1)
            if np.any(path[i] != path[i + 1])]
    return np.array([min(s.distance(shapely.Point(c)) for s in segs) for c in centers])


def assert_clearance(plan, world, tol=1e-9):
    """Every segment keeps the inflated radius from each centre and the edge margin."""
    path = plan.path
    first = 1 if plan.escape_start else 0
    last = len(path) - (1 if plan.escape_goal else 0)
    core = path[first:last]
    if len(core) >= 2 and world.n_obstacles:
        assert np.all(min_clearance(core, world.centers) >= world.inflated_radii - tol)
    if world.edge_normals.size:
        assert np.all(core @ world.edge_normals.T <= world.edge_limits + tol)
    if world.n_obstacles and len(path) >= 2:  # escape segments still keep the body radius
        assert np.all(min_clearance(path, world.centers) >= world.radii + world.body_radius
                      - tol)


# ---------------------------------------------------------------------- optimality
@given(a=st.floats(1.5, 6.0), r=st.floats(0.1, 1.0))
@SETTINGS
def test_path_around_one_disk_matches_the_closed_form(a, r):
    world = PlanningMap(obstacles=[((0.0, 0.0), r)], body_radius=0.2, clearance=0.1)
    rho = r + 0.3
    plan = Planner(world).plan([-a, 0.0], [a, 0.0])
    assert plan.ok
    lo = around_disk(a, rho)
    hi = around_disk(a, rho / math.cos(math.pi / world.segments))
    assert lo - 1e-9 <= plan.length <= hi + 1e-9
    assert plan.length == pytest.approx(plan.cost)
    assert abs(plan.sides[0]) == 1
    assert_clearance(plan, world)


def test_finish_line_through_a_disk_centre_matches_the_closed_form():
    # from (-a, 0) to the line x = 0 through the centre: tangent, then the arc to the top
    a, rho = 3.0, 0.8
    world = PlanningMap(obstacles=[((0.0, 0.0), 0.5)], body_radius=0.2, clearance=0.1)
    plan = Planner(world).plan([-a, 0.0], FinishLine(0.0))
    exact = math.sqrt(a * a - rho * rho) + rho * (math.pi / 2 - math.acos(rho / a))
    big = rho / math.cos(math.pi / world.segments)
    upper = math.sqrt(a * a - big * big) + big * (math.pi / 2 - math.acos(big / a))
    assert plan.ok and plan.finish_line
    assert plan.path[-1, 0] == pytest.approx(0.0, abs=1e-12)
    assert exact - 1e-9 <= plan.length <= upper + 1e-9
    assert_clearance(plan, world)


def test_straight_line_when_nothing_is_in_the_way():
    world = PlanningMap(obstacles=[((5.0, 1.5), 0.2)], edges=ROAD, body_radius=0.2)
    plan = Planner(world).plan([0.0, 0.0], [10.0, 0.0])
    np.testing.assert_allclose(plan.path, [[0.0, 0.0], [10.0, 0.0]])
    assert plan.sides.tolist() == [1]


def test_plan_accepts_a_state_and_drmpc_obstacles():
    world = PlanningMap(obstacles=[Obstacle((3.0, 0.0), 0.5)], body_radius=0.2)
    plan = Planner(world).plan(np.array([0.0, 0.0, 0.3]), [6.0, 0.0])
    assert plan.ok
    np.testing.assert_allclose(plan.start, [0.0, 0.0])


# ---------------------------------------------------------------------- clearance, random maps
@st.composite
def random_maps(draw):
    dense = draw(st.booleans())          # dense maps often have no path
    k = draw(st.integers(4, 12) if dense else st.integers(1, 6))
    obstacles = [((draw(st.floats(1.0, 9.0)), draw(st.floats(-1.8, 1.8))),
                  draw(st.floats(0.2, 0.8) if dense else st.floats(0.1, 0.6)))
                 for _ in range(k)]
    edges = ROAD if dense or draw(st.booleans()) else []
    world = PlanningMap(obstacles=obstacles, edges=edges, body_radius=0.2,
                        clearance=draw(st.floats(0.0, 0.2)),
                        segments=draw(st.sampled_from([8, 16, 32])))
    start = np.array([draw(st.floats(-0.5, 0.5)), draw(st.floats(-1.0, 1.0))])
    goal = (FinishLine(draw(st.floats(8.0, 11.0))) if draw(st.booleans())
            else np.array([draw(st.floats(9.5, 11.0)), draw(st.floats(-1.0, 1.0))]))
    return world, start, goal


def grid_connected(world, start, goal, radius_scale, h=0.02):
    """Independent check: are start and goal connected on a grid in the free space around
    disks of radius ``inflated * radius_scale`` (cells free with a margin h, 8-neighbours)?"""
    xs = np.arange(-1.5, 12.5, h)
    ys = np.arange(-3.5, 3.5, h)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    free = np.ones(X.shape, dtype=bool)
    for c, rho in zip(world.centers, world.inflated_radii * radius_scale, strict=True):
        free &= np.hypot(X - c[0], Y - c[1]) >= rho + h
    for n, lim in zip(world.edge_normals, world.edge_limits, strict=True):
        free &= n[0] * X + n[1] * Y <= lim - h
    labels, _ = ndimage.label(free, structure=np.ones((3, 3)))

    def cell(p):
        return int(round((p[0] - xs[0]) / h)), int(round((p[1] - ys[0]) / h))

    s = labels[cell(start)]
    if s == 0:
        return False
    if isinstance(goal, FinishLine):
        return bool(np.any(labels[X >= goal.x + h] == s))
    return labels[cell(goal)] == s


@given(random_maps())
@SETTINGS
def test_random_maps_keep_clearance_and_find_every_path_a_grid_finds(case):
    world, start, goal = case
    plan = Planner(world).plan(start, goal)
    if plan.ok:
        assert_clearance(plan, world)
        np.testing.assert_allclose(plan.path[0], start)
        if isinstance(goal, FinishLine):
            assert plan.path[-1, 0] >= goal.x - 1e-9
            assert np.all(plan.path[:-1, 0] < goal.x + 1e-9)
        else:
            np.testing.assert_allclose(plan.path[-1], goal)
        assert plan.cpu_time > 0.0 and plan.wall_time > 0.0
    elif plan.status is PlanStatus.NO_PATH:
        # no path around the polygons => no path around the disks that contain them
        big = 1.0 / math.cos(math.pi / world.segments)
        assert not grid_connected(world, start, goal, big)
    if plan.status is not PlanStatus.START_IN_COLLISION and not plan.ok:
        assert plan.path.shape == (0, 2) and plan.length == math.inf
    # completeness, the other way round: a grid path around the polygons' disks exists
    big = 1.0 / math.cos(math.pi / world.segments)
    if grid_connected(world, start, goal, big) and not plan.escape_start:
        assert plan.ok


# ---------------------------------------------------------------------- failures
def test_blocked_road_returns_no_path():
    wall = [((5.0, y), 0.45) for y in np.arange(-2.0, 2.01, 0.8)]
    world = PlanningMap(obstacles=wall, edges=ROAD, body_radius=0.2)
    plan = Planner(world).plan([0.0, 0.0], [10.0, 0.0])
    assert plan.status is PlanStatus.NO_PATH and not plan.ok
    assert plan.path.shape == (0, 2)
    line = Planner(world).plan([0.0, 0.0], FinishLine(9.0))
    assert line.status is PlanStatus.NO_PATH


def test_gap_narrower_than_robot_plus_clearance_is_closed_and_wider_is_open():
    # disks of radius 0.5 at y = +-(0.5 + g/2): gap g; the centre needs 2 (0.2 + 0.1) = 0.6
    def plan_gap(g):
        obstacles = [((5.0, 0.5 + g / 2), 0.5), ((5.0, -0.5 - g / 2), 0.5)]
        edges = [((0.0, 1.0), 1.0 + g / 2), ((0.0, -1.0), 1.0 + g / 2)]
        world = PlanningMap(obstacles=obstacles, edges=edges, body_radius=0.2, clearance=0.1)
        return world, Planner(world).plan([0.0, 0.0], [10.0, 0.0])

    world, plan = plan_gap(0.62)
    assert plan.ok
    assert_clearance(plan, world)
    assert plan.length == pytest.approx(10.0)
    assert plan_gap(0.58)[1].status is PlanStatus.NO_PATH


def test_start_and_goal_in_collision_are_reported():
    world = PlanningMap(obstacles=[((3.0, 0.0), 0.5)], edges=ROAD, body_radius=0.2)
    planner = Planner(world)
    assert planner.plan([3.2, 0.0], [8.0, 0.0]).status is PlanStatus.START_IN_COLLISION
    assert planner.plan([0.0, 1.9], [8.0, 0.0]).status is PlanStatus.START_IN_COLLISION
    assert planner.plan([0.0, 0.0], [3.0, 0.6]).status is PlanStatus.GOAL_IN_COLLISION


def test_start_inside_the_clearance_escapes_first():
    world = PlanningMap(obstacles=[((3.0, 0.0), 0.5)], edges=ROAD, body_radius=0.2,
                        clearance=0.2)
    plan = Planner(world).plan([2.25, 0.0], [8.0, 0.0])   # 0.75 from the centre, 0.9 needed
    assert plan.ok and plan.escape_start and not plan.escape_goal
    esc = plan.path[1]
    assert np.linalg.norm(esc - [3.0, 0.0]) >= 0.9 - 1e-9
    assert_clearance(plan, world)
    near_edge = Planner(world).plan([0.0, 1.65], [8.0, 1.0])  # 0.35 from the edge, 0.4 needed
    assert near_edge.ok and near_edge.escape_start
    assert near_edge.path[1, 1] <= 1.6 + 1e-9


def test_goal_inside_the_clearance_is_reached_by_a_last_escape_segment():
    world = PlanningMap(obstacles=[((5.0, 0.0), 0.5)], body_radius=0.2, clearance=0.2)
    plan = Planner(world).plan([0.0, 0.0], [5.0, 0.8])
    assert plan.ok and plan.escape_goal
    np.testing.assert_allclose(plan.path[-1], [5.0, 0.8])
    assert_clearance(plan, world)


def test_start_past_the_finish_line_is_already_there():
    world = PlanningMap(obstacles=[((3.0, 0.0), 0.5)], body_radius=0.2)
    plan = Planner(world).plan([4.0, 0.0], FinishLine(3.5))
    assert plan.ok and plan.length == 0.0 and plan.path.shape == (2, 2)


def test_bad_arguments_name_themselves():
    with pytest.raises(ConfigurationError, match="radius"):
        PlanningMap(obstacles=[((0.0, 0.0), -1.0)])
    with pytest.raises(ShapeError, match=r"obstacles\[0\].center"):
        PlanningMap(obstacles=[((0.0, np.nan), 1.0)])
    with pytest.raises(ConfigurationError, match="normal"):
        PlanningMap(edges=[((0.0, 0.0), 1.0)])
    with pytest.raises(ConfigurationError, match=r"zones\[0\].cost"):
        PlanningMap(zones=[([[0, 0], [1, 0], [1, 1]], 0.0)])
    with pytest.raises(ShapeError, match=r"zones\[0\].polygon"):
        PlanningMap(zones=[([[0, 0], [1, 0]], 2.0)])
    with pytest.raises(ConfigurationError, match="simple polygon"):
        Planner(PlanningMap(zones=[([[0, 0], [1, 1], [1, 0], [0, 1]], 2.0)]))
    with pytest.raises(ConfigurationError, match="clearance"):
        PlanningMap(clearance=-0.1)
    planner = Planner(PlanningMap())
    with pytest.raises(ShapeError, match="start"):
        planner.plan([0.0], [1.0, 0.0])
    with pytest.raises(ShapeError, match="goal"):
        planner.plan([0.0, 0.0], [1.0, np.inf])
    with pytest.raises(ConfigurationError, match="Planner|PlanningMap"):
        Planner({"obstacles": []})


# ---------------------------------------------------------------------- zone costs
def test_a_costly_zone_moves_the_path_to_the_other_side():
    # the disk sits slightly below the centre line: the shortest path goes above it, unless
    # the upper half of the road costs three times as much
    obstacles = [((5.0, -0.1), 0.5)]
    plain = PlanningMap(obstacles=obstacles, edges=ROAD, body_radius=0.2)
    costly_top = [([[0.0, 0.0], [10.0, 0.0], [10.0, 2.0], [0.0, 2.0]], 3.0)]
    zoned = PlanningMap(obstacles=obstacles, edges=ROAD, body_radius=0.2, zones=costly_top)
    short = Planner(plain).plan([0.0, 0.0], [10.0, 0.0])
    cheap = Planner(zoned).plan([0.0, 0.0], [10.0, 0.0])
    assert short.sides.tolist() == [-1]           # obstacle on the right: path above
    assert cheap.sides.tolist() == [1]            # path below
    assert cheap.length > short.length
    assert_clearance(cheap, zoned)

    def weighted(path):  # independent cost: shapely length inside the zone
        line = shapely.LineString(path)
        inside = line.intersection(shapely.Polygon(costly_top[0][0])).length
        return line.length + 2.0 * inside

    assert cheap.cost == pytest.approx(weighted(cheap.path))
    assert cheap.cost < weighted(short.path)


def test_the_path_goes_round_a_costly_zone_when_that_is_cheaper():
    zone = [([[4.0, -0.5], [6.0, -0.5], [6.0, 0.5], [4.0, 0.5]], 10.0)]
    world = PlanningMap(edges=ROAD, body_radius=0.2, zones=zone)
    plan = Planner(world).plan([0.0, 0.0], [10.0, 0.0])
    detour = 2.0 * math.hypot(4.0, 0.5) + 2.0
    assert plan.length == pytest.approx(detour, rel=1e-9)
    assert plan.cost == pytest.approx(detour, rel=1e-9)
    interior = shapely.Polygon(zone[0][0]).buffer(-1e-6)        # it rides the boundary
    assert shapely.LineString(plan.path).intersection(interior).length == pytest.approx(
        0.0, abs=1e-9)


def test_a_cheap_zone_is_used_and_overlaps_count_the_first_zone():
    cheap = ([[2.0, 0.8], [8.0, 0.8], [8.0, 1.5], [2.0, 1.5]], 0.2)
    over = ([[0.0, -2.0], [10.0, -2.0], [10.0, 2.0], [0.0, 2.0]], 1.0)   # dropped: cost 1
    world = PlanningMap(edges=ROAD, body_radius=0.2, zones=[cheap, over], zone_spacing=0.25)
    plan = Planner(world).plan([0.0, 0.0], [10.0, 0.0])
    line = shapely.LineString(plan.path)
    inside = line.intersection(shapely.Polygon(cheap[0])).length
    assert inside > 5.0                                            # it rides the cheap lane
    assert plan.cost == pytest.approx(line.length - 0.8 * inside)
    assert plan.cost < 10.0


# ---------------------------------------------------------------------- sides and half-spaces
def test_obstacle_sides_of_a_straight_path():
    path = np.array([[0.0, 0.0], [10.0, 0.0]])
    obstacles = [((3.0, 1.0), 0.2), ((5.0, -1.0), 0.2), ((12.0, 0.0), 0.2), ((-2.0, 0.5), 0.2)]
    assert obstacle_sides(path, obstacles).tolist() == [1, -1, 0, 0]


def head_on():
    world = PlanningMap(obstacles=[((4.0, 0.0), 0.5)], edges=ROAD, body_radius=0.2,
                        clearance=0.1)
    plan = Planner(world).plan([0.0, 0.0], [8.0, 0.0])
    # the shifted previous plan of a robot driving straight at the obstacle
    q = np.column_stack([np.linspace(0.3, 5.5, 15), np.zeros(15)])
    return world, plan, q


def test_head_on_half_spaces_contain_the_path_exclude_the_disk_and_face_the_planned_side():
    world, plan, q = head_on()
    obstacles = world.circles
    normals, offsets = side_halfspaces(q, plan.path, obstacles, world.body_radius)
    assert normals.shape == (15, 1, 2) and offsets.shape == (15, 1)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=-1), 1.0)
    feet, _ = project_onto_path(plan.path, q)
    c, rho = world.centers[0], world.radii[0] + world.body_radius
    ang = np.linspace(0.0, 2 * np.pi, 400)
    disk = c + rho * np.column_stack([np.cos(ang), np.sin(ang)])
    foot_c, _ = project_onto_path(plan.path, c[None])
    side = (foot_c[0] - c) / np.linalg.norm(foot_c[0] - c)   # from the centre to the path
    for j in range(q.shape[0]):
        a, b = normals[j, 0], offsets[j, 0]
        assert a @ feet[j] <= b + 1e-9                        # the path's point is admissible
        assert np.all(disk @ a >= b - 1e-9)                   # the disk is not
        assert -a @ side > 0.0                                # it opens to the planned side
    # the plain tangents at the same points face the robot for the stages before the disk
    plain_n, _ = linearize_obstacles(q, (Obstacle(tuple(c), world.radii[0]),),
                                     world.body_radius)
    np.testing.assert_allclose(plain_n[:5, 0], np.tile([1.0, 0.0], (5, 1)), atol=1e-12)


def test_half_spaces_equal_the_plain_tangents_on_the_path():
    world, plan, _ = head_on()
    q = plan_reference(plan.path, [0.0, 0.0], 20, 0.05, 1.5)
    obstacles = [Obstacle(tuple(world.centers[0]), world.radii[0]), Obstacle((6.0, 1.5), 0.3)]
    ours = side_halfspaces(q, plan.path, obstacles, 0.2)
    plain = linearize_obstacles(q, tuple(obstacles), 0.2)
    np.testing.assert_allclose(ours[0], plain[0], atol=1e-9)
    np.testing.assert_allclose(ours[1], plain[1], atol=1e-9)


@given(qx=st.floats(-3, 3), qy=st.floats(-3, 3), rx=st.floats(-3, 3), ry=st.floats(-3, 3),
       rho=st.floats(0.2, 1.0))
@SETTINGS
def test_half_space_keeps_the_anchor_and_the_point_whenever_a_tangent_can(qx, qy, rx, ry, rho):
    q, r = np.array([[qx, qy]]), np.array([[rx, ry]])
    obstacles = [((0.0, 0.0), rho)]
    normals, offsets = side_halfspaces(q, np.vstack([r, r]), obstacles, 0.0, anchors=r)
    a, b = normals[0, 0], offsets[0, 0]
    ang = np.linspace(0.0, 2 * np.pi, 200)
    assert np.all(rho * np.column_stack([np.cos(ang), np.sin(ang)]) @ a >= b - 1e-9)
    seg_clear = shapely.LineString([q[0], r[0]]).distance(shapely.Point(0, 0)) if np.any(
        q[0] != r[0]) else np.hypot(qx, qy)
    if np.hypot(rx, ry) > rho + 1e-9:
        assert a @ r[0] <= b + 1e-9                      # the anchor always
        if seg_clear > rho + 1e-9:                       # a separating tangent exists
            assert a @ q[0] <= b + 1e-9


def point_robot_loop(use_plan, steps=120, n=15, dt=0.1, v=1.0):
    """Receding-horizon QP for a point robot (x+ = x + u, ||u|| <= v dt) driving head-on at
    a disk: tracking either the straight line to the goal with the plain tangents at the
    shifted previous plan, or the planned path with the side half-spaces."""
    world = PlanningMap(obstacles=[((4.0, 0.0), 0.5)], edges=ROAD, body_radius=0.2,
                        clearance=0.1)
    goal = np.array([8.0, 0.0])
    plan = Planner(world).plan([0.0, 0.0], goal)
    X, U = cp.Variable((n + 1, 2)), cp.Variable((n, 2))
    x0, R = cp.Parameter(2), cp.Parameter((n, 2))
    A, B = cp.Parameter((n, 2)), cp.Parameter(n)
    prob = cp.Problem(cp.Minimize(cp.sum_squares(X[1:] - R) + 0.1 * cp.sum_squares(U)),
                      [X[0] == x0, X[1:] == X[:-1] + U, cp.norm(U, 2, axis=1) <= v * dt,
                       cp.sum(cp.multiply(A, X[1:]), axis=1) <= B])
    x, prev, traj = np.zeros(2), None, [np.zeros(2)]
    for _ in range(steps):
        q = (x + np.outer(np.arange(1, n + 1), [v * dt, 0.0]) if prev is None
             else np.vstack([prev[2:], prev[-1:]]))
        if use_plan:
            ref = plan_reference(plan, x, n, dt, v)
            a, b = side_halfspaces(q, plan, world.circles, world.body_radius)
        else:
            ref = reference_positions(goal, x, n, dt, v)
            a, b = linearize_obstacles(q, (Obstacle((4.0, 0.0), 0.5),), world.body_radius)
        x0.value, R.value, A.value, B.value = x, ref, a[:, 0], b[:, 0]
        prob.solve(solver=cp.CLARABEL)
        assert prob.status == "optimal"
        prev = X.value
        x = prev[1]
        traj.append(x)
        if np.linalg.norm(x - goal) < 0.05:
            break
    return np.array(traj), plan


def test_head_on_point_robot_passes_on_the_planned_side_and_stalls_without_the_plan():
    plain, _ = point_robot_loop(use_plan=False)
    assert np.linalg.norm(plain[-1] - [8.0, 0.0]) > 4.0          # stuck before the disk
    assert plain[-1, 0] < 3.4
    ours, plan = point_robot_loop(use_plan=True)
    assert np.linalg.norm(ours[-1] - [8.0, 0.0]) < 0.05          # at the goal
    dist = min_clearance(ours, [[4.0, 0.0]])[0]
    assert dist >= 0.7 - 1e-6                                    # never inside the body disk
    beside = ours[np.argmin(np.abs(ours[:, 0] - 4.0))]
    assert np.sign(beside[1]) == -np.sign(plan.sides[0])         # on the planned side


def test_half_spaces_without_obstacles_have_zero_columns():
    n, b = side_halfspaces(np.zeros((4, 2)), np.array([[0, 0], [1, 0]]), [], 0.2)
    assert n.shape == (4, 0, 2) and b.shape == (4, 0)


# ---------------------------------------------------------------------- replanning
def straight_plan():
    world = PlanningMap(obstacles=[((5.0, 1.2), 0.3)], edges=ROAD, body_radius=0.2)
    planner = Planner(world)
    return world, planner, planner.plan([0.0, 0.0], [10.0, 0.0])


def test_stall_needs_a_full_window_of_too_little_progress():
    world, planner, plan = straight_plan()
    dt = 0.05
    still = np.tile([2.0, 0.05], (21, 1))                       # 1 s standing still
    moving = np.column_stack([2.0 + 1.0 * dt * np.arange(21), np.zeros(21)])  # 1 m/s
    creeping = np.column_stack([2.0 + 0.05 * dt * np.arange(21), np.zeros(21)])  # 5 cm/s
    assert planner.check(plan, still, dt).stalled
    assert planner.check(plan, still, dt).progress == pytest.approx(0.0)
    assert not planner.check(plan, moving, dt).stalled
    assert planner.check(plan, moving, dt).progress == pytest.approx(1.0)
    assert planner.check(plan, creeping, dt).stalled
    assert not planner.check(plan, creeping, dt, ReplanCriteria(min_speed=0.04)).stalled
    short = planner.check(plan, still[:10], dt)
    assert not short.stalled and math.isnan(short.progress)
    at_goal = planner.check(plan, np.tile([9.9, 0.0], (21, 1)), dt)
    assert at_goal.at_goal and not at_goal.stalled and not at_goal.replan


def test_off_path_and_blocked_criteria():
    world, planner, plan = straight_plan()
    dt = 0.05
    near = planner.check(plan, np.array([[3.0, 0.3]]), dt)
    assert not near.replan and near.deviation == pytest.approx(0.3)
    far = planner.check(plan, np.array([[3.0, 0.8]]), dt)
    assert far.off_path and far.reasons == ("off_path",)
    # an obstacle appears on the rest of the path
    new = [*world.circles, ((7.0, 0.1), 0.3)]
    blocked = check_replan(plan, np.array([[3.0, 0.0]]), dt, new, 0.2)
    assert blocked.blocked and blocked.replan
    behind = check_replan(plan, np.array([[8.0, 0.0]]), dt, new, 0.2)
    assert not behind.blocked                                   # already past it
    # the robot is on the other side of an obstacle from its path
    wall = [((3.0, 0.5), 0.3)]
    across = check_replan(plan, np.array([[3.0, 1.1]]), dt, wall, 0.2,
                          ReplanCriteria(max_deviation=2.0))
    assert across.blocked and not across.off_path
    assert across.cpu_time >= 0.0 and across.wall_time >= 0.0


def test_replan_starts_at_the_robot_keeps_the_goal_and_records_its_time():
    world = PlanningMap(obstacles=[((4.0, 0.0), 0.5), ((7.0, 0.6), 0.4)], edges=ROAD,
                        body_radius=0.2, clearance=0.1)
    planner = Planner(world)
    plan = planner.plan([0.0, 0.0], [10.0, 0.0])
    again = planner.replan(plan, np.array([4.0, 1.2, 0.0]))   # pushed above the first disk
    assert again.ok and again.replan and not plan.replan
    np.testing.assert_allclose(again.path[0], [4.0, 1.2])
    np.testing.assert_allclose(again.path[-1], [10.0, 0.0])
    assert again.cpu_time > 0.0 and again.wall_time > 0.0
    assert_clearance(again, world)
    fresh = Planner(world).plan([4.0, 1.2], [10.0, 0.0])
    assert again.length == pytest.approx(fresh.length)        # the reused graph is the same
    line = planner.replan(planner.plan([0.0, 0.0], FinishLine(9.0)), [5.0, -1.0])
    assert line.ok and line.finish_line and line.path[-1, 0] == pytest.approx(9.0)
    with pytest.raises(ConfigurationError, match="plan"):
        planner.replan("plan", [0.0, 0.0])


def test_replan_criteria_are_validated():
    with pytest.raises(ConfigurationError, match="window"):
        ReplanCriteria(window=0.0)
    with pytest.raises(ConfigurationError, match="max_deviation"):
        ReplanCriteria(max_deviation=-1.0)
    world, planner, plan = straight_plan()
    with pytest.raises(ConfigurationError, match="ReplanCriteria"):
        check_replan(plan, np.zeros((3, 2)), 0.05, world.circles, 0.2, {"window": 1.0})
    with pytest.raises(ShapeError, match="positions"):
        check_replan(plan, np.zeros((3, 4)), 0.05)


def test_finish_line_stall_check_counts_the_line_as_the_goal():
    world = PlanningMap(edges=ROAD, body_radius=0.2)
    planner = Planner(world)
    plan = planner.plan([0.0, 0.0], FinishLine(5.0))
    np.testing.assert_allclose(plan.path, [[0.0, 0.0], [5.0, 0.0]])
    past = planner.check(plan, np.tile([5.3, 0.4], (21, 1)), 0.05)
    assert past.at_goal and not past.stalled
    before = planner.check(plan, np.tile([4.0, 0.0], (21, 1)), 0.05)
    assert before.stalled and not before.at_goal


def test_circles_validate_once_and_iterate_as_pairs():
    circles = Circles([[1.0, 2.0], [3.0, 4.0]], [0.5, 0.25])
    pairs = list(circles)
    assert len(circles) == 2 and pairs[1][1] == 0.25
    np.testing.assert_array_equal(pairs[0][0], [1.0, 2.0])
    world = PlanningMap(obstacles=circles, body_radius=0.2)
    np.testing.assert_array_equal(world.circles.centers, circles.centers)
    with pytest.raises(ShapeError, match="radii"):
        Circles([[1.0, 2.0]], [0.5, 0.5])
    with pytest.raises(ConfigurationError, match="radii"):
        Circles([[1.0, 2.0]], [0.0])


def test_check_replan_rejects_a_failed_plan():
    world = PlanningMap(obstacles=[((3.0, 0.0), 0.5)], body_radius=0.2)
    failed = Planner(world).plan([3.0, 0.0], [6.0, 0.0])
    with pytest.raises(ConfigurationError, match="status OK"):
        check_replan(failed, np.zeros((3, 2)), 0.05)


# ---------------------------------------------------------------------- reference
def test_reference_advances_speed_times_dt_along_the_path_and_holds_at_the_end():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    ref = plan_reference(path, [0.2, -0.1], 6, 0.1, 2.0)      # 0.2 m per stage from s0 = 0.2
    expected = [[0.4, 0.0], [0.6, 0.0], [0.8, 0.0], [1.0, 0.0], [1.0, 0.2], [1.0, 0.4]]
    np.testing.assert_allclose(ref, expected, atol=1e-12)
    end = plan_reference(path, [1.0, 0.9], 3, 0.1, 2.0)
    np.testing.assert_allclose(end, [[1.0, 1.0]] * 3)
    ext = plan_reference(path, [1.0, 0.9], 3, 0.1, 2.0, extend=True)
    np.testing.assert_allclose(ext, [[1.0, 1.1], [1.0, 1.3], [1.0, 1.5]], atol=1e-12)
    assert path_progress(path, [1.5, 0.5]) == pytest.approx(1.5)


def test_reference_states_follow_the_segment_directions():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    states = reference_states(path, [0.0, 0.0, 2 * np.pi], 8, 0.1, 2.0)
    assert states.shape == (8, 3)
    np.testing.assert_allclose(states[:4, 2], 2 * np.pi)              # along +x, unwrapped
    np.testing.assert_allclose(states[5:, 2], 2 * np.pi + np.pi / 2)  # along +y
    np.testing.assert_allclose(states[:, :2], plan_reference(path, [0, 0], 8, 0.1, 2.0))


def test_planned_reference_keeps_the_clearance():
    world, plan, _ = head_on()
    ref = plan_reference(plan.path, [0.0, 0.0], 200, 0.05, 1.5)
    d = np.linalg.norm(ref - world.centers[0], axis=1)
    assert np.all(d >= world.inflated_radii[0] - 1e-9)
    np.testing.assert_allclose(ref[-1], [8.0, 0.0])


def test_a_plan_stands_for_its_path_in_every_free_function():
    world, plan, q = head_on()
    circles = world.circles
    for a, b in ((plan_reference(plan, q[0], 12, 0.05, 1.5),
                  plan_reference(plan.path, q[0], 12, 0.05, 1.5)),
                 (reference_states(plan, q[0], 12, 0.05, 1.5),
                  reference_states(plan.path, q[0], 12, 0.05, 1.5)),
                 (side_halfspaces(q, plan, circles, 0.2)[0],
                  side_halfspaces(q, plan.path, list(circles), 0.2)[0]),
                 (project_onto_path(plan, q)[1], project_onto_path(plan.path, q)[1]),
                 (obstacle_sides(plan, circles), obstacle_sides(plan.path, list(circles)))):
        np.testing.assert_array_equal(a, b)
    assert path_progress(plan, q[3]) == path_progress(plan.path, q[3])


def test_plan_path_includes_the_build_in_its_time():
    world = PlanningMap(obstacles=[((3.0, 0.0), 0.5)], body_radius=0.2)
    plan = plan_path([0.0, 0.0], [6.0, 0.0], world)
    assert isinstance(plan, Plan) and plan.ok and plan.cpu_time > 0.0


def test_the_straight_shortcut_is_the_graph_search_result():
    """Without zone costs a free straight segment is the shortest path: the same plan as A*
    on the visibility graph (its length, and its geometry up to collinear waypoints)."""
    rng = np.random.default_rng(12)
    world = PlanningMap(obstacles=[((3.0, 0.4), 0.5), ((6.0, -0.6), 0.4), ((8.5, 0.9), 0.3)],
                        edges=[((0.0, 1.0), 2.0), ((0.0, -1.0), 2.0)], body_radius=0.2,
                        clearance=0.1)
    fast, graph = Planner(world), Planner(world)
    graph._straight_shortcut = False
    straight = found = 0
    for _ in range(200):
        start, goal = rng.uniform([-1.0, -1.5], [11.0, 1.5], (2, 2))
        a, b = fast.plan(start, goal), graph.plan(start, goal)
        assert a.status == b.status
        if not a.ok:
            continue
        found += 1
        assert a.length == pytest.approx(b.length, rel=1e-12, abs=1e-12)
        assert a.cost == pytest.approx(b.cost, rel=1e-12, abs=1e-12)
        assert np.array_equal(a.sides, b.sides)
        if a.path.shape[0] == 2:
            straight += 1
            np.testing.assert_allclose(a.path, [start, goal], atol=1e-12)
    assert 20 < straight < found - 20          # the shortcut was taken, and not always


def test_the_edge_escape_is_the_nearest_point_of_the_free_region():
    """The closed-form escape from one edge's margin equals shapely's nearest point of the
    free region (to rounding), and is used only where it is that point."""
    from shapely import Point
    from shapely.ops import nearest_points

    world = PlanningMap(obstacles=[((3.0, 0.4), 0.5), ((6.0, -0.9), 0.4)],
                        edges=[((0.0, 1.0), 1.2), ((0.0, -1.0), 1.2), ((1.0, 0.0), 9.0)],
                        body_radius=0.2, clearance=0.1)
    planner = Planner(world)
    rng = np.random.default_rng(0)
    fast = total = 0
    for p in rng.uniform([-1.0, -1.3], [9.5, 1.3], (3000, 2)):
        if not planner._needs_escape(p) or planner._collides(p):
            continue
        region = planner._free_region(np.vstack([p, [8.0, 0.0]]))
        want = np.asarray(nearest_points(region, Point(p))[0].coords[0])
        total += 1
        got = planner._edge_escape(p)
        if got is not None:
            fast += 1
            np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-12)
    assert total > 200 and total - 20 > fast > total / 2   # both ways were exercised
