"""The metrics of a run (scenarios.analysis.evaluation) on hand-made results."""

import dataclasses
import json

import numpy as np
import pytest

from scenarios.analysis import evaluation as ev

# The keys of metrics.json, in order: the campaign report, the command line and the
# comparison tables read them (docs: keep them stable).
KEYS = [
    "scenario", "controller", "seed", "collision", "collision_time", "min_clearance",
    "max_violation_rate", "violation_rates", "violation_count", "violation_trials",
    "violation_count_per_constraint", "binding_count", "binding_violation_count",
    "binding_violation_rate", "violation_trials_per_constraint",
    "constraint_level_counts", "stage1_level_counts", "binding_kept_count",
    "binding_kept_violation_count", "gave_way_count", "gave_way_violation_count",
    "stage1_margin_median", "stage1_margin_binding_median", "stage1_margin_binding_p95",
    "stage1_margin_model_median", "stage1_margin_noise_median", "reached_goal",
    "time_to_goal", "path_length", "duration", "cost", "control_effort", "n_solves",
    "fallback_count", "status_counts", "max_slack", "run_wall_time", "realtime_factor",
    *(f"{q}_{s}" for q in ("solve_time", "solver_cpu_time", "wall_time", "alpha_error", "eps_hat")
      for s in ("median", "mean", "p95", "max")),
    "progress", "stalled", "stalled_at", "planner", "plan_status", "replans", "plan_cpu_time",
    "plan_build_cpu_time", "collision_moving", "min_clearance_moving",
    "moving_violation_count", "moving_violation_trials", "moving_binding_count",
    "moving_binding_violation_count",
]


def test_metrics_json_keeps_its_keys_in_order(synthetic_result):
    assert list(ev.run_metrics(synthetic_result)) == KEYS


def test_metrics_of_synthetic_run_match_hand_values(synthetic_result):
    met = ev.run_metrics(synthetic_result)
    # y = 0, edges at |y| <= 1, body 0.2 -> clearance 0.8 everywhere, no obstacle
    assert met["collision"] is False and met["collision_time"] is None
    assert met["min_clearance"] == pytest.approx(0.8)
    # constraint 0 imposed at 19 of 20 steps, never violated; constraint 1 broken 5 times of 20
    assert met["violation_rates"] == [0.0, 0.25]
    assert met["max_violation_rate"] == 0.25
    assert met["violation_count"] == 5 and met["violation_trials"] == 39
    assert met["violation_count_per_constraint"] == [0, 5]
    assert met["violation_trials_per_constraint"] == [19, 20]
    # x = t (1 m/s): goal at 0.75 with tolerance 0.1 reached at t = 0.65
    assert met["reached_goal"] is True and met["time_to_goal"] == pytest.approx(0.65)
    assert met["path_length"] == pytest.approx(1.0) and met["duration"] == pytest.approx(1.0)
    assert met["fallback_count"] == 1
    assert met["status_counts"] == {"fallback": 1, "optimal": 19}
    assert met["alpha_error_max"] == pytest.approx(0.1)
    assert met["alpha_error_mean"] == pytest.approx(0.05)
    assert met["solve_time_median"] == pytest.approx(1.5e-3)
    assert met["eps_hat_max"] == pytest.approx(0.2)
    # 20 periods of 0.05 s with d = (10, 10): 20 * 200 * 0.05
    assert met["control_effort"] == pytest.approx(200.0)
    assert met["cost"] == 20.0 and met["n_solves"] == 20
    assert met["realtime_factor"] == pytest.approx(0.5)
    json.dumps(met)  # plain JSON


def test_collision_detected_when_body_touches_obstacle(result_factory):
    r = result_factory(obstacles=[[0.5, 0.2, 0.05]])  # passes at distance 0.2 < 0.05 + 0.2
    met = ev.run_metrics(r)
    assert met["collision"] is True
    assert met["min_clearance"] == pytest.approx(0.2 - 0.05 - 0.2)
    # the centre is within 0.25 m of (0.5, 0.2) for |x - 0.5| < 0.15: first at x = t = 0.36
    assert met["collision_time"] == pytest.approx(0.36)
    assert ev.body_clearance(r).shape == (len(r.t), 3)


def test_no_obstacle_and_no_edge_gives_infinite_clearance(result_factory):
    r = dataclasses.replace(result_factory(), edges=np.zeros((0, 3)))
    assert np.all(np.isinf(ev.min_clearance_t(r)))
    assert ev.run_metrics(r)["min_clearance"] is None   # inf is stored as JSON null


def test_binding_marks_constraints_the_plan_rides(result_factory):
    r = result_factory()
    plan = r.plan_x.copy()
    plan[:, 1, 1] = 0.5  # planned stage-1 position exactly on the constraint p_y <= 0.5
    r2 = dataclasses.replace(r, plan_x=plan)
    bind = ev.binding(r2)
    assert bind[:, 0].sum() == r2.n_solves - 1 and not bind[0, 0]  # not imposed at step 0
    # wall_x: offset x_next + 0.01 ahead of a plan at x = 0: never within 1 mm
    assert not bind[:, 1].any()
    met = ev.run_metrics(r2)
    assert met["binding_count"] == r2.n_solves - 1
    assert met["binding_violation_count"] == 0 and met["binding_violation_rate"] == 0.0
    plan[:, 1, 1] = 0.5 - 2 * ev.BINDING_TOL   # 2 mm inside: not binding
    assert not ev.binding(dataclasses.replace(r, plan_x=plan)).any()


def test_violation_is_judged_against_the_untightened_bound(result_factory):
    r = result_factory()
    # constraint 1 is broken by 1 cm at the last 5 steps; a 2 cm tightening means the
    # plan was held 2 cm inside, and the chance constraint's bound is offset + tightening
    tight = np.zeros_like(r.stage1_offsets)
    tight[:, 1] = 0.02
    r2 = dataclasses.replace(r, stage1_tightening=tight)
    assert ev.violations(r)[0][:, 1].sum() == 5
    assert ev.violations(r2)[0][:, 1].sum() == 0


def test_a_new_metric_group_reads_extra_and_two_groups_cannot_share_a_key(result_factory):
    r = dataclasses.replace(result_factory(), extra={"replanned": np.r_[np.ones(3),
                                                                        np.zeros(17)]})

    def replanned(result):
        return {"replanned_count": int(np.nansum(result.extra.get("replanned",
                                                                  np.zeros(1))))}

    met = ev.run_metrics(r, groups=(*ev.METRICS, replanned))
    assert met["replanned_count"] == 3 and list(met)[:-1] == KEYS
    with pytest.raises(ValueError, match=r"redefines \['replans'\]"):
        ev.run_metrics(r, groups=(*ev.METRICS, lambda result: {"replans": 0}))
    with pytest.raises(ValueError, match="redefines"):
        ev.run_metrics(r, groups=(ev.identity_metrics, ev.identity_metrics))
