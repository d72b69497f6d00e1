"""scenarios.analysis.timeseries: the table of one row per MPC instant."""

import dataclasses

import numpy as np
import pytest

from scenarios.analysis.timeseries import to_dataframe


def test_dataframe_has_one_row_per_mpc_instant(synthetic_result):
    r = synthetic_result
    df = to_dataframe(r)
    assert len(df) == r.n_solves and df.index.name == "j"
    assert list(df.columns[:8]) == ["t", "p_x", "p_y", "theta", "v_l", "v_r", "alpha_1",
                                    "alpha_2"]
    assert {"alpha_star_3", "eps_hat", "solve_time", "status", "min_clearance"} <= set(df)
    assert df["t"].iloc[1] == pytest.approx(0.05) and df["p_x"].iloc[2] == pytest.approx(0.1)
    assert df["n_violated"].sum() == 5 and df["n_violated"].iloc[-1] == 1
    # y = 0 between edges at |y| = 1 with a 0.2 m body: 0.8 m at every step
    np.testing.assert_allclose(df["min_clearance"], 0.8)
    np.testing.assert_allclose(df["alpha_error"], np.r_[np.zeros(10), np.full(10, 0.1)])


def test_one_value_per_instant_extras_become_columns(synthetic_result):
    r = dataclasses.replace(synthetic_result, extra={"level": np.arange(20.0),
                                                     "plan_cost": np.zeros((20, 2))})
    df = to_dataframe(r)
    np.testing.assert_array_equal(df["level"], np.arange(20.0))
    assert "plan_cost" not in df
