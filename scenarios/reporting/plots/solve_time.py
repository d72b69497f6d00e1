"""Histogram of solve times."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from scenarios.reporting.plots._style import controller_color, new_axes

__all__ = ["plot_solve_times"]


def plot_solve_times(results: Sequence, ax=None):
    """Histogram of the end-to-end time of each ``solve`` (ms), one per controller.

    The legend gives each controller's median and the median CPU time of its solver calls
    (``solver_cpu_time``; Clarabel's own ``solve_time`` drifts on a re-solved solver).

    Parameters
    ----------
    results : sequence of ClosedLoopResult
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = new_axes(ax, figsize=(7, 3.5))
    values = {r.controller: 1e3 * r.wall_time[np.isfinite(r.wall_time)] for r in results}
    values = {k: v for k, v in values.items() if v.size}
    if not values:
        ax.text(0.5, 0.5, "no solves", ha="center", va="center", transform=ax.transAxes)
        return fig
    allv = np.concatenate(list(values.values()))
    bins = np.logspace(np.log10(max(allv.min(), 1e-3)), np.log10(allv.max() * 1.01), 40)
    for name, v in values.items():
        solver = next(r for r in results if r.controller == name).solver_cpu_time
        solver = solver[np.isfinite(solver)]
        med_s = f", solver CPU {1e3 * np.median(solver):.2f} ms" if solver.size else ""
        ax.hist(v, bins=bins, histtype="step", lw=1.5, color=controller_color(name),
                label=f"{name}: median {np.median(v):.2f} ms{med_s}")
    ax.set_xscale("log")
    ax.set_xlabel("time per MPC solve, end to end (ms)")
    ax.set_ylabel("count")
    ax.set_title("Solve times")
    ax.legend(fontsize=8)
    return fig
