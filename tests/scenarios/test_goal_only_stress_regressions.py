"""Defects found by ``benchmarks/goal_only_stress.py`` on goal-only maps the library lacks.

Facing an obstacle at rest, the convex controllers linearized their first solve around the
held input ``start.d0 = 0`` rolled out: a straight creep into the obstacle, along which the
guided half-space is the tangent facing the robot. With the DR-MPC's margin no plan fitted
before that tangent, standing still was the plan of least slack, its roll-out the next
linearization, and on a slippery road with wheels that cannot reverse the robot crept into
the obstacle (stress maps 23 and 27 of the wide tier: 8 of 10 DR-MPC runs collided, 2 of them
deadlocked inside the obstacle; the nominal MPC, without margin, passed). Every controller
now starts from each new planned path (``drmpc.path_warm_start``).
"""

import numpy as np
import pytest

import drmpc
from scenarios.analysis.evaluation import run_metrics
from scenarios.loop.closed_loop import closed_loop
from scenarios.loop.controllers import build_controller
from scenarios.loop.instant import Instant
from scenarios.schema.config import parse_scenario

NOISE = {"kind": "mixture", "weights": [0.5, 0.5],
         "components": [{"kind": "gaussian", "sigma": 0.5},
                        {"kind": "uniform", "half_width": 0.8660254}]}


def _facing(**controller):
    """Stress map 27 (wide tier), cut short: at rest on a slippery road, 0.52 m from an
    obstacle nearly head on, wheels that cannot reverse (d = 0 creeps at 0.3 m/s)."""
    return parse_scenario({
        "name": "facing_at_rest",
        "road": {"edges": [{"normal": [0.0, 1.0], "offset": 2.0956},
                           {"normal": [0.0, -1.0], "offset": 1.1505}]},
        "zones": [{"name": "slippery", "e": [4.0, 0.0], "rectangle": [-1.0, 6.0, -1.1505,
                                                                      2.0956]}],
        "obstacles": [{"center": [1.03706, -0.131546], "radius": 0.310848}],
        "start": {"pose": [0.0, 0.0, -0.126171], "d0": [0.0, 0.0]},
        "goal": {"finish_x": 3.0},
        "robot": {"body_radius": 0.2, "wheel_speed_max": 20.0, "wheel_speed_min": 0.0},
        "noise": NOISE,
        "timing": {"h": 0.001, "mpc_period": 0.05, "duration": 6.0},
        "controller": {"horizon": 20, "beta": 0.05, "cruise_speed": 1.5, **controller}})


def test_the_drmpc_at_rest_facing_an_obstacle_turns_away_instead_of_creeping_into_it():
    """Before the fix: collision at 1.89 s, 0.48 m deep, the planner then failing for a
    start in collision; after: the goal at about 3 s, 4-5 cm from the obstacle."""
    sc = _facing()
    m = run_metrics(closed_loop(sc, build_controller("drmpc", sc, seed=0), 0))
    assert not m["collision"], m["min_clearance"]
    assert m["reached_goal"] and not m["stalled"]
    assert m["min_clearance"] > 0.02
    assert m["plan_status"] == "ok" and m["replans"] == 0


def test_the_first_solve_of_a_convex_controller_starts_from_the_planned_path():
    """The first decision of the DR-MPC turns towards the path (left, v_r > v_l)."""
    sc = _facing()
    built = build_controller("drmpc", sc, seed=0)
    policy = built.policy
    assert policy.warm_start is not None
    policy.reset()
    x = np.array([0.01, -0.01, -0.127])
    now = Instant(j=1, k=50, x=x, d_held=np.zeros(2), alpha_star=np.zeros(3))
    target = policy.reference(now)
    ws = policy.warm_start(x, target.poses, np.array([0.7, 0.3, 0.0]))
    assert isinstance(ws, drmpc.WarmStart) and ws.inputs.shape == (20, 2)
    assert ws.inputs[0, 1] > ws.inputs[0, 0]            # the path turns left first


@pytest.mark.parametrize("alpha", [None, np.array([0.6, 0.3, 0.1])])
def test_the_free_path_warm_start_is_the_nonlinear_controllers(alpha):
    sc = _facing()
    nl = build_controller("nonlinear", sc, seed=0).policy.controller
    poses = np.column_stack([np.linspace(0.05, 1.0, 20), np.linspace(0.0, 0.5, 20),
                             np.full(20, 0.4)])
    x0 = np.array([0.0, 0.0, 0.0])
    a = nl.path_warm_start(x0, poses, alpha)
    b = drmpc.path_warm_start(nl, x0, poses, alpha)
    np.testing.assert_array_equal(a.inputs, b.inputs)
    np.testing.assert_array_equal(a.states, b.states)


# ------------------------------------------------------------------ a passage narrower than
# the clearance: the planner found no path at the scenario's clearance (0.1 m) and the
# controllers tracked the straight line to the goal into the obstacles; now the largest of
# NARROW_FRACTIONS of the clearance with a path is kept.
def _narrow():
    """The only passage: a gap 0.55 m wide (7.5 cm per side of the body), off the straight
    line from the start to the goal, which runs into the lower obstacle."""
    return parse_scenario({
        "name": "narrow_off_line",
        "road": {"edges": [{"normal": [0.0, 1.0], "offset": 1.5},
                           {"normal": [0.0, -1.0], "offset": 1.5}]},
        "zones": [{"name": "sandy", "e": [-6.0, 0.0], "rectangle": [4.2, 8.0, -1.5, 1.5]}],
        "obstacles": [{"center": [5.0, 1.05], "radius": 0.55},
                      {"center": [5.0, -0.6], "radius": 0.55}],
        "start": {"pose": [0.0, 0.9, 0.0]}, "goal": {"position": [9.0, -0.9]},
        "robot": {"body_radius": 0.2, "wheel_speed_max": 20.0}, "noise": NOISE,
        "timing": {"h": 0.001, "mpc_period": 0.05, "duration": 14.0},
        "controller": {"horizon": 20, "beta": 0.05},
        "planner": {"clearance": 0.1}})    # a hand clearance (default 0 since issue 17)


def test_a_passage_narrower_than_the_clearance_is_planned_with_less_clearance():
    from scenarios.loop.reference import NARROW_FRACTIONS, PlannerReference

    sc = _narrow()
    ref = PlannerReference.for_scenario(sc, 1.0)
    assert not ref.planner.plan(np.array([0.0, 0.9, 0.0]), ref.goal).ok   # at 0.1 m: none
    now = Instant(j=1, k=50, x=np.array([0.0, 0.9, 0.0]), d_held=np.zeros(2),
                  alpha_star=np.zeros(3))
    target = ref(now)
    (log,) = ref.summary()["planner"]["plans"]
    assert log["status"] == "ok" and target.guide is not None
    assert log["clearance"] in [0.1 * f for f in NARROW_FRACTIONS]
    assert 0.0 < log["clearance"] < 0.1                  # the largest that fits, not zero
    path = np.asarray(log["path"])
    assert np.min(np.abs(path[:, 0] - 5.0)) < 0.6        # through the gap


def test_the_nominal_mpc_takes_the_narrow_passage_instead_of_the_straight_line():
    """Before: the planner failed at every check (no_path) and the nominal MPC, on the
    straight line, grazed the lower obstacle (1.5 mm deep, seed 0)."""
    sc = _narrow()
    m = run_metrics(closed_loop(sc, build_controller("nominal", sc, seed=0), 0))
    assert m["plan_status"] == "ok"
    assert m["reached_goal"] and not m["collision"] and not m["stalled"]


def test_a_start_in_collision_is_not_retried_with_less_clearance():
    from scenarios.loop.reference import PlannerReference

    sc = _narrow()
    ref = PlannerReference.for_scenario(sc, 1.0)
    inside = np.array([5.0, -0.6 + 0.5, 0.0])            # the body overlaps the obstacle
    ref(Instant(j=1, k=50, x=inside, d_held=np.zeros(2), alpha_star=np.zeros(3)))
    (log,) = ref.summary()["planner"]["plans"]
    assert log["status"] == "start_in_collision" and log["clearance"] == 0.1
    assert set(ref._planners) == {0}                     # no narrower map was built
