"""scenarios.outputs: what `drmpc run` and `drmpc compare` write, called as library functions."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from scenarios.analysis.evaluation import run_metrics
from scenarios.campaigns.campaign import plan_runs, run_campaign
from scenarios.comparison import write_comparison
from scenarios.loop.closed_loop import run_scenario
from scenarios.loop.result import ClosedLoopResult
from scenarios.outputs import write_run
from scenarios.schema.config import load_scenario
from scenarios.schema.library import DEFAULT_SCENARIO, library_path


@pytest.fixture(scope="module")
def short_result(tmp_path_factory):
    sc = load_scenario("three_zones")
    data = sc.model_dump(mode="json")
    data["timing"]["duration"] = 0.5
    return run_scenario(type(sc).model_validate(data), "nominal", seed=3)


def test_write_run_writes_what_drmpc_run_writes_and_keeps_other_files(short_result, tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    written = write_run(short_result, out, figures=False)
    assert written.files == ("result.npz", "result.json", "timeseries.csv", "metrics.json")
    assert sorted(p.name for p in out.iterdir()) == sorted([*written.files, "notes.txt"])
    assert json.loads((out / "metrics.json").read_text()) == json.loads(
        json.dumps(run_metrics(short_result)))
    assert written.metrics == run_metrics(short_result)
    back = ClosedLoopResult.load(out)
    np.testing.assert_array_equal(back.x, short_result.x)
    assert len((out / "timeseries.csv").read_text().splitlines()) == len(short_result.alpha) + 1
    assert [p.name for p in tmp_path.iterdir()] == ["run"]          # no staging folder left


def test_write_run_draws_the_figures_when_asked(short_result, tmp_path):
    written = write_run(short_result, tmp_path / "run")
    assert {"map.png", "ambiguity.png", "learning.png", "clearance.png",
            "solve_times.png"} <= set(written.files)
    for name in written.files:
        assert (tmp_path / "run" / name).stat().st_size > 0


def test_a_failed_write_leaves_out_as_it_was(short_result, tmp_path, monkeypatch):
    import scenarios.outputs

    out = tmp_path / "run"
    write_run(short_result, out, figures=False)
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def full_disk(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(scenarios.outputs, "run_metrics", full_disk)
    with pytest.raises(OSError, match="No space left"):
        write_run(short_result, out, figures=False)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_write_comparison_writes_the_tables_and_reports_of_a_campaign(tmp_path):
    text = library_path(DEFAULT_SCENARIO).read_text()
    text = re.sub(r"(?m)^duration = .*$", "duration = 0.5", text)
    text = re.sub(r'(?m)^name = ".*"$', 'name = "tiny"', text)
    (tmp_path / "tiny.toml").write_text(text)
    specs = plan_runs([str(tmp_path / "tiny.toml")], ["nominal", "drmpc"], [0, 1])
    out = tmp_path / "cmp"
    run_campaign(specs, out, scheduler="synchronous")
    written = write_comparison(out, specs, "test machine")
    assert list(written.table["controller"]) == ["nominal", "drmpc"]
    assert list(written.table["n_runs"]) == [2, 2]
    for key in ("report", "report_html", "comparison_md", "comparison_csv", "summary_csv"):
        assert Path(written.files[key]).is_file() and Path(written.files[key]).parent == \
            out.resolve(), key
    assert "test machine" in (out / "report.md").read_text()
    assert written.frontiers == {} and "frontier_figures" not in written.files
