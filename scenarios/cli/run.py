"""``drmpc run``: one closed loop, its arrays, figures and ``metrics.json``."""

from __future__ import annotations

import logging
import math
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

import scenarios.loop.closed_loop as loop
import scenarios.loop.controllers as controllers
from scenarios.campaigns.campaign_folder import check_run_outputs
from scenarios.cli.common import (
    cli_errors,
    command_logging,
    fail,
)
from scenarios.errors import CampaignError
from scenarios.io.preflight import check_output_dir
from scenarios.io.timeout import RunTimeout, check, deadline
from scenarios.loop.build import check_buildable
from scenarios.loop.work import estimate_work
from scenarios.outputs import write_run
from scenarios.schema.bag_kinds import check_bag_support
from scenarios.schema.config import load_scenario

__all__ = ["run"]

def run(scenario: str, controller: str | None, seed: int, out: Path, gif: bool, figures: bool,
        bag: bool, run_timeout: float, verbose: int, quiet: bool) -> None:
    """``drmpc run`` (its options are declared in :mod:`scenarios.cli`)."""
    command_logging(verbose, quiet)
    console = Console(highlight=False, quiet=quiet)
    with cli_errors("building the controller"):
        sc = load_scenario(scenario)
        name = sc.controller.default if controller is None else controller.strip()
        try:
            controllers.get_spec(name)
        except CampaignError as err:
            raise CampaignError(f"--controller: {err}") from None
        check_buildable(sc, [name])
        if bag:
            check_bag_support(sc.robot.kind, "--bag")
        if not (math.isfinite(run_timeout) and run_timeout >= 0):
            raise CampaignError(f"--run-timeout {run_timeout}: give seconds >= 0 (0: none)")
        check_run_outputs(out)
        check_output_dir(out)  # after: its probe touches the nearest existing folder
        work = estimate_work(sc)
        if work.large:
            logging.getLogger("scenarios").warning(
                "a large run: %s; --run-timeout %g s stops it%s", work.describe(),
                run_timeout, "" if run_timeout else " (0: never)")
        built = controllers.build_controller(name, sc, seed=seed)
    label = f"{sc.name} / {name} / seed {seed}"
    with cli_errors("the run"):
        try:
            with Progress(TextColumn(label), BarColumn(),
                          TextColumn("{task.completed}/{task.total} MPC periods"),
                          TimeRemainingColumn(), console=console, transient=True) as bar:
                task = bar.add_task("run", total=sc.timing.n_periods)

                def progress(j: int, total: int) -> None:
                    bar.update(task, completed=j)
                    check(j, total)

                with deadline(run_timeout or None):
                    result = loop.closed_loop(sc, built, seed, progress=progress)
        except RunTimeout as stop:
            raise fail(f"{label}: {stop} (--run-timeout); nothing was written (give a "
                       "larger --run-timeout, or 0 for none)", code=1) from None
    # written into a fresh folder next to --out, then moved in: never half a run
    with cli_errors("writing the outputs", out=out):
        outputs = write_run(result, out, figures=figures, gif=gif, bag=bag,
                            status=console.status)
    metrics = outputs.metrics

    def show(key, fmt, scale=1.0, none="–"):
        value = metrics[key]
        return none if value is None else fmt.format(scale * value)

    console.print(
        f"[bold]{label}[/bold]: "
        f"collision={metrics['collision']}  "
        f"min_clearance={show('min_clearance', '{:.4f} m', none='no obstacle or edge')}  "
        f"max_violation_rate={show('max_violation_rate', '{:.4f}')}  "
        f"time_to_goal={show('time_to_goal', '{:.2f} s', none='not reached')}  "
        f"solve_time_median={show('solve_time_median', '{:.2f} ms', 1e3, 'no solve')}  "
        f"wall={metrics['run_wall_time']:.2f} s for {result.t[-1]:.2f} s simulated")
    console.print(f"wrote {', '.join(outputs.files)} to {out.resolve()}")
