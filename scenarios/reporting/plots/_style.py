"""Shared colours and helpers of the figures."""

from __future__ import annotations

import matplotlib
import matplotlib.pyplot as plt

from scenarios.schema.config import Scenario, parse_scenario

CONTROLLER_COLORS = {
    "nominal": "#d62728",
    "nominal-smooth": "#ff7f0e",
    "sample-average": "#9467bd",
    "drmpc": "#1f77b4",
    "oracle": "#2ca02c",
    "nonlinear": "#8c564b",
    "open-loop": "#7f7f7f",
}


def use_file_backend() -> None:
    """Draw into files only, with matplotlib's Agg backend (the commands open no window)."""
    matplotlib.use("Agg")


ZONE_COLORS = ["#a6cee3", "#fdbf6f", "#b2df8a", "#cab2d6", "#fb9a99", "#ffff99"]

FAST_RC = {"axes.titley": 1.0}
"""rcParams under which the standard figures are drawn when written to files.

A fixed title height spares matplotlib the search for the title's position above every
axes at each draw (about 7 % of a figure's CPU); the figures here have nothing above their
axes, so the pictures are the same pixel for pixel (checked on every figure of a campaign
at 55 and 110 dpi)."""


def controller_color(name: str) -> str:
    """Colour of a controller's curves (grey for unknown names)."""
    return CONTROLLER_COLORS.get(name, "#333333")


def scenario_of(result) -> Scenario | None:
    """Return the scenario stored in a result's metadata, or None."""
    data = result.info.get("scenario") if isinstance(result.info, dict) else None
    return parse_scenario(data, origin=f"result of {result.scenario}") if data else None


def new_axes(ax=None, figsize=(8, 4)):
    """Return ``(fig, ax)``: the given axes' figure, or a new figure."""
    if ax is not None:
        return ax.figure, ax
    fig, ax = plt.subplots(figsize=figsize, layout="constrained")
    return fig, ax


def zone_change_times(result) -> list[tuple[float, str]]:
    """Return the times (s) at which the robot enters a new zone and the zone's name."""
    zone = result.zone
    changes = []
    for k in range(1, len(zone)):
        if zone[k] != zone[k - 1]:
            name = result.zone_names[zone[k]] if zone[k] >= 0 else "road"
            changes.append((float(result.t[k]), name))
    return changes
