"""The reference planner in the closed loop (issue 8): schema, reference, loop and metrics."""

import dataclasses
import json

import numpy as np
import pytest

from scenarios.analysis import evaluation as ev
from scenarios.errors import ScenarioError
from scenarios.loop.closed_loop import closed_loop, run_scenario
from scenarios.loop.controllers import build_controller
from scenarios.loop.instant import Instant
from scenarios.loop.policies import MPCPolicy
from scenarios.loop.reference import PlannerReference, ScenarioReference, Target, scenario_reference
from scenarios.loop.result import ClosedLoopResult
from scenarios.reporting.tables import aggregate, summary_lines
from scenarios.schema.config import load_scenario, parse_scenario


def _doc(**goal):
    """A small valid scenario document with the given ``[goal]`` table."""
    return {"name": "t", "road": {"edges": [{"normal": [0.0, 1.0], "offset": 1.5},
                                            {"normal": [0.0, -1.0], "offset": 1.5}]},
            "obstacles": [{"center": [3.0, 0.0], "radius": 0.4}],
            "start": {"pose": [0.0, 0.0, 0.0]}, "goal": goal,
            "noise": {"kind": "gaussian", "sigma": 0.5}}


def _with(sc, **tables):
    data = sc.model_dump()
    for table, values in tables.items():
        data[table].update(values)
    return type(sc).model_validate(data)


def _now(x, j=1):
    x = np.asarray(x, dtype=float)
    return Instant(j=j, k=50 * j, x=x, d_held=np.zeros(2), alpha_star=np.zeros(3))


# ------------------------------------------------------------------ schema
def test_a_goal_is_a_point_or_a_finish_line_with_a_marker():
    point = parse_scenario(_doc(position=[6.0, 0.0]))
    assert point.goal.finish_x is None and point.planner.enabled
    line = parse_scenario(_doc(finish_x=6.0))
    assert line.goal.position == (6.0, 0.0)            # the marker: (finish_x, start p_y)
    np.testing.assert_array_equal(line.goal.reached(np.array([[5.99, 0.0], [6.0, 9.0]])),
                                  [False, True])
    np.testing.assert_array_equal(point.goal.reached(np.array([[5.85, 0.1], [5.7, 0.0]])),
                                  [True, False])
    # the dumped scenario (as stored in every result) validates to the same scenario
    assert parse_scenario(line.model_dump(mode="json")) == line


@pytest.mark.parametrize(("goal", "field", "text"), [
    ({}, "goal.position", "give the goal's position, a finish line"),
    ({"finish_x": -1.0}, "goal.finish_x", "already past the finish line"),
    ({"finish_x": 6.0, "position": [5.0, 0.0]}, "goal.position", "must be >= finish_x"),
    ({"finish_x": 6.0, "path": [[0.0, 0.0], [5.0, 1.0]]}, "goal.path",
     "before the finish line"),
    ({"finish_x": 3.0}, "goal.position", "overlaps obstacles[0]"),
])
def test_bad_goals_are_refused_by_field(goal, field, text):
    with pytest.raises(ScenarioError, match=rf"field '{field}'.*{text}".replace("[", r"\[")):
        parse_scenario(_doc(**goal))


def test_d0_must_be_a_pair_of_wheel_speeds_within_the_limits():
    doc = _doc(position=[6.0, 0.0])
    doc["start"]["d0"] = [5.0, 6.0]
    assert parse_scenario(doc).start.d0 == (5.0, 6.0)
    doc["robot"] = {"wheel_speed_min": 0.0}
    doc["start"]["d0"] = [-1.0, 6.0]
    with pytest.raises(ScenarioError, match=r"field 'start.d0'.*outside the robot's limits"):
        parse_scenario(doc)


def test_planner_and_zone_cost_fields_are_bounded():
    doc = _doc(position=[6.0, 0.0])
    doc["zones"] = [{"name": "z", "e": [4.0, 0.0], "rectangle": [1.0, 2.0, -1.5, 1.5],
                     "plan_cost": 1000.0}]
    with pytest.raises(ScenarioError, match=r"field 'zones\[0\].plan_cost'"):
        parse_scenario(doc)
    doc["zones"][0]["plan_cost"] = 3.0
    doc["planner"] = {"clearance": -0.1}
    with pytest.raises(ScenarioError, match=r"field 'planner.clearance'"):
        parse_scenario(doc)
    doc["planner"] = {"check_every": 0}
    with pytest.raises(ScenarioError, match=r"field 'planner.check_every'"):
        parse_scenario(doc)
    doc["planner"] = {"clearance": 0.05, "edge_clearance": 0.0}
    ref = PlannerReference.for_scenario(parse_scenario(doc), 1.0)
    world = ref.planner.world
    assert world.clearance == 0.05 and world.edge_clearance == 0.0
    np.testing.assert_array_equal(world.zone_costs, [3.0])


def test_which_reference_each_scenario_gets():
    drawn = load_scenario("three_zones")
    assert isinstance(scenario_reference(drawn, 1.5), ScenarioReference)
    assert scenario_reference(drawn, 1.5).guide is not None
    assert scenario_reference(_with(drawn, planner={"guide": False}), 1.5).guide is None
    goal_only = load_scenario("three_zones_goal")
    assert isinstance(scenario_reference(goal_only, 1.5), PlannerReference)
    straight = scenario_reference(_with(goal_only, planner={"enabled": False}), 1.5)
    assert isinstance(straight, ScenarioReference) and straight.path is None
    np.testing.assert_array_equal(straight(_now([0.0, 0.0, 0.0])), [11.0, 0.0])


# ------------------------------------------------------------------ the planner's reference
@pytest.fixture
def goal_only():
    """three_zones_goal, its planner checking every 5 periods (default 10)."""
    return _with(load_scenario("three_zones_goal"), planner={"check_every": 5})


def test_the_first_call_plans_and_later_calls_track_the_same_path(goal_only):
    ref = PlannerReference.for_scenario(goal_only, 1.5)
    first = ref(_now([0.0, 0.0, 0.0]))
    assert isinstance(first, Target) and first.guide is ref.plan and ref.plan.ok
    assert first.positions.shape == (11, 2) and first.poses.shape == (10, 3)
    assert first.extra["replan"] == 0.0 and first.extra["plan_cpu_time"] > 0.0
    # stage j is j * 1.5 m/s * 0.05 s along the path
    s = np.cumsum(np.linalg.norm(np.diff(first.positions, axis=0), axis=1))
    np.testing.assert_allclose(s, 0.075 * np.arange(1, 11), atol=1e-9)
    second = ref(_now([0.07, -0.01, -0.1], j=2))
    assert second.guide is ref.plan and second.poses is None
    assert len(ref.summary()["planner"]["plans"]) == 1
    ref.reset()
    assert ref.plan is None and ref.summary()["planner"]["plans"] == []


@pytest.mark.parametrize("name", ["three_zones_goal", "obstacle_row"])
def test_the_stage_positions_are_plan_reference_exactly(name):
    """The reference's per-period fast path equals plan_reference (a point, a finish line)."""
    from drmpc.planning import plan_reference

    sc = load_scenario(name)
    ref = PlannerReference.for_scenario(sc, 1.5)
    rng = np.random.default_rng(4)
    x = np.array([0.0, 0.0, 0.0])
    for j in range(1, 60):
        target = ref(_now(x, j))
        want = plan_reference(ref.plan, x, ref.horizon, ref.dt, ref.speed,
                              extend=ref.plan.finish_line)
        np.testing.assert_array_equal(target.positions[1:], want)
        np.testing.assert_array_equal(target.positions[0], x[:2])
        x = np.append(want[0] + rng.normal(0.0, 0.01, 2), 0.0)
    assert x[0] > 3.0                                        # it went along the path


def test_a_robot_that_stops_makes_the_reference_plan_again(goal_only):
    ref = PlannerReference.for_scenario(goal_only, 1.5)   # checks every 5 calls, 1 s window
    stuck = [0.5, -0.1, -0.2]
    replans = [ref(_now(stuck, j)).extra["replan"] for j in range(1, 41)]
    # the first call plans (the history starts after it); a check every 5 calls; the 1 s
    # window needs 21 positions: the first check that sees a full window is the 26th call
    assert replans[:25] == [0.0] * 25 and replans[25] == 1.0
    plans = ref.summary()["planner"]["plans"]
    assert [p["reason"] for p in plans[:2]] == ["initial", "stalled"]
    assert plans[1]["j"] == 26 and plans[1]["status"] == "ok"
    assert sum(replans) == len(plans) - 1 == 1    # the window refills before the next one


def test_a_robot_off_the_path_makes_the_reference_plan_again(goal_only):
    ref = PlannerReference.for_scenario(goal_only, 1.5)
    ref(_now([0.0, 0.0, 0.0]))
    for j in range(2, 6):
        assert ref(_now([0.075 * j, -0.02 * j, -0.2], j)).extra["replan"] == 0.0
    off = ref(_now([0.5, 1.2, 0.0], 6))
    assert off.extra["replan"] == 1.0 and off.poses is not None
    assert ref.summary()["planner"]["plans"][-1]["reason"] == "off_path"
    np.testing.assert_allclose(ref.plan.path[0], [0.5, 1.2])


def test_without_a_path_the_reference_is_the_goal_until_a_plan_succeeds(goal_only):
    ref = PlannerReference.for_scenario(goal_only, 1.5)
    inside = ref(_now([3.5, 0.15 - 0.6, 0.0]))          # the body overlaps obstacle 0
    assert ref.plan is None and inside.guide is None and inside.poses is None
    np.testing.assert_array_equal(inside.positions, [11.0, 0.0])
    assert ref.summary()["planner"]["plans"][0]["status"] == "start_in_collision"
    for j in range(2, 6):
        ref(_now([3.5, -0.8, 0.0], j))
    retry = ref(_now([3.5, -0.8, 0.0], 6))                # the next check plans again
    assert ref.plan is not None and retry.guide is ref.plan
    assert [p["reason"] for p in ref.summary()["planner"]["plans"]] == ["initial", "retry"]


def test_a_gap_narrower_than_the_clearance_is_planned_with_less_of_it():
    """gap_after_change_goal: 7.5 cm per side, the planner's clearance 0.1 m: half of it."""
    from drmpc.planning import plan_path
    from drmpc.planning.world import PlanningMap

    # a hand clearance (the default is 0 since issue 17: the margins keep the body off)
    sc = _with(load_scenario("gap_after_change_goal"), planner={"clearance": 0.1})
    ref = PlannerReference.for_scenario(sc, 1.5)
    world = ref.planner.world
    assert world.clearance == 0.1
    assert not plan_path(np.array([0.0, 0.7]), np.array(sc.goal.position), world).ok
    target = ref(_now([0.0, 0.7, 0.0]))
    assert ref.plan.ok and target.guide is ref.plan
    (log,) = ref.summary()["planner"]["plans"]
    assert log["status"] == "ok" and log["clearance"] == 0.05
    # the path keeps half the clearance (obstacles and edges alike), and the body's radius
    half = PlanningMap(obstacles=world.obstacles, edges=world.edges,
                       body_radius=world.body_radius, clearance=0.05, edge_clearance=0.05)
    assert plan_path(np.array([0.0, 0.7]), np.array(sc.goal.position), half).ok


def test_no_path_at_any_clearance_keeps_the_straight_reference_and_tries_each_once():
    """The road blocked by a wall of obstacles: every clearance fails, the goal is tracked."""
    sc = load_scenario("three_zones_goal")
    wall = [{"center": [5.0, y], "radius": 0.45} for y in np.arange(-1.8, 2.0, 0.6)]
    data = sc.model_dump()
    data["obstacles"] = wall
    data["planner"]["clearance"] = 0.1          # a hand clearance (default 0 since issue 17)
    blocked = type(sc).model_validate(data)
    ref = PlannerReference.for_scenario(blocked, 1.5)
    target = ref(_now([0.0, 0.0, 0.0]))
    assert ref.plan is None and target.guide is None
    np.testing.assert_array_equal(target.positions, [11.0, 0.0])
    (log,) = ref.summary()["planner"]["plans"]
    assert log["status"] != "ok" and log["clearance"] == 0.0    # the last one tried
    assert sorted(ref._planners) == [-3, -2, -1, 0]       # 0.1, 0.05, 0.025, 0 m, each once


def test_the_poses_of_a_new_path_are_given_to_every_controller():
    from scenarios.loop.controllers import mpc_policy

    sc = load_scenario("three_zones_goal")
    for class_name in ("NominalMPC", "DRMPC", "NonlinearMPC"):
        policy = mpc_policy(class_name, sc, 0)      # every one warm-starts from a new path
        assert policy.warm_start is not None
        assert policy.reference(_now([0.0, 0.0, 0.0])).poses.shape == (10, 3)


def test_a_finish_line_reference_runs_on_past_the_line():
    sc = load_scenario("obstacle_row")
    ref = PlannerReference.for_scenario(sc, 1.5)
    ref(_now([0.0, 0.0, 0.0]))
    near = ref(_now([11.3, -0.95, 0.0], 2)).positions
    assert near[-1, 0] > 11.5 + 0.5                       # 10 stages of 7.5 cm past 11.3


def test_mpc_policy_passes_guide_and_warm_start_from_a_target():
    class Controller:
        def __init__(self):
            self.calls = []

        def reset(self):
            pass

        def solve(self, x0, alpha, ambiguity, reference, d_prev, **options):
            self.calls.append(options)

            class Sol:
                d, status = np.array([1.0, 2.0]), "optimal"
            return Sol()

    poses = np.zeros((3, 3))

    class Ref:
        def reset(self):
            pass

        def __call__(self, now):
            new = now.j == 1
            return Target(np.zeros((4, 2)), guide="path", poses=poses if new else None,
                          extra={"replan": 0.0})

    ctrl, seen = Controller(), []
    policy = MPCPolicy(ctrl, Ref(), m=5, extra=lambda sol: {"d0": sol.d[0]},
                       warm_start=lambda x, p, a: seen.append(p) or "ws")
    first = policy.decide(_now([0, 0, 0], 1), np.ones(3), None)
    later = policy.decide(_now([0, 0, 0], 2), np.ones(3), None)
    assert ctrl.calls == [{"guide": "path", "warm_start": "ws"}, {"guide": "path"}]
    assert seen[0] is poses and len(seen) == 1
    assert first.extra == {"replan": 0.0, "d0": 1.0} and later.extra == first.extra


# ------------------------------------------------------------------ the closed loop
def test_d0_is_applied_in_the_warm_up_and_held_into_the_first_solve():
    sc = _with(load_scenario("three_zones_goal"), start={"d0": [6.0, 6.0]},
               timing={"duration": 0.5})
    r = run_scenario(sc, "nominal", seed=0)
    np.testing.assert_array_equal(r.d[0], [6.0, 6.0])
    assert r.status[0] == "warmup"
    # 50 steps at u1 = r/2 (6 + 6) = 0.9 m/s on the smooth road, plus the noise
    assert r.x[50, 0] == pytest.approx(0.045, abs=0.005)
    # the first solve starts from d0: its input is within dv_max = 4 of it
    assert np.all(np.abs(r.d[1] - 6.0) <= 4.0 + 1e-9)


def test_a_finish_line_run_stops_past_the_line_and_counts_it_reached():
    sc = load_scenario("obstacle_row")
    r = run_scenario(sc, "nominal", seed=0)
    m = ev.run_metrics(r)
    past = np.flatnonzero(r.x[:, 0] >= 11.5)
    assert past.size and m["reached_goal"] and m["time_to_goal"] == pytest.approx(
        r.t[past[0]])
    assert r.x[-1, 0] >= 11.5 and r.x[-2 * r.steps_per_period, 0] < 11.5   # stopped then
    assert not m["collision"] and not m["stalled"] and m["progress"] == 1.0
    assert m["planner"] == "planned" and m["plan_status"] == "ok"


def test_replans_in_the_loop_are_recorded_and_counted(tmp_path):
    # a planner that replans whenever the robot is 1 mm off its path, at every period
    sc = _with(load_scenario("three_zones_goal"), planner={"max_deviation": 0.001,
                                                           "check_every": 1},
               timing={"duration": 2.0})
    r = run_scenario(sc, "drmpc", seed=1)
    m = ev.run_metrics(r)
    plans = r.info["planner"]["plans"]
    assert len(plans) > 5 and m["replans"] == len(plans) - 1
    assert int(np.nansum(r.extra["replan"])) == m["replans"]
    assert m["plan_cpu_time"] == pytest.approx(float(np.nansum(r.extra["plan_cpu_time"])))
    r.save(tmp_path)
    back = ClosedLoopResult.load(tmp_path)
    assert back.info["planner"] == json.loads(json.dumps(r.info["planner"]))
    assert ev.run_metrics(back) == m


@pytest.mark.slow
@pytest.mark.statistical(false_alarm=0.01)
def test_the_head_on_deadlock_is_gone(seed_offset):
    """Issue 8: with the straight reference to the goal every MPC stalls at the first
    obstacle of three_zones met head on; with the planned reference each reaches the goal.

    3 seeds per controller; the claim is all 3 stall and all 3 arrive. Measured before the
    run on seeds 0-9: 10/10 stall with the straight line (nominal, drmpc), 10/10 arrive
    with the planner (benchmarks/goal_only_scp.py); a single failure in 6 planned runs at a
    per-run failure rate below 0.2 % has a probability below 0.01.
    """
    sc = load_scenario("three_zones_goal")
    straight = _with(sc, planner={"enabled": False})
    seeds = [seed_offset * 100 + i for i in range(3)]
    for name in ("nominal", "drmpc"):
        for scenario, planned in ((straight, False), (sc, True)):
            built = build_controller(name, scenario)
            for seed in seeds:
                m = ev.run_metrics(closed_loop(scenario, built, seed))
                if planned:
                    assert m["reached_goal"] and not m["stalled"], (name, seed, m)
                    assert not m["collision"] or name != "drmpc", (name, seed)
                else:
                    assert m["stalled"] and not m["reached_goal"], (name, seed, m)
                    assert m["progress"] < 3.5 / 11.0   # in front of the first obstacle


# ------------------------------------------------------------------ metrics, by hand
def _long(make_result, x_of_t, J=80, goal=(5.0, 0.0), info=None):
    """A hand-made run of J * 5 steps of 0.01 s whose p_x follows ``x_of_t``."""
    r = make_result(J=J)
    x = r.x.copy()
    x[:, 0] = x_of_t(r.t)
    return dataclasses.replace(r, x=x, goal=np.asarray(goal), info=info or {})


def test_a_run_that_stops_short_stalled_and_says_when(result_factory):
    r = _long(result_factory, lambda t: np.minimum(t, 0.5))   # stops at 0.5 m, 4 s run
    m = ev.progress_metrics(r)
    # best distance to the goal: 4.9 - min(t, 0.5) (tolerance 0.1): over [t, t + 2] it
    # improves by 0.5 - t, below 0.1 m from t = 0.4 s on
    assert m["stalled"] and m["stalled_at"] == pytest.approx(0.41, abs=0.011)
    assert m["progress"] == pytest.approx(0.5 / 5.0)      # along the straight line
    assert ev.run_metrics(r)["reached_goal"] is False


def test_oscillating_in_front_of_an_obstacle_is_a_stall_and_a_slow_drive_is_not(result_factory):
    wobble = _long(result_factory, lambda t: 0.5 + 0.3 * np.sin(3.0 * t))  # back and forth, 4 s
    assert ev.progress_metrics(wobble)["stalled"]
    slow = _long(result_factory, lambda t: 0.06 * t)                        # 6 cm/s > 0.1 m per 2 s
    m = ev.progress_metrics(slow)
    assert not m["stalled"] and m["stalled_at"] is None
    assert m["progress"] == pytest.approx(0.06 * slow.t[-1] / 5.0)


def test_a_reached_goal_is_progress_one_and_never_stalled(result_factory):
    # within 0.1 m of the goal from t = 0.65 s
    r = _long(result_factory, lambda t: np.minimum(t, 0.7), goal=(0.75, 0.0))
    m = ev.progress_metrics(r)
    assert m == {"progress": 1.0, "stalled": False, "stalled_at": None}


def test_a_finish_line_is_reached_where_p_x_crosses_it(result_factory):
    info = {"scenario": {"goal": {"position": [0.6, 0.0], "finish_x": 0.6,
                                  "tolerance": 0.1, "path": None}}}
    # the marker is far, the line is not
    r = _long(result_factory, lambda t: t, goal=(0.6, 3.0), info=info)
    m = ev.run_metrics(r)
    assert m["reached_goal"] and m["time_to_goal"] == pytest.approx(0.6)
    np.testing.assert_allclose(ev.goal_distance(r)[:3], [0.6, 0.59, 0.58])


def test_progress_is_measured_along_the_planned_then_the_drawn_path(result_factory):
    bend = [[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]]
    planner = {"kind": "planned", "build_cpu_time": 0.001, "plans": [
        {"j": 1, "reason": "initial", "status": "ok", "cpu_time": 1e-3, "length": 2.83,
         "path": bend},
        {"j": 9, "reason": "stalled", "status": "ok", "cpu_time": 1e-3, "length": 1.0,
         "path": [[0.5, 0.0], [2.0, 0.0]]},
        {"j": 12, "reason": "blocked", "status": "no_path", "cpu_time": 1e-3,
         "length": None, "path": []}]}
    r = _long(result_factory, lambda t: np.minimum(t, 1.0), info={"planner": planner})
    r = dataclasses.replace(r, extra={"plan_cpu_time": np.r_[np.nan, np.full(79, 1e-4)]})
    np.testing.assert_array_equal(ev.reference_path(r), bend)
    # the end (1, 0) projects onto the bend at arc length 1/sqrt(2) (foot (0.5, 0.5))
    assert ev.progress_metrics(r)["progress"] == pytest.approx(np.sqrt(0.5) / np.sqrt(8.0))
    pm = ev.planner_metrics(r)
    assert pm == {"planner": "planned", "plan_status": "ok", "replans": 2,
                  "plan_cpu_time": pytest.approx(79e-4), "plan_build_cpu_time": 0.001}
    drawn = _long(result_factory, lambda t: np.minimum(t, 1.0),
                  info={"scenario": {"goal": {"path": bend}}})
    np.testing.assert_array_equal(ev.reference_path(drawn), bend)
    none = ev.planner_metrics(result_factory())
    assert none == {"planner": None, "plan_status": None, "replans": 0,
                    "plan_cpu_time": None, "plan_build_cpu_time": None}


def test_the_comparison_counts_stalled_runs_and_the_report_says_so(result_factory):
    rows = []
    for seed in range(4):
        for controller in ("nominal", "drmpc"):
            m = ev.run_metrics(result_factory(seed=seed, controller=controller))
            stalled = controller == "drmpc" and seed < 3
            m.update(stalled=stalled, reached_goal=not stalled, replans=seed,
                     progress=0.4 if stalled else 1.0)
            rows.append(m)
    table = aggregate(rows)
    d = table.set_index("controller").loc["drmpc"]
    assert d["stalled_total"] == 3 and d["reached_rate"] == 0.25 and d["replans_total"] == 6
    assert d["progress_median"] == pytest.approx(0.4)
    text = " ".join(summary_lines(table, 0.05))
    assert "Stalled (deadlocked" in text and "drmpc 3/4" in text
    assert "never counted as reaching the goal" in text


def test_the_map_draws_the_planned_path_and_the_finish_line():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from scenarios.reporting.plots.map import planned_paths, plot_map

    sc = _with(load_scenario("obstacle_row"), timing={"duration": 1.0},
               planner={"clearance": 0.1})     # a hand clearance (default 0, issue 17)
    r = run_scenario(sc, "nominal", seed=0)
    assert len(planned_paths(r)) == 1
    fig = plot_map([r])
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "planned path" in labels and "finish line" in labels
    line = next(ln for ln in fig.axes[0].lines if ln.get_label() == "planned path")
    np.testing.assert_allclose(np.column_stack(line.get_data()), planned_paths(r)[0][2])
    plt.close(fig)
    assert "kept by the planner (0.1 m)" in labels
    # a path planned with less than the scenario's clearance shows the clearance it kept
    narrow = run_scenario(_with(load_scenario("gap_after_change_goal"),
                                timing={"duration": 0.5}, planner={"clearance": 0.1}),
                          "nominal", seed=0)
    fig = plot_map([narrow])
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "kept by the planner (0.05 m)" in labels
    plt.close(fig)
