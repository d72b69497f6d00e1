"""Reproduction of the Simulations section of the paper (open-loop unicycle, three zones).

:func:`reproduce` runs seeds x modes of the open-loop example (:mod:`.simulation`), writes
the paper's figures as PNG (:mod:`scenarios.reporting.plots.paper`) and a per-zone summary
(:mod:`.summary`) as CSV (:mod:`.files`), and returns the table. ``drmpc reproduce-paper``
is its command line.
"""

from scenarios.paper.files import write_csv
from scenarios.paper.reproduce import ReproductionResult, reproduce
from scenarios.paper.simulation import (
    PaperConfig,
    PaperRun,
    confidence_sweep,
    paper_trajectory,
    run_paper,
)
from scenarios.paper.summary import SUMMARY_COLUMNS, aggregate, zone_summary

__all__ = ["SUMMARY_COLUMNS", "PaperConfig", "PaperRun", "ReproductionResult", "aggregate",
           "confidence_sweep", "paper_trajectory", "reproduce", "run_paper", "write_csv",
           "zone_summary"]
