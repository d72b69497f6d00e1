"""What ``drmpc compare`` writes once its runs are done, as a function a notebook can call.

:func:`write_comparison`: a finished campaign's tables (``comparison.*``, ``summary.csv``),
figures, ``report.md`` and ``report.html``, and the frontier tables of its families of beta
variants. One run's outputs: :func:`scenarios.outputs.write_run`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from scenarios.campaigns.campaign import load_run_metrics
from scenarios.reporting.frontier import families, frontier_table
from scenarios.reporting.report import write_campaign_outputs

__all__ = ["ComparisonOutputs", "write_comparison"]


@dataclass(frozen=True)
class ComparisonOutputs:
    """What :func:`write_comparison` wrote.

    Attributes
    ----------
    table : pandas.DataFrame
        The comparison table (:func:`scenarios.reporting.tables.aggregate`).
    files : dict
        ``report``, ``report_html``, ``comparison_md``, ``comparison_csv``, ``summary_csv``
        (absolute paths), ``figures`` (scenario -> folder) and, with beta variants,
        ``frontier_figures`` (family -> PNG).
    frontiers : dict
        Family of beta variants -> its frontier table (empty without ``--betas``).
    """

    table: pd.DataFrame
    files: dict[str, Any]
    frontiers: dict[str, pd.DataFrame] = field(default_factory=dict)


def frontiers_of(out: str | Path, specs: Sequence) -> dict[str, pd.DataFrame]:
    """Frontier tables of the campaign's families of beta variants (empty if none)."""
    if not any(getattr(s, "beta", None) is not None for s in specs):
        return {}
    rows = load_run_metrics(out, specs)
    return {family: frontier_table(rows, family) for family in families(rows)}


def write_comparison(out: str | Path, specs: Sequence, machine: str, *, executor: Any = None,
                     prefetch: Any = None) -> ComparisonOutputs:
    """Write the tables, figures and reports of a finished campaign in ``out``.

    Parameters
    ----------
    out : str or pathlib.Path
        Campaign folder (``drmpc compare --out``).
    specs : sequence of scenarios.campaigns.runspec.RunSpec
        Its runs (those not on disk are left out).
    machine : str
        Description of the machine, written into the reports.
    executor : concurrent.futures.Executor, optional
        Draws the report's drill-down figures in parallel.
    prefetch : scenarios.reporting.html_report.DrilldownPrefetch, optional
        Drill-down figures submitted while the campaign finished.

    Returns
    -------
    ComparisonOutputs
    """
    out = Path(out)
    table, report, figure_dirs = write_campaign_outputs(out, specs, machine, executor=executor,
                                                        prefetch=prefetch)
    files: dict[str, Any] = {
        "report": str(report.resolve()),
        "report_html": str(report.with_name("report.html").resolve()),
        "comparison_md": str((out / "comparison.md").resolve()),
        "comparison_csv": str((out / "comparison.csv").resolve()),
        "summary_csv": str((out / "summary.csv").resolve()),
        "figures": {k: str(Path(d).resolve()) for k, d in figure_dirs.items()}}
    frontiers = frontiers_of(out, specs)
    if frontiers:
        files["frontier_figures"] = {f: str((out / f"frontier_{f}.png").resolve())
                                     for f in frontiers}
    return ComparisonOutputs(table, files, frontiers)
