"""The drill-down figure of the moving obstacles' predicted sets (reporting.plots.forecast)."""

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.patches import Ellipse  # noqa: E402

from scenarios.analysis.evaluation import body_clearance  # noqa: E402
from scenarios.loop.closed_loop import run_scenario  # noqa: E402
from scenarios.reporting.plots.forecast import (  # noqa: E402
    BEFORE_CLOSEST,
    forecast_instants,
    plot_predicted_sets,
)
from scenarios.schema.config import load_scenario  # noqa: E402


@pytest.fixture(scope="module")
def crossing():
    return run_scenario("crossing_slippery", "drmpc", 3)


def test_the_instants_are_before_the_closest_approach(crossing):
    step = int(np.argmin(body_clearance(crossing)[:, 0]))      # the pedestrian's column
    closest = step // crossing.steps_per_period
    assert forecast_instants(crossing) == [closest - b for b in BEFORE_CLOSEST]
    assert forecast_instants(crossing, before=(0, 0, 10 ** 6)) == [closest]


def test_one_panel_per_instant_with_the_sets_of_every_drawn_stage(crossing):
    fig = plot_predicted_sets(crossing, every=4)
    N = crossing.extra["moving_centers"].shape[1]
    assert len(fig.axes) == len(BEFORE_CLOSEST)
    for ax in fig.axes:
        ellipses = [p for p in ax.patches if type(p) is Ellipse]     # not the disks
        assert len(ellipses) == len(range(0, N, 4))              # one obstacle
        widths = [e.width for e in ellipses]
        assert widths[-1] > widths[0]                             # the spread grows
        assert "next centre in the one-period set" in ax.get_title()


def test_a_run_without_moving_obstacles_has_no_such_figure():
    sc = load_scenario("three_zones")
    short = sc.model_copy(update={"timing": sc.timing.model_copy(update={"duration": 0.3})})
    assert plot_predicted_sets(run_scenario(short, "nominal", 0)) is None
