import json

from typer.testing import CliRunner

from scenarios.cli import app

runner = CliRunner()


def test_help_lists_every_command():
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    for command in ("run", "compare", "scenarios", "report", "reproduce-paper"):
        assert command in result.output


def test_scenarios_lists_the_library():
    result = runner.invoke(app, ["scenarios"], env={"COLUMNS": "200"})
    assert result.exit_code == 0
    for name in ("three_zones", "paper_open_loop", "yaw_slip", "narrow_gap", "heavy_tail"):
        assert name in result.output


def test_invalid_scenario_file_exits_2_naming_file_and_field(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[start]\npose = [0.0, 0.0, "north"]\n')
    result = runner.invoke(app, ["run", str(bad)], env={"COLUMNS": "300"})
    assert result.exit_code == 2
    text = result.output
    assert "bad.toml" in text and "start.pose[2]" in text and "Traceback" not in text
    assert "field 'goal': Field required" in text


def test_unknown_controller_and_bad_seeds_exit_2(short_scenario, tmp_path):
    r1 = runner.invoke(app, ["run", str(short_scenario), "-c", "magic"])
    assert r1.exit_code == 2 and "unknown controller" in r1.output
    r2 = runner.invoke(app, ["compare", str(short_scenario), "--seeds", "many",
                             "--out", str(tmp_path)])
    assert r2.exit_code == 2 and "--seeds" in r2.output


def test_run_writes_arrays_figures_and_metrics(short_scenario, tmp_path):
    out = tmp_path / "run"
    result = runner.invoke(app, ["run", str(short_scenario), "--controller", "drmpc",
                                 "--seed", "2", "--out", str(out)])
    assert result.exit_code == 0, result.output
    metrics = json.loads((out / "metrics.json").read_text())
    for key in ("collision", "max_violation_rate", "min_clearance", "time_to_goal",
                "solve_time_median"):
        assert key in metrics
    for name in ("result.npz", "result.json", "timeseries.csv", "map.png", "ambiguity.png",
                 "learning.png", "clearance.png", "solve_times.png"):
        assert (out / name).stat().st_size > 0


def test_compare_writes_tables_and_report_and_resumes(short_scenario, tmp_path):
    out = tmp_path / "cmp"
    args = ["compare", str(short_scenario), "--controllers", "nominal,drmpc", "--seeds", "2",
            "--scheduler", "synchronous", "--out", str(out)]
    first = runner.invoke(app, args)
    assert first.exit_code == 0, first.output
    for name in ("summary.csv", "comparison.csv", "comparison.md", "report.md",
                 "figures/short/map.png", "rates_short.png"):
        assert (out / name).is_file(), name
    runs = sorted((out / "runs").glob("short/*/seed_*/metrics.json"))
    assert len(runs) == 4
    stamps = [p.stat().st_mtime_ns for p in runs]
    again = runner.invoke(app, args)
    assert again.exit_code == 0
    assert [p.stat().st_mtime_ns for p in runs] == stamps  # nothing recomputed
    table = (out / "comparison.md").read_text()
    assert "| nominal |" in table and "| drmpc |" in table
