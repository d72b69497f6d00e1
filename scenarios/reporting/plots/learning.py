"""Learning over time: alpha against alpha*, and eps_hat, with zone changes marked."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from scenarios.reporting.plots._style import zone_change_times

__all__ = ["plot_learning"]


def plot_learning(result):
    """Plot ``alpha_i`` (solid) against ``alpha*_i`` (dashed) and the radius over time.

    Parameters
    ----------
    result : ClosedLoopResult

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, (ax_a, ax_e) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, layout="constrained")
    t = result.t_mpc
    for i in range(result.alpha.shape[1]):
        line, = ax_a.plot(t, result.alpha[:, i], lw=1.4, label=f"alpha_{i + 1}")
        ax_a.plot(t, result.alpha_star[:, i], ls="--", color=line.get_color(), lw=1.0,
                  label=f"alpha*_{i + 1}")
    ax_a.set_ylabel("weight")
    ax_a.legend(ncol=3, fontsize=8, loc="best")
    ax_a.set_title(f"{result.scenario} / {result.controller} (seed {result.seed}): learning")
    finite = np.isfinite(result.eps_hat) & (result.eps_hat > 0)
    if finite.any():
        ax_e.semilogy(t[finite], 1e3 * result.eps_hat[finite], label="eps_hat (one step)")
        eps = result.eps
        ok = np.isfinite(eps) & (eps > 0)
        if ok.any():
            ax_e.semilogy(t[ok], 1e3 * eps[ok], ls="--", label="eps (Lemma)")
        ax_e.set_ylabel("radius (mm)")
        ax_e.legend(fontsize=8)
    else:
        ax_e.text(0.5, 0.5, "this controller uses no ambiguity set", ha="center",
                  va="center", transform=ax_e.transAxes)
        ax_e.set_yticks([])
    for axis in (ax_a, ax_e):
        for tc, _name in zone_change_times(result):
            axis.axvline(tc, color="0.4", ls=":", lw=1)
    for tc, name in zone_change_times(result):
        ax_a.annotate(name, (tc, 1.0), xycoords=("data", "axes fraction"), fontsize=7,
                      rotation=90, va="top", ha="right", color="0.3")
    ax_e.set_xlabel("t (s)")
    return fig
