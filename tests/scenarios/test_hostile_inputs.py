"""Inputs of phase 2 that a hostile user found to end in a traceback or a hang (issue 9).

Each case was tried as a scenario file through `drmpc run` or through the library API the way
the notebooks use it (``parse_scenario`` then ``Scenario.model_copy(update=...)`` then
``run_scenario``). The files that must be refused are in the corpus
(``tests/corpus/make_corpus.py``); here are the ones that must run to the end (a planner
status instead of a crash) and the API path, which skips the file's validation.
"""

import numpy as np
import pytest

from drmpc.planning import Planner, PlanningMap
from scenarios.errors import ScenarioError
from scenarios.loop.closed_loop import run_scenario
from scenarios.schema.config import check_scenario, load_scenario, parse_scenario
from scenarios.schema.library import list_scenarios


def _doc(**tables):
    """A small goal-only scenario (the planner plans), 0.2 s, with ``tables`` merged in."""
    doc = {"name": "hostile",
           "road": {"edges": [{"normal": [0.0, 1.0], "offset": 1.0},
                              {"normal": [0.0, -1.0], "offset": 1.0}]},
           "zones": [{"name": "slippery", "e": [4.0, 0.0], "rectangle": [0.5, 1.5, -1.0, 1.0]}],
           "obstacles": [{"center": [1.2, 0.1], "radius": 0.2}],
           "start": {"pose": [0.0, 0.0, 0.0]}, "goal": {"position": [2.5, 0.0]},
           "noise": {"kind": "gaussian", "sigma": 0.5},
           "timing": {"duration": 0.2}, "learner": {"T0": 100},
           "controller": {"horizon": 5, "cruise_speed": 1.5}}
    for key, value in tables.items():
        if isinstance(value, dict) and isinstance(doc.get(key), dict):
            doc[key] = {**doc[key], **value}
        else:
            doc[key] = value
    return doc


def _plans(result):
    return [p["status"] for p in result.info["planner"]["plans"]]


# ------------------------------------------------------------------ runs that must finish
def test_an_edge_clearance_wider_than_the_road_is_a_planner_status_not_a_crash():
    # The free region of the planner is empty: shapely raised GEOSException on the NaN
    # bounds of the empty polygon ("Points of LinearRing do not form a closed linestring").
    # The start is free by the body radius: no path at that clearance (it read
    # start_in_collision), and the plan falls back to none (the body's radius alone).
    sc = parse_scenario(_doc(planner={"edge_clearance": 100.0}))
    r = run_scenario(sc, "drmpc", seed=0)
    assert _plans(r) and set(_plans(r)) == {"ok"}
    assert r.info["planner"]["plans"][0]["clearance"] == 0.0
    assert np.all(np.isfinite(r.x))


def test_a_tiny_plan_cost_over_the_whole_map_gives_no_negative_edge_and_a_plan():
    # plan_cost = 1e-300: length + (cost - 1) * inside rounds to about -1e-15 on some edges,
    # a negative cycle of the undirected graph on which A* never returned (a hang).
    world = PlanningMap(obstacles=[((1.2, 0.1), 0.2)], edges=[((0.0, 1.0), 1.0),
                                                               ((0.0, -1.0), 1.0)],
                        body_radius=0.2, clearance=0.1,
                        zones=[(np.array([[-10.0, -1.0], [10.0, -1.0], [10.0, 1.0],
                                          [-10.0, 1.0]]), 1e-300)])
    planner = Planner(world)
    weights = [d["weight"] for *_, d in planner._graph.edges(data=True)]
    assert weights and min(weights) >= 0.0        # checked first: a regression hangs below
    plan = planner.plan(np.array([0.0, 0.0]), np.array([2.5, 0.0]))
    assert plan.ok and plan.length >= 2.5
    sc = parse_scenario(_doc(zones=[{"name": "cheap", "e": [0.0, 0.0], "plan_cost": 1e-300,
                                     "rectangle": [-10.0, 10.0, -1.0, 1.0]}]))
    assert _plans(run_scenario(sc, "nominal", seed=0)) == ["ok"]


def test_the_figures_of_an_infinite_data_driven_radius_are_drawn(tmp_path):
    # T0 = 1 with radius_rule = "data": eps_hat = inf; the ambiguity figure raised "Axis
    # limits cannot be NaN or Inf" after result.npz and metrics.json had been written.
    from scenarios.reporting.plots import save_run_figures

    sc = parse_scenario(_doc(learner={"T0": 1, "radius_rule": "data"}))
    r = run_scenario(sc, "drmpc", seed=0)
    assert np.isinf(r.snapshot_radius).any()
    written = {p.name for p in save_run_figures(r, tmp_path)}
    assert {"map.png", "ambiguity.png", "learning.png", "clearance.png",
            "solve_times.png"} <= written
    assert all((tmp_path / name).stat().st_size > 0 for name in written)


# ------------------------------------------------------------------ the API path
def _copy(sc, section, **update):
    return sc.model_copy(update={section: getattr(sc, section).model_copy(update=update)})


@pytest.mark.parametrize(("section", "update", "field", "text"), [
    ("planner", {"check_every": 0}, "planner.check_every", "greater than or equal to 1"),
    ("planner", {"stall_window": 0.0}, "planner.stall_window", "greater than 0"),
    ("controller", {"risk": "bogus"}, "controller.risk", "Input should be"),
    ("learner", {"change_detection": {"recent": 500}}, "learner.change_detection.recent",
     "must be below T0 = 100"),
    ("goal", {"position": (1.2, 0.1)}, "goal.position", "overlaps obstacles[0]"),
    ("goal", {"finish_x": -1.0}, "goal.finish_x", "already past the finish line"),
    ("start", {"d0": (50.0, 50.0)}, "start.d0", "outside the robot's limits"),
])
def test_run_scenario_validates_a_model_copy_and_names_the_field(section, update, field, text):
    # model_copy(update=...) runs no validator: before, these ended in ZeroDivisionError,
    # AttributeError ('dict' object has no attribute 'enabled'), ConfigurationError, or a
    # run with an unreachable goal.
    sc = _copy(parse_scenario(_doc()), section, **update)
    with pytest.raises(ScenarioError) as err:
        run_scenario(sc, "drmpc", seed=0)
    line = str(err.value)
    assert line.startswith("scenario 'hostile': ") and f"field '{field}'" in line
    assert text in line and "\n" not in line


def test_check_scenario_leaves_every_valid_scenario_alone():
    # a validated scenario validates again to itself (so run_scenario never refuses one)
    for info in list_scenarios():
        sc = load_scenario(info.name)
        check_scenario(sc)
        assert parse_scenario(sc.model_dump()) == sc
    line = parse_scenario(_doc(goal={"finish_x": 2.0, "position": None}))
    check_scenario(line)
    assert parse_scenario(line.model_dump()) == line
