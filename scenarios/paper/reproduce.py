"""The reproduction of the Simulations section: every (mode, seed), figures, CSV tables."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from scenarios.paper.files import write_csv
from scenarios.paper.simulation import PaperConfig, confidence_sweep, run_paper
from scenarios.paper.summary import aggregate, zone_summary
from scenarios.reporting.plots.paper import save_paper_figures

__all__ = ["ReproductionResult", "reproduce"]


@dataclass(frozen=True)
class ReproductionResult:
    """Output of :func:`reproduce`.

    Attributes
    ----------
    rows : list of dict
        Per (mode, seed, zone) metrics (:data:`SUMMARY_COLUMNS`).
    aggregate : list of dict
        Per (mode, zone) means over seeds.
    files : list of pathlib.Path
        Files written.
    """

    rows: list[dict[str, object]]
    aggregate: list[dict[str, object]]
    files: list[Path]


def reproduce(config: PaperConfig, out: Path | str, figures: bool = True) -> ReproductionResult:
    """Run every (mode, seed), write figures (first seed) and ``summary.csv`` to ``out``.

    Parameters
    ----------
    config : PaperConfig
    out : path-like
        Output directory (created).
    figures : bool
        Whether to draw the PNG figures.

    Returns
    -------
    ReproductionResult
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, object]] = []
    files: list[Path] = []
    for mode in config.modes:
        for i, seed in enumerate(config.seeds):
            run = run_paper(config, seed, mode)
            rows.extend(zone_summary(run))
            if figures and i == 0:
                sweep = confidence_sweep(config, seed, mode)
                files.extend(save_paper_figures(run, sweep, out))
    agg = aggregate(rows)
    write_csv(rows, out / "summary_per_seed.csv")
    write_csv(agg, out / "summary.csv")
    files += [out / "summary_per_seed.csv", out / "summary.csv"]
    return ReproductionResult(rows, agg, files)
