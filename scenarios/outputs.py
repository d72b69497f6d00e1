"""What ``drmpc run`` and ``drmpc compare`` write, as functions a notebook can call.

* :func:`write_run`: one run's ``result.npz`` + ``result.json``, ``timeseries.csv``,
  ``metrics.json``, its figures and, optionally, an animated GIF and a ROS 2 bag. Everything
  is written into a fresh folder beside ``out`` and moved in at the end, so an error or a
  Ctrl-C while writing leaves ``out`` as it was, never half a run.
* :func:`write_comparison`: a finished campaign's tables (``comparison.*``,
  ``summary.csv``), figures, ``report.md`` and ``report.html``, and the frontier tables of its
  families of beta variants.

The command line prints what they return; they print nothing.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Sequence
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from scenarios.analysis.evaluation import run_metrics
from scenarios.analysis.timeseries import to_dataframe
from scenarios.campaigns.campaign import load_run_metrics
from scenarios.loop.result import ClosedLoopResult
from scenarios.reporting.frontier import families, frontier_table
from scenarios.reporting.report import write_campaign_outputs

__all__ = ["ComparisonOutputs", "RunOutputs", "write_comparison", "write_run"]

Status = Callable[[str], AbstractContextManager[Any]]
"""``status(text)``: a context manager shown around a slow stage (e.g. rich's
``Console.status``)."""


@dataclass(frozen=True)
class RunOutputs:
    """What :func:`write_run` wrote.

    Attributes
    ----------
    files : tuple of str
        Names of the files and folders written into ``out``, in the order written.
    metrics : dict
        The run's metrics (``metrics.json``).
    """

    files: tuple[str, ...]
    metrics: dict[str, Any]


def write_run(result: ClosedLoopResult, out: str | Path, *, figures: bool = True,
              gif: bool = False, bag: bool = False, status: Status | None = None
              ) -> RunOutputs:
    """Write one run's outputs into ``out``, all of them or none.

    Parameters
    ----------
    result : ClosedLoopResult
    out : str or pathlib.Path
        Output folder (created; other files in it are kept, a former run's replaced).
    figures : bool
        Write ``map.png``, ``ambiguity.png``, ``learning.png``, ``clearance.png``,
        ``solve_times.png`` (matplotlib's Agg backend is selected).
    gif : bool
        Also ``run.gif`` (with ``figures``).
    bag : bool
        Also ``bag/``, a ROS 2 bag (MCAP) of the run.
    status : callable, optional
        ``status(text)`` context manager around the figures (a progress display).

    Returns
    -------
    RunOutputs

    Raises
    ------
    OSError
        If a file cannot be written; ``out`` is then as it was.
    """
    out = Path(out)
    staging = None
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
        result.save(staging)
        to_dataframe(result).to_csv(staging / "timeseries.csv")
        metrics = run_metrics(result)
        (staging / "metrics.json").write_text(json.dumps(metrics, indent=2))
        written = ["result.npz", "result.json", "timeseries.csv", "metrics.json"]
        if figures:
            # on demand: matplotlib (0.5 s CPU) only when figures are asked for
            from scenarios.reporting import plots

            plots.use_file_backend()
            with status("drawing figures") if status else contextlib.nullcontext():
                written += [p.name for p in plots.save_run_figures(result, staging, gif=gif)]
        if bag:
            # on demand: rosbags and its message types only for --bag
            from scenarios.bags import write_run_bag

            written.append(write_run_bag(result, staging / "bag").name)
        out.mkdir(parents=True, exist_ok=True)
        for path in staging.iterdir():      # whatever was written, not a list kept in step
            if path.is_dir() and (out / path.name).is_dir():    # the bag of a previous run
                shutil.rmtree(out / path.name)
            os.replace(path, out / path.name)
    finally:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)
    return RunOutputs(tuple(written), metrics)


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
