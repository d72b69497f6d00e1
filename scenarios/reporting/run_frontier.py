"""Run-level results of a campaign: per-run collision rates against the run budget (issue 17).

A run budget ``delta`` (``[controller] run_risk``, ``drmpc compare --run-risks``) promises
that at most a fraction ``delta`` of the runs has any collision or road-edge crossing. The
runs of a campaign are independent (one seed each), so the collision count of ``n`` runs is
binomial and its exact Clopper-Pearson 95 % interval says whether the promise was kept
(upper bound <= delta), broken (lower bound > delta), or not resolved with ``n`` runs (0
collisions in ``n`` runs bound the rate by ``1 - 0.025^(1/n)``: 0.036 at 100 runs, so delta
= 0.01 cannot be confirmed below about 370 runs).

This module builds

* :func:`run_level_table`: one row per (scenario, controller): runs, collisions, the
  interval, the budget, the clearance, the runs with a violation at a period end (what the
  union bound of the ledger covers, :mod:`drmpc.risk.ledger`), goal reached, time to goal;
* :func:`plot_run_frontier`: per-run collision rate against median time to goal, one point
  per variant of a family (the nominal MPC at each hand clearance, the DR-MPC at each run
  budget, ``drmpc compare --clearances ... --run-risks ...``);
* :func:`plot_ledger`: the ledger over one run (remaining budget, spent, the rate, each
  instant's charge);
* :func:`run_level_markdown` (``report.md``) and :func:`run_budget_section` (the slot of
  ``report.html``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from scipy.special import betaincinv

from scenarios.campaigns.campaign import load_run_metrics
from scenarios.campaigns.integrity import load_result, split_timed_out
from scenarios.campaigns.run_budget import variant_family
from scenarios.campaigns.runspec import DIGEST_CHARS
from scenarios.errors import ResultFormatError
from scenarios.reporting.plots._style import controller_color
from scenarios.reporting.sections import ReportFigure, ReportSection
from scenarios.reporting.tables import markdown_table

__all__ = ["RUN_LEVEL_COLUMNS", "clopper_pearson", "plot_ledger", "plot_run_frontier",
           "run_budget_section", "run_level_markdown", "run_level_table"]

RUN_LEVEL_COLUMNS = (
    ("scenario", "scenario", "{}"),
    ("controller", "controller", "{}"),
    ("run_risk", "run budget delta", "{:g}"),
    ("clearance", "planner clearance (m)", "{:g}"),
    ("n_runs", "runs", "{:d}"),
    ("collisions", "runs with a collision", "{:d}"),
    ("collision_rate", "per-run collision rate", "{:.3f}"),
    ("cp_interval", "Clopper-Pearson 95%", "{}"),
    ("verdict", "against delta", "{}"),
    ("period_end_runs", "runs violating at a period end", "{:d}"),
    ("reached_rate", "reached goal", "{:.2f}"),
    ("time_to_goal_median", "time to goal (s)", "{:.2f}"),
    ("overspent_runs", "ledger overspent", "{:d}"),
)
"""Columns of :func:`run_level_table`: key, header, format."""


def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper-Pearson) confidence interval of a binomial proportion.

    Parameters
    ----------
    k : int
        Successes (runs with a collision), ``0 <= k <= n``.
    n : int
        Trials (runs).
    level : float
        Confidence level.

    Returns
    -------
    tuple of float
        ``(low, high)``: ``low = B^{-1}(a/2; k, n - k + 1)`` (0 for ``k = 0``), ``high =
        B^{-1}(1 - a/2; k + 1, n - k)`` (1 for ``k = n``), ``a = 1 - level``; NaN for
        ``n = 0``.
    """
    if n <= 0:
        return math.nan, math.nan
    a = 1.0 - level
    low = 0.0 if k == 0 else float(betaincinv(k, n - k + 1, a / 2))
    high = 1.0 if k == n else float(betaincinv(k + 1, n - k, 1 - a / 2))
    return low, high


def _verdict(low: float, high: float, delta: float | None) -> str:
    if delta is None or not math.isfinite(high):
        return "–"
    if high <= delta:
        return "kept (upper bound <= delta)"
    if low > delta:
        return "BROKEN (lower bound > delta)"
    return "not resolved (delta inside the interval)"


def run_level_table(rows: Sequence[dict[str, Any]]) -> pd.DataFrame:
    """Tabulate the runs by (scenario, controller) at the run level.

    Parameters
    ----------
    rows : sequence of dict
        Per-run metrics (``metrics.json``; timed-out runs are left out).

    Returns
    -------
    pandas.DataFrame
        The keys of :data:`RUN_LEVEL_COLUMNS` plus ``family``, ``cp_low``, ``cp_high``; in
        the order the runs come.
    """
    rows, _ = split_timed_out(rows)
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((str(r["scenario"]), str(r["controller"])), []).append(r)
    out = []
    for (scenario, controller), g in groups.items():
        n = len(g)
        k = sum(bool(r.get("collision")) for r in g)
        low, high = clopper_pearson(k, n)
        deltas = {r.get("controller_run_risk") for r in g} - {None}
        delta = float(deltas.pop()) if len(deltas) == 1 else None
        clear = {r.get("planner_clearance") for r in g} - {None}
        ttg = [r["time_to_goal"] for r in g if r.get("time_to_goal") is not None]
        out.append({
            "family": str(g[0].get("run_family") or variant_family(scenario)),
            "scenario": scenario, "controller": controller,
            "run_risk": math.nan if delta is None else delta,
            "clearance": float(clear.pop()) if len(clear) == 1 else math.nan,
            "n_runs": n, "collisions": k, "collision_rate": k / n if n else math.nan,
            "cp_low": low, "cp_high": high, "cp_interval": f"[{low:.3f}, {high:.3f}]",
            "verdict": _verdict(low, high, delta),
            "period_end_runs": sum(sum(r.get("violation_count_per_constraint") or [0]) > 0
                                   for r in g),
            "reached_rate": float(np.mean([bool(r.get("reached_goal")) for r in g])),
            "time_to_goal_median": float(np.median(ttg)) if ttg else math.nan,
            "overspent_runs": sum(bool(r.get("ledger_overspent")) for r in g),
        })
    return pd.DataFrame(out)


def _kind(row) -> tuple[str, float]:
    """``("delta", value)`` for a run budget, ``("clearance", value)`` or ``("", nan)``."""
    if math.isfinite(row["run_risk"]):
        return "delta", float(row["run_risk"])
    if math.isfinite(row["clearance"]):
        return "clearance", float(row["clearance"])
    return "", math.nan


def plot_run_frontier(table: pd.DataFrame, family: str):
    """Draw per-run collision rate (Clopper-Pearson 95 %) against median time to goal.

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`run_level_table`; the rows of ``family`` are drawn.
    family : str

    Returns
    -------
    matplotlib.figure.Figure
        One curve per (controller, kind): the controller at each hand clearance (squares)
        and, for a controller that spends a run budget, at each budget (circles), each point
        labelled with its value; a short dashed line at ``delta`` beside each budget point.
    """
    g = table[table["family"] == family].copy()
    g["kind"], g["value"] = zip(*(_kind(r) for _, r in g.iterrows()), strict=True) \
        if len(g) else ((), ())
    fig, ax = plt.subplots(figsize=(8.5, 4.8), layout="constrained")
    x_all = g["time_to_goal_median"].to_numpy(float)
    span = np.nanmax(x_all) - np.nanmin(x_all) if np.isfinite(x_all).any() else 1.0
    dash = 0.04 * (span if span > 0 else 1.0)
    for (controller, kind), curve in g.groupby(["controller", "kind"], sort=False):
        curve = curve.sort_values("value")
        ok = np.isfinite(curve["time_to_goal_median"].to_numpy(float))
        curve = curve[ok]
        if curve.empty:
            continue
        color = controller_color(str(controller))
        marker = {"delta": "o", "clearance": "s"}.get(kind, "*")
        x, y = curve["time_to_goal_median"].to_numpy(float), curve["collision_rate"].to_numpy(
            float)
        err = np.vstack([np.clip(y - curve["cp_low"], 0, None),
                         np.clip(curve["cp_high"] - y, 0, None)])
        name = f"{controller} ({kind})" if kind else f"{controller} (scenario's own)"
        ax.errorbar(x, y, yerr=err, marker=marker, ms=5, capsize=3, color=color, lw=1.0,
                    ls="-" if kind else "none", label=name, alpha=0.9)
        for xi, yi, v in zip(x, y, curve["value"], strict=True):
            if math.isfinite(v):
                ax.annotate(f"{'d' if kind == 'delta' else 'c'}={v:g}", (xi, yi),
                            textcoords="offset points", xytext=(4, 6 if kind == "delta" else -10),
                            fontsize=7, color=color)
                if kind == "delta":
                    ax.plot([xi - dash, xi + dash], [v, v], ls="--", color=color, lw=0.9)
    ax.set_xlabel("median time to goal (s, runs that reached it)")
    ax.set_ylabel("per-run collision rate")
    ax.set_ylim(bottom=-0.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    n = int(g["n_runs"].max()) if len(g) else 0
    ax.set_title(f"{family}: per-run collision rate against time to goal, {n} paired seeds\n"
                 "bars: Clopper-Pearson 95%; c = hand planner clearance (m), d = run budget "
                 "delta (dashes at delta)", fontsize=9)
    return fig


def plot_ledger(result):
    """Draw a run's risk ledger over time (``result.extra["ledger_*"]``).

    Parameters
    ----------
    result : scenarios.loop.result.ClosedLoopResult
        A run of a controller with a run budget.

    Returns
    -------
    matplotlib.figure.Figure or None
        Two panels: remaining and spent budget; the per-instant rate and charge (log
        scale), with the instants where a stage-1 constraint was within reach shaded.
        ``None`` if the run has no ledger.
    """
    extra = getattr(result, "extra", {}) or {}
    if "ledger_remaining" not in extra:
        return None
    t = np.asarray(result.t_mpc, dtype=float) if hasattr(result, "t_mpc") else \
        np.arange(len(extra["ledger_remaining"]))
    get = {k: np.asarray(extra[f"ledger_{k}"], dtype=float)
           for k in ("remaining", "spent", "rate", "charge", "in_reach", "exhausted")}
    t = t[:len(get["remaining"])]
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6), layout="constrained")
    axes[0].plot(t, get["remaining"], label="remaining")
    axes[0].plot(t, get["spent"], label="spent")
    delta = float(np.nanmax(get["remaining"] + get["spent"]))
    axes[0].axhline(delta, ls="--", color="k", lw=0.8, label=f"delta = {delta:g}")
    axes[0].set_ylabel("probability")
    axes[0].set_title("run budget", fontsize=10)
    axes[0].legend(fontsize=8)
    near = get["in_reach"] > 0
    for ax in axes:
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    axes[1].plot(t, get["rate"], label="rate (per instant)")
    charge = np.where(get["charge"] > 0, get["charge"], np.nan)
    axes[1].plot(t, charge, ".", ms=3, label="charge (what the plan risked)")
    axes[1].set_yscale("log")
    top = np.nanmax(np.concatenate([get["rate"], get["charge"]]))
    if np.isfinite(top):
        axes[1].fill_between(t, 0, top, where=near, color="0.85", step="mid",
                             label="a stage-1 constraint within reach")
    axes[1].set_title("per instant", fontsize=10)
    axes[1].legend(fontsize=8)
    exhausted = np.flatnonzero(get["exhausted"] > 0)
    if exhausted.size:
        axes[0].axvline(t[exhausted[0]], color="r", lw=1.0, label="exhausted")
    fig.suptitle(f"risk ledger of {result.controller}, seed {result.seed}", fontsize=10)
    return fig


def _first_ledger_run(out: Path, rows: Sequence[dict[str, Any]]):
    """Return the result of the lowest-seed run that spent a run budget, or ``None``."""
    mine = sorted((r for r in rows if r.get("controller_run_risk") is not None
                   and not r.get("timed_out")), key=lambda r: int(r["seed"]))
    for r in mine[:3]:
        path = (Path(out) / "runs" / f"{r['scenario']}-{str(r['scenario_digest'])[:DIGEST_CHARS]}"
                / str(r["controller"]) / f"seed_{int(r['seed']):04d}")
        try:
            return load_result(path)
        except (ResultFormatError, OSError, KeyError):
            continue
    return None


def _text(table: pd.DataFrame) -> list[str]:
    return ["Per-run collision rate: runs in which the body penetrated an obstacle or "
            "crossed a road edge at any plant step (1 ms), with its exact Clopper-Pearson 95% "
            "interval over the independent runs. A controller given a run budget delta "
            "promises a rate at most delta: kept when the interval's upper bound is at most "
            "delta; with few runs it cannot be resolved (0 collisions in n runs bound the "
            "rate by 1 - 0.025^(1/n): 0.036 at 100 runs, 0.0122 at 300). The ledger's union "
            "bound covers the constraints at the MPC instants (period ends): 'runs violating "
            "at a period end' counts those, the collisions column every plant step."]


def run_level_markdown(out: str | Path, rows: Sequence[dict[str, Any]]) -> list[str]:
    """Return the run-level section of ``report.md`` and write its figures into ``out``.

    Empty when no run of the campaign spent a run budget and none is a clearance variant.
    """
    out = Path(out)
    table = run_level_table(rows)
    if table.empty or not (np.isfinite(table["run_risk"]).any()
                           or (table["scenario"] != table["family"]).any()):
        return []
    lines = ["## Run budget: per-run collision rate against delta", ""]
    lines += [p + "\n" for p in _text(table)]
    lines += [markdown_table(table, RUN_LEVEL_COLUMNS), ""]
    for family in dict.fromkeys(table["family"]):
        if int((table["family"] == family).sum()) < 3:
            continue
        fig = plot_run_frontier(table, family)
        png = out / f"run_frontier_{family}.png"
        fig.savefig(png, dpi=110)
        plt.close(fig)
        lines += [f"**run-level frontier: {family}**", "", f"![run frontier]({png.name})", ""]
    result = _first_ledger_run(out, rows)
    fig = None if result is None else plot_ledger(result)
    if fig is not None:
        png = out / "ledger.png"
        fig.savefig(png, dpi=110)
        plt.close(fig)
        lines += [f"**the risk ledger over one run ({result.scenario}, {result.controller}, "
                  f"seed {result.seed})**", "", "![ledger](ledger.png)", ""]
    return lines


def run_budget_section(view) -> Any:
    """Return the run-level block of ``report.html`` for one scenario (its slot), or ``None``.

    The scenario's rows of :func:`run_level_table`, the run-level frontier of its family
    (under the family's own scenario, or its first variant on the page) and the ledger of
    its first run with a budget.
    """
    mine = run_level_table(view.rows)
    if mine.empty or not (np.isfinite(mine["run_risk"]).any()
                          or (mine["scenario"] != mine["family"]).any()):
        return None
    keys = [k for k, _, _ in RUN_LEVEL_COLUMNS if k in mine.columns]
    shown = mine[keys].copy()
    shown.columns = [h for k, h, _ in RUN_LEVEL_COLUMNS if k in mine.columns]
    figures = []
    family = str(mine["family"].iloc[0])
    everything = run_level_table(load_run_metrics(Path(view.out)))
    members = list(dict.fromkeys(everything[everything["family"] == family]["scenario"]))
    if members and view.scenario == (family if family in members else members[0]) and \
            len(everything[everything["family"] == family]) >= 3:
        figures.append(ReportFigure.from_matplotlib(
            plot_run_frontier(everything, family), f"run-level frontier: {family}",
            "Per-run collision rate (Clopper-Pearson 95%) against median time to goal, "
            "every variant of the family (hand clearances, run budgets).", dpi=80))
    result = _first_ledger_run(Path(view.out), view.rows)
    fig = None if result is None else plot_ledger(result)
    if fig is not None:
        figures.append(ReportFigure.from_matplotlib(
            fig, f"risk ledger ({result.controller}, seed {result.seed})",
            "Remaining and spent budget; per-instant rate and charge; shaded: a stage-1 "
            "constraint within reach.", dpi=70))
    return ReportSection("run budget: per-run collision rate against delta", _text(mine),
                         figures, shown.set_index("controller"))
