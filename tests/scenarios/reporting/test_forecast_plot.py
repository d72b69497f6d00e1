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


def test_the_report_drill_down_of_a_moving_run_shows_its_predicted_sets(tmp_path):
    bs4 = pytest.importorskip("bs4")
    import re

    from typer.testing import CliRunner

    from scenarios.cli import app
    from scenarios.reporting.html_report import run_id
    from scenarios.schema.library import library_path

    text = library_path("crossing_slippery").read_text()
    text = re.sub(r"(?m)^duration = .*$", "duration = 5.0", text)   # the meeting is at 3.8 s
    text = re.sub(r'(?m)^name = ".*"$', 'name = "tiny_crossing"', text)
    scenario = tmp_path / "tiny_crossing.toml"
    scenario.write_text(text)
    out = tmp_path / "cmp"
    result = CliRunner().invoke(app, ["compare", str(scenario), "--controllers", "drmpc",
                                      "--seeds", "1", "--scheduler", "synchronous",
                                      "--out", str(out)])
    assert result.exit_code == 0, result.output
    soup = bs4.BeautifulSoup((out / "report.html").read_text(encoding="utf-8"), "html.parser")
    detail = soup.find(id=run_id("tiny_crossing", "drmpc", 0))
    assert detail is not None
    titles = [img["alt"] for img in detail.find_all("img")]
    assert titles == ["map", "clearance", "learning", "solve times", "predicted sets"]
