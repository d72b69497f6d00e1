import matplotlib

matplotlib.use("Agg")

import dataclasses  # noqa: E402

import pytest  # noqa: E402

from scenarios.analysis.evaluation import run_metrics  # noqa: E402
from scenarios.reporting.plots import (  # noqa: E402
    plot_ambiguity,
    plot_clearance,
    plot_learning,
    plot_map,
    plot_solve_times,
    save_gif,
    save_run_figures,
)
from scenarios.reporting.tables import aggregate  # noqa: E402


@pytest.fixture
def two_results(result_factory):
    return [result_factory(controller="nominal", obstacles=[[0.5, 0.2, 0.05]]),
            result_factory(controller="drmpc", y_offset=-0.3)]


def test_map_draws_one_path_per_result_and_marks_collisions(two_results):
    fig = plot_map(two_results)
    ax = fig.axes[0]
    labels = [line.get_label() for line in ax.lines]
    assert any(lbl.startswith("nominal (collision)") for lbl in labels)
    assert any(lbl.startswith("drmpc (min clearance") for lbl in labels)


def test_each_figure_family_renders(two_results):
    r = two_results[0]
    for fig in (plot_ambiguity(r), plot_learning(r), plot_clearance(two_results),
                plot_solve_times(two_results)):
        assert fig.axes
        fig.canvas.draw()


def test_ambiguity_figure_explains_when_there_is_no_set(two_results):
    r = dataclasses.replace(two_results[0], snapshot_index=two_results[0].snapshot_index[:0])
    fig = plot_ambiguity(r)
    assert "uses no ambiguity set" in fig.axes[0].texts[0].get_text()


def test_run_figures_and_gif_are_written(tmp_path, two_results):
    files = save_run_figures(two_results[1], tmp_path, gif=False)
    assert {f.name for f in files} >= {"map.png", "learning.png", "clearance.png"}
    gif = save_gif(two_results[1], tmp_path / "run.gif", max_frames=5)
    assert gif.read_bytes()[:3] == b"GIF"


def test_campaign_rates_figure_from_aggregate(two_results):
    from scenarios.reporting.plots.campaign import plot_campaign_rates

    rows = [run_metrics(r) for r in two_results]
    table = aggregate(rows)
    assert list(table["controller"]) == ["nominal", "drmpc"]
    assert table.loc[0, "collision_rate"] == 1.0 and table.loc[1, "collision_rate"] == 0.0
    fig = plot_campaign_rates(table, beta=0.05)
    assert len(fig.axes) == 4
