"""Hostile goal-only scenarios and planner inputs (issue 8's feature, after phase 2).

Two kinds of case, as in the rest of the corpus:

* files that must be refused: exit code 2 from ``drmpc run`` and ``drmpc compare``, one line
  naming the file and the field, no traceback, nothing written;
* files that are valid but have no solution, or sit at a corner of the planner's inputs: the
  run ends with exit code 0 and a documented outcome (the planner's ``no_path``, the goal
  not reached), never an exception, a hang or an absurd plan.

Each case names what it did before the fix where that differed (``before``).
"""

import copy
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from drmpc.planning import FinishLine, Planner, PlanningMap, PlanStatus
from drmpc.planning.visibility import MAX_ZONE_NODES, zone_node_count
from drmpc.planning.world import MAX_SEGMENTS
from robots.errors import ConfigurationError
from scenarios.cli import app
from scenarios.errors import ScenarioError
from scenarios.loop.closed_loop import run_scenario
from scenarios.loop.reference import PlannerReference
from scenarios.schema import schema_types
from scenarios.schema.config import load_scenario, parse_scenario

sys.path.insert(0, str(Path(__file__).resolve().parent))
from corpus_checks import assert_one_line, snapshot  # noqa: E402
from make_corpus import to_toml  # noqa: E402

runner = CliRunner()

ROAD = [{"normal": [0.0, 1.0], "offset": 1.0}, {"normal": [0.0, -1.0], "offset": 1.0}]
WALL = [{"center": [1.2, y], "radius": 0.3} for y in (-0.8, -0.3, 0.2, 0.7)]
"""Four overlapping discs across the 2 m road: no path, at any clearance."""

BASE = {"name": "hostile", "road": {"edges": ROAD},
        "obstacles": [{"center": [1.2, 0.1], "radius": 0.2}],
        "start": {"pose": [0.0, 0.0, 0.0]}, "goal": {"position": [2.5, 0.0]},
        "noise": {"kind": "gaussian", "sigma": 0.5},
        "timing": {"duration": 0.5}, "learner": {"T0": 100},
        "controller": {"horizon": 5, "cruise_speed": 1.5}}


def doc(**tables):
    """``BASE`` with tables merged in (a value None deletes the key)."""
    d = copy.deepcopy(BASE)
    for key, value in tables.items():
        if isinstance(value, dict) and isinstance(d.get(key), dict):
            merged = {**d[key], **value}
            d[key] = {k: v for k, v in merged.items() if v is not None}
        else:
            d[key] = value
    return d


def _square_zone(half: float) -> dict:
    return {"name": "costly", "e": [0.0, 0.0], "plan_cost": 2.0,
            "rectangle": [-half, half, -half, half]}


def _polygon(cx: float, cy: float, r: float, k: int) -> list:
    return [[cx + r * math.cos(2 * math.pi * i / k), cy + r * math.sin(2 * math.pi * i / k)]
            for i in range(k)]


def _wide_road(half: float) -> list:
    return [{"normal": [0.0, 1.0], "offset": half}, {"normal": [0.0, -1.0], "offset": half}]


# (name, document, field, message fragment, why / before)
REFUSED = [
    ("stall-window-below-a-period", doc(planner={"stall_window": 0.01}),
     "planner.stall_window", "must be at least one MPC period",
     "before: accepted; the planner kept one position and never checked blocked, strayed "
     "or stalled"),
    ("stall-window-tiny", doc(planner={"stall_window": 1e-300}), "planner.stall_window",
     "must be at least one MPC period", "before: accepted, every replanning check off"),
    ("cost-zone-400-m-square", doc(road={"edges": _wide_road(200.0)},
                                   zones=[_square_zone(200.0)]),
     "zones", "graph nodes on the boundaries",
     "before: 1598 nodes, 12 s CPU to build, 3.9 s a plan (and hours at 2 km)"),
    ("cost-zones-32-of-256-vertices",
     doc(road={"edges": _wide_road(50.0)},
         zones=[{"name": f"z{i}", "e": [0.0, 0.0], "plan_cost": 2.0,
                 "polygon": _polygon(-40 + 10 * (i % 8), -30 + 20 * (i // 8), 4.0, 256)}
                for i in range(32)]),
     "zones", "graph nodes on the boundaries",
     "before: exit 1, numpy MemoryError (1.4 GiB array) after 14 s"),
    ("finish-line-beyond-the-road-end",
     doc(road={"edges": ROAD + [{"normal": [1.0, 0.0], "offset": 2.0}]},
         goal={"position": None, "finish_x": 2.5}),
     "goal.position", "it defaults to (finish_x, p_y of the start)",
     "before: the same field, without saying the position was the default marker"),
    ("goal-beyond-the-road-end",
     doc(road={"edges": ROAD + [{"normal": [1.0, 0.0], "offset": 2.0}]}),
     "goal.position", "crosses road.edges[2]", "a road that ends before the goal"),
    ("road-narrower-than-the-body",
     doc(road={"edges": [{"normal": [0.0, 1.0], "offset": 0.1},
                         {"normal": [0.0, -1.0], "offset": 0.1}]}),
     "start.pose", "crosses road.edges[0]", "no place on the road fits the body"),
    ("road-empty", doc(road={"edges": [{"normal": [0.0, 1.0], "offset": -1.0},
                                       {"normal": [0.0, -1.0], "offset": -1.0}]}),
     "start.pose", "crosses road.edges[0]", "edges that exclude each other"),
    ("finish-line-at-the-start", doc(goal={"position": None, "finish_x": 0.0}),
     "goal.finish_x", "already past the finish line", "p_x = finish_x at the start"),
    ("goal-neither-point-nor-line", doc(goal={"position": None}), "goal.position",
     "give the goal's position, a finish line", "a goal table with a tolerance only"),
    ("goal-point-before-the-line", doc(goal={"position": [2.0, 0.0], "finish_x": 2.5}),
     "goal.position", "must be >= finish_x", "a marker outside the goal set"),
    ("path-of-one-point", doc(goal={"path": [[2.5, 0.0]]}), "goal.path",
     "at least 2 waypoints", "a path of one waypoint"),
    ("path-and-line-short", doc(goal={"position": None, "finish_x": 2.5,
                                      "path": [[0.0, 0.0], [2.0, 0.0]]}),
     "goal.path", "before the finish line", "a drawn path that stops before the line"),
    ("plan-cost-zero", doc(zones=[{**_square_zone(1.0), "plan_cost": 0.0}]),
     "zones[0].plan_cost", "greater than 0", "a free zone (zero-weight edges)"),
    ("plan-cost-negative", doc(zones=[{**_square_zone(1.0), "plan_cost": -1.0}]),
     "zones[0].plan_cost", "greater than 0", "a negative cycle for the search"),
    ("plan-cost-inf", doc(zones=[{**_square_zone(1.0), "plan_cost": math.inf}]),
     "zones[0].plan_cost", "finite number", "an infinite weight"),
    ("plan-cost-nan", doc(zones=[{**_square_zone(1.0), "plan_cost": math.nan}]),
     "zones[0].plan_cost", "finite number", "NaN passes every comparison"),
    ("plan-cost-above-bound", doc(zones=[{**_square_zone(1.0), "plan_cost": 1e6}]),
     "zones[0].plan_cost", "less than or equal to 100", "beyond MAX_ZONE_COST"),
    ("d0-nan", doc(start={"d0": [math.nan, 0.0]}), "start.d0[0]", "finite number",
     "a NaN wheel speed"),
    ("d0-one-number", doc(start={"d0": [1.0]}), "start.d0[1]", "Field required",
     "one wheel"),
    ("d0-three-numbers", doc(start={"d0": [1.0, 1.0, 1.0]}), "start.d0",
     "at most 2 items", "three wheels"),
    ("d0-a-string", doc(start={"d0": "fast"}), "start.d0", "valid tuple", "a word"),
    ("d0-reverse-on-forward-wheels", doc(start={"d0": [-1.0, 1.0]},
                                         robot={"wheel_speed_min": 0.0}),
     "start.d0", "outside the robot's limits", "below wheel_speed_min = 0"),
    ("d0-beyond-the-maximum", doc(start={"d0": [21.0, 0.0]}), "start.d0",
     "outside the robot's limits", "above wheel_speed_max = 20"),
    ("obstacle-radius-zero", doc(obstacles=[{"center": [1.2, 0.1], "radius": 0.0}]),
     "obstacles[0].radius", "greater than 0", "a point obstacle"),
    ("obstacles-33", doc(obstacles=[{"center": [1.0 + 0.5 * i, 5.0], "radius": 0.1}
                                    for i in range(33)]),
     "obstacles", "at most 32 items", "beyond MAX_OBSTACLES"),
    ("clearance-negative", doc(planner={"clearance": -0.1}), "planner.clearance",
     "greater than or equal to 0", "a negative clearance"),
    ("clearance-nan", doc(planner={"clearance": math.nan}), "planner.clearance",
     "finite number", "NaN clearance"),
    ("edge-clearance-inf", doc(planner={"edge_clearance": math.inf}),
     "planner.edge_clearance", "finite number", "an infinite edge clearance"),
    ("check-every-zero", doc(planner={"check_every": 0}), "planner.check_every",
     "greater than or equal to 1", "a modulo by zero"),
    ("stall-speed-negative", doc(planner={"stall_speed": -1.0}), "planner.stall_speed",
     "greater than or equal to 0", "never a stall"),
    ("max-deviation-zero", doc(planner={"max_deviation": 0.0}), "planner.max_deviation",
     "greater than 0", "always off the path"),
    ("stall-clearance-nan", doc(planner={"stall_clearance": math.nan}),
     "planner.stall_clearance", "finite number", "NaN clearance steps"),
    ("goal-position-inf", doc(goal={"position": [math.inf, 0.0]}), "goal.position[0]",
     "finite number", "a goal at infinity"),
    ("finish-x-nan", doc(goal={"position": None, "finish_x": math.nan}), "goal.finish_x",
     "finite number", "a NaN finish line"),
]


@pytest.mark.parametrize(("name", "document", "field", "message", "why"), REFUSED,
                         ids=[c[0] for c in REFUSED])
def test_a_goal_only_file_is_refused_with_one_line(name, document, field, message, why,
                                                    tmp_path, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    path = work / f"{name}.toml"
    path.write_text(to_toml(document))
    monkeypatch.chdir(work)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert_one_line(str(err.value), [str(path), f"field '{field}'", message], name)
    before = snapshot(work)
    for args in (["run", str(path), "-o", str(work / "out")],
                 ["compare", str(path), "--seeds", "2", "--scheduler", "synchronous",
                  "--out", str(work / "out")]):
        result = runner.invoke(app, args)
        assert result.exit_code == 2, (args, result.output, result.exception)
        assert result.exception is None or isinstance(result.exception, SystemExit)
        assert_one_line(result.stderr, ["error: ", str(path), f"field '{field}'", message],
                        f"{args[0]} {name}")
        assert snapshot(work) == before, f"{args[0]} {name} wrote something"


# ------------------------------------------------------------------ valid, no solution
def _cli_run(tmp_path, name, document, controller="nominal"):
    path = tmp_path / f"{name}.toml"
    path.write_text(to_toml(document))
    out = tmp_path / "out"
    result = runner.invoke(app, ["run", str(path), "-c", controller, "-o", str(out),
                                 "--no-figures"])
    assert result.exit_code == 0, (result.output, result.exception)
    assert "Traceback" not in result.stderr
    assert {p.name for p in out.iterdir()} == {"metrics.json", "result.json", "result.npz",
                                              "timeseries.csv"}
    metrics = json.loads((out / "metrics.json").read_text())
    plans = json.loads((out / "result.json").read_text())["info"]["planner"]["plans"]
    return metrics, plans


@pytest.mark.parametrize(("name", "document"), [
    ("wall-across-the-road", doc(obstacles=WALL, timing={"duration": 3.0})),
    ("wall-before-a-finish-line", doc(obstacles=WALL, timing={"duration": 3.0},
                                      goal={"position": None, "finish_x": 2.5})),
    ("gap-narrower-than-the-body",
     doc(obstacles=[{"center": [1.2, 0.55], "radius": 0.4},        # 0.3 m between them
                    {"center": [1.2, -0.55], "radius": 0.4}], timing={"duration": 3.0})),
    ("obstacle-filling-the-road-width", doc(obstacles=[{"center": [1.2, 0.0], "radius": 0.6}],
                                            timing={"duration": 3.0})),
    ("finish-line-inside-the-wall", doc(obstacles=WALL, timing={"duration": 3.0},
                                        goal={"position": [2.5, 0.0], "finish_x": 1.2})),
])
def test_no_path_is_the_planners_status_and_the_run_does_not_arrive(name, document,
                                                                     tmp_path):
    metrics, plans = _cli_run(tmp_path, name, document)
    assert metrics["plan_status"] == "no_path" and plans[0]["status"] == "no_path"
    # the retries find no path either (or the body already touches the wall, where the
    # nominal MPC tracking the straight line to the goal pushed it)
    assert {p["status"] for p in plans} <= {"no_path", "start_in_collision"}
    assert [p["reason"] for p in plans] == ["initial"] + ["retry"] * (len(plans) - 1)
    assert len(plans) == 6                     # 3 s = 60 periods, a retry every 10
    assert metrics["reached_goal"] is False and metrics["time_to_goal"] is None


@pytest.mark.parametrize(("name", "document"), [
    # before the clearance fallback: "no_path" (and before that "start_in_collision",
    # although the start is free: the escape found no room)
    ("clearance-wider-than-the-road", doc(planner={"clearance": 100.0},
                                          timing={"duration": 3.0})),
    ("edge-clearance-wider-than-the-road", doc(planner={"edge_clearance": 100.0},
                                               timing={"duration": 3.0})),
])
def test_a_clearance_wider_than_the_road_falls_back_to_the_body_radius(name, document,
                                                                       tmp_path):
    metrics, plans = _cli_run(tmp_path, name, document)
    assert metrics["plan_status"] == "ok"
    assert plans[0]["status"] == "ok" and plans[0]["clearance"] == 0.0
    assert metrics["collision"] is False


def test_a_stalled_run_without_a_path_is_recorded_as_stalled(tmp_path):
    metrics, plans = _cli_run(tmp_path, "wall-5s", doc(obstacles=WALL,
                                                        timing={"duration": 5.0}), "drmpc")
    assert metrics["plan_status"] == "no_path"
    assert metrics["reached_goal"] is False and metrics["stalled"] is True
    assert metrics["collision"] is False


@pytest.mark.parametrize(("name", "document"), [
    ("goal-in-the-clearance-margin", doc(goal={"position": [1.2, 0.75]})),
    ("goal-in-obstacle-and-edge-margins", doc(goal={"position": [2.5, 0.79]})),
    ("start-in-the-clearance-margin", doc(start={"pose": [1.2, -0.5, 0.0]},
                                          goal={"position": [2.5, -0.5]})),
    ("start-in-the-edge-margin", doc(start={"pose": [0.0, 0.79, 0.0]})),
    ("overlapping-obstacles", doc(obstacles=[{"center": [1.2, 0.1], "radius": 0.3},
                                             {"center": [1.3, 0.1], "radius": 0.3},
                                             {"center": [1.2, 0.1], "radius": 0.3}])),
    ("obstacle-across-an-edge", doc(obstacles=[{"center": [1.2, 1.0], "radius": 0.5}])),
    ("obstacle-off-the-road", doc(obstacles=[{"center": [1.2, 5.0], "radius": 0.5}])),
    ("obstacle-radius-tiny", doc(obstacles=[{"center": [1.2, 0.1], "radius": 1e-300}],
                                 robot={"body_radius": 0.0}, planner={"clearance": 0.0})),
    ("finish-line-and-a-point", doc(goal={"position": [2.6, 0.5], "finish_x": 2.5})),
    ("single-edge", doc(road={"edges": ROAD[:1]})),
    ("no-edges", doc(road={"edges": []}, obstacles=WALL)),
    ("check-every-at-its-bound", doc(planner={"check_every": 20000})),
    ("stall-window-at-its-bound", doc(planner={"stall_window": 3600.0})),
])
def test_a_corner_of_the_planners_inputs_plans_a_path(name, document, tmp_path):
    metrics, plans = _cli_run(tmp_path, name, document)
    assert plans[0]["status"] == "ok" and metrics["plan_status"] == "ok"
    assert metrics["collision"] is False
    path = np.asarray(plans[0]["path"])
    assert np.isfinite(path).all() and plans[0]["length"] < 10.0     # the way is ~2.5-3 m


def test_a_goal_within_tolerance_of_the_start_is_reached_at_once(tmp_path):
    metrics, plans = _cli_run(tmp_path, "goal-at-start", doc(goal={"position": [0.1, 0.0]}))
    assert metrics["reached_goal"] is True and metrics["time_to_goal"] == 0.0
    assert plans == []


# ------------------------------------------------------------------ planner guards (API)
def test_more_clearance_after_a_stall_does_not_escape_farther_than_the_goal():
    # before: stall_clearance = 100 on a 2 m road planned a 100 m escape keeping the body
    # radius alone (start -> (102, -0.7) -> goal); the robot drove past the goal and missed
    # (the clearance set by hand: its default is 0 since the run budget, issue 17)
    sc = parse_scenario(doc(planner={"stall_speed": 100.0, "stall_clearance": 100.0,
                                     "check_every": 1, "clearance": 0.1},
                            timing={"duration": 3.0}))
    r = run_scenario(sc, "nominal", seed=0)
    plans = r.info["planner"]["plans"]
    assert any("stalled" in p["reason"] for p in plans)
    assert all(p["status"] == "ok" and p["length"] < 10.0 for p in plans)
    assert all(p["clearance"] == pytest.approx(0.1) for p in plans)
    assert r.info["planner"] and np.isfinite(r.x).all()
    ref = PlannerReference.for_scenario(sc, 1.5)
    big = ref._planner(1).replan(ref.planner.plan([1.28, -0.45], ref.goal), [1.28, -0.45])
    assert big.ok and big.escape_start and big.escape_goal and big.length > 100.0
    assert ref._escapes_away(big)


def test_a_stall_window_below_a_period_still_checks_the_path():
    # the API path, which skips the schema: the history keeps two positions at least
    # (before: one, so the blocked / strayed / stalled checks never ran)
    from scenarios.loop.instant import Instant

    sc = parse_scenario(doc())
    base = PlannerReference.for_scenario(sc, 1.5)
    criteria = type(base.criteria)(window=1e-6, max_deviation=0.5)
    ref = PlannerReference(base.planner, base.goal, 5, 0.05, 1.5, check_every=1,
                           criteria=criteria)
    assert ref._history.maxlen == 2

    def now(x, j):
        return Instant(j=j, k=50 * j, x=np.asarray(x, dtype=float), d_held=np.zeros(2),
                       alpha_star=np.zeros(3))

    ref(now([0.0, 0.0, 0.0], 0))                           # plans, history cleared
    ref(now([0.05, 0.0, 0.0], 1))
    off = ref(now([0.5, 0.9, 0.0], 2))                     # 0.9 m off the path
    assert off.extra["replan"] == 1.0
    assert "off_path" in ref.summary()["planner"]["plans"][-1]["reason"]


def test_a_failed_escape_is_no_path_and_a_body_overlap_is_a_collision():
    edges = [((0.0, 1.0), 1.0), ((0.0, -1.0), 1.0)]
    wide = Planner(PlanningMap([((1.2, 0.1), 0.2)], edges, 0.2, clearance=100.0))
    assert wide.plan([0.0, 0.0], [2.5, 0.0]).status is PlanStatus.NO_PATH
    assert wide.plan([0.0, 0.0], FinishLine(2.5)).status is PlanStatus.NO_PATH
    hard = Planner(PlanningMap([((1.2, 0.1), 0.2)], edges, 0.2))
    assert hard.plan([1.2, 0.3], [2.5, 0.0]).status is PlanStatus.START_IN_COLLISION
    assert hard.plan([0.0, 0.0], [1.2, 0.3]).status is PlanStatus.GOAL_IN_COLLISION


def test_the_zone_node_limit_is_the_schemas_and_the_planner_refuses_more():
    assert schema_types.MAX_ZONE_NODES == MAX_ZONE_NODES
    edges = [((0.0, 1.0), 200.0), ((0.0, -1.0), 200.0)]
    square = np.array([[-200.0, -200.0], [200.0, -200.0], [200.0, 200.0], [-200.0, 200.0]])
    world = PlanningMap([], edges, 0.2, zones=[(square, 2.0)])
    c0 = time.thread_time()
    assert zone_node_count(world) > MAX_ZONE_NODES
    with pytest.raises(ConfigurationError, match="graph nodes on the boundaries"):
        Planner(world)
    assert time.thread_time() - c0 < 5.0          # refused before any pair is tested
    # a long zone on a narrow road keeps few nodes (those inside the road) and is accepted
    strip = np.array([[-900.0, -1.0], [900.0, -1.0], [900.0, 1.0], [-900.0, 1.0]])
    narrow = PlanningMap([], [((0.0, 1.0), 1.0), ((0.0, -1.0), 1.0)], 0.2,
                         zones=[(strip, 2.0)])
    assert zone_node_count(narrow) <= MAX_ZONE_NODES
    assert Planner(narrow).plan([0.0, 0.0], [5.0, 0.0]).ok


def test_segments_are_bounded():
    edges = [((0.0, 1.0), 1.0), ((0.0, -1.0), 1.0)]
    with pytest.raises(ConfigurationError, match=f"at most {MAX_SEGMENTS}"):
        PlanningMap([((1.2, 0.1), 0.2)], edges, 0.2, segments=10 ** 6)   # before: a hang
    assert Planner(PlanningMap([((1.2, 0.1), 0.2)], edges, 0.2,
                               segments=MAX_SEGMENTS)).plan([0.0, 0.0], [2.5, 0.0]).ok


def test_the_blocked_tangent_pairs_are_the_full_matrix_ones():
    def full(p):
        xy, u = p._xy, p._radial
        dx = xy[None, :, 0] - xy[:, None, 0]
        dy = xy[None, :, 1] - xy[:, None, 1]
        cross = np.abs(dx * u[:, None, 1] - dy * u[:, None, 0])
        ok = (cross >= (p._cos - 1e-9) * np.hypot(dx, dy)) | np.isnan(u[:, None, 0])
        ok &= ok.T
        return np.nonzero(np.triu(ok, 1))

    rng = np.random.default_rng(3)
    edges = [((0.0, 1.0), 3.0), ((0.0, -1.0), 3.0)]
    for t in range(8):
        k = int(rng.integers(0, 30))
        centres = np.column_stack([rng.uniform(0, 20, k), rng.uniform(-3, 3, k)])
        zones = [([[2.0, -3.0], [6.0, -3.0], [6.0, 3.0], [2.0, 3.0]], 2.0)] if t % 2 else []
        p = Planner(PlanningMap([(c, rng.uniform(0.1, 0.6)) for c in centres], edges, 0.2,
                                zones=zones, segments=int(rng.integers(8, 40))))
        got, want = p._tangent_pairs(), full(p)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])


@pytest.mark.slow
def test_two_hundred_obstacles_plan_in_seconds_of_cpu():
    # the schema allows 32; the API takes any number. Measured: 5749 nodes, 3.5 s CPU to
    # build (0.29 GB peak; the full (V, V) matrices were 0.26 GB each), 0.09 s a plan
    rng = np.random.default_rng(0)
    centres = np.column_stack([rng.uniform(1, 99, 200), rng.uniform(-9, 9, 200)])
    world = PlanningMap([(c, 0.2) for c in centres], [((0.0, 1.0), 10.0),
                                                      ((0.0, -1.0), 10.0)], 0.2)
    planner = Planner(world)
    plan = planner.plan([0.0, 0.0], [99.5, 0.0])
    assert planner.build_cpu_time < 60.0 and plan.cpu_time < 10.0
    assert plan.status in (PlanStatus.OK, PlanStatus.NO_PATH)
    line = planner.plan([0.0, 0.0], FinishLine(99.0))
    assert line.cpu_time < 10.0
