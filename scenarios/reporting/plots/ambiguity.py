"""The ambiguity set at a few instants: atoms and radius around the predicted state."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle

from scenarios.reporting.plots.map import plot_map

__all__ = ["plot_ambiguity"]


def plot_ambiguity(result, n_instants: int = 4):
    """Show where the ambiguity set sits and what it looks like at a few MPC instants.

    Top: the map with the plan at each chosen instant and, around the planned state one
    period ahead, a circle whose radius is the largest stage-1 tightening (the margin the
    controller keeps for the period's uncertainty: empirical CVaR of the period atoms plus
    the Wasserstein term). Bottom: one panel per instant, zoomed on the one-step
    prediction: the empirical atoms (their ``(p_x, p_y)`` relative to the centre, mm) and
    the circle of radius ``eps_hat`` around the centre.

    Parameters
    ----------
    result : ClosedLoopResult
    n_instants : int
        Number of instants (chosen evenly among the stored snapshots).

    Returns
    -------
    matplotlib.figure.Figure
    """
    S = len(result.snapshot_index)
    fig = plt.figure(figsize=(11, 7.5), layout="constrained")
    if S == 0:
        ax = fig.add_subplot(1, 1, 1)
        ax.text(0.5, 0.5, f"{result.controller} uses no ambiguity set", ha="center",
                va="center", transform=ax.transAxes)
        ax.set_axis_off()
        return fig
    pick = np.unique(np.linspace(0, S - 1, min(n_instants, S)).round().astype(int))
    grid = fig.add_gridspec(2, len(pick), height_ratios=[1.2, 1.0])
    ax_map = fig.add_subplot(grid[0, :])
    plot_map([result], ax=ax_map, title=f"{result.scenario} / {result.controller}: "
             "ambiguity set at a few instants (circles: stage-1 margin)", legend_inside=True)
    for c, s in enumerate(pick):
        j = int(result.snapshot_index[s])
        plan = result.plan_x[j]
        colour = plt.cm.viridis(c / max(1, len(pick) - 1))
        ax_map.plot(plan[:, 0], plan[:, 1], color=colour, lw=1.0, ls="--", zorder=7)
        margin = np.nanmax(result.stage1_tightening[j]) if np.isfinite(
            result.stage1_tightening[j]).any() else 0.0
        if np.all(np.isfinite(plan[1, :2])):
            ax_map.add_patch(Circle(plan[1, :2], margin, fill=False, color=colour, lw=1.2,
                                    zorder=7))
            ax_map.annotate(f"t={result.t_mpc[j]:.2f}s", plan[1, :2], fontsize=7,
                            color=colour, xytext=(4, 6), textcoords="offset points")
        ax = fig.add_subplot(grid[1, c])
        residuals = result.snapshot_residuals[s]
        residuals = residuals[np.all(np.isfinite(residuals), axis=1)]
        rel = 1e3 * residuals[:, :2]
        ax.scatter(rel[:, 0], rel[:, 1], s=5, color=colour, alpha=0.6,
                   label=f"{len(residuals)} atoms")
        rad = 1e3 * result.snapshot_radius[s]
        if np.isfinite(rad):
            ax.add_patch(Circle((0, 0), rad, fill=False, color="k", lw=1.2,
                                label=f"eps_hat = {rad:.2f} mm"))
        else:  # e.g. the data-driven radius of too few transitions: no circle to draw
            ax.plot([], [], " ", label=f"eps_hat = {rad} mm")
            rad = 0.0
        ax.plot(0, 0, "k+", ms=8)
        lim = 1.15 * max(rad, float(np.abs(rel).max()) if rel.size else 1.0) or 1.0
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.set_title(f"t = {result.t_mpc[j]:.2f} s", fontsize=9)
        ax.set_xlabel("p_x - centre (mm)")
        if c == 0:
            ax.set_ylabel("p_y - centre (mm)")
        ax.legend(fontsize=7, loc="lower left")
    return fig
