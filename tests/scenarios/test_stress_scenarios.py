"""The stress scenarios of issue 7: what their files claim, and that every controller runs them.

``gap_after_change`` (a narrow passage soon after a zone change), ``noisy_road`` (noise 4x
the paper's) and ``slippery_uturn`` (a slippery zone the robot cannot brake on with wheel
speeds >= 0). The geometry is checked against its description by independent computations
(distances, the plant's own step), so that an edit of a file that breaks what it is meant to
test fails here. What today's controllers do on them is measured by
``benchmarks/campaign_library.py``, not asserted here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from scenarios.analysis.evaluation import run_metrics
from scenarios.analysis.metrics import clearance
from scenarios.loop.build import build_noise, build_zone_map
from scenarios.loop.closed_loop import run_scenario
from scenarios.loop.controllers import CONTROLLERS
from scenarios.schema.config import load_scenario
from scenarios.schema.library import list_scenarios

STRESS = ("gap_after_change", "noisy_road", "slippery_uturn")


def _arrays(sc):
    obstacles = np.array([[*o.center, o.radius] for o in sc.obstacles]).reshape(-1, 3)
    edges = np.array([[*e.normal, e.offset] for e in sc.road.edges]).reshape(-1, 3)
    return obstacles, edges


def _dense(path, step=0.005):
    """Points every ``step`` metres along a polyline."""
    path = np.asarray(path, dtype=float)
    out = [path[0]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        n = max(1, int(math.ceil(np.linalg.norm(b - a) / step)))
        out.extend(a + (b - a) * (k / n) for k in range(1, n + 1))
    return np.array(out)


def _path_clearance(sc):
    obstacles, edges = _arrays(sc)
    return clearance(_dense(sc.goal.path), obstacles, edges, sc.robot.body_radius).min(axis=1)


def test_the_stress_scenarios_are_in_the_library_and_validate():
    names = [e.name for e in list_scenarios()]
    for name in STRESS:
        assert name in names
        sc = load_scenario(name)
        assert sc.name == name and "issue 7" in sc.description
        assert sc.goal.path is not None   # a reference path through the corridors


def test_gap_after_change_has_7_5_cm_per_side_half_a_metre_after_the_zone_change():
    sc = load_scenario("gap_after_change")
    (a, b) = sc.obstacles
    body = sc.robot.body_radius
    assert a.center[0] == b.center[0]
    gap = (a.center[1] - a.radius) - (b.center[1] + b.radius)
    assert gap == pytest.approx(2 * (body + 0.075), abs=1e-9)
    # no way around: between each obstacle and its road edge the body does not fit
    top, bottom = sc.road.edges
    assert top.offset - (a.center[1] + a.radius) < 2 * body
    assert (b.center[1] - b.radius) - (-bottom.offset) < 2 * body
    # the zone changes 0.5 m before the narrowest point, and the robot comes from the smooth road
    zone = build_zone_map(sc)
    before, after = zone.index_at(np.array([[a.center[0] - 0.51, 0.0],
                                            [a.center[0] - 0.49, 0.0]]))
    assert (before, after) == (-1, 0)
    assert sc.zones[0].e == (4.0, 0.0)
    # the path runs through the middle of the gap: 7.5 cm on both sides where it is narrowest
    obstacles, edges = _arrays(sc)
    at_gap = clearance(np.array([[a.center[0], 0.0]]), obstacles, edges, body)[0]
    assert at_gap[0] == pytest.approx(0.075) and at_gap[1] == pytest.approx(0.075)
    assert _path_clearance(sc).min() == pytest.approx(0.075, abs=1e-3)


def test_noisy_road_has_4x_the_paper_noise_and_corridors_that_fit_the_body():
    from scenarios.sim.noise import paper_noise

    sc = load_scenario("noisy_road")
    paper = load_scenario("three_zones")
    noisy, base = build_noise(sc.noise), build_noise(paper.noise)
    assert noisy.std == pytest.approx(4 * base.std, rel=1e-7)
    assert noisy.std == pytest.approx(paper_noise(2.0).std, rel=1e-7)
    assert noisy.subgaussian_sigma == pytest.approx(4 * base.subgaussian_sigma, rel=1e-7)
    # sampled: the empirical standard deviation of w is 2.0 (4 x 0.5); 3e5 draws give a
    # relative standard error of about 0.1% (fixed seed, deterministic), the tolerance is 1%
    w = noisy.sample(np.random.default_rng(7), 100_000)
    assert np.std(w) == pytest.approx(2.0, rel=0.01)
    # the paper's zones in the same places, the path keeps 0.45 m beside the body
    assert [(z.name, z.e) for z in sc.zones] == [(z.name, z.e) for z in paper.zones]
    assert _path_clearance(sc).min() == pytest.approx(0.45, abs=0.02)


def test_slippery_uturn_cannot_brake_and_its_tightest_turn_fits_the_path():
    from robots import Unicycle

    sc = load_scenario("slippery_uturn")
    assert sc.robot.wheel_speed_min == 0.0
    (slippery,) = sc.zones
    e = np.array(slippery.e, dtype=float)
    robot = Unicycle(h=sc.timing.h, r=sc.robot.r, R=sc.robot.R)
    # the plant's own step at d = 0 on the slippery road: 0.3 m/s forward
    x0 = np.array([4.0, -0.9, 0.0])
    x1 = robot.step(x0, np.zeros(2), e)
    assert (x1[0] - x0[0]) / sc.timing.h == pytest.approx(0.3, rel=1e-12)
    # with wheel speeds in [0, v_max] the speed is at least 0.3 m/s there
    grid = np.linspace(0.0, sc.robot.wheel_speed_max, 41)
    speeds = np.array([robot.body_speeds(np.array([vl, vr]), e)[0]
                       for vl in grid for vr in grid])
    assert speeds.min() == pytest.approx(0.3, rel=1e-12)
    # tightest turn (one wheel stopped, the other at v_max): radius R (v + e1) / v = 0.48 m,
    # below the 0.9 m of the reference half circle
    v = sc.robot.wheel_speed_max
    u1, u2 = robot.body_speeds(np.array([0.0, v]), e)
    assert abs(u1 / u2) == pytest.approx(sc.robot.R * (v + e[0]) / v, rel=1e-12)
    assert abs(u1 / u2) < 0.9
    # the whole turn is on the slippery road, which starts 0.5 m before it
    zone = build_zone_map(sc)
    turn = _dense(sc.goal.path)
    turn = turn[turn[:, 0] > 3.5]
    assert np.all(zone.index_at(turn) == 0)
    assert slippery.rectangle[0] == pytest.approx(3.0)
    # 10 cm beside the body everywhere on the path (9.2 cm at the chords of the half circle)
    c = _path_clearance(sc)
    assert 0.09 <= c.min() <= 0.1 + 1e-9


@pytest.mark.parametrize("name", STRESS)
@pytest.mark.parametrize("controller", [c for c in CONTROLLERS if c != "open-loop"])
def test_every_controller_survives_a_short_run(name, controller):
    sc = load_scenario(name)
    data = sc.model_dump()
    data["timing"]["duration"] = 1.5
    short = type(sc).model_validate(data)
    r = run_scenario(short, controller, seed=3)
    m = run_metrics(r)
    assert r.n_solves == 30 and np.all(np.isfinite(r.x))
    # the first 1.5 s (about 2 m) are clear of every obstacle and edge for every controller
    assert not m["collision"] and m["min_clearance"] > 0.0
