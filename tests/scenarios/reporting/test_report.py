import math

import pytest

from scenarios.reporting.tables import aggregate, markdown_table


def _row(controller, seed, collision, viol, trials, ttg, length):
    return {"scenario": "s", "controller": controller, "seed": seed, "collision": collision,
            "violation_count_per_constraint": viol, "violation_trials_per_constraint": trials,
            "violation_count": sum(viol), "violation_trials": sum(trials),
            "max_violation_rate": max(v / t for v, t in zip(viol, trials, strict=True)),
            "binding_count": 4, "binding_violation_count": 1 if collision else 0,
            "min_clearance": -0.01 if collision else 0.1, "reached_goal": ttg is not None,
            "time_to_goal": ttg, "path_length": length, "cost": 1.0, "control_effort": 2.0,
            "solve_time_median": 1e-3, "wall_time_median": 2e-3, "wall_time_p95": 3e-3,
            "fallback_count": 0, "status_counts": {"optimal": 10, "soft": 1},
            "alpha_error_mean": 0.1, "eps_hat_median": 1e-4, "run_wall_time": 1.0}


def test_aggregate_pools_worst_constraint_over_seeds_and_pairs_by_seed():
    rows = [_row("nominal", 0, True, [3, 1], [100, 100], 7.0, 10.0),
            _row("nominal", 1, False, [2, 0], [100, 100], 7.2, 10.1),
            _row("drmpc", 0, False, [0, 1], [100, 100], 7.5, 10.4),
            _row("drmpc", 1, False, [0, 0], [100, 100], None, 9.0)]
    t = aggregate(rows).set_index("controller")
    assert t.loc["nominal", "collision_rate"] == 0.5
    assert t.loc["nominal", "max_constraint_violation_rate"] == pytest.approx(5 / 200)
    assert t.loc["nominal", "worst_constraint"] == 0
    assert t.loc["drmpc", "max_constraint_violation_rate"] == pytest.approx(1 / 200)
    assert t.loc["drmpc", "worst_constraint"] == 1
    # paired: only seed 0 has both times -> 7.5 - 7.0
    assert t.loc["drmpc", "time_to_goal_vs_baseline"] == pytest.approx(0.5)
    assert t.loc["drmpc", "path_length_vs_baseline"] == pytest.approx(
        (0.4 + (9.0 - 10.1)) / 2)
    assert t.loc["drmpc", "reached_rate"] == 0.5
    assert t.loc["nominal", "soft_total"] == 2
    lo, hi = t.loc["nominal", "collision_ci_low"], t.loc["nominal", "collision_ci_high"]
    assert lo < 0.5 < hi


def test_markdown_table_has_a_row_per_controller_and_dashes_for_nan():
    rows = [_row("nominal", 0, True, [3], [100], None, 10.0)]
    text = markdown_table(aggregate(rows))
    lines = text.splitlines()
    assert len(lines) == 3 and lines[2].startswith("| nominal | 1 | 1.00 |")
    assert "–" in lines[2]  # time to goal never reached
    assert not math.isnan(aggregate(rows).loc[0, "collision_rate"])
