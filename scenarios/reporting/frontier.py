"""The risk-performance frontier of a campaign run at several risk levels (issue 7).

``drmpc compare SCENARIO --betas 0.02,0.05,0.1`` runs every (scenario, controller, seed) at
each beta, as the beta variant of the scenario (:func:`scenarios.campaigns.runspec.with_beta`; the
variants of one scenario are its *family*). This module puts the variants side by side: for
each controller, against beta,

* the collision rate (runs with any penetration; Wilson 95% interval over runs),
* the violation rate of the stage-1 chance constraints on the steps where the plan rode
  them ("when binding"; Wilson 95% interval over those steps, which are correlated within a
  run, so the interval is optimistic), and the worst constraint's per-step rate,
* the median time to goal (runs that reached it) and the fraction of runs that reached it.

Every number is the comparison table's (:func:`scenarios.reporting.tables.aggregate`) of the
variant's scenario: the frontier is that table regrouped by family and beta. A family shows
a frontier when its runs cover at least two betas.

Where it appears: ``report.md`` (:func:`frontier_markdown`, one section per family with a
figure ``frontier_<family>.png`` and a table, before the per-scenario sections) and
``report.html`` (:func:`frontier_section`, the page's frontier slot, under the first
variant of each family on the page).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from scenarios.campaigns.campaign import load_run_metrics
from scenarios.reporting.plots._style import controller_color
from scenarios.reporting.sections import ReportFigure, ReportSection
from scenarios.reporting.tables import aggregate, markdown_table

__all__ = ["FRONTIER_COLUMNS", "families", "frontier_markdown", "frontier_section",
           "frontier_table", "plot_frontier"]

FAMILY_KEY = "scenario_family"
"""Key of ``metrics.json`` naming the scenario a beta variant belongs to."""
BETA_KEY = "controller_beta"
"""Key of ``metrics.json`` holding a beta variant's risk level."""

FRONTIER_COLUMNS = (
    ("controller", "controller", "{}"),
    ("scenario", "scenario", "{}"),          # the beta variant: every table names its rows
    ("beta", "beta", "{:g}"),
    ("n_runs", "runs", "{:d}"),
    ("collision_rate", "collision rate", "{:.2f}"),
    ("collision_ci", "95% CI (collisions)", "{}"),
    ("binding_violation_rate", "violation rate when binding", "{:.3f}"),
    ("binding_violation_ci", "95% CI (when binding)", "{}"),
    ("binding_trials", "binding steps", "{:d}"),
    ("max_constraint_violation_rate", "worst-constraint violation rate", "{:.4f}"),
    ("reached_rate", "reached goal", "{:.2f}"),
    ("time_to_goal_median", "time to goal (s)", "{:.2f}"),
    ("timed_out", "timed out", "{:d}"),
)
"""Columns of the frontier table: key of :func:`frontier_table`, header, format."""


def _ci(lo: float, hi: float) -> str:
    return "–" if not (np.isfinite(lo) and np.isfinite(hi)) else f"[{lo:.3f}, {hi:.3f}]"


def families(rows: Sequence[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Find the families of beta variants in a campaign's runs.

    Parameters
    ----------
    rows : sequence of dict
        Per-run metrics (``metrics.json``); a beta variant's carry ``scenario_family`` and
        ``controller_beta`` (written by :func:`scenarios.campaigns.campaign.run_one`).

    Returns
    -------
    dict
        ``family -> {variant scenario label -> beta}``, in the order the runs come, for the
        families whose runs cover at least two betas.
    """
    found: dict[str, dict[str, float]] = {}
    for r in rows:
        family, beta = r.get(FAMILY_KEY), r.get(BETA_KEY)
        if family is None or not isinstance(beta, int | float) or isinstance(beta, bool):
            continue
        found.setdefault(str(family), {}).setdefault(str(r["scenario"]), float(beta))
    return {f: v for f, v in found.items() if len(set(v.values())) >= 2}


def frontier_table(rows: Sequence[dict[str, Any]], family: str) -> pd.DataFrame:
    """Tabulate the frontier of one family: one row per (controller, beta).

    Parameters
    ----------
    rows : sequence of dict
        Per-run metrics of the campaign (other scenarios are ignored).
    family : str
        Scenario whose beta variants are compared.

    Returns
    -------
    pandas.DataFrame
        The columns of :func:`scenarios.reporting.tables.aggregate` (rates, their ``*_ci_low`` /
        ``*_ci_high`` bounds, medians) for each variant, plus ``family``, ``beta`` and the
        interval texts ``collision_ci`` and ``binding_violation_ci``; sorted by controller
        (in the order of the runs) then beta. Empty if the family has no variant.
    """
    variants = families(rows).get(family, {})
    mine = [r for r in rows if str(r.get("scenario")) in variants]
    if not mine:
        return pd.DataFrame()
    table = aggregate(mine)
    table.insert(0, "family", family)
    table.insert(2, "beta", table["scenario"].map(variants).astype(float))
    order = {c: i for i, c in enumerate(dict.fromkeys(str(r["controller"]) for r in mine))}
    table["_order"] = table["controller"].map(order)
    table = table.sort_values(["_order", "beta"]).drop(columns="_order").reset_index(drop=True)
    table["collision_ci"] = [_ci(lo, hi) for lo, hi in zip(
        table["collision_ci_low"], table["collision_ci_high"], strict=True)]
    table["binding_violation_ci"] = [_ci(lo, hi) for lo, hi in zip(
        table["binding_violation_ci_low"], table["binding_violation_ci_high"], strict=True)]
    return table


def _errorbars(ax, x, y, lo, hi, **style) -> None:
    y = np.asarray(y, dtype=float)
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    ok = np.isfinite(y)
    if not ok.any():
        return
    err = np.vstack([np.clip(y - lo, 0, None), np.clip(hi - y, 0, None)])
    err = np.where(np.isfinite(err), err, 0.0)
    ax.errorbar(np.asarray(x)[ok], y[ok], yerr=err[:, ok], capsize=3, marker="o", ms=4,
                lw=1.2, **style)


def plot_frontier(table: pd.DataFrame, family: str | None = None):
    """Draw the frontier: collision rate, violation rate when binding, time to goal vs beta.

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`frontier_table`.
    family : str, optional
        Shown in the title (default: the table's).

    Returns
    -------
    matplotlib.figure.Figure
        Three panels sharing a logarithmic beta axis; one line per controller, shifted
        sideways a little so that the intervals do not hide each other. The violation panel
        draws ``rate = beta`` (the chance constraint's promise) dashed.
    """
    family = family or str(table["family"].iloc[0])
    betas = np.sort(table["beta"].unique())
    controllers = list(dict.fromkeys(table["controller"]))
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.0), layout="constrained")
    for i, name in enumerate(controllers):
        g = table[table["controller"] == name].sort_values("beta")
        shift = 1.0 + 0.035 * (i - (len(controllers) - 1) / 2)
        x = g["beta"].to_numpy(float) * shift
        style = {"color": controller_color(name), "label": name}
        _errorbars(axes[0], x, g["collision_rate"], g["collision_ci_low"],
                   g["collision_ci_high"], **style)
        _errorbars(axes[1], x, g["binding_violation_rate"], g["binding_violation_ci_low"],
                   g["binding_violation_ci_high"], **style)
        ttg = g["time_to_goal_median"].to_numpy(float)
        axes[2].plot(x, ttg, marker="o", ms=4, lw=1.2, **style)
    span = np.array([betas.min() / 1.3, betas.max() * 1.3])
    axes[1].plot(span, span, ls="--", color="k", lw=1.0, label="rate = beta")
    titles = ("collision rate (runs, Wilson 95%)",
              "violation rate when binding (steps, Wilson 95%)",
              "median time to goal (runs that reached it), s")
    for ax, title in zip(axes, titles, strict=True):
        ax.set_xscale("log")
        ax.set_xticks(betas, [f"{b:g}" for b in betas])
        ax.minorticks_off()
        ax.set_xlim(*span)
        ax.set_xlabel("beta")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
    axes[0].set_ylim(-0.03, 1.03)
    axes[0].legend(fontsize=8)
    axes[1].set_ylim(bottom=0.0)
    axes[1].legend(handles=axes[1].get_lines()[-1:], fontsize=8)
    for ax, key, what in ((axes[1], "binding_violation_rate", "no binding step"),
                          (axes[2], "time_to_goal_median", "no run reached the goal")):
        if not np.isfinite(table[key].to_numpy(float)).any():
            ax.text(0.5, 0.5, what, transform=ax.transAxes, ha="center", va="center",
                    color="0.4")
    n = int(table["n_runs"].max())
    fig.suptitle(f"{family}: risk-performance frontier ({n} paired seeds per controller "
                 "and beta)")
    return fig


def _display(table: pd.DataFrame) -> pd.DataFrame:
    """Return the frontier's columns under their headers (for the HTML page)."""
    keys = [k for k, _, _ in FRONTIER_COLUMNS if k in table.columns]
    heads = {k: h for k, h, _ in FRONTIER_COLUMNS}
    shown = table[keys].copy()
    shown.columns = [heads[k] for k in keys]
    return shown


def _text(table: pd.DataFrame) -> list[str]:
    """Return the sentences under the frontier: what was run, and how to read it."""
    betas = ", ".join(f"{b:g}" for b in sorted(table["beta"].unique()))
    n = int(table["n_runs"].max())
    variants = ", ".join(dict.fromkeys(table.sort_values("beta")["scenario"]))
    return [f"Every controller ran the same {n} seeds of {table['family'].iloc[0]} at each "
            f"beta ({betas}), with controller.beta replaced (the learner's own beta is "
            f"unchanged); each beta is a scenario of its own in the tables ({variants}).",
            "Collision rate: runs with any penetration (Wilson 95% over runs). Violation rate "
            "when binding: stage-1 chance-constraint violations on the steps where the plan "
            "rode the constraint (Wilson 95% over steps; steps of a run are correlated, so "
            "the interval is optimistic); a calibrated controller sits near, and not above, "
            "the dashed line rate = beta. Time to goal: median over the runs that reached it. "
            "A controller that imposes no chance constraint (nominal) runs the same at every "
            "beta: its flat line is the reference."]


def frontier_markdown(out: str | Path, rows: Sequence[dict[str, Any]]) -> list[str]:
    """Return the frontier sections of ``report.md``; write ``frontier_<family>.png`` into ``out``.

    Parameters
    ----------
    out : str or pathlib.Path
        Campaign directory.
    rows : sequence of dict
        Per-run metrics of the campaign.

    Returns
    -------
    list of str
        Markdown lines (empty when no family covers two betas).
    """
    out = Path(out)
    lines: list[str] = []
    for family in families(rows):
        table = frontier_table(rows, family)
        fig = plot_frontier(table, family)
        png = out / f"frontier_{family}.png"
        fig.savefig(png, dpi=110)
        plt.close(fig)
        lines += [f"## Risk-performance frontier: {family}", ""]
        for paragraph in _text(table):
            lines += [paragraph, ""]
        lines += [markdown_table(table, FRONTIER_COLUMNS), "", f"![frontier]({png.name})", ""]
    return lines


def frontier_section(view) -> Any:
    """Return the frontier block of ``report.html`` for one scenario of the page (its slot).

    The frontier of a family is shown under its first variant on the page; the other
    variants get a line pointing there; scenarios that are no beta variant get nothing.
    The family's runs are those of the campaign's manifest in ``view.out`` (the runs the
    page is built from when ``drmpc compare`` or ``drmpc report`` writes it).

    Parameters
    ----------
    view : scenarios.reporting.html_report.CampaignView

    Returns
    -------
    scenarios.reporting.sections.ReportSection or None
    """
    mine = [r for r in view.rows if r.get(FAMILY_KEY) is not None]
    if not mine:
        return None
    family = str(mine[0][FAMILY_KEY])
    rows = load_run_metrics(Path(view.out))
    variants = families(rows).get(family)
    if not variants:
        return None
    first = next(iter(variants))
    title = f"risk-performance frontier: {family}"
    if view.scenario != first:
        betas = ", ".join(f"{b:g}" for b in sorted(set(variants.values())))
        return ReportSection(title, [f"The frontier of {family} over beta {betas} is shown "
                                     f"under {first}."])
    table = frontier_table(rows, family)
    figure = ReportFigure.from_matplotlib(
        plot_frontier(table, family), title,
        "Collision rate, violation rate when binding (dashed: rate = beta) and median time "
        "to goal against beta, per controller (Wilson 95% intervals).", dpi=80)
    return ReportSection(title, _text(table), [figure], _display(table))
