"""Campaign figures: rates with Wilson intervals per controller, against beta."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from scenarios.reporting.plots._style import controller_color

__all__ = ["plot_campaign_rates"]


def _bars(ax, names, values, lo, hi, title, beta=None):
    x = np.arange(len(names))
    values = np.asarray(values, dtype=float)
    err = np.vstack([np.clip(values - lo, 0, None), np.clip(hi - values, 0, None)])
    ax.bar(x, np.nan_to_num(values), color=[controller_color(n) for n in names], alpha=0.85)
    ok = np.isfinite(values) & np.all(np.isfinite(err), axis=0)
    ax.errorbar(x[ok], values[ok], yerr=err[:, ok], fmt="none", ecolor="k", capsize=4)
    if beta is not None:
        ax.axhline(beta, color="k", ls="--", lw=1.2, label=f"beta = {beta:g}")
        ax.legend(fontsize=8)
    ax.set_xticks(x, names, rotation=30, ha="right", fontsize=8)
    ax.set_title(title, fontsize=10)


def plot_campaign_rates(table, beta: float | None = None):
    """Collision rate, worst-constraint violation rate and binding violation rate per controller.

    Parameters
    ----------
    table : pandas.DataFrame
        Rows of one scenario from :func:`scenarios.reporting.tables.aggregate`.
    beta : float, optional
        Drawn as a dashed line on the violation panels.

    Returns
    -------
    matplotlib.figure.Figure
    """
    names = list(table["controller"])
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.8), layout="constrained")
    _bars(axes[0], names, table["collision_rate"], table["collision_ci_low"],
          table["collision_ci_high"], "collision rate (runs, 95% CI)")
    _bars(axes[1], names, table["max_constraint_violation_rate"],
          table["max_constraint_violation_ci_low"], table["max_constraint_violation_ci_high"],
          "max per-step violation rate (95% CI)", beta)
    _bars(axes[2], names, table["binding_violation_rate"], table["binding_violation_ci_low"],
          table["binding_violation_ci_high"], "violation rate when binding (95% CI)", beta)
    med = 100 * table["min_clearance_median"].to_numpy(float)
    mn = 100 * table["min_clearance_min"].to_numpy(float)
    _bars(axes[3], names, med, mn, med, "min clearance, cm (median; bar to worst run)")
    axes[3].axhline(0.0, color="k", lw=1)
    n = int(table["n_runs"].max())
    fig.suptitle(f"{table['scenario'].iloc[0]}: {n} paired seeds per controller")
    return fig
