"""Moving obstacles on the map: their tracks and where they were when the robots came closest."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.patches import Circle, Ellipse

from scenarios.analysis.evaluation import body_clearance, moving_mask
from scenarios.reporting.plots._style import controller_color

__all__ = ["draw_forecast", "draw_tracks", "moving_extent", "moving_frames"]


def moving_extent(result) -> np.ndarray:
    """Points the map must show for the moving obstacles (m), shape ``(P, 2)``."""
    mask = moving_mask(result)
    if result.obstacle_track is None or not mask.any():
        return np.zeros((0, 2))
    track = result.obstacle_track[:, mask].reshape(-1, 2)
    radius = result.obstacles[mask, 2].max()
    return np.concatenate([track.min(axis=0, keepdims=True) - radius,
                           track.max(axis=0, keepdims=True) + radius])


def draw_tracks(ax, results: Sequence) -> None:
    """Draw each moving obstacle's track (the first result's) and its disk at closest approach.

    The track is a thin line with a dot every second; for every result, the obstacle's disk
    (and the body radius around it, dotted) at the plant step the robot came closest, in the
    result's colour.
    """
    first = results[0]
    mask = moving_mask(first)
    if first.obstacle_track is None or not mask.any():
        return
    index = np.flatnonzero(mask)
    every = max(1, int(round(1.0 / first.h)))
    for n, k in enumerate(index):
        track = first.obstacle_track[:, k]
        ax.plot(track[:, 0], track[:, 1], color="0.35", lw=1.0, ls="-", zorder=3,
                label="moving obstacle track (dots: 1 s)" if n == 0 else None)
        ax.plot(track[::every, 0], track[::every, 1], ".", color="0.35", ms=4, zorder=3)
        radius = first.obstacles[k, 2]
        ax.add_patch(Circle(track[0], radius, fill=False, ls="--", color="0.35", zorder=3,
                            label="moving obstacle at t = 0" if n == 0 else None))
        for r in results:
            if r.obstacle_track is None:
                continue
            c = body_clearance(r)[:, k]
            step = int(np.argmin(c))
            centre = r.obstacle_track[step, k]
            col = controller_color(r.controller)
            ax.add_patch(Circle(centre, radius, color=col, alpha=0.35, zorder=3))
            ax.add_patch(Circle(centre, radius + r.body_radius, fill=False, ls=":",
                                color=col, zorder=3))
            ax.plot(*r.x[step, :2], "o", color=col, ms=3, zorder=5)


def draw_forecast(ax, result, j: int, level: float = 0.9, every: int = 4) -> None:
    """Draw the predicted sets of the moving obstacles over the horizon at instant ``j``.

    The ellipses ``{c: (c - mean)^T C^{-1} (c - mean) <= chi2_2(level)}`` of every
    ``every``-th stage of the forecast the controller was given (``extra["moving_centers"]``,
    ``["moving_covariances"]``), the spread growing with the stage.
    """
    centers = result.extra.get("moving_centers")
    covs = result.extra.get("moving_covariances")
    if centers is None or covs is None:
        return
    chi2 = -2.0 * np.log(1.0 - level)
    N, K = centers.shape[1:3]
    for k in range(K):
        for s in range(0, N, every):
            vals, vecs = np.linalg.eigh(covs[j, s, k])
            angle = np.degrees(np.arctan2(vecs[1, 1], vecs[0, 1]))
            w, h = 2.0 * np.sqrt(chi2 * np.maximum(vals[::-1], 0.0))
            ax.add_patch(Ellipse(centers[j, s, k], w, h, angle=angle, fill=False,
                                 color="tab:red", lw=0.8, alpha=0.4 + 0.6 * (1 - s / N),
                                 zorder=4, label=f"predicted sets ({level:g})"
                                 if k == 0 and s == 0 else None))


def _ellipse_shape(cov: np.ndarray, chi2: float) -> tuple[float, float, float]:
    vals, vecs = np.linalg.eigh(cov)
    angle = float(np.degrees(np.arctan2(vecs[1, 1], vecs[0, 1])))
    w, h = 2.0 * np.sqrt(chi2 * np.maximum(vals[::-1], 0.0))
    return float(w), float(h), angle


def moving_frames(ax, result, level: float = 0.9, every: int = 4):
    """Add the moving obstacles to an animation: their disks and their predicted sets.

    Returns
    -------
    callable or None
        ``update(j)`` moves the disks to instant ``j`` and draws the predicted sets the
        controller was given there (every ``every``-th stage, level ``level``); None when no
        obstacle of the run moves.
    """
    mask = moving_mask(result)
    centers = result.extra.get("moving_centers")
    covs = result.extra.get("moving_covariances")
    if result.obstacle_track is None or not mask.any() or centers is None or covs is None:
        return None
    index = np.flatnonzero(mask)
    chi2 = -2.0 * np.log(1.0 - level)
    m = result.steps_per_period
    disks = [ax.add_patch(Circle(result.obstacle_track[0, k], result.obstacles[k, 2],
                                 color="0.2", zorder=7)) for k in index]
    stages = range(0, centers.shape[1], every)
    sets = [[ax.add_patch(Ellipse((0.0, 0.0), 0.0, 0.0, fill=False, color="tab:red", lw=0.8,
                                  zorder=7)) for _ in stages] for _ in index]

    def update(j: int) -> None:
        for n, k in enumerate(index):
            disks[n].center = result.obstacle_track[min(j * m, len(result.obstacle_track) - 1),
                                                    k]
            for e, s in zip(sets[n], stages, strict=True):
                if not np.all(np.isfinite(centers[j, s, n])):
                    e.set_visible(False)
                    continue
                w, h, angle = _ellipse_shape(covs[j, s, n], chi2)
                e.set_visible(True)
                e.set_center(centers[j, s, n])
                e.set_width(w)
                e.set_height(h)
                e.set_angle(angle)

    return update
