"""One row per MPC instant of a run, as a table (``timeseries.csv`` of ``drmpc run``)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from scenarios.analysis.evaluation import alpha_error, min_clearance_t, violations
from scenarios.loop.result import ClosedLoopResult

__all__ = ["to_dataframe"]

_COPIED = ("eps_hat", "eps", "gamma", "H", "confidence", "cost", "solve_time", "wall_time",
           "iterations", "status", "fallback", "max_slack", "solver_cpu_time")
"""Per-instant arrays of the result copied as columns."""


def to_dataframe(result: ClosedLoopResult) -> pd.DataFrame:
    """One row per MPC instant: time, state, input, learning, solver and clearance.

    Parameters
    ----------
    result : ClosedLoopResult

    Returns
    -------
    pandas.DataFrame
        Columns ``t, p_x, p_y, theta, v_l, v_r, alpha_1..p, alpha_star_1..p, alpha_error,
        eps_hat, eps, gamma, H, confidence, cost, solve_time, wall_time, iterations, status,
        fallback, max_slack, solver_cpu_time, n_violated, min_clearance`` (seconds, metres,
        radians, rad/s),
        then one column per ``result.extra`` array of one value per instant; indexed by
        the MPC instant ``j``. ``min_clearance`` is the smallest over the period's plant
        steps. A value that does not exist (no obstacle or edge to be clear of, no solve)
        is NaN, written as an empty cell in ``timeseries.csv``: the convention of
        ``metrics.json``, which writes ``null``; never ``inf``.
    """
    xm = result.x_mpc
    cols: dict[str, Any] = {"t": result.t_mpc, "p_x": xm[:, 0], "p_y": xm[:, 1],
                            "theta": xm[:, 2], "v_l": result.d[:, 0], "v_r": result.d[:, 1]}
    for name in ("alpha", "alpha_star"):
        values = getattr(result, name)
        cols.update({f"{name}_{i + 1}": values[:, i] for i in range(values.shape[1])})
    cols["alpha_error"] = alpha_error(result)
    cols.update({name: getattr(result, name) for name in _COPIED})
    cols["n_violated"] = violations(result)[0].sum(axis=1)
    J, m = result.n_solves, result.steps_per_period
    cols["min_clearance"] = (min_clearance_t(result)[: J * m].reshape(J, m).min(axis=1)
                             if J else np.zeros(0))
    cols.update({k: v for k, v in result.extra.items() if np.ndim(v) == 1})
    df = pd.DataFrame(cols)
    numeric = df.select_dtypes(include="number").columns
    df[numeric] = df[numeric].where(np.isfinite(df[numeric]))   # inf: no value, as null
    df.index.name = "j"
    return df
