"""The ``drmpc`` command line (console script ``drmpc = scenarios.cli:main``).

Conventions: an input error (a scenario file, an option) prints one line per problem that
names the file and field or the option, and exits with code 2 before anything is written;
Ctrl-C exits with code 130 (finished runs are kept); ``--json`` prints machine-readable
output on stdout (everything else goes to stderr); ``-v/--verbose`` and ``-q/--quiet`` set
the level of the libraries' ``logging`` (warnings by default); ``drmpc --version``.
"""

from __future__ import annotations

import contextlib
import json
import logging
import math
import os
import platform
import sys
import time
from pathlib import Path
from typing import Annotated, Any

import typer

from scenarios.io.exits import guarded

app = typer.Typer(help="drmpc: P-Learning of uncertain environments and a DR-CVaR MPC.",
                  no_args_is_help=True, add_completion=False, rich_markup_mode=None)

MAX_PAPER_SECONDS = 1000.0
"""Longest simulated time of ``drmpc reproduce-paper`` (schema_types.MAX_PLANT_STEPS at 1 ms)."""

LIBRARY_LOGGERS = ("scenarios", "learning", "drmpc", "robots")
"""Loggers of the libraries, configured by ``-v/--verbose`` and ``-q/--quiet``."""


class _StderrHandler(logging.Handler):
    """Write records to the current ``sys.stderr`` (test runners replace it)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            sys.stderr.write(self.format(record) + "\n")
        except Exception:  # noqa: BLE001  (logging must never raise)
            self.handleError(record)


class _Formatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        prefix = "" if record.levelno == logging.INFO else f"{record.levelname.lower()}: "
        return prefix + record.getMessage()


_HANDLER = _StderrHandler()
_HANDLER.setFormatter(_Formatter())


def configure_logging(verbose: int = 0, quiet: bool = False) -> None:
    """Route the libraries' logging to stderr at the level the flags ask for.

    Parameters
    ----------
    verbose : int
        0: warnings; 1: also progress (info); 2 or more: debug.
    quiet : bool
        Errors only (wins over ``verbose``).
    """
    level = logging.ERROR if quiet else max(logging.DEBUG, logging.WARNING - 10 * verbose)
    for name in LIBRARY_LOGGERS:
        logger = logging.getLogger(name)
        logger.setLevel(level)
        if _HANDLER not in logger.handlers:
            logger.addHandler(_HANDLER)


def _version_callback(value: bool) -> None:
    if value:
        from importlib.metadata import PackageNotFoundError, version

        from scenarios.campaigns.versioning import code_version

        try:
            v = version("drmpc")
        except PackageNotFoundError:
            v = "unknown"
        typer.echo(f"drmpc {v} (code version {code_version()})")
        raise typer.Exit()


Verbose = Annotated[int, typer.Option("--verbose", "-v", count=True,
                                      help="More messages on stderr (-v progress, -vv debug).")]
Quiet = Annotated[bool, typer.Option("--quiet", "-q", help="Errors only.")]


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


def _command_logging(verbose: int, quiet: bool) -> None:
    """Apply a command's own ``-v``/``-q`` (otherwise those given before it hold)."""
    if verbose or quiet:
        configure_logging(verbose, quiet)



@app.command("reproduce-paper")
@guarded
def reproduce_paper(
    out: Annotated[Path, typer.Option("--out", help="Output directory.")] = Path(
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
    from rich.console import Console
    from rich.table import Table

    from scenarios.errors import CampaignError, ScenarioPackageError
    from scenarios.io.preflight import check_output_dir
    from scenarios.paper import PaperConfig, reproduce

    console = Console()
    console = Console(width=max(console.width, 130))
    try:
        if not (math.isfinite(seconds) and 0 < seconds <= MAX_PAPER_SECONDS):
            raise CampaignError(f"--seconds {seconds}: give a simulated time in (0, "
                                f"{MAX_PAPER_SECONDS:g}] s (memory: one state per 1 ms)")
        mode_list = tuple(m.strip() for m in modes.split(",") if m.strip())
        if not mode_list or not set(mode_list) <= {"default", "paper"}:
            raise CampaignError(f"--modes {modes!r}: comma-separated learner modes among "
                                "default, paper")
        config = PaperConfig(seconds=seconds, seeds=tuple(range(seeds)), modes=mode_list)
        check_output_dir(out)
    except ScenarioPackageError as exc:
        raise _fail(exc) from None
    try:
        t0 = time.perf_counter()
        res = reproduce(config, out, figures=figures)
    except ScenarioPackageError as exc:
        raise _fail(exc) from None
    except KeyboardInterrupt:
        raise _interrupted(None) from None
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


# --------------------------------------------------------------------------------------------
# Closed-loop commands: scenarios, run, compare, report (scenarios engineer).
# --------------------------------------------------------------------------------------------

from scenarios.loop.controllers import (  # noqa: E402  (light: no solver import)
    COMPARE_DEFAULT,
    CONTROLLERS,
)

CONTROLLER_NAMES = tuple(CONTROLLERS)
"""Every registered controller, as the help texts list them."""

app.info.epilog = (
    "Start with `drmpc compare` (default scenario three_zones, 5 controllers, 10 paired "
    "seeds; open results/compare/report.html). SCENARIO is a library name (`drmpc "
    "scenarios`) or a scenario .toml file; an invalid file or option is rejected with one "
    "line naming the file and field or the option (exit code 2), before anything is "
    "written. Controllers: " + ", ".join(CONTROLLER_NAMES) + ". `drmpc COMMAND --help` "
    "explains each command."
)

_SCENARIO_HELP = ("Library scenario name (see `drmpc scenarios`) or path to a scenario .toml "
                  "file.")
DEFAULT_RUN_TIMEOUT = 1800.0
"""Default per-run wall-time limit of ``drmpc compare``, s."""
EXIT_INPUT = 2
"""Exit code of an input error (file, field or option)."""
EXIT_INTERRUPTED = 130
"""Exit code after Ctrl-C."""


def _headless_plots() -> None:
    """Draw into files only (the commands never open a window)."""
    import matplotlib

    matplotlib.use("Agg")


def _machine() -> str:
    import os

    return f"{platform.platform()}, {os.cpu_count()} CPUs, Python {platform.python_version()}"


def _fail(exc: BaseException | str, code: int = EXIT_INPUT) -> typer.Exit:
    """Print an error (one plain line per problem, no traceback); return the exit."""
    from scenarios.errors import printable

    for line in str(exc).split("\n") or [type(exc).__name__]:
        sys.stderr.write(f"error: {printable(line)}\n")
    return typer.Exit(code=code)


def _internal_error(err: BaseException, during: str) -> typer.Exit:
    """Report an unexpected error (a defect of drmpc, not of the input) without a traceback.

    One line names the exception and where it happened; with ``-v`` (before or after the
    command) the traceback is logged too. Exit status 1, like any other failure that is not
    the input's.
    """
    logging.getLogger("scenarios").info("traceback of the internal error", exc_info=err)
    return _fail(f"internal error during {during}: {type(err).__name__}: {err} (a defect of "
                 f"drmpc, please report it with the scenario file; -v shows the traceback; "
                 f"nothing was written)", code=1)


def _caused_by_interrupt(err: BaseException) -> bool:
    """Whether ``err`` was raised because a Ctrl-C arrived inside a C extension.

    A KeyboardInterrupt delivered while CasADi or numpy runs C code can surface as another
    exception (e.g. ``SystemError: ... returned a result with an exception set``) whose
    cause or context chain holds the KeyboardInterrupt.
    """
    seen = set()
    while err is not None and id(err) not in seen:
        if isinstance(err, KeyboardInterrupt):
            return True
        seen.add(id(err))
        err = err.__cause__ or err.__context__
    return False


def _interrupted(out: Path | None) -> typer.Exit:
    where = f"; finished runs are kept in {out} and the same command resumes" if out else ""
    sys.stderr.write(f"interrupted{where}\n")
    return typer.Exit(code=EXIT_INTERRUPTED)


def _jsonable(value: Any) -> Any:
    """Plain JSON values: NaN and inf become null, numpy scalars Python numbers."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, str):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _print_json(data: Any) -> None:
    sys.stdout.write(json.dumps(_jsonable(data), indent=2) + "\n")


def parse_controllers(text: str) -> list[str]:
    """Parse ``--controllers``: comma-separated known names (repeats kept for the warning).

    Raises
    ------
    CampaignError
        If no name is given or one is unknown.
    """
    from scenarios.errors import CampaignError
    from scenarios.loop.controllers import get_spec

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


@app.command("scenarios")
@guarded
def scenarios_command(
    as_json: Annotated[bool, typer.Option("--json", help="Print the list as JSON.")] = False,
    verbose: Verbose = 0,
    quiet: Quiet = False,
) -> None:
    """List the scenarios shipped in the library (the default first)."""
    from rich.console import Console

    from scenarios.errors import ScenarioPackageError
    from scenarios.schema.config import load_scenario
    from scenarios.schema.library import DEFAULT_SCENARIO, library_dir, list_scenarios

    _command_logging(verbose, quiet)
    entries = []
    for entry in list_scenarios():
        item: dict[str, Any] = {"name": entry.name, "description": entry.description,
                                "path": str(entry.path), "default": entry.name ==
                                DEFAULT_SCENARIO}
        try:
            sc = load_scenario(entry.path)
        except ScenarioPackageError as err:
            item["error"] = str(err)
        else:
            item.update({
                "zones": [{"name": z.name, "e": list(z.e)} for z in sc.zones],
                "obstacles": len(sc.obstacles), "duration": sc.timing.duration,
                "goal": list(sc.goal.position), "has_path": sc.goal.path is not None,
                "controller_default": sc.controller.default})
        entries.append(item)
    if as_json:
        _print_json({"library": str(library_dir()), "scenarios": entries})
        return
    console = Console(highlight=False)
    console.print(f"scenario library ({library_dir()}); use a name wherever SCENARIO is "
                  "asked, or copy a file and edit it\n")
    for item in entries:
        tag = " [green](default)[/green]" if item["default"] else ""
        console.print(f"[bold]{item['name']}[/bold]{tag}: {item['description']}")
        if "error" in item:
            console.print(f"    [red]invalid:[/red] {item['error']}")
            continue
        zones = ", ".join(f"{z['name']} e=({z['e'][0]:g}, {z['e'][1]:g})"
                          for z in item["zones"]) or "none"
        console.print(f"    zones: {zones}; {item['obstacles']} obstacles; "
                      f"{item['duration']:g} s; controller for `drmpc run`: "
                      f"{item['controller_default']}")


@app.command("run", help=(
    "Run one closed loop and write its arrays, figures and metrics.json.\n\n"
    "Writes result.npz + result.json (raw arrays; reload with "
    "scenarios.ClosedLoopResult.load), timeseries.csv (one row per MPC instant), "
    "metrics.json (collision, max_violation_rate, min_clearance, time_to_goal, "
    "solve_time_median, ...) and map.png, ambiguity.png, learning.png, clearance.png, "
    "solve_times.png (and run.gif with --gif; a ROS 2 bag in bag/ with --bag)."))
@guarded
def run_command(
    scenario: Annotated[str, typer.Argument(help=_SCENARIO_HELP)] = "three_zones",
    controller: Annotated[str | None, typer.Option(
        "--controller", "-c", help="Controller: " + ", ".join(CONTROLLER_NAMES) + ". "
        "Default: the scenario's [controller] default."
    )] = None,
    seed: Annotated[int, typer.Option("--seed", "-s", help="Seed of the noise realization.",
                                      min=0, max=2**63 - 1)] = 0,
    out: Annotated[Path, typer.Option("--out", "-o", help="Output directory.")] = Path(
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
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    from scenarios.analysis.evaluation import run_metrics
    from scenarios.analysis.timeseries import to_dataframe
    from scenarios.campaigns.campaign_folder import check_run_outputs
    from scenarios.errors import CampaignError, ScenarioPackageError
    from scenarios.io.preflight import check_output_dir
    from scenarios.io.timeout import RunTimeout, check, deadline
    from scenarios.loop.build import check_buildable
    from scenarios.loop.closed_loop import closed_loop
    from scenarios.loop.controllers import build_controller, get_spec
    from scenarios.loop.work import estimate_work
    from scenarios.schema.config import load_scenario

    _command_logging(verbose, quiet)
    console = Console(highlight=False, quiet=quiet)
    try:
        sc = load_scenario(scenario)
        name = sc.controller.default if controller is None else controller.strip()
        try:
            get_spec(name)
        except CampaignError as err:
            raise CampaignError(f"--controller: {err}") from None
        check_buildable(sc, [name])
        if bag:
            from scenarios.bags import check_bag_support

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
        built = build_controller(name, sc, seed=seed)
    except ScenarioPackageError as exc:
        raise _fail(exc) from None
    except KeyboardInterrupt:
        raise _interrupted(None) from None
    except Exception as err:  # not a refused input: one line, the traceback with -v
        if _caused_by_interrupt(err):
            raise _interrupted(None) from None
        raise _internal_error(err, "building the controller") from None
    try:
        with Progress(TextColumn(f"{sc.name} / {name} / seed {seed}"), BarColumn(),
                      TextColumn("{task.completed}/{task.total} MPC periods"),
                      TimeRemainingColumn(), console=console, transient=True) as bar:
            task = bar.add_task("run", total=sc.timing.n_periods)

            def progress(j: int, total: int) -> None:
                bar.update(task, completed=j)
                check(j, total)

            with deadline(run_timeout or None):
                result = closed_loop(sc, built, seed, progress=progress)
    except KeyboardInterrupt:
        raise _interrupted(None) from None
    except RunTimeout as stop:
        raise _fail(f"{sc.name} / {name} / seed {seed}: {stop} (--run-timeout); nothing "
                    "was written (give a larger --run-timeout, or 0 for none)", code=1
                    ) from None
    except Exception as err:  # a Ctrl-C inside CasADi's C code arrives as another error
        if _caused_by_interrupt(err):
            raise _interrupted(None) from None
        raise _internal_error(err, "the run") from None
    # everything is written into a fresh folder next to --out, then moved in: an error or a
    # Ctrl-C while writing leaves --out as it was, never half a run
    import shutil
    import tempfile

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
            _headless_plots()
            from scenarios.reporting.plots import save_run_figures

            with console.status("drawing figures"):
                written += [p.name for p in save_run_figures(result, staging, gif=gif)]
        if bag:
            from scenarios.bags import write_run_bag

            written.append(write_run_bag(result, staging / "bag").name)
        out.mkdir(parents=True, exist_ok=True)
        for path in staging.iterdir():      # whatever was written, not a list kept in step
            if path.is_dir() and (out / path.name).is_dir():    # the bag of a previous run
                shutil.rmtree(out / path.name)
            os.replace(path, out / path.name)
    except OSError as exc:
        from scenarios.io.safe_io import os_error_text

        raise _fail(f"--out {out}: cannot write: {os_error_text(exc)}") from None
    except KeyboardInterrupt:
        raise _interrupted(None) from None
    except Exception as err:
        raise _internal_error(err, "writing the outputs") from None
    finally:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)

    def show(key, fmt, scale=1.0, none="–"):
        value = metrics[key]
        return none if value is None else fmt.format(scale * value)

    console.print(
        f"[bold]{sc.name} / {name} / seed {seed}[/bold]: "
        f"collision={metrics['collision']}  "
        f"min_clearance={show('min_clearance', '{:.4f} m', none='no obstacle or edge')}  "
        f"max_violation_rate={show('max_violation_rate', '{:.4f}')}  "
        f"time_to_goal={show('time_to_goal', '{:.2f} s', none='not reached')}  "
        f"solve_time_median={show('solve_time_median', '{:.2f} ms', 1e3, 'no solve')}  "
        f"wall={metrics['run_wall_time']:.2f} s for {result.t[-1]:.2f} s simulated")
    console.print(f"wrote {', '.join(written)} to {out.resolve()}")


def _count(value: Any, n: Any) -> str:
    """``"k/n"`` from a rate and a count (``"–"`` when there were no runs)."""
    try:
        return f"{round(float(value) * int(n))}/{int(n)}"
    except (TypeError, ValueError, OverflowError):
        return "–"


def _frontiers(out: Path, specs) -> dict:
    """Frontier tables of the campaign's families of beta variants (empty if none)."""
    from scenarios.campaigns.campaign import load_run_metrics
    from scenarios.reporting.frontier import families, frontier_table

    if not any(getattr(s, "beta", None) is not None for s in specs):
        return {}
    rows = load_run_metrics(out, specs)
    return {family: frontier_table(rows, family) for family in families(rows)}


def _write_comparison_outputs(out: Path, specs, console, as_json: bool = False,
                              executor=None, prefetch=None) -> None:
    """Comparison table, first-seed figures and report of a finished campaign.

    ``executor`` (optional) draws the report's drill-down figures in parallel; ``prefetch``
    (optional, a :class:`scenarios.reporting.html_report.DrilldownPrefetch`) holds those submitted
    while the campaign finished.
    """
    from rich.table import Table

    from scenarios.campaigns.versioning import code_version
    from scenarios.reporting.report import write_campaign_outputs

    _headless_plots()
    with console.status("writing tables, figures and report"):
        table, report, figure_dirs = write_campaign_outputs(out, specs, _machine(),
                                                            executor=executor,
                                                            prefetch=prefetch)
    html = report.with_name("report.html")
    files = {"report": str(report.resolve()), "report_html": str(html.resolve()),
             "comparison_md": str((out / "comparison.md").resolve()),
             "comparison_csv": str((out / "comparison.csv").resolve()),
             "summary_csv": str((out / "summary.csv").resolve()),
             "figures": {k: str(Path(d).resolve()) for k, d in figure_dirs.items()}}
    frontiers = _frontiers(out, specs)
    if frontiers:
        files["frontier_figures"] = {f: str((out / f"frontier_{f}.png").resolve())
                                     for f in frontiers}
    if as_json:
        _print_json({"out": str(out.resolve()), "code_version": code_version(),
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
            def num(value, fmt):
                try:
                    return "–" if value != value else fmt.format(value)
                except (TypeError, ValueError):
                    return "–"
            cells = [
                r["controller"], _count(r["collision_rate"], r["n_runs"]),
                num(r.get("max_constraint_violation_rate"), "{:.4f}"),
                num(r.get("binding_violation_rate"), "{:.2f}"),
                num(100 * r.get("min_clearance_min", math.nan), "{:.1f}"),
                num(r.get("time_to_goal_median"), "{:.2f}"),
                num(r.get("path_length_vs_baseline"), "{:+.2f}"),
                num(r.get("wall_time_median"), "{:.1f}")]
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
        help=_SCENARIO_HELP + " Several may be given.")] = None,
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
    out: Annotated[Path, typer.Option("--out", "-o", help="Campaign directory.")] = Path(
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
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from scenarios.campaigns.campaign import (
        CampaignCluster,
        parse_betas,
        parse_seeds,
        plan_runs,
        run_campaign,
    )
    from scenarios.campaigns.campaign_folder import check_campaign_outputs
    from scenarios.errors import CampaignError, ScenarioPackageError
    from scenarios.io.preflight import (
        check_output_dir,
        check_run_count,
        parse_scheduler,
        probe_scheduler,
    )
    from scenarios.loop.build import check_buildable
    from scenarios.schema.library import DEFAULT_SCENARIO

    _command_logging(verbose, quiet)
    console = Console(stderr=as_json, highlight=False, quiet=quiet)
    names = scenario or [DEFAULT_SCENARIO]
    remote = scheduler is not None and scheduler.strip() != "synchronous"
    try:
        ctrl_names = parse_controllers(controllers)
        seed_list = parse_seeds(seeds)
        beta_list = None if betas is None else parse_betas(betas)
        if not (math.isfinite(run_timeout) and run_timeout >= 0):
            raise CampaignError(f"--run-timeout {run_timeout}: give seconds >= 0 (0: none)")
        if remote:
            parse_scheduler(scheduler)
        specs = plan_runs(names, ctrl_names, seed_list, beta_list)
        if run_risks is not None or clearances is not None:
            from scenarios.campaigns.run_budget import (
                parse_clearances,
                parse_run_risks,
                variant_specs,
            )
            from scenarios.campaigns.runspec import dedupe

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
    except ScenarioPackageError as exc:
        raise _fail(exc) from None
    except KeyboardInterrupt:
        raise _interrupted(None) from None
    from scenarios.reporting.html_report import DrilldownPrefetch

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
        with Progress(TextColumn("[bold]campaign[/bold]"), BarColumn(), MofNCompleteColumn(),
                      TextColumn("runs"), TimeElapsedColumn(), TimeRemainingColumn(),
                      console=console) as bar:
            task = bar.add_task("runs", total=len(specs))
            run_campaign(specs, out, on_done=done, wall_limit=run_timeout or None,
                         recompute_stale=recompute_stale, cluster=cluster)
        console.print(f"{len(specs)} runs done in {time.perf_counter() - t0:.1f} s "
                      f"({_machine()})")
        _write_comparison_outputs(out, specs, console, as_json, executor=cluster.executor(),
                                  prefetch=prefetch)
    except ScenarioPackageError as exc:
        raise _fail(exc) from None
    except KeyboardInterrupt:
        raise _interrupted(out) from None
    finally:
        prefetch.cancel()
        cluster.close()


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
    from rich.console import Console

    from scenarios.campaigns.campaign import check_campaign_folder
    from scenarios.campaigns.campaign_folder import check_campaign_outputs, legacy_message
    from scenarios.campaigns.integrity import campaign_lock, discover_specs, read_manifest
    from scenarios.errors import CampaignError, ScenarioPackageError
    from scenarios.io.preflight import check_output_dir

    _command_logging(verbose, quiet)
    console = Console(stderr=as_json, highlight=False, quiet=quiet)
    try:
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
    except ScenarioPackageError as exc:
        raise _fail(exc) from None
    try:
        with campaign_lock(out):  # not while a campaign writes to the same folder
            _report(out, manifest, rebuilt, console, as_json)
    except ScenarioPackageError as exc:
        raise _fail(exc) from None
    except KeyboardInterrupt:
        raise _interrupted(None) from None


def _report(out: Path, manifest, rebuilt: bool, console, as_json: bool) -> None:
    """Body of ``drmpc report`` once its arguments are checked (under the folder's lock)."""
    from scenarios.campaigns.campaign import load_run_metrics, write_summary
    from scenarios.campaigns.integrity import write_manifest
    from scenarios.errors import CampaignError

    if rebuilt:
        write_manifest(out, manifest.specs, manifest.code_version, None)
        logging.getLogger("scenarios").warning(
            "%s: no campaign.json; rebuilt it from the %d keyed runs found", out,
            len(manifest.specs))
    if not load_run_metrics(out):
        from scenarios.campaigns.campaign_folder import legacy_message, legacy_runs

        legacy = legacy_runs(out)
        raise CampaignError(legacy_message(out, legacy, len(manifest.specs)) if legacy else
                            f"{out}: none of the {len(manifest.specs)} runs of its campaign "
                            "is on disk and readable")
    write_summary(out)
    with _figure_pool(len(load_run_metrics(out))) as pool:
        _write_comparison_outputs(out, manifest.specs, console, as_json, executor=pool)


POOL_MIN_RUNS = 8
"""``drmpc report`` draws the drill-down figures in a pool of processes from this many runs
(below, starting the processes costs more than it saves)."""


@contextlib.contextmanager
def _figure_pool(n_runs: int):
    """Yield a process pool for the report's figures, or None where it would not pay."""
    import os

    from scenarios.reporting.html_report import DRILLDOWN_MAX_RUNS

    n = min(os.cpu_count() or 1, 4, n_runs)
    if min(n_runs, DRILLDOWN_MAX_RUNS) < POOL_MIN_RUNS or n < 2:
        yield None
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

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
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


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
    out: Annotated[Path, typer.Option("--out", "-o", help="Output directory.")] = Path(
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
    from scenarios.errors import ScenarioPackageError
    from scenarios.logs.command import run_learn

    _command_logging(verbose, quiet)
    try:
        res, written = run_learn(log, robot, out, pose_topic=pose_topic, cmd_topic=cmd_topic,
                                 max_gap=max_gap, figures=figures)
    except ScenarioPackageError as exc:
        raise _fail(exc) from None
    except OSError as exc:
        from scenarios.io.safe_io import os_error_text

        raise _fail(f"--out {out}: cannot write: {os_error_text(exc)}") from None
    except KeyboardInterrupt:
        raise _interrupted(None) from None
    except Exception as err:
        raise _internal_error(err, "learning from the log") from None
    if not quiet:
        alpha = ", ".join(f"{v:.4f}" for v in res.alpha[-1])
        sys.stderr.write(f"{len(res.t)} learner steps, {len(res.gaps)} gaps, "
                         f"{len(res.change_t)} changes; final alpha = ({alpha})\n"
                         f"wrote {', '.join(written)} to {out.resolve()}\n")


@app.command("export", help=(
    "Write a stored run (the --out of `drmpc run`) as a ROS 2 bag (MCAP storage) that "
    "replays in Foxglove or RViz: pose, planned path, obstacles, road edges and zones, wheel "
    "commands and alpha (topics: docs/logs.md)."))
@guarded
def export_command(
    run_dir: Annotated[Path, typer.Argument(help="A run folder (result.npz, result.json).")],
    out: Annotated[Path | None, typer.Option(
        "--out", "-o", help="The bag folder to write. Default: RUN_DIR/bag.")] = None,
    verbose: Verbose = 0,
    quiet: Quiet = False,
) -> None:
    """Write a stored run as a ROS 2 bag (MCAP storage)."""
    from scenarios.bags.command import run_export
    from scenarios.errors import ScenarioPackageError

    _command_logging(verbose, quiet)
    try:
        bag = run_export(run_dir, out)
    except ScenarioPackageError as exc:
        raise _fail(exc) from None
    except OSError as exc:
        from scenarios.io.safe_io import os_error_text

        raise _fail(f"--out {out}: cannot write: {os_error_text(exc)}") from None
    except KeyboardInterrupt:
        raise _interrupted(None) from None
    except Exception as err:
        raise _internal_error(err, "writing the bag") from None
    if not quiet:
        sys.stderr.write(f"wrote the bag {bag.resolve()}\n")


def main() -> None:
    """Entry point of the ``drmpc`` console script.

    Once the command has returned (its files written, its local cluster or process pool
    closed, its output printed), the process ends with ``os._exit`` after flushing the
    standard streams: finalizing the interpreter (numpy, pandas, matplotlib, Dask and the
    rest of a campaign's imports) costs 0.4-1 s of wall time that nothing needs. An
    exception that escapes the command ends the process the ordinary way (its traceback).
    """
    from scenarios.io.exits import prepare_streams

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
    import os

    if code is None:
        code = 0
    elif not isinstance(code, int):
        sys.stderr.write(f"{code}\n")
        code = 1
    import errno

    from scenarios.io.exits import EXIT_INPUT, say_error
    from scenarios.io.safe_io import os_error_text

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
