import numpy as np
import pytest

from scenarios.build import build_zone_map
from scenarios.closed_loop import closed_loop, run_scenario
from scenarios.config import load_scenario
from scenarios.controllers import build_controller
from scenarios.library import list_scenarios
from scenarios.metrics import wilson_interval
from scenarios.plant import UnicycleParams, paper_wheel_plan, unicycle_mean_step
from scenarios.result import ClosedLoopResult


def _realized_noise(result, scenario):
    """w_k = (x_{k+1} - f_e(x_k, d_k)) / h, recomputed from the trajectory."""
    params = UnicycleParams(h=scenario.timing.h, r=scenario.robot.r, R=scenario.robot.R)
    zmap = build_zone_map(scenario)
    m = result.steps_per_period
    w = np.empty((len(result.t) - 1, 3))
    for k in range(len(w)):
        d = result.d[k // m]
        mean = unicycle_mean_step(params, result.x[k], d, zmap.e_at(result.x[k, :2]))
        w[k] = (result.x[k + 1] - mean) / params.h
    return w


def test_same_seed_gives_every_controller_the_same_noise(short_scenario):
    sc = load_scenario(short_scenario)
    a = run_scenario(sc, "nominal", seed=3)
    b = run_scenario(sc, "drmpc", seed=3)
    assert not np.allclose(a.x, b.x)  # they drive differently ...
    wa, wb = _realized_noise(a, sc), _realized_noise(b, sc)
    np.testing.assert_allclose(wa, wb, atol=1e-6)  # ... through the same noise
    c = run_scenario(sc, "nominal", seed=4)
    assert not np.allclose(_realized_noise(c, sc), wa, atol=1e-3)


def test_drmpc_run_holds_its_invariants(short_scenario):
    sc = load_scenario(short_scenario)
    r = run_scenario(sc, "drmpc", seed=0)
    m = sc.timing.steps_per_period
    assert len(r.t) == r.n_solves * m + 1 and r.x.shape == (len(r.t), 3)
    assert r.n_solves == sc.timing.n_periods  # 3 s: the goal is not reached
    assert r.status[0] == "warmup" and np.all(r.d[0] == 0)
    assert np.all(np.abs(r.d) <= sc.robot.wheel_speed_max + 1e-6)
    assert set(r.status[1:]) <= {"optimal", "optimal_inaccurate", "soft", "fallback_shift",
                                 "fallback_brake"}
    assert np.all(np.isfinite(r.solve_time[1:])) and np.all(np.isfinite(r.eps_hat[1:]))
    assert not r.collision
    assert r.stage1_offsets.shape == (r.n_solves, len(sc.obstacles) + len(sc.road.edges))
    assert np.all(r.stage1_tightening[1:] >= 0)
    assert r.snapshot_atoms.shape[1:] == (sc.learner.T0, 3) and len(r.snapshot_index) >= 2


def test_real_run_survives_save_and_load(tmp_path, short_scenario):
    r = run_scenario(short_scenario, "sample-average", seed=1)
    r.save(tmp_path)
    back = ClosedLoopResult.load(tmp_path)
    assert back.metrics == r.metrics
    assert back.to_dataframe().equals(r.to_dataframe())


def test_feeds_match_the_controller_table(short_scenario):
    sc = load_scenario(short_scenario)
    oracle = run_scenario(sc, "oracle", seed=0)
    np.testing.assert_allclose(oracle.alpha, oracle.alpha_star, atol=1e-12)
    smooth = run_scenario(sc, "nominal-smooth", seed=0)
    assert np.all(smooth.alpha == [1.0, 0.0, 0.0])
    assert np.all(np.isnan(smooth.eps_hat))
    drmpc = run_scenario(sc, "drmpc", seed=0)
    assert not np.allclose(drmpc.alpha[-1], [1.0, 0.0, 0.0])  # it learned the slippery zone?


def test_open_loop_plays_the_paper_plan():
    sc = load_scenario("paper_open_loop")
    r = run_scenario(sc, "open-loop", seed=0)
    m = sc.timing.steps_per_period
    plan = paper_wheel_plan(len(r.t) - 1, sc.timing.h)
    np.testing.assert_allclose(r.d, plan[::m])
    # alpha tracks alpha* of the slippery zone between 1 s and 2 s (paper's Fig. "alpha")
    j = int(1.0 / sc.timing.mpc_period)
    np.testing.assert_allclose(r.alpha_star[j:2 * j], [[0.6, 0.4, 0.0]] * j, atol=1e-12)
    # a learner not fed the plant's transitions would stay at (1, 0, 0): error 0.4
    assert np.median(r.alpha_error[j:2 * j]) < 0.1


def test_run_stops_when_the_goal_is_reached():
    sc = load_scenario("three_zones")
    built = build_controller("nominal", sc)
    r = closed_loop(sc, built, seed=0)
    m = sc.timing.steps_per_period
    dist = np.linalg.norm(r.x[::m, :2] - r.goal, axis=1)
    assert dist[-1] <= sc.goal.tolerance < dist[-2]
    assert r.time_to_goal is not None and r.time_to_goal <= r.t[-1]


@pytest.mark.slow
def test_drmpc_violation_rate_is_below_beta_and_nominal_collides_more():
    """Monte Carlo over 6 paired seeds of the default scenario.

    Claim: the DR-MPC's pooled violation rate of its worst chance constraint has a Wilson
    95% upper bound below beta = 0.05, and the nominal MPC collides in more runs.
    """
    sc = load_scenario("three_zones")
    dr = build_controller("drmpc", sc)
    nom = build_controller("nominal", sc)
    viol = trials = 0
    coll_dr = coll_nom = 0
    for seed in range(6):
        r = closed_loop(sc, dr, seed)
        v, n = r.violated.sum(axis=0), r.imposed.sum(axis=0)
        k = int(np.argmax(v / np.maximum(n, 1)))
        viol, trials = viol + int(v[k]), trials + int(n[k])
        coll_dr += r.collision
        coll_nom += closed_loop(sc, nom, seed).collision
    assert wilson_interval(viol, trials)[1] < sc.controller.beta
    assert coll_dr == 0
    assert coll_nom >= 3


@pytest.mark.parametrize("entry", [e.name for e in list_scenarios()])
def test_every_library_scenario_runs_its_default_controller(entry):
    sc = load_scenario(entry)
    data = sc.model_dump()
    data["timing"]["duration"] = 1.0
    short = type(sc).model_validate(data)
    r = run_scenario(short, sc.controller.default, seed=0)
    assert r.n_solves == 20 and len(r.t) == 20 * sc.timing.steps_per_period + 1
    assert not r.collision
    assert np.all(np.isfinite(r.x))
