import json

import numpy as np
import pytest

from scenarios.errors import ResultFormatError
from scenarios.result import ClosedLoopResult


def test_metrics_of_synthetic_run_match_hand_values(synthetic_result):
    r = synthetic_result
    met = r.metrics
    # y = 0, edges at |y| <= 1, body 0.2 -> clearance 0.8 everywhere, no obstacle
    assert met["collision"] is False
    assert met["min_clearance"] == pytest.approx(0.8)
    # constraint 0 imposed at 19 of 20 steps, never violated; constraint 1 broken 5 times of 20
    assert met["violation_rates"] == [0.0, 0.25]
    assert met["max_violation_rate"] == 0.25
    assert met["violation_count"] == 5 and met["violation_trials"] == 39
    # x = t (1 m/s): goal at 0.75 with tolerance 0.1 reached at t = 0.65
    assert met["time_to_goal"] == pytest.approx(0.65)
    assert met["path_length"] == pytest.approx(1.0)
    assert met["fallback_count"] == 1
    assert met["status_counts"] == {"fallback": 1, "optimal": 19}
    assert met["alpha_error_max"] == pytest.approx(0.1)
    assert met["solve_time_median"] == pytest.approx(1.5e-3)
    # 20 periods of 0.05 s with d = (10, 10): 20 * 200 * 0.05
    assert met["control_effort"] == pytest.approx(200.0)
    json.dumps(met)  # plain JSON


def test_collision_detected_when_body_touches_obstacle(result_factory):
    r = result_factory(obstacles=[[0.5, 0.2, 0.05]])  # passes at distance 0.2 < 0.05 + 0.2
    assert r.collision
    assert r.min_clearance == pytest.approx(0.2 - 0.05 - 0.2)
    assert r.metrics["collision_time"] is not None


def test_save_load_round_trip_keeps_every_array(tmp_path, synthetic_result):
    r = synthetic_result
    r.save(tmp_path / "run")
    back = ClosedLoopResult.load(tmp_path / "run")
    assert back.metrics == r.metrics
    for name in ("x", "t", "stage1_offsets", "status", "snapshot_atoms", "fallback"):
        np.testing.assert_array_equal(getattr(back, name), getattr(r, name))
    assert back.info == {"note": "synthetic"}
    assert back.constraint_names == ["edge_y", "wall_x"]


def test_saved_result_contains_no_pickle(tmp_path, synthetic_result):
    synthetic_result.save(tmp_path)
    with np.load(tmp_path / "result.npz", allow_pickle=False) as npz:
        assert all(npz[k].dtype != object for k in npz.files)


def test_loading_a_missing_result_raises_format_error(tmp_path):
    with pytest.raises(ResultFormatError, match="cannot read"):
        ClosedLoopResult.load(tmp_path)


def test_dataframe_has_one_row_per_mpc_instant(synthetic_result):
    df = synthetic_result.to_dataframe()
    assert len(df) == synthetic_result.n_solves
    assert {"t", "p_x", "alpha_1", "eps_hat", "solve_time", "min_clearance"} <= set(df.columns)
    assert df["t"].iloc[1] == pytest.approx(0.05)
    assert df["n_violated"].sum() == 5


def test_binding_marks_constraints_the_plan_rides(result_factory):
    r = result_factory()
    plan = r.plan_x.copy()
    plan[:, 1, 1] = 0.5  # planned stage-1 position exactly on the constraint p_y <= 0.5
    import dataclasses

    r2 = dataclasses.replace(r, plan_x=plan)
    assert r2.binding[:, 0].sum() == r2.n_solves - 1  # not imposed at step 0
    assert r2.metrics["binding_count"] >= r2.n_solves - 1
    assert r2.metrics["binding_violation_count"] == 0


def test_violation_is_judged_against_the_untightened_bound(result_factory):
    import dataclasses

    r = result_factory()
    # constraint 1 is broken by 1 cm at the last 5 steps; a 2 cm tightening means the
    # plan was held 2 cm inside, and the chance constraint's bound is offset + tightening
    tight = np.zeros_like(r.stage1_offsets)
    tight[:, 1] = 0.02
    r2 = dataclasses.replace(r, stage1_tightening=tight)
    assert r.violated[:, 1].sum() == 5
    assert r2.violated[:, 1].sum() == 0
