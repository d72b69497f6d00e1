"""Robot kinds in the application: the registry, the generic plant, the bicycle end to end."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from typer.testing import CliRunner

from robots import PYMATH, Bicycle, Unicycle
from scenarios.cli import app
from scenarios.loop.build import build_learner, build_noise, build_plant, build_zone_map, plant_rng
from scenarios.schema.config import load_scenario
from scenarios.schema.library import library_path, list_scenarios
from scenarios.schema.robot_kinds import ROBOT_KINDS, robot_of
from scenarios.sim.plant import Plant, UnicycleParams, UnicyclePlant

runner = CliRunner()


@pytest.fixture()
def short_bicycle(tmp_path):
    """The library's bicycle scenario cut to its first 3 s, as a file."""
    text = library_path("bicycle_sand").read_text()
    text = re.sub(r"(?m)^duration = .*$", "duration = 3.0", text)
    text = re.sub(r'(?m)^name = ".*"$', 'name = "bike"', text)
    path = tmp_path / "bike.toml"
    path.write_text(text)
    return path


def test_every_existing_scenario_is_a_unicycle_and_the_kind_selects_the_robot():
    kinds = {e.name: load_scenario(e.name).robot.kind for e in list_scenarios()}
    assert {k for n, k in kinds.items() if n != "bicycle_sand"} == {"unicycle"}
    assert kinds["bicycle_sand"] == "bicycle"
    bike = load_scenario("bicycle_sand")
    assert robot_of(bike) == Bicycle(h=bike.timing.h, wheelbase=bike.robot.wheelbase)
    uni = load_scenario("three_zones")
    assert robot_of(uni) == Unicycle(h=uni.timing.h, r=uni.robot.r, R=uni.robot.R)
    assert set(ROBOT_KINDS) == {"unicycle", "bicycle"}


def test_the_generic_plant_steps_the_unicycle_bit_for_bit_like_its_fast_path():
    sc = load_scenario("three_zones")
    robot = robot_of(sc)
    noise = build_noise(sc.noise, robot.n)
    fast = UnicyclePlant(UnicycleParams(h=robot.h, r=robot.r, R=robot.R), build_zone_map(sc),
                         noise, plant_rng(7))
    generic = Plant(robot, build_zone_map(sc), noise, plant_rng(7))
    D = np.column_stack([np.linspace(5, 15, 400), np.linspace(12, 6, 400)])
    x0 = np.array([2.5, 0.1, 0.2])       # crosses into the slippery zone
    X_fast, X_gen = fast.simulate(x0, D), generic.simulate(x0, D)
    assert np.array_equal(X_fast, X_gen)
    assert type(build_plant(sc, 0)) is UnicyclePlant


def test_the_bicycle_plant_is_the_robot_step_plus_h_w():
    sc = load_scenario("bicycle_sand")
    plant = build_plant(sc, 3)
    assert type(plant) is Plant and isinstance(plant.robot, Bicycle)
    twin = build_plant(sc, 3)
    x, d = np.array([1.6, 0.0, 0.1]), np.array([0.5, 0.05])     # inside the sand zone
    X = plant.simulate(x, np.tile(d, (3, 1)))
    e = np.asarray(sc.zones[0].e)
    for k in range(3):
        w = twin.next_noise()
        want = np.asarray(plant.robot.step(X[k], d, e, PYMATH)) + sc.timing.h * w
        assert np.array_equal(X[k + 1], want)


def test_the_bicycle_learner_learns_the_sand():
    """On the sand zone (speed gain -0.3 = 0.6 x the second predictor's -0.5) the learner's
    weights approach alpha* = (0.4, 0.6, 0) after a second of driving there."""
    sc = load_scenario("bicycle_sand")
    plant, learner = build_plant(sc, 0), build_learner(sc)
    alpha_star = learner.predictors.alpha_star(tuple(sc.zones[0].e))
    np.testing.assert_allclose(alpha_star, [0.4, 0.6, 0.0], atol=1e-12)
    rng = np.random.default_rng(1)
    D = np.column_stack([0.5 + 0.1 * rng.standard_normal(1000),
                         0.1 * rng.standard_normal(1000)])
    X = plant.simulate(np.array([1.6, 0.0, 0.0]), D)
    learner.update_many(X, D)
    assert np.abs(learner.alpha - alpha_star).max() < 0.1


def test_drmpc_run_and_compare_drive_the_bicycle(short_bicycle, tmp_path):
    out = tmp_path / "run"
    result = runner.invoke(app, ["run", str(short_bicycle), "-c", "drmpc", "-o", str(out)])
    assert result.exit_code == 0, result.output
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["collision"] is False
    saved = json.loads((out / "result.json").read_text())
    assert saved["info"]["scenario"]["robot"]["kind"] == "bicycle"
    x = np.load(out / "result.npz")["x"]
    assert x[-1, 0] > 1.2                   # 3 s at about 0.6 m/s, through the sand
    cmp = tmp_path / "cmp"
    result = runner.invoke(app, ["compare", str(short_bicycle), "--controllers",
                                 "nominal,drmpc", "--seeds", "2", "--scheduler", "synchronous",
                                 "--out", str(cmp)])
    assert result.exit_code == 0, result.output
    assert len(sorted((cmp / "runs").glob("bike-*/*/seed_*/metrics.json"))) == 4
    table = (cmp / "comparison.md").read_text()
    assert "| nominal |" in table and "| drmpc |" in table
    assert (cmp / "report.html").stat().st_size > 0


def test_a_new_robot_kind_is_one_registry_line(monkeypatch):
    """The recipe of docs/architecture.md: a RobotModel class and one RobotKind line run the
    closed loop (the generic plant, predictors and model; no InputsForPath: the warm start
    gives states only). The class here is a differential drive written from scratch with its
    own parameters read from the [robot] table (r and R), stepped at 1 ms."""
    from dataclasses import dataclass
    from types import MappingProxyType
    from typing import ClassVar

    import scenarios.schema.robot_kinds as kinds
    from scenarios.analysis.evaluation import run_metrics
    from scenarios.loop.closed_loop import closed_loop
    from scenarios.loop.controllers import build_controller

    @dataclass(frozen=True)
    class Skid:
        h: float = 1e-3
        r: float = 0.15
        R: float = 0.4
        n: ClassVar[int] = 3
        n_input: ClassVar[int] = 2
        n_road: ClassVar[int] = 2
        angle_components: ClassVar[tuple[int, ...]] = (2,)
        position_components: ClassVar[tuple[int, ...]] = (0, 1)
        heading_component: ClassVar[int | None] = 2

        def step(self, x, d, e, ns):
            v = 0.5 * self.r * (d[0] + d[1] + e[0])
            w = 0.5 * self.r / self.R * (d[1] - d[0] + e[1])
            return ns.stack([x[0] + self.h * v * ns.cos(x[2]),
                             x[1] + self.h * v * ns.sin(x[2]), x[2] + self.h * w])

    monkeypatch.setattr(kinds, "ROBOT_KINDS", MappingProxyType(
        {**kinds.ROBOT_KINDS, "skid": kinds.RobotKind("skid", Skid, ("r", "R"),
                                                       ((0.0, 0.0), (10.0, 0.0), (0.0, 10.0)))}))
    sc = load_scenario("three_zones")
    sc = sc.model_copy(update={
        "robot": sc.robot.model_copy(update={"kind": "skid"}),
        "timing": sc.timing.model_copy(update={"duration": 1.0})})
    assert type(build_plant(sc, 0)) is Plant and isinstance(robot_of(sc), Skid)
    result = closed_loop(sc, build_controller("nominal", sc, 0), 0)
    assert result.x.shape == (20 * 50 + 1, 3) and not run_metrics(result)["collision"]
    assert result.x[-1, 0] > 0.5            # it drove forwards along the path
