"""The map: road edges, shaded zones, obstacles, start, goal, the planned and driven paths."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.patches import Circle, Polygon

from scenarios.analysis.evaluation import min_clearance_t, moving_mask
from scenarios.reporting.plots._style import ZONE_COLORS, controller_color, new_axes, scenario_of
from scenarios.reporting.plots.tracks import draw_tracks, moving_extent

__all__ = ["planned_paths", "plot_map"]


def planned_paths(result) -> list[tuple[int, str, np.ndarray]]:
    """Return the paths the reference planner made during a run (``info["planner"]``).

    Parameters
    ----------
    result : ClosedLoopResult

    Returns
    -------
    list of (int, str, numpy.ndarray)
        ``(j, reason, path)`` for every plan that found a path, in order: the MPC instant,
        ``"initial"`` or the replanning reasons, and the waypoints ``(W, 2)`` in metres.
        Empty for a run without planner (a drawn path, the straight line, open loop).
    """
    info = result.info if isinstance(result.info, dict) else {}
    plans = (info.get("planner") or {}).get("plans", [])
    return [(int(p["j"]), str(p["reason"]), np.asarray(p["path"], dtype=float))
            for p in plans if p.get("status") == "ok" and len(p.get("path", [])) >= 2]


def plot_map(results: Sequence, ax=None, title: str | None = None, legend_inside: bool = False):
    """Draw the scenario of ``results[0]`` and the path of every result.

    Parameters
    ----------
    results : sequence of ClosedLoopResult
        Runs on the same scenario (e.g. one per controller, same seed).
    ax : matplotlib.axes.Axes, optional
    title : str, optional
    legend_inside : bool
        Put the legend inside the axes (for figures with several panels).

    Returns
    -------
    matplotlib.figure.Figure
    """
    results = list(results)
    first = results[0]
    sc = scenario_of(first)
    plans = [planned_paths(r) for r in results]
    pts = [r.x[:, :2] for r in results] + [p for run in plans for _, _, p in run]
    extra = [first.goal[None, :]]
    if sc is not None:
        extra += [z.vertices() for z in sc.zones]
    extra += [first.obstacles[:, :2] + s * first.obstacles[:, 2:3] for s in (-1, 1)]
    extra.append(moving_extent(first))
    allp = np.concatenate(pts + extra)
    lo, hi = allp.min(axis=0) - 0.5, allp.max(axis=0) + 0.5
    if len(first.edges):
        # keep the plot within the road (edges bound y on the library's straight roads)
        for _nx, ny, off in first.edges:
            if abs(ny) > 0.9:
                bound = off / ny
                lo[1], hi[1] = (min(lo[1], bound - 0.3), hi[1]) if ny < 0 else \
                    (lo[1], max(hi[1], bound + 0.3))
    span = hi - lo
    width = min(14.0, 4.5 + span[0])
    height = min(8.0, 1.3 + (width - 3.8) * span[1] / span[0])
    fig, ax = new_axes(ax, figsize=(width, height))
    if sc is not None:
        for i, z in enumerate(sc.zones):
            ax.add_patch(Polygon(z.vertices(), closed=True, alpha=0.45, lw=0,
                                 color=ZONE_COLORS[i % len(ZONE_COLORS)],
                                 label=f"{z.name} e=({z.e[0]:g}, {z.e[1]:g})"))
    for nx, ny, off in first.edges:
        _draw_edge(ax, nx, ny, off, lo, hi)
    clearance = None if sc is None or not plans[0] else sc.planner.clearance
    info = first.info if isinstance(first.info, dict) else {}
    for plan in (info.get("planner") or {}).get("plans", []):
        if plan.get("status") == "ok" and plan.get("clearance") is not None:
            clearance = plan["clearance"]    # the first path's: less where no path kept it
            break
    draw_tracks(ax, results)
    static = ~moving_mask(first)
    for k, (cx, cy, rad) in enumerate(first.obstacles[static]):
        ax.add_patch(Circle((cx, cy), rad, color="0.25", zorder=3,
                            label="obstacle" if k == 0 else None))
        ax.add_patch(Circle((cx, cy), rad + first.body_radius, fill=False, ls=":", color="0.25",
                            zorder=3, label="obstacle + body radius" if k == 0 else None))
        if clearance:
            ax.add_patch(Circle((cx, cy), rad + first.body_radius + clearance, fill=False,
                                ls=(0, (1, 3)), lw=0.8, color="0.45", zorder=3,
                                label=f"kept by the planner ({clearance:g} m)" if k == 0
                                else None))
    if sc is not None and sc.goal.path is not None:
        path = np.asarray(sc.goal.path)
        ax.plot(path[:, 0], path[:, 1], ls="--", color="0.45", lw=1.0, zorder=3,
                label="reference path")
    if plans[0]:
        path = plans[0][0][2]
        ax.plot(path[:, 0], path[:, 1], ls="--", color="0.3", lw=1.1, zorder=3,
                label="planned path")
    for r, run in zip(results, plans, strict=True):
        for i, (_, _, path) in enumerate(run[1:]):
            ax.plot(path[:, 0], path[:, 1], ls=":", lw=1.0, zorder=3,
                    color=controller_color(r.controller),
                    label=f"{r.controller}: replanned ({len(run) - 1})" if i == 0 else None)
    for r in results:
        col = controller_color(r.controller)
        clearance = min_clearance_t(r)
        if clearance.min() < 0:
            tag = "collision"
        elif np.isfinite(clearance.min()):
            tag = f"min clearance {100 * clearance.min():.1f} cm"
        else:
            tag = "no obstacle or edge"
        ax.plot(r.x[:, 0], r.x[:, 1], color=col, lw=1.6, zorder=4,
                label=f"{r.controller} ({tag})")
        bad = clearance < 0
        if bad.any():
            ax.plot(r.x[bad, 0], r.x[bad, 1], "x", color=col, ms=5, zorder=5)
    x0 = first.x[0]
    ax.plot(*x0[:2], "k^", ms=9, zorder=6, label="start")
    if sc is not None and sc.goal.finish_x is not None:
        ax.axvline(sc.goal.finish_x, color="k", lw=1.2, ls="-.", zorder=6, label="finish line")
    else:
        ax.add_patch(Circle(first.goal, first.goal_tolerance, fill=False, color="k", lw=1.2,
                            zorder=6))
        ax.plot(*first.goal, "k*", ms=12, zorder=6, label="goal")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("p_x (m)")
    ax.set_ylabel("p_y (m)")
    ax.set_title(title or f"{first.scenario}: paths (seed {first.seed})")
    if legend_inside:
        ax.legend(loc="lower right", fontsize=7, ncol=2, framealpha=0.85)
    else:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    return fig


def _draw_edge(ax, nx, ny, off, lo, hi):
    """Draw the line ``n . p = offset`` and hatch the forbidden side."""
    if abs(ny) >= abs(nx):
        xs = np.array([lo[0] - 1, hi[0] + 1])
        ys = (off - nx * xs) / ny
    else:
        ys = np.array([lo[1] - 1, hi[1] + 1])
        xs = (off - ny * ys) / nx
    ax.plot(xs, ys, color="k", lw=2.0, zorder=2)
    far = 5.0
    ax.fill(np.r_[xs, xs[::-1] + far * nx], np.r_[ys, ys[::-1] + far * ny], color="0.6",
            alpha=0.5, hatch="//", zorder=1, lw=0)
