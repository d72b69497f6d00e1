"""Moving obstacles in the application: schema, plant motion, streams, collisions, identity."""

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from scenarios.analysis.evaluation import run_metrics
from scenarios.loop.closed_loop import run_scenario
from scenarios.loop.result import ClosedLoopResult
from scenarios.schema.config import ScenarioError, load_scenario, parse_scenario
from scenarios.sim.traffic import Traffic, build_traffic

DATA = Path(__file__).parents[1] / "data"


def scenario_dict(**obstacle):
    sc = load_scenario("crossing_slippery").model_dump(mode="json", exclude_none=True)
    if obstacle:
        sc["obstacles"] = [{**sc["obstacles"][0], **obstacle}]
    return sc


def test_a_static_obstacle_refuses_motion_fields_naming_the_field():
    sc = scenario_dict()
    ob = sc["obstacles"][0]
    del ob["velocity"]
    with pytest.raises(ScenarioError, match=r"obstacles\.0\.accel_std|accel_std"):
        parse_scenario(sc)


def test_the_documented_example_with_a_moving_obstacle_is_valid():
    import tomllib

    import scenarios.schema.config as config

    text = config.__doc__.split("::", 1)[1].split("\n\n", 1)[1]
    # the example block is the indented text up to the first unindented line
    block = []
    for line in text.splitlines():
        if line and not line.startswith("    "):
            break
        block.append(line[4:])
    sc = parse_scenario(tomllib.loads("\n".join(block)))
    assert [o.moving for o in sc.obstacles] == [False, True]


@pytest.mark.statistical(false_alarm=1e-3)
def test_obstacles_move_with_the_white_noise_acceleration_law(seed_offset):
    """Position and velocity after 1 s over 300 seeds against the exact law.

    Per axis ``Var p(T) = q T^3 / 3``, ``Var v(T) = q T``, mean ``p0 + v0 T``. The sample
    variances of 300 draws (both axes pooled: 600) lie within 25 % of the truth with
    probability about 1 - 1e-4 each, the means within 4 standard errors; 1e-3 in all.
    """
    q, T, n = 0.5 ** 2, 1.0, 300
    sc = parse_scenario(scenario_dict(velocity=[1.0, -0.5], accel_std=0.5))
    steps = int(round(T / sc.timing.h))
    P, V = [], []
    for i in range(n):
        traffic = Traffic(sc, 1000 * seed_offset + i)
        traffic.advance(steps)
        P.append(traffic.p[0])
        V.append(traffic.v[0])
    P, V = np.array(P), np.array(V)
    p0 = np.array(sc.obstacles[0].center)
    dp = P - (p0 + np.array([1.0, -0.5]) * T)
    assert np.all(np.abs(dp.mean(axis=0)) < 4 * np.sqrt(q * T ** 3 / 3 / n))
    assert np.var(dp, ddof=1) == pytest.approx(q * T ** 3 / 3, rel=0.25)
    assert np.var(V - np.array([1.0, -0.5]), ddof=1) == pytest.approx(q * T, rel=0.25)


def test_the_motion_is_reproducible_per_seed_and_differs_between_seeds():
    sc = parse_scenario(scenario_dict(accel_std=0.5))
    tracks = []
    for seed in (3, 3, 4):
        traffic = Traffic(sc, seed)
        traffic.advance(200)
        tracks.append(traffic.track())
    np.testing.assert_array_equal(tracks[0], tracks[1])
    assert not np.array_equal(tracks[0], tracks[2])
    assert build_traffic(load_scenario("three_zones"), 0) is None


def test_a_moving_obstacle_does_not_change_the_robot_s_noise_draws():
    """The open-loop plan ignores obstacles: its states are the plant's noise realization."""
    moving = load_scenario("crossing_slippery")
    without = moving.model_copy(update={"obstacles": []})
    a = run_scenario(moving, "open-loop", 5)
    b = run_scenario(without, "open-loop", 5)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.obstacle_track is not None and b.obstacle_track is None


def test_a_collision_with_a_moving_obstacle_is_counted_apart(tmp_path):
    # the paper's open-loop plan drives along y ~ 0 at about 1.5 m/s; the pedestrian reaches
    # y = 0 at x = 3 after 2 s, when the robot is there
    sc = parse_scenario(scenario_dict(center=[3.0, -1.5], velocity=[0.0, 0.75],
                                      accel_std=0.0, measurement_std=0.0))
    result = run_scenario(sc, "open-loop", 0)
    met = run_metrics(result)
    assert met["collision"] and met["collision_moving"]
    assert met["min_clearance_moving"] < 0.0
    # the track survives a save and a load, and so do the metrics
    loaded = ClosedLoopResult.load(result.save(tmp_path / "run"))
    np.testing.assert_array_equal(loaded.obstacle_track, result.obstacle_track)
    assert run_metrics(loaded) == met


def test_static_scenarios_report_no_moving_collision():
    met = run_metrics(run_scenario(load_scenario("three_zones").model_copy(
        update={"timing": load_scenario("three_zones").timing.model_copy(
            update={"duration": 0.5})}), "nominal", 0))
    assert met["collision_moving"] is False and met["min_clearance_moving"] is None


def _digest(result):
    return hashlib.sha256(np.ascontiguousarray(result.x).tobytes()
                          + np.ascontiguousarray(result.plan_x).tobytes()
                          + np.ascontiguousarray(result.stage1_offsets).tobytes()).hexdigest()


@pytest.mark.slow
def test_closed_loops_without_moving_obstacles_are_bit_identical_to_main():
    """Five library runs against the digests main computed before moving obstacles."""
    expected = json.loads((DATA / "static_identity.json").read_text())
    for key, digest in expected.items():
        name, controller, seed = key.split("/")
        assert _digest(run_scenario(name, controller, int(seed))) == digest, key


def test_the_map_and_the_gif_show_the_moving_obstacles(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from scenarios.reporting.plots.animation import save_gif
    from scenarios.reporting.plots.map import plot_map

    sc = load_scenario("crossing_slippery")
    short = sc.model_copy(update={"timing": sc.timing.model_copy(update={"duration": 1.0})})
    result = run_scenario(short, "drmpc", 0)
    fig = plot_map([result])
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any("moving obstacle track" in t for t in labels)
    track = [line for line in fig.axes[0].lines
             if line.get_label().startswith("moving obstacle track")][0]
    np.testing.assert_allclose(track.get_xydata(), result.obstacle_track[:, 0])
    path = save_gif(result, tmp_path / "run.gif", max_frames=3)
    assert path.stat().st_size > 0
