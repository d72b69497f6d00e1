"""The reproduction of the Simulations section: every (mode, seed), figures, CSV tables."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from scenarios.errors import CampaignError, printable
from scenarios.io.safe_io import UnsafeFolderError, read_bounded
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
    check_foreign_outputs(out, config.modes)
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


SUMMARY_HEADER = b"mode,seed,zone,steps,"
"""How ``summary_per_seed.csv`` of an earlier reproduction starts."""


def check_foreign_outputs(out: Path, modes: tuple[str, ...]) -> None:
    """Refuse an ``out`` that holds files of the reproduction's names it did not write.

    An earlier reproduction (its ``summary_per_seed.csv``) is replaced; a folder of the
    user's with a ``summary.csv`` or ``alpha_default.png`` of its own is not written into.

    Raises
    ------
    scenarios.errors.CampaignError
        Naming ``out`` and the files in the way.
    """
    names = ["summary.csv", "summary_per_seed.csv", "path_zones.png"] + [
        f"{kind}_{m}.png" for m in modes for kind in ("alpha", "alpha_error", "eps_hat",
                                                      "confidence")]
    taken = [n for n in names if os.path.lexists(out / n)]
    if not taken:
        return
    try:
        ours = read_bounded(out / "summary_per_seed.csv", 1 << 26).startswith(SUMMARY_HEADER)
    except (OSError, UnsafeFolderError):
        ours = False
    if not ours:
        raise CampaignError(f"--out {printable(str(out))}: holds {', '.join(taken[:3])}, not "
                            "written by an earlier `drmpc reproduce-paper`; drmpc does not "
                            "overwrite them: choose another --out or move them away")
