"""The ``drmpc`` command line (console script ``drmpc = scenarios.cli:main``)."""

from __future__ import annotations

import platform
import time
from pathlib import Path
from typing import Annotated

import typer

app = typer.Typer(help="drmpc: P-Learning of uncertain environments and a DR-CVaR MPC.",
                  no_args_is_help=True, add_completion=False)


@app.callback()
def _root() -> None:
    """Drmpc: P-Learning of uncertain environments and a DR-CVaR MPC."""


@app.command("reproduce-paper")
def reproduce_paper(
    out: Annotated[Path, typer.Option("--out", help="Output directory.")] = Path(
        "results/paper"),
    seconds: Annotated[float, typer.Option("--seconds", help="Simulated time per run, s.")
                       ] = 10.0,
    seeds: Annotated[int, typer.Option("--seeds", help="Number of noise seeds (0..N-1).")
                     ] = 5,
    modes: Annotated[str, typer.Option("--modes", help="Comma-separated learner modes: "
                                                       "default, paper.")] = "default,paper",
    figures: Annotated[bool, typer.Option("--figures/--no-figures",
                                          help="Write PNG figures.")] = True,
) -> None:
    """Reproduce the paper's Simulations section: figures (PNG) and a per-zone summary."""
    from rich.console import Console
    from rich.table import Table

    from scenarios.errors import ScenarioPackageError
    from scenarios.paper import PaperConfig, reproduce

    console = Console()
    console = Console(width=max(console.width, 130))
    try:
        config = PaperConfig(seconds=seconds, seeds=tuple(range(seeds)),
                             modes=tuple(m.strip() for m in modes.split(",") if m.strip()))
        t0 = time.perf_counter()
        res = reproduce(config, out, figures=figures)
    except ScenarioPackageError as exc:
        console.print(f"[red]error:[/red] {exc}")
        raise typer.Exit(code=2) from exc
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

app.info.epilog = (
    "Start with `drmpc compare` (default scenario three_zones, 5 controllers, 10 paired "
    "seeds; pictures in results/compare/report.md). SCENARIO is a library name (`drmpc "
    "scenarios`) or a scenario .toml file; an invalid file is rejected with its file, field "
    "and problem (exit code 2). Controllers: nominal, nominal-smooth, sample-average, drmpc, "
    "oracle, nonlinear, open-loop. `drmpc COMMAND --help` explains each command."
)

from scenarios.controllers import COMPARE_DEFAULT  # noqa: E402  (light: no solver import)

_SCENARIO_HELP = ("Library scenario name (see `drmpc scenarios`) or path to a scenario .toml "
                  "file.")


def _headless_plots() -> None:
    """Draw into files only (the commands never open a window)."""
    import matplotlib

    matplotlib.use("Agg")


def _machine() -> str:
    import os

    return f"{platform.platform()}, {os.cpu_count()} CPUs, Python {platform.python_version()}"


def _fail(exc: Exception) -> typer.Exit:
    """Print an input error (no traceback) and return the exit with code 2."""
    import sys

    from rich.console import Console

    Console(file=sys.stderr).print(f"[red]error:[/red] {exc}", markup=True, highlight=False)
    return typer.Exit(code=2)


@app.command("scenarios")
def scenarios_command() -> None:
    """List the scenarios shipped in the library (the default first)."""
    from rich.console import Console

    from scenarios.config import load_scenario
    from scenarios.library import DEFAULT_SCENARIO, library_dir, list_scenarios

    console = Console()
    console.print(f"scenario library ({library_dir()}); use a name wherever SCENARIO is "
                  "asked, or copy a file and edit it\n")
    for entry in list_scenarios():
        sc = load_scenario(entry.path)
        zones = ", ".join(f"{z.name} e=({z.e[0]:g}, {z.e[1]:g})" for z in sc.zones) or "none"
        tag = " [green](default)[/green]" if entry.name == DEFAULT_SCENARIO else ""
        console.print(f"[bold]{entry.name}[/bold]{tag}: {entry.description}")
        console.print(f"    zones: {zones}; {len(sc.obstacles)} obstacles; "
                      f"{sc.timing.duration:g} s; controller for `drmpc run`: "
                      f"{sc.controller.default}", highlight=False)


@app.command("run", help=(
    "Run one closed loop and write its arrays, figures and metrics.json.\n\n"
    "Writes result.npz + result.json (raw arrays; reload with "
    "scenarios.ClosedLoopResult.load), timeseries.csv (one row per MPC instant), "
    "metrics.json (collision, max_violation_rate, min_clearance, time_to_goal, "
    "solve_time_median, ...) and map.png, ambiguity.png, learning.png, clearance.png, "
    "solve_times.png (and run.gif with --gif)."))
def run_command(
    scenario: Annotated[str, typer.Argument(help=_SCENARIO_HELP)] = "three_zones",
    controller: Annotated[str | None, typer.Option(
        "--controller", "-c", help="Controller: nominal, nominal-smooth, sample-average, "
        "drmpc, oracle, nonlinear, open-loop. Default: the scenario's [controller] default."
    )] = None,
    seed: Annotated[int, typer.Option("--seed", "-s", help="Seed of the noise realization.",
                                      min=0)] = 0,
    out: Annotated[Path, typer.Option("--out", "-o", help="Output directory.")] = Path(
        "results/run"),
    gif: Annotated[bool, typer.Option("--gif/--no-gif", help="Also write an animated GIF.")
                   ] = False,
    figures: Annotated[bool, typer.Option("--figures/--no-figures", help="Write PNG figures.")
                       ] = True,
) -> None:
    """Run one closed loop and write its arrays, figures and metrics.json."""
    import json

    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    from scenarios.build import check_buildable
    from scenarios.closed_loop import closed_loop
    from scenarios.config import load_scenario
    from scenarios.controllers import build_controller
    from scenarios.errors import ScenarioPackageError
    from scenarios.evaluation import run_metrics
    from scenarios.timeseries import to_dataframe

    console = Console()
    try:
        sc = load_scenario(scenario)
        name = controller or sc.controller.default
        check_buildable(sc, [name])
        built = build_controller(name, sc, seed=seed)
    except ScenarioPackageError as exc:
        raise _fail(exc) from None
    with Progress(TextColumn(f"{sc.name} / {name} / seed {seed}"), BarColumn(),
                  TextColumn("{task.completed}/{task.total} MPC periods"),
                  TimeRemainingColumn(), console=console, transient=True) as bar:
        task = bar.add_task("run", total=sc.timing.n_periods)
        result = closed_loop(sc, built, seed,
                             progress=lambda j, total: bar.update(task, completed=j))
    out.mkdir(parents=True, exist_ok=True)
    result.save(out)
    to_dataframe(result).to_csv(out / "timeseries.csv")
    metrics = run_metrics(result)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    written = ["result.npz", "result.json", "timeseries.csv", "metrics.json"]
    if figures:
        _headless_plots()
        from scenarios.plots import save_run_figures

        with console.status("drawing figures"):
            written += [p.name for p in save_run_figures(result, out, gif=gif)]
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


def _write_comparison_outputs(out: Path, specs, console) -> None:
    """Comparison table, first-seed figures and report of a finished campaign."""
    from rich.table import Table

    from scenarios.report import write_campaign_outputs

    _headless_plots()
    with console.status("writing tables, figures and report"):
        table, report, figure_dirs = write_campaign_outputs(out, specs, _machine())
    for scenario, g in table.groupby("scenario", sort=False):
        show = Table(title=f"{scenario}: {int(g['n_runs'].max())} paired seeds "
                           "(full table: comparison.md)")
        for head in ("controller", "coll.", "max viol.", "viol. bind.", "min clear. cm",
                     "t goal s", "Δ length m", "solve ms"):
            show.add_column(head, justify="left" if head == "controller" else "right",
                            no_wrap=head == "controller")
        for _, r in g.iterrows():
            def num(value, fmt):
                return "–" if value != value else fmt.format(value)
            show.add_row(
                r["controller"], f"{round(r['collision_rate'] * r['n_runs'])}/{r['n_runs']}",
                num(r["max_constraint_violation_rate"], "{:.4f}"),
                num(r["binding_violation_rate"], "{:.2f}"),
                num(100 * r["min_clearance_min"], "{:.1f}"),
                num(r["time_to_goal_median"], "{:.2f}"),
                num(r["path_length_vs_baseline"], "{:+.2f}"),
                num(r["wall_time_median"], "{:.1f}"))
        console.print(show)
    console.print("coll.: runs with any body penetration; max viol.: per-step violation rate "
                  "of the worst chance constraint; viol. bind.: the same on steps where the "
                  "plan rode the constraint; Δ length: paired median vs nominal.")
    console.print(f"report: {report.resolve()}")
    console.print(f"tables: {(out / 'comparison.md').resolve()}, "
                  f"{(out / 'comparison.csv').resolve()}, {(out / 'summary.csv').resolve()}")
    for label, d in figure_dirs.items():
        console.print(f"figures ({label}): {d.resolve()}/map.png, clearance.png, "
                      "solve_times.png")


@app.command("compare", help=(
    "Compare controllers on paired seeds (every controller sees the same noise for a given "
    "seed): a resumable campaign on Dask.\n\n"
    "Every (scenario, controller, seed) run is written to OUT/runs/... as soon as it "
    "finishes; run the same command again to resume a killed campaign (finished runs are "
    "neither lost nor recomputed). With --scheduler the workers of that cluster run the "
    "runs: they need this package installed and must see OUT and any scenario file at the "
    "same path (a shared file system).\n\n"
    "Writes summary.csv (one row per run), comparison.md and comparison.csv (pooled per "
    "controller, Wilson 95% intervals), report.md with the rate plots, and "
    "OUT/figures/<scenario>/ (map with every controller's path, clearance, solve-time "
    "histogram, for the first seed)."))
def compare_command(
    scenario: Annotated[list[str] | None, typer.Argument(
        help=_SCENARIO_HELP + " Several may be given.")] = None,
    controllers: Annotated[str, typer.Option(
        "--controllers", help="Comma-separated controllers (see `drmpc run --help`).")
    ] = ",".join(COMPARE_DEFAULT),
    seeds: Annotated[str, typer.Option(
        "--seeds", help="Seeds: a count (10 = seeds 0..9), a range (10:20) or a list (1,5,7).")
    ] = "10",
    out: Annotated[Path, typer.Option("--out", "-o", help="Campaign directory.")] = Path(
        "results/compare"),
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", help="Address of a running Dask scheduler (tcp://host:8786); "
        "'synchronous' runs in this process. Default: a local cluster of --workers.")] = None,
    workers: Annotated[int, typer.Option("--workers", help="Workers of the local cluster.",
                                         min=1)] = 2,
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

    from scenarios.build import check_buildable
    from scenarios.campaign import RunSpec, parse_seeds, run_campaign
    from scenarios.config import load_scenario
    from scenarios.errors import ScenarioPackageError
    from scenarios.library import DEFAULT_SCENARIO

    console = Console()
    names = scenario or [DEFAULT_SCENARIO]
    try:
        ctrl_names = [c.strip() for c in controllers.split(",") if c.strip()]
        for name in names:
            check_buildable(load_scenario(name), ctrl_names)
        seed_list = parse_seeds(seeds)
    except ScenarioPackageError as exc:
        raise _fail(exc) from None
    # a file is passed to the workers by absolute path (they may run elsewhere)
    names = [str(Path(n).resolve()) if Path(n).is_file() else n for n in names]
    specs = [RunSpec(n, c, k) for n in names for c in ctrl_names for k in seed_list]
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    with Progress(TextColumn("[bold]campaign[/bold]"), BarColumn(), MofNCompleteColumn(),
                  TextColumn("runs"), TimeElapsedColumn(), TimeRemainingColumn(),
                  console=console) as bar:
        task = bar.add_task("runs", total=len(specs))
        try:
            run_campaign(specs, out, scheduler=scheduler, n_workers=workers,
                         on_done=lambda spec, m: bar.advance(task))
        except ScenarioPackageError as exc:
            raise _fail(exc) from None
    console.print(f"{len(specs)} runs done in {time.perf_counter() - t0:.1f} s "
                  f"({_machine()})")
    _write_comparison_outputs(out, specs, console)


@app.command("report")
def report_command(
    out: Annotated[Path, typer.Argument(help="Campaign directory written by `drmpc compare`.")],
) -> None:
    """Rebuild summary.csv, the comparison tables, figures and report.md from finished runs."""
    from rich.console import Console

    from scenarios.campaign import RunSpec, load_run_metrics, write_summary

    rows = load_run_metrics(out)
    if not rows:
        raise _fail(FileNotFoundError(f"{out}: no finished runs under {out / 'runs'}"))
    write_summary(out)
    from scenarios.controllers import controller_names

    order = {name: i for i, name in enumerate(controller_names())}
    specs = sorted((RunSpec(r["scenario"], r["controller"], int(r["seed"])) for r in rows),
                   key=lambda s: (s.scenario, order.get(s.controller, len(order)), s.seed))
    _write_comparison_outputs(out, specs, Console())


def main() -> None:
    """Entry point of the ``drmpc`` console script."""
    app()
