"""Campaign reports: the comparison table (markdown and CSV) and the report with figures.

The comparison pools the runs of each (scenario, controller) over seeds. Rates come with
Wilson 95% intervals; note that the (step, constraint) trials of one run are correlated in
time, so the pooled per-step intervals are optimistic, while the collision rate counts
independent runs.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib
import matplotlib.pyplot as plt
import pandas as pd

from scenarios.campaigns.campaign import load_run_metrics, run_dir
from scenarios.campaigns.integrity import load_result
from scenarios.errors import ResultFormatError
from scenarios.loop.controllers import controller_lines
from scenarios.reporting.frontier import frontier_markdown
from scenarios.reporting.html_report import DrilldownFigures, write_html_report
from scenarios.reporting.plots import save_comparison_figures
from scenarios.reporting.plots._style import FAST_RC
from scenarios.reporting.plots.campaign import plot_campaign_rates
from scenarios.reporting.run_frontier import run_level_markdown
from scenarios.reporting.tables import BASELINE, aggregate, markdown_table, summary_lines

__all__ = ["write_campaign_outputs", "write_comparison", "write_report"]


def write_comparison(rows: Sequence[dict[str, Any]], out: str | Path,
                     baseline: str = BASELINE) -> pd.DataFrame:
    """Write ``comparison.csv`` and ``comparison.md`` into ``out``; return the table."""
    out = Path(out)
    table = aggregate(rows, baseline)
    table.to_csv(out / "comparison.csv", index=False)
    parts = []
    for scenario, g in table.groupby("scenario", sort=False) if not table.empty else []:
        parts.append(f"### {scenario}\n\n{markdown_table(g)}\n")
    (out / "comparison.md").write_text("\n".join(parts) if parts else "(no finished runs)\n",
                                         encoding="utf-8")
    return table


def write_report(out: str | Path, rows: Sequence[dict[str, Any]], table: pd.DataFrame,
                 figure_dirs: dict[str, Path], machine: str, beta: float | None = None) -> Path:
    """Write ``report.md``: what was run, the comparison tables and the figures.

    Parameters
    ----------
    out : str or pathlib.Path
        Campaign directory.
    rows : sequence of dict
        Per-run metrics.
    table : pandas.DataFrame
        From :func:`aggregate`.
    figure_dirs : dict
        Scenario name -> directory holding its figures (relative links are written).
    machine : str
        Description of the machine (platform, CPU count).
    beta : float, optional
        Risk level of the chance constraints, for the text.

    Returns
    -------
    pathlib.Path
    """
    out = Path(out)
    seeds = sorted({int(r["seed"]) for r in rows})
    lines = ["# drmpc comparison report", "",
             f"{len(rows)} runs; seeds {seeds[0]}..{seeds[-1]} ({len(seeds)} seeds), paired: "
             "every controller sees the same noise realization for a given seed.",
             f"Machine: {machine}.", "",
             "The same report as one page with sortable tables and each run's figures: "
             "[report.html](report.html).", ""]
    if beta is not None:
        lines += [f"Chance constraints are imposed with beta = {beta}: a robust controller "
                  f"should show a violation rate at most {beta}.", ""]
    lines += [
        "Columns: *collision rate* = fraction of runs in which the body penetrated an "
        "obstacle or a road edge at any plant step (Wilson 95% CI over runs); *with moving "
        "obstacles* = the fraction with such a penetration of a moving obstacle (counted in "
        "the collision rate too); *max violation "
        "rate* = for the worst constraint, the fraction of MPC steps at which the realized "
        "position one period later broke the stage-1 constraint the controller imposed, "
        "pooled over seeds (Wilson 95% CI; steps within a run are correlated, so this "
        "interval is optimistic); *violation rate when binding* = the same restricted to the "
        "steps where the planned stage-1 position was on the constraint (the controller "
        "relied on it); *stalled (deadlock)* = runs that did not reach the goal and whose "
        "distance to it improved by less than 0.1 m over some 2 s (they count as not "
        "reaching it); *median progress* = fraction of the reference path covered (1 at the "
        "goal); *replans* = new paths the planner made after the first (goal-only "
        "scenarios); *paired Δ* = median over seeds of (controller − nominal).", ""]

    described = controller_lines(str(r["controller"]) for r in rows)
    if described:
        lines += ["Controllers:", "", *described, ""]

    lines += frontier_markdown(out, rows)

    lines += run_level_markdown(out, rows)
    for scenario, g in table.groupby("scenario", sort=False):
        lines += [f"## {scenario}", ""]
        lines += summary_lines(g, beta)
        lines += [markdown_table(g), ""]

        with matplotlib.rc_context(FAST_RC):
            fig = plot_campaign_rates(g, beta)
            rates_png = out / f"rates_{scenario}.png"
            fig.savefig(rates_png, dpi=110)
        plt.close(fig)
        lines += [f"![rates]({rates_png.name})", ""]
        d = figure_dirs.get(scenario)
        if d is not None:
            rel = Path(d).relative_to(out) if Path(d).is_relative_to(out) else Path(d)
            for name, caption in (("map.png", "paths of every controller (first seed)"),
                                  ("clearance.png", "clearance over time (first seed)"),
                                  ("solve_times.png", "solve times (first seed)")):
                if (Path(d) / name).is_file():
                    lines += [f"**{caption}**", "", f"![{name}]({rel / name})", ""]
    path = out / "report.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def write_campaign_outputs(out: str | Path, specs: Sequence, machine: str,
                           executor: Any = None, prefetch: Any = None
                           ) -> tuple[pd.DataFrame, Path, dict[str, Path]]:
    """Comparison tables, first-seed figures and reports of a finished campaign.

    Writes ``comparison.csv``/``.md``, ``figures/<scenario>/``, ``rates_<scenario>.png``,
    ``report.md`` and ``report.html`` (:func:`scenarios.reporting.html_report.write_html_report`).
    With an ``executor`` the drill-down figures of ``report.html`` (most of the drawing) are
    submitted to it first and drawn there while this process draws and writes the rest.

    Parameters
    ----------
    out : str or pathlib.Path
        Campaign directory.
    specs : sequence of scenarios.campaigns.campaign.RunSpec
        The runs of the campaign (those not on disk are skipped).
    machine : str
        Description of the machine, written into the report.
    executor : concurrent.futures.Executor, optional
        Where the drill-down figures are drawn
        (:class:`scenarios.reporting.html_report.DrilldownFigures`);
        default: in this process.
    prefetch : scenarios.reporting.html_report.DrilldownPrefetch, optional
        Drill-down figures submitted while the campaign finished (taken where chosen).

    Returns
    -------
    table : pandas.DataFrame
        From :func:`aggregate`.
    report : pathlib.Path
        ``report.md``.
    figure_dirs : dict
        Scenario name -> directory of its comparison figures.
    """
    out = Path(out)
    rows = load_run_metrics(out, specs)
    table = write_comparison(rows, out)
    drilldown = DrilldownFigures(out, rows, executor=executor,   # first: drawn meanwhile
                                 prefetch=prefetch)
    try:
        by_scenario: dict[str, list] = {}
        for spec in specs:
            by_scenario.setdefault(spec.scenario_label, []).append(spec)
        figure_dirs: dict[str, Path] = {}
        betas = set()
        for label, group in by_scenario.items():
            first_seed = min(s.seed for s in group)
            results = []
            for spec in group:
                if spec.seed == first_seed:
                    try:
                        results.append(load_result(run_dir(out, spec)))
                    except ResultFormatError:
                        continue
            if results:
                betas.add(results[0].beta)
                figure_dirs[label] = out / "figures" / label
                save_comparison_figures(results, figure_dirs[label])
        beta = betas.pop() if len(betas) == 1 else None  # several (--betas): the frontier's
        report = write_report(out, rows, table, figure_dirs, machine, beta)
        write_html_report(out, rows, table, figure_dirs, machine, beta, drilldown=drilldown)
    finally:
        drilldown.cancel()
    return table, report, figure_dirs
