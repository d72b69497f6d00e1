"""``drmpc compare``: controllers on paired seeds, a resumable campaign on Dask."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table

from scenarios.campaigns.campaign import (
    CampaignCluster,
    parse_betas,
    parse_seeds,
    plan_runs,
    run_campaign,
)
from scenarios.campaigns.campaign_folder import check_campaign_outputs
from scenarios.campaigns.run_budget import parse_clearances, parse_run_risks, variant_specs
from scenarios.campaigns.runspec import dedupe
from scenarios.campaigns.versioning import code_version
from scenarios.cli.common import (
    cli_errors,
    command_logging,
    machine,
    print_json,
)
from scenarios.comparison import write_comparison
from scenarios.errors import CampaignError
from scenarios.io.preflight import (
    check_output_dir,
    check_run_count,
    parse_scheduler,
    probe_scheduler,
)
from scenarios.loop.build import check_buildable
from scenarios.loop.controllers import get_spec
from scenarios.reporting.html_report import DrilldownPrefetch
from scenarios.reporting.plots import use_file_backend
from scenarios.schema.controller_names import COMPARE_DEFAULT
from scenarios.schema.library import DEFAULT_SCENARIO

__all__ = ["compare", "parse_controllers", "print_comparison"]

def parse_controllers(text: str) -> list[str]:
    """Parse ``--controllers``: comma-separated known names (repeats kept for the warning).

    Raises
    ------
    CampaignError
        If no name is given or one is unknown.
    """
    names = [c.strip() for c in text.split(",") if c.strip()]
    if not names:
        raise CampaignError(f"--controllers {text!r}: names no controller (e.g. "
                            f"--controllers {','.join(COMPARE_DEFAULT[:2])})")
    for name in names:
        try:
            get_spec(name)
        except CampaignError as err:
            raise CampaignError(f"--controllers: {err}") from None
    return names


def compare(scenario: list[str] | None, controllers: str, seeds: str, betas: str | None,
            run_risks: str | None, clearances: str | None, out: Path, scheduler: str | None,
            workers: int, run_timeout: float, recompute_stale: bool, max_runs: int,
            as_json: bool, verbose: int, quiet: bool) -> None:
    """``drmpc compare`` (its options are declared in :mod:`scenarios.cli`)."""
    command_logging(verbose, quiet)
    console = Console(stderr=as_json, highlight=False, quiet=quiet)
    names = scenario or [DEFAULT_SCENARIO]
    remote = scheduler is not None and scheduler.strip() != "synchronous"
    with cli_errors():
        ctrl_names = parse_controllers(controllers)
        seed_list = parse_seeds(seeds)
        beta_list = None if betas is None else parse_betas(betas)
        if not (math.isfinite(run_timeout) and run_timeout >= 0):
            raise CampaignError(f"--run-timeout {run_timeout}: give seconds >= 0 (0: none)")
        if remote:
            parse_scheduler(scheduler)
        specs = plan_runs(names, ctrl_names, seed_list, beta_list)
        if run_risks is not None or clearances is not None:
            specs = dedupe(specs + variant_specs(
                [s for s in specs if s.beta is None],
                None if run_risks is None else parse_run_risks(run_risks),
                None if clearances is None else parse_clearances(clearances)))
        configs = {s.key[0]: s.config for s in specs}
        for config in configs.values():
            check_buildable(config, sorted(set(ctrl_names)))
        seconds = sum(c.timing.duration for c in configs.values()) / len(configs)
        check_run_count(len(specs), max_runs, seconds, 1 if scheduler == "synchronous"
                        else workers)
        if remote:
            probe_scheduler(scheduler)
        check_campaign_outputs(out, {s.scenario_label for s in specs} | {s.family for s in specs})
        check_output_dir(out)  # last: its probe touches the nearest existing folder
    t0 = time.perf_counter()
    # kept open after the runs: its workers draw the report's figures, from the campaign's
    # tail on (a worker with no run left draws the drill-downs of the runs finished so far)
    cluster = CampaignCluster(out, scheduler.strip() if scheduler else None, workers)
    prefetch = DrilldownPrefetch(out, cluster.executor, total=len(specs),
                                 idle_after=workers if scheduler is None else 1)

    def done(spec, metrics) -> None:
        bar.advance(task)
        prefetch.add(metrics)

    try:
        with cli_errors(kept=out):
            with Progress(TextColumn("[bold]campaign[/bold]"), BarColumn(),
                          MofNCompleteColumn(), TextColumn("runs"), TimeElapsedColumn(),
                          TimeRemainingColumn(), console=console) as bar:
                task = bar.add_task("runs", total=len(specs))
                run_campaign(specs, out, on_done=done, wall_limit=run_timeout or None,
                             recompute_stale=recompute_stale, cluster=cluster)
            console.print(f"{len(specs)} runs done in {time.perf_counter() - t0:.1f} s "
                          f"({machine()})")
            print_comparison(out, specs, console, as_json, executor=cluster.executor(),
                             prefetch=prefetch)
    finally:
        prefetch.cancel()
        cluster.close()


def _count(value: Any, n: Any) -> str:
    """``"k/n"`` from a rate and a count (``"–"`` when there were no runs)."""
    try:
        return f"{round(float(value) * int(n))}/{int(n)}"
    except (TypeError, ValueError, OverflowError):
        return "–"


def _num(value: Any, fmt: str) -> str:
    try:
        return "–" if value != value else fmt.format(value)
    except (TypeError, ValueError):
        return "–"


def print_comparison(out: Path, specs, console: Console, as_json: bool = False,
                     executor: Any = None, prefetch: Any = None) -> None:
    """Write a finished campaign's outputs and print its tables (or ``--json``'s JSON).

    The outputs: :func:`scenarios.comparison.write_comparison`.
    """
    use_file_backend()
    with console.status("writing tables, figures and report"):
        written = write_comparison(out, specs, machine(), executor=executor,
                                   prefetch=prefetch)
    table, files, frontiers = written.table, written.files, written.frontiers
    if as_json:
        print_json({"out": str(out.resolve()), "code_version": code_version(),
                    "runs": len(specs),
                    "comparison": table.to_dict(orient="records") if not table.empty else [],
                    "frontier": {f: t.to_dict(orient="records") for f, t in frontiers.items()},
                    "files": files})
        return
    if table.empty:
        console.print("no finished runs to compare")
        return
    for scenario, g in table.groupby("scenario", sort=False):
        show = Table(title=f"{scenario}: {int(g['n_runs'].max())} paired seeds "
                           "(full table: comparison.md)")
        heads = ["controller", "coll.", "max viol.", "viol. bind.", "min clear. cm",
                 "t goal s", "Δ length m", "solve ms"]
        timed = "timed_out" in g and g["timed_out"].fillna(0).sum() > 0
        if timed:
            heads.append("timed out")
        for head in heads:
            show.add_column(head, justify="left" if head == "controller" else "right",
                            no_wrap=head == "controller")
        for _, r in g.iterrows():
            cells = [
                r["controller"], _count(r["collision_rate"], r["n_runs"]),
                _num(r.get("max_constraint_violation_rate"), "{:.4f}"),
                _num(r.get("binding_violation_rate"), "{:.2f}"),
                _num(100 * r.get("min_clearance_min", math.nan), "{:.1f}"),
                _num(r.get("time_to_goal_median"), "{:.2f}"),
                _num(r.get("path_length_vs_baseline"), "{:+.2f}"),
                _num(r.get("wall_time_median"), "{:.1f}")]
            if timed:
                cells.append(str(int(r.get("timed_out", 0) or 0)))
            show.add_row(*cells)
        console.print(show)
    for family, g in frontiers.items():
        show = Table(title=f"{family}: risk-performance frontier (report.md, report.html)")
        for head in ("controller", "beta", "coll.", "viol. bind. [95% CI]", "reached",
                     "t goal s"):
            show.add_column(head, justify="left" if head == "controller" else "right",
                            no_wrap=True)
        for _, r in g.iterrows():
            rate = r["binding_violation_rate"]
            viol = "–" if rate != rate else f"{rate:.3f} {r['binding_violation_ci']}"
            ttg = r["time_to_goal_median"]
            show.add_row(r["controller"], f"{r['beta']:g}",
                         _count(r["collision_rate"], r["n_runs"]), viol,
                         _count(r["reached_rate"], r["n_runs"]),
                         "–" if ttg != ttg else f"{ttg:.2f}")
        console.print(show)
    console.print("coll.: runs with any body penetration; max viol.: per-step violation rate "
                  "of the worst chance constraint; viol. bind.: the same on steps where the "
                  "plan rode the constraint; Δ length: paired median vs nominal.")
    console.print(f"report: {files['report_html']} (and {Path(files['report']).name})")
    console.print(f"tables: {files['comparison_md']}, {files['comparison_csv']}, "
                  f"{files['summary_csv']}")
    for label, d in files["figures"].items():
        console.print(f"figures ({label}): {d}/map.png, clearance.png, solve_times.png")
