"""The standard set of figures of a run and of a comparison, written as PNG files."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt

from scenarios.reporting.plots._style import FAST_RC
from scenarios.reporting.plots.ambiguity import plot_ambiguity
from scenarios.reporting.plots.animation import save_gif
from scenarios.reporting.plots.clearance import plot_clearance
from scenarios.reporting.plots.learning import plot_learning
from scenarios.reporting.plots.map import plot_map
from scenarios.reporting.plots.solve_time import plot_solve_times

__all__ = ["save_comparison_figures", "save_run_figures"]


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def save_run_figures(result, directory: str | Path, gif: bool = False) -> list[Path]:
    """Write the figures of one run.

    ``map.png``, ``ambiguity.png``, ``learning.png``, ``clearance.png``, ``solve_times.png``
    and, with ``gif``, ``run.gif``.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    with matplotlib.rc_context(FAST_RC):
        out = [
            _save(plot_map([result]), d / "map.png"),
            _save(plot_ambiguity(result), d / "ambiguity.png"),
            _save(plot_learning(result), d / "learning.png"),
            _save(plot_clearance([result]), d / "clearance.png"),
            _save(plot_solve_times([result]), d / "solve_times.png"),
        ]
        if gif:
            out.append(save_gif(result, d / "run.gif"))
    return out


def save_comparison_figures(results: Sequence, directory: str | Path) -> list[Path]:
    """Write ``map.png``, ``clearance.png`` and ``solve_times.png`` comparing runs (one seed).

    Returns
    -------
    list of pathlib.Path
    """
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    with matplotlib.rc_context(FAST_RC):
        return [
            _save(plot_map(results), d / "map.png"),
            _save(plot_clearance(results), d / "clearance.png"),
            _save(plot_solve_times(results), d / "solve_times.png"),
        ]
