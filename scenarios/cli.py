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


def main() -> None:
    """Entry point of the ``drmpc`` console script."""
    app()
