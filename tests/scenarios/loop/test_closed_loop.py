import numpy as np
import pytest
from scipy.stats import binom, norm

from scenarios.analysis.evaluation import alpha_error, run_metrics
from scenarios.analysis.timeseries import to_dataframe
from scenarios.loop.build import build_zone_map
from scenarios.loop.closed_loop import closed_loop, run_scenario
from scenarios.loop.controllers import build_controller
from scenarios.loop.feeds import OracleFeed
from scenarios.loop.result import ClosedLoopResult
from scenarios.schema.config import load_scenario
from scenarios.schema.library import list_scenarios
from scenarios.sim.plant import UnicycleParams, paper_wheel_plan, unicycle_mean_step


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
    assert not run_metrics(r)["collision"]
    assert r.stage1_offsets.shape == (r.n_solves, len(sc.obstacles) + len(sc.road.edges))
    assert np.all(r.stage1_tightening[1:] >= 0)
    assert r.snapshot_residuals.shape[1:] == (sc.learner.T0, 3)
    np.testing.assert_array_equal(r.snapshot_index, np.arange(1, r.n_solves, 10))
    np.testing.assert_array_equal(r.snapshot_radius, r.eps_hat[r.snapshot_index])


def test_real_run_survives_save_and_load(tmp_path, short_scenario):
    r = run_scenario(short_scenario, "sample-average", seed=1)
    r.save(tmp_path)
    back = ClosedLoopResult.load(tmp_path)
    assert run_metrics(back) == run_metrics(r)
    assert to_dataframe(back).equals(to_dataframe(r))


def _replay_learner(sc, r):
    """A fresh learner fed the run's transitions; yields (j, learner) at each MPC instant."""
    from scenarios.loop.build import build_learner

    learner, m = build_learner(sc), r.steps_per_period
    for j in range(r.n_solves):
        yield j, learner
        for k in range(j * m, (j + 1) * m):
            learner.update(r.x[k], r.d[j], r.x[k + 1])


@pytest.mark.parametrize("mode", ["default", "paper"])
def test_drmpc_is_fed_the_learners_alpha_and_the_set_of_the_held_input(short_scenario, mode):
    """The lag of LearnedSetFeed, seen from the outside: eps_hat[j] is the radius of the set
    for d[j - 1] (the input held over the last period), not for d[j] (the one chosen).

    In paper mode H depends on d, so the two radii differ and the test can tell them apart;
    in default mode H is built on differences of predictors, which for the unicycle do not
    depend on d: there the lag changes nothing (asserted, so that a change is noticed).
    """
    sc = load_scenario(short_scenario)
    data = sc.model_dump()
    data["learner"]["mode"] = mode
    sc = type(sc).model_validate(data)
    r = run_scenario(sc, "drmpc", seed=0)
    held, chosen = [], []
    for j, learner in _replay_learner(sc, r):
        np.testing.assert_array_equal(r.alpha[j], learner.alpha)
        if j >= 1:
            held.append(learner.ambiguity_set(r.d[j - 1], x=r.x_mpc[j]).radius)
            chosen.append(learner.ambiguity_set(r.d[j], x=r.x_mpc[j]).radius)
    held, chosen = np.array(held), np.array(chosen)
    assert np.all(np.isfinite(held)) and len(held) == r.n_solves - 1
    np.testing.assert_array_equal(r.eps_hat[1:], held)
    relative = np.abs(chosen - held) / held
    if mode == "paper":
        assert relative.max() > 1e-4
    else:
        # only rounding: H from rolling sums (docs/learning.md) moves by ~1e-9 relative
        assert relative.max() < 1e-6


def test_feeds_match_the_controller_table(short_scenario):
    sc = load_scenario(short_scenario)
    oracle = run_scenario(sc, "oracle", seed=0)
    np.testing.assert_allclose(oracle.alpha, oracle.alpha_star, atol=1e-12)
    np.testing.assert_array_equal(oracle.eps_hat[1:], OracleFeed.for_scenario(sc).radius)
    assert np.all(np.isnan(oracle.gamma))          # not the learner's set
    smooth = run_scenario(sc, "nominal-smooth", seed=0)
    assert np.all(smooth.alpha == [1.0, 0.0, 0.0])
    assert np.all(np.isnan(smooth.eps_hat)) and len(smooth.snapshot_index) == 0
    nominal = run_scenario(sc, "nominal", seed=0)
    for j, learner in _replay_learner(sc, nominal):
        np.testing.assert_array_equal(nominal.alpha[j], learner.alpha)
    assert np.all(np.isnan(nominal.eps_hat)) and np.all(nominal.stage1_tightening[1:] == 0)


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
    assert np.median(alpha_error(r)[j:2 * j]) < 0.1
    assert set(r.status) == {"open-loop"}


def test_run_stops_when_the_goal_is_reached():
    sc = load_scenario("three_zones")
    built = build_controller("nominal", sc)
    r = closed_loop(sc, built, seed=0)
    m = sc.timing.steps_per_period
    dist = np.linalg.norm(r.x[::m, :2] - r.goal, axis=1)
    assert dist[-1] <= sc.goal.tolerance < dist[-2]
    ttg = run_metrics(r)["time_to_goal"]
    assert ttg is not None and r.t[-1] - r.t_mpc[1] <= ttg <= r.t[-1]


# Moments of the per-seed statistics below, measured on seeds 0..49 of three_zones (nominal
# and the calibrated drmpc, paired, each run as `drmpc compare` makes it: controller built
# with the run's seed), printed by `python benchmarks/calibration_three_zones.py --seeds 50
# --controllers nominal,drmpc` ("MOMENTS" line): (mean, standard deviation) in metres or
# seconds. Collisions on those seeds: nominal 47/50 (Wilson 95 % [0.838, 0.979]), drmpc 1/50
# ([0.004, 0.105]); stage-1 margins 7-9 mm (the split construction at beta = 0.05).
MOMENTS = {
    "clearance_gain": (0.0183, 0.0050),   # drmpc min clearance - nominal min clearance
    "dr_clearance": (0.0137, 0.0067),     # drmpc min clearance
    "length_excess": (0.0123, 0.0287),    # drmpc path length - nominal path length
    "time_excess": (-0.0068, 0.0154),     # drmpc time to goal - nominal time to goal
}
N_SEEDS, SEED_BASE = 10, 10_000       # seeds disjoint from the 0..49 the moments came from
P_NOMINAL_LOW, P_DR_HIGH = 0.838, 0.105   # Wilson bounds of the collision rates above


def _cantelli(stat: str, threshold: float, n: int = 1) -> float:
    """Bound on P(the mean of n draws is beyond threshold), from the measured moments.

    One-sided Chebyshev (Cantelli): P(M - mu >= t) <= s^2 / (s^2 + n t^2) for the mean M of
    n independent draws of standard deviation s, t = |threshold - mu|.
    """
    mu, sd = MOMENTS[stat]
    t = abs(threshold - mu)
    return sd * sd / (sd * sd + n * t * t)


_FALSE_ALARM = (_cantelli("clearance_gain", 0.004, N_SEEDS)
                + float(binom.cdf(3, N_SEEDS, P_NOMINAL_LOW))
                + float(binom.sf(3, N_SEEDS, P_DR_HIGH))
                + _cantelli("dr_clearance", 0.05, N_SEEDS)
                + _cantelli("length_excess", 0.15, N_SEEDS)
                + _cantelli("time_excess", 0.20, N_SEEDS))


@pytest.mark.slow
@pytest.mark.statistical(false_alarm=0.04)
def test_drmpc_is_safer_than_nominal_at_a_bounded_price(seed_offset):
    """Paired runs of nominal and the calibrated DR-MPC on three_zones, 10 seeds.

    Claims. Safer: the paired gain in minimum clearance averages >= 4 mm (measured 18 mm:
    the calibrated margin is millimetres, not the paper's 13 cm), the nominal MPC collides in
    >= 4 of 10 runs (so the gain is a real safety gain) and the DR-MPC in at most 3 (a
    calibrated per-step chance constraint spends its budget: 1 of 50 measured, see
    docs/formulation.md section 4.8 on three_zones). Not conservative: its mean minimum
    clearance is <= 5 cm (the paper's construction: 15 cm), its paired path-length excess
    averages <= 0.15 m and its time-to-goal excess <= 0.2 s (a run that never arrives counts
    as infinitely late), and its stage-1 margins are calibrated: their median (over every
    imposed stage-1 constraint) is below 3 times the oracle-needed 5.8 mm (a margin the size
    of the paper's fails). A DR-MPC that drove like the nominal one fails the first claims;
    one whose margin blew up, or that stopped short, fails the last ones.

    False alarm: at most 0.04 (union bound of the terms of ``_FALSE_ALARM``, checked below:
    Cantelli bounds from ``MOMENTS``, binomial tails at the Wilson bounds of the measured
    collision rates); the margin claim is deterministic in practice (the construction's
    value, 7-9 mm in every run measured).
    """
    assert _FALSE_ALARM <= 0.04
    sc = load_scenario("three_zones")
    runs = {name: [] for name in ("nominal", "drmpc")}
    margins = []
    for i in range(N_SEEDS):
        seed = SEED_BASE + seed_offset * N_SEEDS + i
        for name in runs:
            r = run_scenario(sc, name, seed)
            runs[name].append(run_metrics(r))
            if name == "drmpc":
                margins.append(runs[name][-1]["stage1_margin_median"])
    nom, dr = runs["nominal"], runs["drmpc"]

    def paired(key, missing=np.inf):
        return np.array([(missing if b[key] is None else b[key])
                         - (missing if a[key] is None else a[key])
                         for a, b in zip(nom, dr, strict=True)])

    dr_clearance = np.array([r["min_clearance"] for r in dr])
    summary = {"clearance gain": paired("min_clearance"), "dr clearance": dr_clearance,
               "nominal collisions": sum(r["collision"] for r in nom),
               "dr collisions": sum(r["collision"] for r in dr), "margins": margins}
    assert paired("min_clearance").mean() >= 0.004, summary
    assert sum(r["collision"] for r in nom) >= 4, summary
    assert sum(r["collision"] for r in dr) <= 3, summary
    assert dr_clearance.mean() <= 0.05, summary
    assert paired("path_length").mean() <= 0.15, paired("path_length")
    assert paired("time_to_goal").mean() <= 0.20, paired("time_to_goal")
    oracle = float(norm.isf(sc.controller.beta)) * np.sqrt(sc.timing.steps_per_period) * 5e-4
    assert np.median(margins) <= 3 * oracle, summary


@pytest.mark.parametrize("entry", [e.name for e in list_scenarios()])
def test_every_library_scenario_runs_its_default_controller(entry):
    sc = load_scenario(entry)
    data = sc.model_dump()
    data["timing"]["duration"] = 1.0
    short = type(sc).model_validate(data)
    r = run_scenario(short, sc.controller.default, seed=0)
    assert r.n_solves == 20 and len(r.t) == 20 * sc.timing.steps_per_period + 1
    if not entry.startswith("calibration_"):
        # (the calibration scenarios ride a road edge by design: a calibrated chance
        # constraint crosses it by millimetres at a rate of about beta / 2 per binding step)
        assert not run_metrics(r)["collision"]
    assert np.all(np.isfinite(r.x))
