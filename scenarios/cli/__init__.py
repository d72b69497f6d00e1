"""The ``drmpc`` command line (console script ``drmpc = scenarios.cli:main``).

Conventions: an input error (a scenario file, an option) prints one line per problem that
names the file and field or the option, and exits with code 2 before anything is written;
Ctrl-C exits with code 130 (finished runs are kept); ``--json`` prints machine-readable
output on stdout (everything else goes to stderr); ``-v/--verbose`` and ``-q/--quiet`` set
the level of the libraries' ``logging`` (warnings by default); ``drmpc --version``.

This module declares the commands and their options; each command's body is a module of
this package (:mod:`scenarios.cli.run`, :mod:`scenarios.cli.compare`,
:mod:`scenarios.cli.listing`, :mod:`scenarios.cli.commands`), imported when the command
runs, and what a body computes or writes is library code (:mod:`scenarios.outputs` and the
rest). How a stage's errors end a command: :func:`scenarios.cli.common.cli_errors`.
"""

from __future__ import annotations

import contextlib
import errno
import importlib
import logging
import multiprocessing
import os
import signal
import sys
from concurrent.futures import ProcessPoolExecutor
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from types import ModuleType
from typing import Annotated

import typer

from scenarios.campaigns.versioning import code_version
from scenarios.cli.common import (
    DEFAULT_RUN_TIMEOUT,
    EXIT_INPUT,
    EXIT_INTERRUPTED,
    SCENARIO_HELP,
    Quiet,
    Verbose,
    command_logging,
    configure_logging,
)
from scenarios.cli.common import (  # noqa: F401  (the CLI tests import it from here)
    caused_by_interrupt as _caused_by_interrupt,
)
from scenarios.cli.out_option import OUT_METAVAR, out_path
from scenarios.io.exits import guarded, prepare_streams, say_error
from scenarios.io.safe_io import os_error_text
from scenarios.schema.controller_names import COMPARE_DEFAULT, CONTROLLER_DESCRIPTIONS

__all__ = ["EXIT_INPUT", "EXIT_INTERRUPTED", "POOL_MIN_RUNS", "configure_logging", "main"]

CONTROLLER_NAMES = tuple(CONTROLLER_DESCRIPTIONS)
"""Every registered controller, as the help texts list them."""

app = typer.Typer(help="drmpc: P-Learning of uncertain environments and a DR-CVaR MPC.",
                  no_args_is_help=True, add_completion=False, rich_markup_mode=None)
app.info.epilog = (
    "Start with `drmpc compare` (default scenario three_zones, 5 controllers, 10 paired "
    "seeds; open results/compare/report.html). SCENARIO is a library name (`drmpc "
    "scenarios`) or a scenario .toml file; an invalid file or option is rejected with one "
    "line naming the file and field or the option (exit code 2), before anything is "
    "written. Controllers: " + ", ".join(CONTROLLER_NAMES) + ". `drmpc COMMAND --help` "
    "explains each command.")


def _version_callback(value: bool) -> None:
    if value:
        try:
            v = version("drmpc")
        except PackageNotFoundError:
            v = "unknown"
        typer.echo(f"drmpc {v} (code version {code_version()})")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[bool, typer.Option("--version", callback=_version_callback,
                                          is_eager=True, help="Print the version and exit.")
                       ] = False,
    verbose: Verbose = 0,
    quiet: Quiet = False,
) -> None:
    """Drmpc: P-Learning of uncertain environments and a DR-CVaR MPC."""
    configure_logging(verbose, quiet)



def _body(name: str) -> ModuleType:
    """Import ``scenarios.cli.<name>``, the body of a command, when the command runs.

    The one on-demand import of the command line: it starts in 0.5 s of CPU instead of
    1.4 s with every command's libraries (Dask, pandas, matplotlib, rosbags), which
    ``drmpc --help``, ``drmpc scenarios`` and every refused input would pay.
    """
    return importlib.import_module(f"scenarios.cli.{name}")


@app.command("reproduce-paper")
@guarded
def reproduce_paper(
    out: Annotated[Path, typer.Option("--out", help="Output directory.", parser=out_path,
                                         metavar=OUT_METAVAR)] = Path(
        "results/paper"),
    seconds: Annotated[float, typer.Option("--seconds", help="Simulated time per run, s.")
                       ] = 10.0,
    seeds: Annotated[int, typer.Option("--seeds", help="Number of noise seeds (0..N-1).",
                                       min=1, max=1000)] = 5,
    modes: Annotated[str, typer.Option("--modes", help="Comma-separated learner modes: "
                                                       "default, paper.")] = "default,paper",
    figures: Annotated[bool, typer.Option("--figures/--no-figures",
                                          help="Write PNG figures.")] = True,
) -> None:
    """Reproduce the paper's Simulations section: figures (PNG) and a per-zone summary."""
    _body("commands").reproduce_paper(out, seconds, seeds, modes, figures)


@app.command("scenarios")
@guarded
def scenarios_command(
    as_json: Annotated[bool, typer.Option("--json", help="Print the list as JSON.")] = False,
    verbose: Verbose = 0,
    quiet: Quiet = False,
) -> None:
    """List the scenarios shipped in the library (the default first)."""
    command_logging(verbose, quiet)
    _body("listing").list_library(as_json)


@app.command("run", help=(
    "Run one closed loop and write its arrays, figures and metrics.json.\n\n"
    "Writes result.npz + result.json (raw arrays; reload with "
    "scenarios.ClosedLoopResult.load), timeseries.csv (one row per MPC instant), "
    "metrics.json (collision, max_violation_rate, min_clearance, time_to_goal, "
    "solve_time_median, ...) and map.png, ambiguity.png, learning.png, clearance.png, "
    "solve_times.png (and run.gif with --gif; a ROS 2 bag in bag/ with --bag)."))
@guarded
def run_command(
    scenario: Annotated[str, typer.Argument(help=SCENARIO_HELP)] = "three_zones",
    controller: Annotated[str | None, typer.Option(
        "--controller", "-c", help="Controller: " + ", ".join(CONTROLLER_NAMES) + ". "
        "Default: the scenario's [controller] default."
    )] = None,
    seed: Annotated[int, typer.Option("--seed", "-s", help="Seed of the noise realization.",
                                      min=0, max=2**63 - 1)] = 0,
    out: Annotated[Path, typer.Option("--out", "-o", help="Output directory.",
                                         parser=out_path, metavar=OUT_METAVAR)] = Path(
        "results/run"),
    gif: Annotated[bool, typer.Option("--gif/--no-gif", help="Also write an animated GIF.")
                   ] = False,
    figures: Annotated[bool, typer.Option("--figures/--no-figures", help="Write PNG figures.")
                       ] = True,
    bag: Annotated[bool, typer.Option("--bag/--no-bag", help="Also write OUT/bag, a ROS 2 bag "
                                      "(MCAP) of the run for Foxglove or RViz.")] = False,
    run_timeout: Annotated[float, typer.Option(
        "--run-timeout", help="Wall-time limit of the run, s (0: none); past it the run "
        "stops, nothing is written and the exit code is 1.")] = DEFAULT_RUN_TIMEOUT,
    verbose: Verbose = 0,
    quiet: Quiet = False,
) -> None:
    """Run one closed loop and write its arrays, figures and metrics.json."""
    _body("run").run(scenario, controller, seed, out, gif, figures, bag, run_timeout, verbose,
                     quiet)


@app.command("compare", help=(
    "Compare controllers on paired seeds (every controller sees the same noise for a given "
    "seed): a resumable campaign on Dask.\n\n"
    "Every (scenario, controller, seed) run is written to OUT/runs/... as soon as it "
    "finishes, keyed by the scenario's content (a digest) and recording the code version; "
    "run the same command again to resume a killed campaign (finished runs are neither lost "
    "nor recomputed). Runs of another code version are never mixed in: the command refuses "
    "(or recomputes them with --recompute-stale). Repeated seeds, controllers or scenarios "
    "are run and counted once. A run past --run-timeout is recorded as timed out. With "
    "--scheduler the workers of that cluster run the runs: they need the same drmpc "
    "installed.\n\n"
    "Writes report.html (one self-contained page: the tables, the figures and each run's "
    "drill-down), summary.csv (one row per run), comparison.md and comparison.csv (pooled "
    "per controller, Wilson 95% intervals), report.md with the rate plots, campaign.json (the "
    "runs of this campaign, for `drmpc report`) and OUT/figures/<scenario>/ (map with every "
    "controller's path, clearance, solve-time histogram, for the first seed). With --betas the "
    "report adds, per scenario, the risk-performance frontier: collision rate, violation "
    "rate when binding and time to goal against beta for each controller "
    "(frontier_<scenario>.png and a table)."))
@guarded
def compare_command(
    scenario: Annotated[list[str] | None, typer.Argument(
        help=SCENARIO_HELP + " Several may be given.")] = None,
    controllers: Annotated[str, typer.Option(
        "--controllers", help="Comma-separated controllers (see `drmpc run --help`).")
    ] = ",".join(COMPARE_DEFAULT),
    seeds: Annotated[str, typer.Option(
        "--seeds", help="Seeds: a count (10 = seeds 0..9), a range (10:20) or a list (1,5,7).")
    ] = "10",
    betas: Annotated[str | None, typer.Option(
        "--betas", help="Risk levels, comma-separated (0.02,0.05,0.1): every run is made at "
        "each, as a variant of its scenario with controller.beta replaced (named "
        "<scenario>-beta<beta>, its own runs), with the same seeds; the report adds the "
        "risk-performance frontier. Default: each scenario's own beta.")] = None,
    run_risks: Annotated[str | None, typer.Option(
        "--run-risks", help="Run budgets, comma-separated (0.01,0.05,0.2): the probability "
        "that a run has any collision. Every run of a controller that spends one (the DR-MPCs) "
        "is also made at each, as a variant with controller.run_risk replaced (named "
        "<scenario>-risk<delta>), same seeds; the report adds the run-level frontier.")
    ] = None,
    clearances: Annotated[str | None, typer.Option(
        "--clearances", help="Hand planner clearances, m, comma-separated "
        "(0,0.025,0.05,0.1,0.2): every run of a goal-only scenario is also made at each, as "
        "a variant with planner.clearance replaced (<scenario>-clear<m>), same seeds.")
    ] = None,
    out: Annotated[Path, typer.Option("--out", "-o", help="Campaign directory.",
                                         parser=out_path, metavar=OUT_METAVAR)] = Path(
        "results/compare"),
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", help="Address of a running Dask scheduler (tcp://host:8786); "
        "'synchronous' runs in this process. Default: a local cluster of --workers.")] = None,
    workers: Annotated[int, typer.Option("--workers", help="Workers of the local cluster.",
                                         min=1, max=1024)] = 2,
    run_timeout: Annotated[float, typer.Option(
        "--run-timeout", help="Wall-time limit of one run, s (0: none). A run past it is "
        "recorded as timed out, and retried only under a larger limit.")
    ] = DEFAULT_RUN_TIMEOUT,
    recompute_stale: Annotated[bool, typer.Option(
        "--recompute-stale", help="Recompute runs in OUT computed by another code version "
        "(default: refuse).")] = False,
    max_runs: Annotated[int, typer.Option(
        "--max-runs", help="Refuse campaigns of more runs than this.", min=1)] = 10_000,
    as_json: Annotated[bool, typer.Option(
        "--json", help="Print the comparison as JSON on stdout (progress on stderr).")
    ] = False,
    verbose: Verbose = 0,
    quiet: Quiet = False,
) -> None:
    """Compare controllers on paired seeds: a resumable campaign on Dask."""
    _body("compare").compare(scenario, controllers, seeds, betas, run_risks, clearances, out,
                             scheduler, workers, run_timeout, recompute_stale, max_runs,
                             as_json, verbose, quiet)


@app.command("report")
@guarded
def report_command(
    out: Annotated[Path, typer.Argument(help="Campaign directory written by `drmpc compare`.")],
    as_json: Annotated[bool, typer.Option("--json", help="Print the comparison as JSON.")
                       ] = False,
    verbose: Verbose = 0,
    quiet: Quiet = False,
) -> None:
    """Rebuild summary.csv, the comparison tables, figures, report.html and report.md.

    The runs are those of the folder's last campaign (campaign.json). A run folder whose
    files cannot be read is moved to OUT/quarantine/ (named in a warning) and left out.
    """
    command_logging(verbose, quiet)
    _body("commands").report(out, as_json, quiet, lambda n_runs: _figure_pool(n_runs))


POOL_MIN_RUNS = 8
"""``drmpc report`` draws the drill-down figures in a pool of processes from this many runs
(below, starting the processes costs more than it saves)."""

@contextlib.contextmanager
def _figure_pool(n_runs: int):
    """Yield a process pool for ``n_runs`` runs' drill-down figures (None: it would not pay)."""
    n = min(os.cpu_count() or 1, 4, n_runs)
    if n_runs < POOL_MIN_RUNS or n < 2:
        yield None
        return
    # spawn: fresh interpreters (this process may hold threads; fork would copy their locks);
    # the workers ignore Ctrl-C, which this process handles (exit 130, no traceback)
    pool = ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_ignore_sigint)
    try:
        yield pool
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def main() -> None:
    """Entry point of the ``drmpc`` console script.

    Once the command has returned (its files written, its local cluster or process pool
    closed, its output printed), the process ends with ``os._exit`` after flushing the
    standard streams: finalizing the interpreter (numpy, pandas, matplotlib, Dask and the
    rest of a campaign's imports) costs 0.4-1 s of wall time that nothing needs (and about
    1 s of CPU: 0.8-1.2 s over 4 interleaved pairs of a process with ``drmpc compare``'s
    imports, exiting normally or so, issue 19). An exception that escapes the command ends
    the process the ordinary way (its traceback).
    """
    code = prepare_streams()
    if code is not None:
        _quick_exit(code)
    try:
        app()
    except SystemExit as stop:
        _quick_exit(stop.code)
    _quick_exit(0)


def _quick_exit(code: int | str | None) -> None:
    """Flush stdout and stderr and end the process with ``os._exit`` (``sys.exit`` codes)."""
    if code is None:
        code = 0
    elif not isinstance(code, int):
        sys.stderr.write(f"{code}\n")
        code = 1
    for stream in (sys.stdout, sys.stderr):
        try:
            if stream is not None:
                stream.flush()
        except OSError as err:  # a full device: the output is lost, say so
            if stream is sys.stdout and err.errno != errno.EPIPE and code == 0:
                say_error(f"stdout: {os_error_text(err)} (the output is lost)")
                code = EXIT_INPUT
        except ValueError:  # a closed stream: nothing left to say
            pass
    logging.shutdown()
    os._exit(code)


@app.command("learn", help=(
    "Learn the road from a recorded run: a CSV or Parquet log (columns t, x, y, theta, "
    "v_left, v_right; or v, omega) or a ROS 2 bag (a folder or an .mcap file; odometry and "
    "command topics).\n\n"
    "FILE.toml holds the scenario schema's [robot], [timing] (its h is the learner's step) "
    "and [learner] tables (a scenario file will do). Writes DIR/alpha.csv (t, alpha_1..p, "
    "one row per learner step), the radius and the detected changes over time (CSV and "
    "Parquet), figures and report.md, report.html. The rules (times, resampling, gaps) are "
    "in docs/logs.md."))
@guarded
def learn_command(
    log: Annotated[Path, typer.Argument(help="The log: .csv, .parquet, a bag folder or .mcap.")],
    robot: Annotated[Path, typer.Option("--robot", help="Robot file (.toml): [robot], "
                                        "[timing], [learner].")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output directory.",
                                         parser=out_path, metavar=OUT_METAVAR)] = Path(
        "results/learn"),
    pose_topic: Annotated[str | None, typer.Option(
        "--pose-topic", help="Bag topic of the poses (nav_msgs/msg/Odometry, or a "
        "Float64MultiArray x, y, theta). Default: /drmpc/state, else /odom.")] = None,
    cmd_topic: Annotated[str | None, typer.Option(
        "--cmd-topic", help="Bag topic of the commands (geometry_msgs/msg/Twist, or a "
        "Float64MultiArray v_left, v_right). Default: /drmpc/wheel_speeds, else /cmd_vel.")
    ] = None,
    max_gap: Annotated[float | None, typer.Option(
        "--max-gap", help="An interval between samples longer than this (s) is a gap: the "
        "learner's window is emptied there. Default: 5 times the median interval.")] = None,
    figures: Annotated[bool, typer.Option("--figures/--no-figures", help="Write PNG figures.")
                       ] = True,
    verbose: Verbose = 0,
    quiet: Quiet = False,
) -> None:
    """Learn the road from a recorded run (a CSV/Parquet log or a ROS 2 bag)."""
    _body("commands").learn(log, robot, out, pose_topic, cmd_topic, max_gap, figures, verbose,
                            quiet)


@app.command("export", help=(
    "Write a stored run (the --out of `drmpc run`) as a ROS 2 bag (MCAP storage) that "
    "replays in Foxglove or RViz: pose, planned path, obstacles, road edges and zones, wheel "
    "commands and alpha (topics: docs/logs.md)."))
@guarded
def export_command(
    run_dir: Annotated[Path, typer.Argument(help="A run folder (result.npz, result.json).")],
    out: Annotated[Path | None, typer.Option(
        "--out", "-o", help="The bag folder to write. Default: RUN_DIR/bag.",
        parser=out_path, metavar=OUT_METAVAR)] = None,
    verbose: Verbose = 0,
    quiet: Quiet = False,
) -> None:
    """Write a stored run as a ROS 2 bag (MCAP storage)."""
    _body("commands").export(run_dir, out, verbose, quiet)
