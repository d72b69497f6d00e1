"""The comparison table of a campaign: pooled metrics per controller, and its text forms.

The shared table model of the three report modules (:mod:`.report` writes ``report.md`` and
``comparison.*``, :mod:`.html_report` the page, :mod:`.frontier` and :mod:`.run_frontier`
their tables): :func:`aggregate` pools the runs' metrics per (scenario, controller),
:data:`COMPARISON_COLUMNS` names its columns, :func:`markdown_table` and
:func:`summary_lines` write it as text.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from scenarios.analysis.metrics import wilson_interval
from scenarios.campaigns.integrity import split_timed_out

__all__ = ["BASELINE", "COMPARISON_COLUMNS", "aggregate", "markdown_table", "summary_lines"]


BASELINE = "nominal"
"""Controller against which the paired price of robustness is computed."""


COMPARISON_COLUMNS = (
    ("controller", "controller", "{}"),
    ("n_runs", "runs", "{:d}"),
    ("collision_rate", "collision rate", "{:.2f}"),
    ("collision_ci", "95% CI", "{}"),
    ("collision_moving_rate", "with moving obstacles", "{:.2f}"),
    ("max_constraint_violation_rate", "max violation rate", "{:.4f}"),
    ("max_constraint_violation_ci", "95% CI", "{}"),
    ("binding_violation_rate", "violation rate when binding", "{:.3f}"),
    ("min_clearance_min", "min clearance (m)", "{:.4f}"),
    ("min_clearance_median", "median min clearance (m)", "{:.4f}"),
    ("reached_rate", "reached goal", "{:.2f}"),
    ("stalled_total", "stalled (deadlock)", "{:d}"),
    ("progress_median", "median progress", "{:.2f}"),
    ("replans_total", "replans", "{:d}"),
    ("time_to_goal_median", "time to goal (s)", "{:.2f}"),
    ("time_to_goal_vs_baseline", "paired Δ time (s)", "{:+.3f}"),
    ("path_length_median", "path length (m)", "{:.2f}"),
    ("path_length_vs_baseline", "paired Δ length (m)", "{:+.3f}"),
    ("cost_median", "cost", "{:.4g}"),
    ("control_effort_median", "effort", "{:.4g}"),
    ("solve_time_median", "solver time (ms)", "{:.2f}"),
    ("solver_cpu_time_median", "solver CPU (ms)", "{:.2f}"),
    ("wall_time_median", "solve wall (ms)", "{:.2f}"),
    ("wall_time_p95", "solve wall p95 (ms)", "{:.2f}"),
    ("fallback_total", "fallbacks", "{:d}"),
    ("soft_total", "soft solves", "{:d}"),
    ("alpha_error_mean", "mean alpha error", "{:.3f}"),
    ("eps_hat_median", "median eps_hat (mm)", "{:.3f}"),
    ("timed_out", "timed out (not in the other columns)", "{:d}"),
)


def _ci_text(lo: float, hi: float) -> str:
    return "–" if math.isnan(lo) else f"[{lo:.3f}, {hi:.3f}]"


def _median(values: Sequence[Any]) -> float:
    v = np.array([x for x in values if x is not None], dtype=float)
    v = v[np.isfinite(v)]
    return float(np.median(v)) if v.size else math.nan


def aggregate(rows: Sequence[dict[str, Any]], baseline: str = BASELINE) -> pd.DataFrame:
    """Pool per-run metrics into one row per (scenario, controller).

    Parameters
    ----------
    rows : sequence of dict
        Per-run metrics (``metrics.json`` of each run).
    baseline : str
        Controller of the paired differences (``*_vs_baseline``: median over the seeds where
        both runs reached the goal of ``controller - baseline``).

    Returns
    -------
    pandas.DataFrame
        Columns: see :data:`COMPARISON_COLUMNS` (and their raw interval bounds).
    """
    rows, timed_out = split_timed_out(rows)
    df = pd.DataFrame(list(rows))
    nan_row = {k: math.nan for k, _, _ in COMPARISON_COLUMNS} | {
        f"{k}_ci_{e}": math.nan for k in ("collision", "max_constraint_violation",
                                           "binding_violation") for e in ("low", "high")}
    out = [nan_row | {"scenario": s, "controller": c, "n_runs": 0, "timed_out": n,
                      "collision_ci": "–", "max_constraint_violation_ci": "–"}
           for (s, c), n in timed_out.items() if df.empty or not (
               (df["scenario"] == s) & (df["controller"] == c)).any()]
    if df.empty:
        return pd.DataFrame(out)
    for (scenario, controller), g in df.groupby(["scenario", "controller"], sort=False):
        n = len(g)
        n_coll = int(g["collision"].astype(bool).sum())
        c_lo, c_hi = wilson_interval(n_coll, n)
        # pooled per-constraint violation counts over seeds, then the worst constraint
        counts = np.sum([np.asarray(v, dtype=int) for v in g["violation_count_per_constraint"]],
                        axis=0) if n else np.zeros(0)
        trials = np.sum([np.asarray(v, dtype=int) for v in g["violation_trials_per_constraint"]],
                        axis=0) if n else np.zeros(0)
        counts, trials = np.atleast_1d(counts), np.atleast_1d(trials)
        if trials.size and trials.max() > 0:
            rates = np.where(trials > 0, counts / np.maximum(trials, 1), -1.0)
            worst = int(np.argmax(rates))
            v_rate = float(rates[worst])
            v_lo, v_hi = wilson_interval(int(counts[worst]), int(trials[worst]))
        else:
            worst, v_rate, v_lo, v_hi = -1, math.nan, math.nan, math.nan
        b_count = int(g.get("binding_count", pd.Series([0] * n)).sum())
        b_viol = int(g.get("binding_violation_count", pd.Series([0] * n)).sum())
        b_lo, b_hi = wilson_interval(b_viol, b_count)
        soft = sum(int(sc.get("soft", 0)) for sc in g["status_counts"])
        row = {
            "scenario": scenario, "controller": controller, "n_runs": n,
            "timed_out": timed_out.get((scenario, controller), 0),
            "collision_rate": n_coll / n, "collision_ci_low": c_lo, "collision_ci_high": c_hi,
            "collision_ci": _ci_text(c_lo, c_hi),
            "collision_moving_rate": (float(g["collision_moving"].astype(bool).mean())
                                      if "collision_moving" in g else 0.0),
            "max_constraint_violation_rate": v_rate, "worst_constraint": worst,
            "max_constraint_violation_ci_low": v_lo, "max_constraint_violation_ci_high": v_hi,
            "max_constraint_violation_ci": _ci_text(v_lo, v_hi),
            "pooled_violation_rate": float(g["violation_count"].sum()
                                           / max(1, g["violation_trials"].sum())),
            "run_max_violation_rate_mean": float(g["max_violation_rate"].mean()),
            "binding_trials": b_count,
            "binding_violation_rate": b_viol / b_count if b_count else math.nan,
            "binding_violation_ci_low": b_lo, "binding_violation_ci_high": b_hi,
            "min_clearance_min": float(g["min_clearance"].min()),
            "min_clearance_median": float(g["min_clearance"].median()),
            "reached_rate": float(g["reached_goal"].astype(bool).mean()),
            "time_to_goal_median": _median(g["time_to_goal"]),
            "path_length_median": _median(g["path_length"]),
            "cost_median": _median(g["cost"]),
            "control_effort_median": _median(g["control_effort"]),
            "solve_time_median": 1e3 * _median(g["solve_time_median"]),
            "solver_cpu_time_median": 1e3 * _median(
                g.get("solver_cpu_time_median", ())),
            "wall_time_median": 1e3 * _median(g["wall_time_median"]),
            "wall_time_p95": 1e3 * _median(g["wall_time_p95"]),
            "fallback_total": int(g["fallback_count"].sum()),
            "soft_total": soft,
            "alpha_error_mean": float(pd.to_numeric(g["alpha_error_mean"]).mean()),
            "eps_hat_median": 1e3 * _median(g["eps_hat_median"]),
            "run_wall_time_median": _median(g["run_wall_time"]),
        }
        row.update(_planner_columns(g))
        base = df[(df["scenario"] == scenario) & (df["controller"] == baseline)]
        for metric in ("time_to_goal", "path_length"):
            paired = g.merge(base[["seed", metric]], on="seed", suffixes=("", "_base"))
            diff = pd.to_numeric(paired[metric]) - pd.to_numeric(paired[f"{metric}_base"])
            row[f"{metric}_vs_baseline"] = _median(diff.tolist()) if len(base) else math.nan
        out.append(row)
    return pd.DataFrame(out)


def _planner_columns(g: pd.DataFrame) -> dict[str, Any]:
    """Stalled runs, median progress and replans of one group (NaN for older runs)."""
    if "stalled" not in g.columns:
        return {"stalled_total": math.nan, "progress_median": math.nan,
                "replans_total": math.nan}
    stalled = g["stalled"].fillna(False).astype(bool)
    replans = pd.to_numeric(g.get("replans", pd.Series(dtype=float)), errors="coerce")
    return {"stalled_total": int(stalled.sum()),
            "progress_median": _median(g["progress"]) if "progress" in g.columns
            else math.nan,
            "replans_total": int(replans.fillna(0).sum())}


def markdown_table(table: pd.DataFrame, columns=COMPARISON_COLUMNS) -> str:
    """Render the comparison as a GitHub markdown table (NaN shown as ``–``)."""
    present = [(key, head, fmt) for key, head, fmt in columns if key in table.columns]
    lines = ["| " + " | ".join(head for _, head, _ in present) + " |",
             "|" + "|".join("---" for _ in present) + "|"]
    for _, row in table.iterrows():
        cells = []
        for key, _, fmt in present:
            value = row[key]
            if isinstance(value, float) and not np.isfinite(value):
                cells.append("–")
            else:
                try:
                    cells.append(fmt.format(value))
                except (ValueError, TypeError):
                    cells.append(str(value))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def summary_lines(g: pd.DataFrame, beta: float | None) -> list[str]:
    """Write a few sentences answering "what does robustness buy, and what does it cost".

    Parameters
    ----------
    g : pandas.DataFrame
        One scenario's rows of :func:`aggregate`.
    beta : float or None
        Risk level of the chance constraints.

    Returns
    -------
    list of str
        Markdown bullet lines (``"- ..."``) and a closing blank line; empty without a
        ``drmpc`` row.
    """
    rows = g.set_index("controller")
    if "drmpc" not in rows.index:
        return []
    d = rows.loc["drmpc"]
    n = int(d["n_runs"])
    if n == 0:  # every DR-MPC run timed out
        return [f"- DR-MPC: all {int(d['timed_out'])} runs timed out.", ""]
    text = [f"DR-MPC: {round(d['collision_rate'] * n)}/{n} runs with a collision"]
    for other in ("nominal", "nominal-smooth", "sample-average", "nonlinear"):
        if other in rows.index:
            o = rows.loc[other]
            text.append(f"{other} {round(o['collision_rate'] * o['n_runs'])}/{int(o['n_runs'])}")
    lines = ["- " + "; ".join(text) + "."]
    stalled = [(name, rows.loc[name]) for name in rows.index
               if np.isfinite(rows.loc[name].get("stalled_total", math.nan))
               and rows.loc[name]["stalled_total"] > 0]
    if stalled:
        lines.append("- Stalled (deadlocked: the distance to the goal improved by less than "
                     "0.1 m over 2 s; never counted as reaching the goal): " + "; ".join(
                         f"{name} {int(r['stalled_total'])}/{int(r['n_runs'])}"
                         for name, r in stalled) + ".")
    rate, lo, hi = (d["max_constraint_violation_rate"], d["max_constraint_violation_ci_low"],
                    d["max_constraint_violation_ci_high"])
    if np.isfinite(rate):
        verdict = "" if beta is None else (" (at most beta)" if rate <= beta
                                           else " (ABOVE beta)")
        lines.append(f"- DR-MPC worst-constraint violation rate {rate:.4f}, Wilson 95% "
                     f"[{lo:.4f}, {hi:.4f}]" + (f", beta = {beta}" if beta is not None else "")
                     + verdict + ".")
    if np.isfinite(d.get("time_to_goal_vs_baseline", math.nan)):
        lines.append(f"- Price of robustness against {BASELINE} (paired medians): time to goal "
                     f"{d['time_to_goal_vs_baseline']:+.3f} s, path length "
                     f"{d['path_length_vs_baseline']:+.3f} m; minimum clearance "
                     f"{100 * d['min_clearance_min']:.1f} cm (worst run).")
    return lines + [""]
