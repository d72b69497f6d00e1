"""The figures of the paper's Simulations section, from one open-loop run.

Each ``plot_paper_*`` function takes a :class:`scenarios.paper.PaperRun` and returns a
:class:`matplotlib.figure.Figure` built without pyplot (no global backend is selected);
:func:`save_paper_figures` writes them as the PNG files of ``drmpc reproduce-paper``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from scenarios.sim.zones import ZoneMap, paper_zone_map

__all__ = ["plot_paper_alpha", "plot_paper_alpha_error", "plot_paper_confidence",
           "plot_paper_path", "plot_paper_radius", "save_paper_figures"]

ZONE_SHADES = {"slippery": "#9ecae1", "sandy": "#fdd0a2", "smooth": "#c7e9c0"}
"""Colour of each zone of the paper's road."""


def _shade_zones(ax, run) -> None:
    """Shade the time axis by the zone the robot was in."""
    t = run.time
    for name in dict.fromkeys(run.zone.tolist()):
        idx = np.flatnonzero(run.zone == name)
        ax.axvspan(t[idx[0]], t[idx[-1]], color=ZONE_SHADES.get(name, "#eeeeee"), alpha=0.5,
                   lw=0, label=name)


def _zoned_axes(run, figsize=(7, 3.5)):
    """Return ``(fig, ax)``: one time axis shaded by zone."""
    fig = Figure(figsize=figsize)
    ax = fig.subplots()
    _shade_zones(ax, run)
    return fig, ax


def plot_paper_path(run, zones: ZoneMap | None = None) -> Figure:
    """Draw the zones, the plan's noise-free path and the actual one (Fig. "vec_plan")."""
    zones = zones or paper_zone_map()
    fig = Figure(figsize=(8, 3.2))
    ax = fig.subplots()
    xmax = float(run.X[:, 0].max()) + 1.0
    for z in zones.zones:
        poly = z.polygon.copy()
        poly[:, 0] = np.clip(poly[:, 0], -1.5, xmax)
        ax.add_patch(Polygon(poly, closed=True, color=ZONE_SHADES.get(z.name, "#eee"),
                             alpha=0.6, label=f"{z.name} e={z.e}"))
    ax.plot(run.X_plan[:, 0], run.X_plan[:, 1], "k--", lw=1, label="plan (smooth road)")
    ax.plot(run.X[:, 0], run.X[:, 1], "r-", lw=1, label=f"actual (seed {run.seed})")
    ax.set_xlim(-1.5, xmax)
    ax.set_ylim(-0.6, 0.6)
    ax.set_xlabel("p_x [m]")
    ax.set_ylabel("p_y [m]")
    ax.set_title("Path plan and actual trajectory in the road zones")
    ax.legend(fontsize=7, loc="upper left", ncol=3)
    return fig


def plot_paper_alpha(run) -> Figure:
    """Plot ``alpha_1`` and ``alpha_2`` against ``alpha*`` over time (Fig. "vec_alpha")."""
    fig = Figure(figsize=(10, 3.5))
    for j, ax in enumerate(fig.subplots(1, 2)):
        _shade_zones(ax, run)
        ax.plot(run.time, run.alpha[:, j], lw=0.8, label=f"alpha_{j + 1}")
        ax.plot(run.time, run.alpha_star[:, j], "k--", lw=1, label=f"alpha*_{j + 1}")
        ax.set_xlabel("time [s]")
        ax.set_title(f"alpha_{j + 1} ({run.mode} mode)")
        lo, hi = np.percentile(run.alpha[:, j], [1, 99])
        lo, hi = min(lo, run.alpha_star[:, j].min()), max(hi, run.alpha_star[:, j].max())
        pad = 0.2 * (hi - lo) + 0.05
        ax.set_ylim(lo - pad, hi + pad)
        ax.legend(fontsize=7)
    return fig


def plot_paper_alpha_error(run) -> Figure:
    """Plot ``||alpha - alpha*||_inf`` against its bound gamma (Fig. "vec_epsilon")."""
    fig, ax = _zoned_axes(run)
    ax.semilogy(run.time, run.alpha_error, lw=0.8, label="||alpha - alpha*||_inf")
    ax.semilogy(run.time, np.where(np.isfinite(run.gamma), run.gamma, np.nan), "k-", lw=1,
                label="gamma")
    ax.set_xlabel("time [s]")
    ax.set_title(f"Quality of alpha ({run.mode} mode)")
    ax.legend(fontsize=7)
    return fig


def plot_paper_radius(run) -> Figure:
    """Plot the radius ``eps_hat = eps + gamma H`` and its parts (Fig. "vec_epsilon")."""
    fig, ax = _zoned_axes(run)
    ax.semilogy(run.time, np.where(np.isfinite(run.eps_hat), run.eps_hat, np.nan), lw=1,
                label="eps_hat = eps + gamma H")
    ax.semilogy(run.time, run.eps + run.alpha_error * run.H, "r-", lw=0.6, alpha=0.7,
                label="a-priori eps_hat = eps + ||alpha - alpha*||_inf H")
    ax.semilogy(run.time, run.eps, "k--", lw=1, label="eps (Lemma perfectenv)")
    gh = run.gamma * run.H
    ax.semilogy(run.time, np.where((gh > 0) & np.isfinite(gh), gh, np.nan), "g:", lw=1,
                label="gamma H")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("[state units]")
    ax.set_title(f"Radius of the ambiguity set ({run.mode} mode)")
    ax.legend(fontsize=7, loc="upper right")
    return fig


def plot_paper_confidence(run, sweep: dict[int, np.ndarray] | None = None) -> Figure:
    """Plot the confidence of eq. "modgua" over time, for this run and a sweep of ``T0``.

    Parameters
    ----------
    run : scenarios.paper.PaperRun
    sweep : dict, optional
        ``{T0: array (S, 2)}`` of (time s, confidence), from
        :func:`scenarios.paper.confidence_sweep`.
    """
    fig = Figure(figsize=(10, 3.5))
    axes = fig.subplots(1, 2)
    for ax, tmax in zip(axes, (None, 0.5), strict=True):
        if tmax is None:
            _shade_zones(ax, run)
        ax.plot(run.time, run.confidence, "k-", lw=2.0, alpha=0.4,
                label=f"this run (T0={run.T0})")
        for T0, arr in (sweep or {}).items():
            ax.plot(arr[:, 0], arr[:, 1], lw=0.8, label=f"T0={T0}")
        ax.set_ylim(-0.02, 1.0)
        if tmax is not None:
            ax.set_xlim(0.0, tmax)
        ax.set_xlabel("time [s]")
        ax.legend(fontsize=7, loc="lower right")
    axes[0].set_title(f"Confidence, eq. modgua ({run.mode} mode)" if run.mode == "paper"
                      else "Confidence 1 - beta - delta (default mode)")
    axes[1].set_title("first 0.5 s")
    return fig


def save_paper_figures(run, sweep: dict[int, np.ndarray] | None, out: str | Path,
                       zones: ZoneMap | None = None) -> list[Path]:
    """Write the paper's figures for one run as PNG files in ``out``.

    Files: ``path_zones.png`` (written for the default mode, or if absent),
    ``alpha_<mode>.png``, ``alpha_error_<mode>.png``, ``eps_hat_<mode>.png`` and
    ``confidence_<mode>.png``.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    out = Path(out)
    m = run.mode
    figures = []
    if run.mode == "default" or not (out / "path_zones.png").exists():
        figures.append(("path_zones.png", plot_paper_path(run, zones)))
    figures += [(f"alpha_{m}.png", plot_paper_alpha(run)),
                (f"alpha_error_{m}.png", plot_paper_alpha_error(run)),
                (f"eps_hat_{m}.png", plot_paper_radius(run)),
                (f"confidence_{m}.png", plot_paper_confidence(run, sweep))]
    written = []
    for name, fig in figures:
        fig.tight_layout()
        fig.savefig(out / name, dpi=120)
        written.append(out / name)
    return written
