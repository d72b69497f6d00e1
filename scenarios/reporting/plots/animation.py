"""An animated GIF of a run: the robot, its plan and its trail on the map.

Moving obstacles move with the frames, and the sets the controller was given for them over
the horizon are drawn at each frame (:func:`scenarios.reporting.plots.tracks.moving_frames`).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.patches import Circle

from scenarios.reporting.plots._style import controller_color
from scenarios.reporting.plots.map import plot_map
from scenarios.reporting.plots.tracks import moving_frames

__all__ = ["save_gif"]


def save_gif(result, path: str | Path, max_frames: int = 80, fps: int = 10) -> Path:
    """Write an animated GIF of the run.

    Parameters
    ----------
    result : ClosedLoopResult
    path : str or pathlib.Path
        Output file (``.gif``).
    max_frames : int
        Frames are taken at evenly spaced MPC instants, at most this many.
    fps : int
        Frames per second of the GIF.

    Returns
    -------
    pathlib.Path
    """
    path = Path(path)
    fig = plot_map([result])
    ax = fig.axes[0]
    for line in ax.lines:  # the whole path stays as a faint preview under the trail
        if line.get_label().startswith(result.controller):
            line.set_alpha(0.2)
    col = controller_color(result.controller)
    body = Circle(result.x[0, :2], result.body_radius, color=col, alpha=0.8, zorder=8)
    ax.add_patch(body)
    trail, = ax.plot([], [], color=col, lw=2.0, zorder=8)
    plan, = ax.plot([], [], color="k", lw=1.0, ls="--", zorder=8)
    label = ax.text(0.01, 0.02, "", transform=ax.transAxes, fontsize=9)
    moving = moving_frames(ax, result)
    m = result.steps_per_period
    frames = np.unique(np.linspace(0, result.n_solves - 1, min(max_frames, result.n_solves))
                       .round().astype(int))

    def draw(j):
        k = j * m
        body.center = result.x[k, :2]
        trail.set_data(result.x[: k + 1, 0], result.x[: k + 1, 1])
        p = result.plan_x[j]
        plan.set_data(p[:, 0], p[:, 1])
        label.set_text(f"t = {result.t[k]:.2f} s   {result.status[j]}")
        if moving is not None:
            moving(j)
        return body, trail, plan, label

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    anim.save(path, writer=PillowWriter(fps=fps), dpi=80)
    plt.close(fig)
    return path
