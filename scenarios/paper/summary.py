"""Summary of the open-loop runs: per-zone tracking metrics, and their means over seeds."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from scenarios.paper.simulation import PaperRun

__all__ = ["SUMMARY_COLUMNS", "aggregate", "zone_summary"]

SUMMARY_COLUMNS = ("mode", "seed", "zone", "steps", "mean_err_2nd_half", "p95_err_2nd_half",
                   "frac_err_le_gamma", "frac_err_le_gamma_2nd_half", "median_eps_hat")


def zone_summary(run: PaperRun) -> list[dict[str, object]]:
    """Per-zone metrics of one run.

    For each zone visited: mean and 95th percentile of ``||alpha - alpha*||_inf`` over the
    second half (in time) of the zone's steps, the fraction of steps with
    ``||alpha - alpha*||_inf <= gamma`` (whole zone and second half) and the median eps_hat.
    """
    err = run.alpha_error
    rows = []
    for name in dict.fromkeys(run.zone.tolist()):
        idx = np.flatnonzero(run.zone == name)
        second = idx[len(idx) // 2:]
        rows.append({
            "mode": run.mode, "seed": run.seed, "zone": name, "steps": int(idx.size),
            "mean_err_2nd_half": float(err[second].mean()),
            "p95_err_2nd_half": float(np.percentile(err[second], 95)),
            "frac_err_le_gamma": float(np.mean(err[idx] <= run.gamma[idx])),
            "frac_err_le_gamma_2nd_half": float(np.mean(err[second] <= run.gamma[second])),
            "median_eps_hat": float(np.median(run.eps_hat[idx])),
        })
    return rows


def aggregate(rows: Sequence[dict[str, object]]) -> list[dict[str, object]]:
    """Mean over seeds of the per-zone metrics (seed column set to "all")."""
    out = []
    keys = dict.fromkeys((r["mode"], r["zone"]) for r in rows)
    for mode, zone in keys:
        sel = [r for r in rows if r["mode"] == mode and r["zone"] == zone]
        agg: dict[str, object] = {"mode": mode, "seed": "all", "zone": zone,
                                  "steps": int(np.mean([r["steps"] for r in sel]))}
        for col in SUMMARY_COLUMNS[4:]:
            agg[col] = float(np.mean([r[col] for r in sel]))
        agg["max_p95_err_over_seeds"] = float(max(r["p95_err_2nd_half"] for r in sel))
        agg["max_mean_err_over_seeds"] = float(max(r["mean_err_2nd_half"] for r in sel))
        out.append(agg)
    return out
