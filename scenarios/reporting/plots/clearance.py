"""Clearance of the robot's body over time, against zero."""

from __future__ import annotations

from collections.abc import Sequence

from scenarios.analysis.evaluation import min_clearance_t
from scenarios.reporting.plots._style import controller_color, new_axes

__all__ = ["plot_clearance"]


def plot_clearance(results: Sequence, ax=None):
    """Plot the smallest body clearance to any obstacle or edge over time, per result.

    Parameters
    ----------
    results : sequence of ClosedLoopResult
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = new_axes(ax, figsize=(8, 3.5))
    clearances = [min_clearance_t(r) for r in results]
    for r, c in zip(results, clearances, strict=True):
        ax.plot(r.t, 100 * c, color=controller_color(r.controller), lw=1.2,
                label=f"{r.controller} (min {100 * c.min():.1f} cm)")
    ax.axhline(0.0, color="k", lw=1.2)
    ax.axhspan(ax.get_ylim()[0], 0.0, color="#d62728", alpha=0.08, lw=0)
    ax.set_ylim(bottom=min(-2.0, ax.get_ylim()[0]))
    top = max(100 * float(c.max()) for c in clearances)
    ax.set_ylim(top=min(top * 1.05, 60.0))
    ax.set_xlabel("t (s)")
    ax.set_ylabel("clearance (cm)")
    ax.set_title("Body clearance to the nearest obstacle or road edge (below 0: collision)")
    ax.legend(fontsize=8)
    return fig
