"""The moving obstacles' predicted sets at a few instants of one run (the report's drill-down)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle

from scenarios.analysis.evaluation import body_clearance, moving_mask
from scenarios.reporting.plots._style import controller_color
from scenarios.reporting.plots.tracks import draw_forecast
from scenarios.sim.traffic import PREDICTION_LEVEL

__all__ = ["BEFORE_CLOSEST", "forecast_instants", "plot_predicted_sets"]

BEFORE_CLOSEST = (20, 10, 0)
"""Instants drawn, in MPC periods before the one nearest the closest approach to a moving
obstacle (1 s, 0.5 s and at it, at the paper's 50 ms period)."""


def forecast_instants(result, before: tuple[int, ...] = BEFORE_CLOSEST) -> list[int]:
    """Return the MPC instants to draw: ``before`` periods before the closest approach.

    The closest approach is the plant step where the body came nearest any moving obstacle
    (:func:`scenarios.analysis.evaluation.body_clearance`); instants before the first are dropped,
    duplicates removed. Empty for a run without moving obstacles or forecasts.
    """
    mask = moving_mask(result)
    centers = result.extra.get("moving_centers")
    if result.obstacle_track is None or not mask.any() or centers is None:
        return []
    clearance = body_clearance(result)[:, :mask.size][:, mask].min(axis=1)   # (M + E) cols
    step = int(np.argmin(clearance))
    J = min(int(centers.shape[0]), int(result.n_solves))
    closest = min(step // int(result.steps_per_period), J - 1)
    return sorted({closest - b for b in before if closest - b >= 0})


def plot_predicted_sets(result, level: float | None = None, every: int = 4,
                        before: tuple[int, ...] = BEFORE_CLOSEST):
    """Draw the predicted sets the controller was given, at instants before the closest approach.

    One panel per instant of :func:`forecast_instants`: the driven path, the robot's body at
    that instant and its plan over the horizon, every static obstacle, each moving
    obstacle's disk then and its true track over the next horizon (dotted), and the
    ellipses of its predicted sets at the claimed level, every ``every``-th stage
    (:func:`scenarios.reporting.plots.tracks.draw_forecast`, the spread growing with the stage). The
    title says whether the true centre one period later lay in the one-period set.

    Parameters
    ----------
    result : ClosedLoopResult
        A run with moving obstacles (``extra["moving_centers"]``, ``["moving_covariances"]``).
    level : float, optional
        Level of the drawn sets; default :data:`scenarios.sim.traffic.PREDICTION_LEVEL`.
    every : int
        Stride of the stages drawn.
    before : tuple of int
        Periods before the closest approach (:data:`BEFORE_CLOSEST`).

    Returns
    -------
    matplotlib.figure.Figure or None
        None when the run has no moving obstacle or no forecast.
    """
    level = PREDICTION_LEVEL if level is None else float(level)
    instants = forecast_instants(result, before)
    covs = result.extra.get("moving_covariances")
    if not instants or covs is None:
        return None
    centers = result.extra["moving_centers"]
    mask = moving_mask(result)
    moving = np.flatnonzero(mask)
    m = int(result.steps_per_period)
    N = int(centers.shape[1])
    track = result.obstacle_track
    chi2 = -2.0 * np.log(1.0 - level)
    col = controller_color(result.controller)
    fig, axes = plt.subplots(1, len(instants), figsize=(3.6 * len(instants), 3.6),
                             squeeze=False)
    for ax, j in zip(axes[0], instants, strict=True):
        step = min(j * m, len(result.x) - 1)
        robot = result.x[step, :2]
        ax.plot(result.x[:, 0], result.x[:, 1], color=col, lw=1.0, alpha=0.5)
        plan = np.asarray(result.plan_x[j])[:, :2] if j < len(result.plan_x) else None
        if plan is not None and np.all(np.isfinite(plan)):
            ax.plot(plan[:, 0], plan[:, 1], ".-", color=col, ms=2, lw=0.8, label="plan")
        ax.add_patch(Circle(robot, result.body_radius, color=col, alpha=0.6, zorder=5,
                            label=f"{result.controller} (body)"))
        for o, moves in zip(result.obstacles, mask, strict=True):
            if not moves:
                ax.add_patch(Circle(o[:2], o[2], color="0.6", zorder=2))
        inside = []
        for n, k in enumerate(moving):
            ahead = track[step: min(step + N * m + 1, len(track)), k]
            ax.plot(ahead[:, 0], ahead[:, 1], ":", color="0.2", lw=1.0, zorder=6,
                    label="true track, next horizon" if n == 0 else None)
            ax.add_patch(Circle(track[step, k], result.obstacles[k, 2], color="0.2",
                                alpha=0.5, zorder=6))
            nxt = min(step + m, len(track) - 1)
            d = track[nxt, k] - centers[j, 0, n]
            with np.errstate(all="ignore"):
                quad = float(d @ np.linalg.solve(covs[j, 0, n], d))
            inside.append(bool(np.isfinite(quad) and quad <= chi2))
        draw_forecast(ax, result, j, level=level, every=every)
        centre = np.vstack([robot[None, :], track[step, moving]]).mean(axis=0)
        span = max(2.0, float(np.max(np.abs(track[step, moving] - robot))) + 1.0)
        ax.set_xlim(centre[0] - span, centre[0] + span)
        ax.set_ylim(centre[1] - span, centre[1] + span)
        ax.set_aspect("equal")
        ax.set_xlabel("p_x (m)")
        ax.set_title(f"t = {j * m * result.h:.2f} s; next centre in the one-period set: "
                     + ", ".join("yes" if v else "no" for v in inside), fontsize=7)
    axes[0][0].set_ylabel("p_y (m)")
    axes[0][0].legend(fontsize=6, loc="lower left")
    fig.suptitle(f"predicted sets of the moving obstacles (level {level:g}, every "
                 f"{every}-th stage), before the closest approach", fontsize=8)
    fig.tight_layout()
    return fig

