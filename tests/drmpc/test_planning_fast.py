"""The planner's per-period hot paths agree with the implementations they replaced.

``old_*`` below are verbatim copies of the code on main before the hot paths were rewritten
(commit 948e28a: ``drmpc/planning/homotopy.py`` ``guided_halfspaces``/``_sided``,
``drmpc/planning/_paths.py`` ``Track.project``). They are the oracles: the fast code must
give the same arrays (``numpy.array_equal``: same values, only the sign of a zero may differ),
on random inputs that exercise every branch (obstacles near and far, contiguous or not,
points inside a disk or on a centre, anchors given or projected) and on the inputs a
library scenario's closed loop produces.
"""

import numpy as np
import pytest

from drmpc.planning._paths import Track, dedupe
from drmpc.planning.homotopy import _wrap, guided_halfspaces, side_halfspaces

# ---------------------------------------------------------------------- the oracles


def old_sided(q, r, centers, rho):
    n_stage = q.shape[0]
    d = np.concatenate([q, r])[:, None, :] - centers
    dist = np.hypot(d[..., 0], d[..., 1])
    angle = np.arctan2(d[..., 1], d[..., 0])
    ratio = rho / np.maximum(dist, 1e-300)
    outside = ratio < 1.0
    phi = np.arccos(np.where(outside, ratio, -1.0))
    theta_q = angle[:n_stage]
    on_centre = dist[:n_stage] < 1e-12
    if on_centre.any():
        theta_q[on_centre] = np.pi
    theta_r, phi_q, phi_r = angle[n_stage:], phi[:n_stage], phi[n_stage:]
    target = np.where(outside[n_stage:], theta_r, theta_q)
    theta1 = theta_q + np.clip(_wrap(target - theta_q), -phi_q, phi_q)
    theta = theta_r + np.clip(_wrap(theta1 - theta_r), -phi_r, phi_r)
    normals = np.empty((*theta.shape, 2))
    np.cos(theta, out=normals[..., 0])
    np.sin(theta, out=normals[..., 1])
    np.negative(normals, out=normals)
    offsets = (normals * centers).sum(axis=-1) - rho
    return normals, offsets


def old_project(track, points):
    m = points.shape[0]
    if track.path.shape[0] < 2:
        return np.tile(track.path[0], (m, 1)), np.zeros(m), np.zeros(m, dtype=int)
    dx, dy = track.dx, track.dy
    wx = points[:, 0, None] - track.ax
    wy = points[:, 1, None] - track.ay
    t = (wx * dx + wy * dy) * track.inv_len2
    np.clip(t, 0.0, 1.0, out=t)
    wx -= t * dx
    wy -= t * dy
    i = (wx * wx + wy * wy).argmin(axis=1)
    ti = t[np.arange(m), i]
    feet = np.empty((m, 2))
    feet[:, 0] = track.ax[i] + ti * dx[i]
    feet[:, 1] = track.ay[i] + ti * dy[i]
    return feet, track.cum[i] + ti * track.seg_len[i], i


def old_guided(q, track, centers, rho, reach, anchors=None):
    cx, cy = centers.T
    d = centers - q[:, None, :]
    dist = np.hypot(d[..., 0], d[..., 1])
    # one deliberate change since 948e28a: an obstacle is near by its true distance (a point
    # on its centre, whose distance is replaced by 1 below, used to count as 1 m away)
    near = np.flatnonzero(dist.min(axis=0) - rho < reach)
    degenerate = dist < 1e-12
    if degenerate.any():
        dist[degenerate] = 1.0
        d[degenerate] = (1.0, 0.0)
    normals = d / dist[..., None]
    offsets = (d[..., 0] * cx + d[..., 1] * cy) / dist - rho
    if near.size:
        r = old_project(track, q)[0] if anchors is None else anchors
        normals[:, near], offsets[:, near] = old_sided(q, r, centers[near], rho[near])
    return normals, offsets


# ---------------------------------------------------------------------- random inputs


def random_case(rng):
    """A path, obstacles along it and linearization points near it (m)."""
    n_way = int(rng.integers(1, 8))
    path = np.cumsum(rng.normal(0.0, 1.0, (n_way, 2)), axis=0)
    if rng.random() < 0.2:                                   # a repeated waypoint
        path = np.insert(path, int(rng.integers(0, n_way)), path[0], axis=0)
    track = Track(dedupe(path))
    k = int(rng.integers(1, 7))
    centers = path[rng.integers(0, path.shape[0], k)] + rng.normal(0.0, 1.5, (k, 2))
    rho = rng.uniform(0.05, 1.0, k)
    n = int(rng.integers(1, 21))
    q = path[rng.integers(0, path.shape[0], n)] + rng.normal(0.0, 1.0, (n, 2))
    if rng.random() < 0.2:                                   # a point inside a disk
        q[int(rng.integers(0, n))] = centers[0] + 0.5 * rho[0] * rng.uniform(-1, 1, 2)
    if rng.random() < 0.1:                                   # a point on a centre
        q[int(rng.integers(0, n))] = centers[-1]
    anchors = None if rng.random() < 0.7 else q + rng.normal(0.0, 0.5, q.shape)
    reach = float(rng.choice([0.0, 0.3, 0.5, 2.0, 50.0]))
    return q, track, centers, rho, reach, anchors


@pytest.mark.parametrize("seed", range(400))
def test_guided_halfspaces_equal_the_old_implementation(seed):
    q, track, centers, rho, reach, anchors = random_case(np.random.default_rng(seed))
    want = old_guided(q.copy(), track, centers, rho, reach, anchors)
    got = guided_halfspaces(q.copy(), track, centers, rho, reach, anchors)
    for w, g in zip(want, got, strict=True):
        assert g.shape == w.shape
        assert np.array_equal(g, w)


@pytest.mark.parametrize("seed", range(200))
def test_feet_and_locate_equal_the_old_projection(seed):
    q, track, *_ = random_case(np.random.default_rng(1000 + seed))
    feet, s, seg = old_project(track, q)
    assert np.array_equal(track.feet(q), feet)
    for j in range(q.shape[0]):
        fx, fy, sj, i = track.locate(q[j])
        assert (fx, fy, sj, i) == (feet[j, 0], feet[j, 1], s[j], seg[j])
        assert track.arc(q[j]) == s[j]


@pytest.mark.parametrize("seed", range(100))
def test_side_halfspaces_without_reach_equal_the_old_sided_tangents(seed):
    q, track, centers, rho, _, anchors = random_case(np.random.default_rng(2000 + seed))
    body = 0.1
    r = old_project(track, q)[0] if anchors is None else anchors
    want = old_sided(q, r, centers, rho + body)
    got = side_halfspaces(q, track.path, list(zip(centers.tolist(), rho.tolist(),
                                                  strict=True)), body, anchors=anchors)
    for w, g in zip(want, got, strict=True):
        assert np.array_equal(g, w)


# ---------------------------------------------------------------------- replanning checks


def old_check_figures(plan, pos, dt, centers, radii, body, criteria):
    """The figures of main's ``check_replan`` (everything but the times)."""
    import shapely

    from drmpc.planning import FinishLine

    track, path = plan.track, plan.track.path
    n_back = int(round(criteria.window / dt))
    full = pos.shape[0] >= n_back + 1
    ends = pos[[-(n_back + 1), -1]] if full else pos[-1:]
    feet, s_all, seg = old_project(track, ends)
    p, foot, s = ends[-1], feet[-1], float(s_all[-1])
    deviation = float(np.hypot(*(p - foot)))
    if isinstance(plan.goal, FinishLine):
        at_goal = plan.goal.reached(p) or track.length - s <= criteria.goal_tolerance
    else:
        at_goal = bool(np.hypot(*(p - path[-1])) <= criteria.goal_tolerance)
    progress = float(s - s_all[0]) if full else float("nan")
    stalled = bool(np.isfinite(progress) and progress < criteria.min_speed * criteria.window
                   and not at_goal)
    rest = dedupe(np.vstack([p, foot, path[seg[-1] + 1:]]))
    geom = shapely.LineString(rest) if rest.shape[0] > 1 else shapely.Point(rest[0])
    blocked = bool(np.any(shapely.distance(geom, shapely.points(centers)) < radii + body))
    return dict(blocked=blocked, stalled=stalled, off_path=deviation > criteria.max_deviation,
                progress=progress, deviation=deviation, s=s, at_goal=bool(at_goal))


@pytest.mark.parametrize("seed", range(150))
def test_check_replan_gives_the_old_figures(seed):
    from drmpc.planning import Circles, FinishLine, Plan, PlanStatus, ReplanCriteria, check_replan

    rng = np.random.default_rng(3000 + seed)
    path = dedupe(np.cumsum(rng.normal(0.0, 1.0, (int(rng.integers(2, 8)), 2)), axis=0))
    if path.shape[0] < 2:
        path = np.vstack([path, path[0] + 1.0])
    goal = FinishLine(float(path[-1, 0])) if rng.random() < 0.3 else path[-1]
    length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    plan = Plan(status=PlanStatus.OK, path=path, start=path[0], goal=goal, length=length,
                cost=length, sides=np.zeros(0, dtype=int))
    k = int(rng.integers(1, 6))
    centers = path[rng.integers(0, path.shape[0], k)] + rng.normal(0.0, 1.0, (k, 2))
    radii = rng.uniform(0.05, 0.8, k)
    m = int(rng.integers(1, 30))
    start = path[int(rng.integers(0, path.shape[0]))]
    pos = start + np.cumsum(rng.normal(0.0, 0.1, (m, 2)), axis=0)
    if rng.random() < 0.2:
        pos[-1] = path[int(rng.integers(0, path.shape[0]))]   # the robot on a waypoint
    criteria = ReplanCriteria(window=float(rng.choice([0.2, 0.5, 1.0])))
    dt, body = 0.05, 0.1
    want = old_check_figures(plan, pos, dt, centers, radii, body, criteria)
    for obstacles in (Circles(centers, radii),
                      list(zip(centers.tolist(), radii.tolist(), strict=True))):
        got = check_replan(plan, pos, dt, obstacles, body, criteria)
        have = {name: getattr(got, name) for name in want}
        assert np.isnan(have.pop("progress")) == np.isnan(want["progress"])
        if not np.isnan(want["progress"]):
            assert got.progress == want["progress"]
        assert have == {k: v for k, v in want.items() if k != "progress"}


# ---------------------------------------------------------------------- the reference


@pytest.mark.parametrize("seed", range(100))
def test_plan_reference_equals_the_old_formula(seed):
    from drmpc.planning import plan_reference, reference_states

    q, track, *_ = random_case(np.random.default_rng(4000 + seed))
    n = 1 + seed % 20
    dt, speed = 0.05, float(np.random.default_rng(seed).uniform(0.2, 2.0))
    for extend in (False, True):
        got = plan_reference(track.path, q[0], n, dt, speed, extend=extend)
        # main's stage arc lengths, then the same interpolation
        s = old_project(track, q[:1])[1][0] + (dt * speed) * np.arange(1, n + 1)
        want = np.column_stack([np.interp(s, track.cum, track.path[:, 0]),
                                np.interp(s, track.cum, track.path[:, 1])])
        if extend and track.path.shape[0] > 1 and s[-1] > track.cum[-1]:
            beyond = np.maximum(s - track.cum[-1], 0.0) / track.seg_len[-1]
            want += beyond[:, None] * np.array([track.dx[-1], track.dy[-1]])
        elif track.path.shape[0] == 1:
            want = np.tile(track.path[0], (n, 1))
        assert np.array_equal(got, want)
        poses = reference_states(track.path, q[0], n, dt, speed, extend=extend)
        assert np.array_equal(poses[:, :2], want)


# ---------------------------------------------------------------------- a closed loop


def test_a_goal_only_closed_loop_is_identical_with_the_old_hot_paths(monkeypatch):
    """obstacle_row (4 obstacles in a row, planned path, checks, guided half-spaces), run with
    the new code and with main's half-spaces and checks: the same trajectory, to rounding."""
    from drmpc.controllers import base
    from drmpc.planning import ReplanCheck, homotopy, visibility
    from scenarios.loop.closed_loop import closed_loop
    from scenarios.loop.controllers import build_controller
    from scenarios.schema.config import load_scenario

    def run():
        scenario = load_scenario("obstacle_row")
        return closed_loop(scenario, build_controller("nominal", scenario), 0)

    new = run()

    def old_check(plan, positions, dt, obstacles, body, criteria):
        from drmpc.planning.world import as_circles

        pos = np.asarray(positions, dtype=float)[:, :2]
        centers, radii = as_circles(obstacles)
        return ReplanCheck(**old_check_figures(plan, pos, dt, centers, radii, body, criteria),
                           cpu_time=0.0, wall_time=0.0)

    monkeypatch.setattr(homotopy, "guided_halfspaces", old_guided)
    monkeypatch.setattr(base, "guided_halfspaces", old_guided)   # the controllers' name
    monkeypatch.setattr(visibility, "check_replan", old_check)
    old = run()
    assert new.n_solves == old.n_solves
    # the half-spaces agree with the old ones bit for bit but for the sign of a zero (the
    # tests above); what follows from them, to 1e-9
    np.testing.assert_allclose(new.x, old.x, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(new.d, old.d, rtol=0.0, atol=1e-7)
    assert np.array_equal(new.extra["replan"], old.extra["replan"], equal_nan=True)
    assert [p["path"] for p in new.info["planner"]["plans"]] == \
        [p["path"] for p in old.info["planner"]["plans"]]
