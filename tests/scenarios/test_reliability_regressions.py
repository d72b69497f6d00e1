"""Regression tests of the smaller failures of issue 21 (the corpus holds the hostile ones)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from scenarios.errors import ScenarioError
from scenarios.schema.config import load_scenario

DRAWN = """\
name = "drawn"
[start]
pose = [0.0, 0.0, 0.0]
[goal]
position = [4.0, 0.0]
path = [[0.0, 0.0], [4.0, 0.0]]
[noise]
kind = "gaussian"
sigma = 0.01
[timing]
duration = 4.0
mpc_period = 2.0
"""


def test_a_drawn_path_with_a_long_period_is_not_refused_for_the_unused_planner(tmp_path):
    path = tmp_path / "drawn.toml"
    path.write_text(DRAWN)
    sc = load_scenario(path)
    assert sc.timing.mpc_period == 2.0 and sc.planner.stall_window == 1.0


def test_a_planned_scenario_still_needs_a_window_of_one_period(tmp_path):
    path = tmp_path / "planned.toml"
    path.write_text(DRAWN.replace("path = [[0.0, 0.0], [4.0, 0.0]]\n", ""))
    with pytest.raises(ScenarioError, match="planner.stall_window"):
        load_scenario(path)


def test_timeseries_writes_no_inf_where_metrics_write_null(tmp_path):
    from scenarios.analysis.evaluation import run_metrics
    from scenarios.analysis.timeseries import to_dataframe
    from scenarios.loop.closed_loop import run_scenario

    sc = load_scenario("three_zones")
    sc = sc.model_copy(update={"obstacles": [], "timing": sc.timing.model_copy(
        update={"duration": 0.5})})
    sc = sc.model_copy(update={"road": sc.road.model_copy(update={"edges": []})})
    result = run_scenario(sc, "nominal", 0)
    assert run_metrics(result)["min_clearance"] is None    # nothing to be clear of
    df = to_dataframe(result)
    assert df["min_clearance"].isna().all()
    df.to_csv(tmp_path / "timeseries.csv")
    text = (tmp_path / "timeseries.csv").read_text()
    assert "inf" not in text
    back = pd.read_csv(tmp_path / "timeseries.csv", index_col="j")
    numbers = back.select_dtypes(include="number").to_numpy(dtype=float)
    assert not np.isinf(numbers).any()


def _calibration_rows():
    rows = []
    for controller, kept, viol in (("drmpc", 40, 1), ("nominal", 40, 9)):
        for seed in range(2):
            rows.append({"scenario": "tiny", "controller": controller, "seed": seed,
                         "binding_kept_count": kept, "binding_kept_violation_count": viol,
                         "gave_way_count": 0, "gave_way_violation_count": 0,
                         "stage1_margin_median": 0.01, "stage1_margin_model_median": None})
    return rows


def test_the_calibration_table_names_controller_and_scenario(tmp_path):
    from scenarios.reporting.html_report import CampaignView, _generic_table, calibration_section

    section = calibration_section(CampaignView(tmp_path, "tiny", _calibration_rows(),
                                               pd.DataFrame(), 0.05))
    table = _generic_table(section.table)
    assert table["heads"][:2] == ["controller", "scenario"]
    first = [[cell["text"] for cell in row[:2]] for row in table["rows"]]
    assert first == [["drmpc", "tiny"], ["nominal", "tiny"]]
    rates = {row[0]["text"]: row[table["heads"].index("rate")]["text"] for row in
             table["rows"]}
    assert rates == {"drmpc": f"{2 / 80:.4g}", "nominal": f"{18 / 80:.4g}"}


def test_the_suggested_run_command_names_the_scenario_file(tmp_path):
    from scenarios.campaigns.integrity import write_manifest
    from scenarios.campaigns.runspec import RunSpec
    from scenarios.reporting.html_report import run_argument

    digest = "0" * 64
    specs = [RunSpec("my dir/tiny.toml", "nominal", 0, digest=digest, name="tiny"),
             RunSpec("three_zones", "nominal", 0, digest="1" * 64, name="three_zones")]
    write_manifest(tmp_path, specs, "abc", None)
    assert run_argument(tmp_path, "tiny") == "'my dir/tiny.toml'"
    assert run_argument(tmp_path, "three_zones") == "three_zones"
    assert run_argument(tmp_path / "none", "tiny") == "tiny"


def test_concurrent_entry_from_one_thread_is_allowed_and_released():
    from drmpc.concurrency import exclusive

    class Thing:
        pass

    thing = Thing()
    with exclusive(thing), exclusive(thing):   # a method calling another
        pass
    assert "_drmpc_owner_thread" not in thing.__dict__


def test_the_work_estimate_is_the_product():
    from scenarios.loop.work import SECONDS_PER_PERIOD, SECONDS_PER_UNIT, estimate_work

    sc = load_scenario("three_zones")
    work = estimate_work(sc)
    hc = sc.controller.horizon * (len(sc.obstacles) + len(sc.road.edges))
    assert work.units == sc.timing.n_periods * hc and not work.large
    assert math.isclose(work.seconds, sc.timing.n_periods * (SECONDS_PER_PERIOD
                                                             + SECONDS_PER_UNIT * hc))
