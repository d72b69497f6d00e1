"""The bodies of ``drmpc report``, ``reproduce-paper``, ``learn`` and ``export``.

Their options are declared in :mod:`scenarios.cli`; what they compute is library code
(:mod:`scenarios.schema.library`, :mod:`scenarios.outputs`, :mod:`scenarios.paper`,
:mod:`scenarios.logs`, :mod:`scenarios.bags`). Modules are looked up when a command runs
(``library.list_scenarios``), so a test can replace one.
"""

from __future__ import annotations

import logging
import math
import platform
import sys
import time
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

import scenarios.paper as paper
from scenarios.bags.command import run_export
from scenarios.campaigns.campaign import check_campaign_folder, load_run_metrics, write_summary
from scenarios.campaigns.campaign_folder import (
    check_campaign_outputs,
    legacy_message,
    legacy_runs,
)
from scenarios.campaigns.integrity import (
    campaign_lock,
    discover_specs,
    read_manifest,
    write_manifest,
)
from scenarios.cli.common import cli_errors, command_logging
from scenarios.cli.compare import print_comparison
from scenarios.errors import CampaignError
from scenarios.io.preflight import check_output_dir
from scenarios.logs.command import run_learn
from scenarios.reporting.html_report import DRILLDOWN_MAX_RUNS

__all__ = ["MAX_PAPER_SECONDS", "export", "learn", "report", "reproduce_paper"]

MAX_PAPER_SECONDS = 1000.0
"""Longest simulated time of ``drmpc reproduce-paper`` (schema_types.MAX_PLANT_STEPS at 1 ms)."""


def report(out: Path, as_json: bool, quiet: bool, figure_pool: Any) -> None:
    """``drmpc report OUT``: check the folder, then rebuild its tables, figures and reports.

    ``figure_pool(n)``: a context manager yielding the executor of ``n`` runs' drill-down
    figures (or None).
    """
    console = Console(stderr=as_json, highlight=False, quiet=quiet)
    with cli_errors():
        if "\x00" in str(out) or not out.exists():
            raise CampaignError(f"{out}: no such folder")
        if not out.is_dir():
            raise CampaignError(f"{out}: not a folder (give the --out of `drmpc compare`)")
        manifest = read_manifest(out)
        rebuilt = manifest is None
        if rebuilt:
            manifest = discover_specs(out)
        if not manifest.specs:
            raise CampaignError(legacy_message(out, manifest.legacy) if manifest.legacy
                                else f"{out}: no finished runs under {out / 'runs'}")
        check_campaign_outputs(out, {s.scenario_label for s in manifest.specs}
                               | {s.family for s in manifest.specs})
        check_campaign_folder(out)   # the whole folder is checked before anything is written
        check_output_dir(out, "OUT")
    with cli_errors(), campaign_lock(out):  # not while a campaign writes to the same folder
        if rebuilt:
            write_manifest(out, manifest.specs, manifest.code_version, None)
            logging.getLogger("scenarios").warning(
                "%s: no campaign.json; rebuilt it from the %d keyed runs found", out,
                len(manifest.specs))
        if not load_run_metrics(out):
            legacy = legacy_runs(out)
            raise CampaignError(legacy_message(out, legacy, len(manifest.specs)) if legacy
                                else f"{out}: none of the {len(manifest.specs)} runs of its "
                                "campaign is on disk and readable")
        write_summary(out)
        with figure_pool(min(len(load_run_metrics(out)), DRILLDOWN_MAX_RUNS)) as pool:
            print_comparison(out, manifest.specs, console, as_json, executor=pool)


def reproduce_paper(out: Path, seconds: float, seeds: int, modes: str, figures: bool) -> None:
    """``drmpc reproduce-paper``: the paper's open-loop runs, their table and figures."""
    console = Console()
    console = Console(width=max(console.width, 130))
    with cli_errors():
        if not (math.isfinite(seconds) and 0 < seconds <= MAX_PAPER_SECONDS):
            raise CampaignError(f"--seconds {seconds}: give a simulated time in (0, "
                                f"{MAX_PAPER_SECONDS:g}] s (memory: one state per 1 ms)")
        mode_list = tuple(m.strip() for m in modes.split(",") if m.strip())
        if not mode_list or not set(mode_list) <= {"default", "paper"}:
            raise CampaignError(f"--modes {modes!r}: comma-separated learner modes among "
                                "default, paper")
        config = paper.PaperConfig(seconds=seconds, seeds=tuple(range(seeds)), modes=mode_list)
        check_output_dir(out)
    with cli_errors():
        t0 = time.perf_counter()
        res = paper.reproduce(config, out, figures=figures)
    table = Table(title=f"P-Learning, open-loop paper example: {seconds:g} s, "
                        f"{seeds} seed(s), T0={config.T0} (means over seeds)")
    cols = {"mode": "mode", "zone": "zone", "steps": "steps",
            "mean_err_2nd_half": "mean err", "p95_err_2nd_half": "p95 err",
            "max_p95_err_over_seeds": "max p95 err (seeds)",
            "frac_err_le_gamma": "frac err<=gamma", "median_eps_hat": "median eps_hat"}
    for c, label in cols.items():
        table.add_column(label, justify="right" if c not in ("mode", "zone") else "left",
                         no_wrap=True)
    for r in res.aggregate:
        table.add_row(*[f"{r[c]:.4g}" if isinstance(r[c], float) else str(r[c]) for c in cols])
    console.print(table)
    console.print("err = ||alpha - alpha*||_inf over the second half (in time) of each zone; "
                  "frac err<=gamma over the whole zone; eps_hat in state units.")
    console.print(f"wrote {len(res.files)} files to {Path(out).resolve()} in "
                  f"{time.perf_counter() - t0:.1f} s on {platform.platform()}")


def learn(log: Path, robot: Path, out: Path, pose_topic: str | None, cmd_topic: str | None,
          max_gap: float | None, figures: bool, verbose: int, quiet: bool) -> None:
    """``drmpc learn LOG --robot FILE.toml --out DIR``."""
    command_logging(verbose, quiet)
    with cli_errors("learning from the log", out=out):
        res, written = run_learn(log, robot, out, pose_topic=pose_topic, cmd_topic=cmd_topic,
                                 max_gap=max_gap, figures=figures)
    if not quiet:
        alpha = ", ".join(f"{v:.4f}" for v in res.alpha[-1])
        sys.stderr.write(f"{len(res.t)} learner steps, {len(res.gaps)} gaps, "
                         f"{len(res.change_t)} changes; final alpha = ({alpha})\n"
                         f"wrote {', '.join(written)} to {out.resolve()}\n")


def export(run_dir: Path, out: Path | None, verbose: int, quiet: bool) -> None:
    """``drmpc export RUN_DIR [--out BAG]``."""
    command_logging(verbose, quiet)
    with cli_errors("writing the bag", out=out):
        bag = run_export(run_dir, out)
    if not quiet:
        sys.stderr.write(f"wrote the bag {bag.resolve()}\n")
