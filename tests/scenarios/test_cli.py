import json

import pytest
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
    r1 = runner.invoke(app, ["run", str(short_scenario), "-c", "magic", "-o", str(tmp_path)])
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
    runs = sorted((out / "runs").glob("short-*/*/seed_*/metrics.json"))
    assert len(runs) == 4
    stamps = [p.stat().st_mtime_ns for p in runs]
    again = runner.invoke(app, args)
    assert again.exit_code == 0
    assert [p.stat().st_mtime_ns for p in runs] == stamps  # nothing recomputed
    table = (out / "comparison.md").read_text()
    assert "| nominal |" in table and "| drmpc |" in table


def test_version_names_the_package_and_the_code_version():
    from scenarios.campaigns.versioning import code_version

    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.output.startswith("drmpc ") and code_version() in result.output


def test_scenarios_json_lists_the_library_as_data():
    from scenarios.schema.library import list_scenarios

    result = runner.invoke(app, ["scenarios", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    names = [s["name"] for s in data["scenarios"]]
    assert names == [e.name for e in list_scenarios()]
    first = data["scenarios"][0]
    assert first["default"] is True and first["obstacles"] == 2 and first["duration"] == 12.0
    assert {z["name"] for z in first["zones"]} == {"slippery", "sandy"}


def test_compare_json_is_the_comparison_and_nothing_else_on_stdout(short_scenario, tmp_path):
    import pandas as pd

    out = tmp_path / "cmp"
    result = runner.invoke(app, ["compare", str(short_scenario), "--controllers",
                                 "nominal,drmpc", "--seeds", "1", "--scheduler", "synchronous",
                                 "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)  # stdout holds exactly one JSON document
    table = pd.read_csv(out / "comparison.csv")
    assert [r["controller"] for r in data["comparison"]] == list(table["controller"])
    for row, (_, ref) in zip(data["comparison"], table.iterrows(), strict=True):
        assert row["n_runs"] == ref["n_runs"] == 1
        assert row["collision_rate"] == ref["collision_rate"]
    assert data["runs"] == 2 and data["files"]["report"].endswith("report.md")
    again = runner.invoke(app, ["report", str(out), "--json"])
    assert again.exit_code == 0, again.output
    assert json.loads(again.stdout)["comparison"] == data["comparison"]


def test_verbosity_flags_set_the_libraries_logging_level():
    import logging

    from scenarios.cli import configure_logging

    levels = {}
    for args in ([], ["-v"], ["-vv"], ["--quiet"], ["-v", "--quiet"]):
        runner.invoke(app, [*args, "scenarios", "--json"])
        levels[" ".join(args)] = logging.getLogger("learning").getEffectiveLevel()
    assert levels == {"": logging.WARNING, "-v": logging.INFO, "-vv": logging.DEBUG,
                      "--quiet": logging.ERROR, "-v --quiet": logging.ERROR}
    configure_logging()


def test_warnings_of_the_libraries_reach_stderr_and_quiet_silences_them(short_scenario,
                                                                        tmp_path):
    args = ["compare", str(short_scenario), "--controllers", "nominal,nominal", "--seeds",
            "1,1", "--scheduler", "synchronous"]
    loud = runner.invoke(app, [*args, "--out", str(tmp_path / "a")])
    assert loud.exit_code == 0, loud.output
    assert "warning: --controllers: ignored 1 repeated value(s) (nominal)" in loud.stderr
    assert "warning: --seeds: ignored 1 repeated value(s) (1)" in loud.stderr
    quiet = runner.invoke(app, ["--quiet", *args, "--out", str(tmp_path / "b")])
    assert quiet.exit_code == 0 and "warning" not in quiet.stderr


def test_no_print_in_library_code():
    """Libraries log (stdlib logging); only the command line writes to the terminal."""
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    offenders = []
    for package in ("robots", "learning", "drmpc", "scenarios"):
        for path in (root / package).rglob("*.py"):
            if path.name == "cli.py":
                continue
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "print":
                    offenders.append(f"{path.relative_to(root)}:{node.lineno}")
    assert offenders == []


def test_run_checks_the_output_folder_before_simulating(short_scenario, tmp_path, monkeypatch):
    import importlib

    loop_module = importlib.import_module("scenarios.loop.closed_loop")

    def must_not_run(*a, **k):
        raise AssertionError("simulated before checking --out")

    monkeypatch.setattr(loop_module, "closed_loop", must_not_run)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    result = runner.invoke(app, ["run", str(short_scenario), "-o", str(blocker / "sub")])
    assert result.exit_code == 2
    assert f"error: --out {blocker / 'sub'}: cannot be created, {blocker} is a file" in \
        result.stderr


def test_report_works_when_the_name_differs_from_the_file_stem(short_scenario, tmp_path):
    other = tmp_path / "file_stem.toml"
    other.write_text(short_scenario.read_text().replace('name = "short"',
                                                        'name = "another_name"'))
    out = tmp_path / "cmp"
    first = runner.invoke(app, ["compare", str(other), "--controllers", "nominal", "--seeds",
                                "1", "--scheduler", "synchronous", "--out", str(out)])
    assert first.exit_code == 0, first.output
    table = (out / "comparison.md").read_text()
    report = runner.invoke(app, ["report", str(out)])
    assert report.exit_code == 0, report.output
    assert (out / "comparison.md").read_text() == table and "another_name" in table
    assert (out / "figures" / "another_name" / "map.png").is_file()


def test_a_ctrl_c_inside_c_code_is_recognized_through_the_exception_chain():
    from scenarios.cli import _caused_by_interrupt

    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as interrupt:  # what CPython does when C code returns NULL
            raise SystemError("returned a result with an exception set") from interrupt
    except SystemError as err:
        assert _caused_by_interrupt(err)
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise RuntimeError("raised while handling it")  # noqa: B904 (context, not cause)
    except RuntimeError as err:
        assert _caused_by_interrupt(err)
    assert not _caused_by_interrupt(ValueError("an ordinary error"))


def test_a_defect_while_writing_the_figures_leaves_no_half_run(short_scenario, tmp_path,
                                                                monkeypatch):
    # issue 9: an unexpected error is one line (no traceback, exit 1) and --out is left as
    # it was: the outputs are written next to it and moved in only when all are there
    import scenarios.reporting.plots

    def broken(*args, **kwargs):
        raise RuntimeError("figure backend exploded")

    monkeypatch.setattr(scenarios.reporting.plots, "save_run_figures", broken)
    out = tmp_path / "outputs" / "run"
    out.mkdir(parents=True)
    (out / "notes.txt").write_text("mine")
    result = runner.invoke(app, ["run", str(short_scenario), "-c", "nominal", "-o", str(out)])
    assert result.exit_code == 1, result.output
    assert "internal error during writing the outputs: RuntimeError: figure backend " \
           "exploded" in result.output and "Traceback" not in result.output
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
    assert [p.name for p in out.parent.iterdir()] == ["run"]   # no staging folder left


@pytest.mark.parametrize(("module", "name", "error", "during"), [
    ("scenarios.loop.controllers", "build_controller", MemoryError("a planner graph too large"),
     "building the controller"),
    # (the package exports the function under the module's name: patch the module's)
    ("scenarios.loop.closed_loop", "closed_loop", ZeroDivisionError("division by zero"),
     "the run"),
])
def test_a_defect_is_one_line_and_writes_nothing(module, name, error, during, short_scenario,
                                                 tmp_path, monkeypatch):
    import importlib

    def broken(*args, **kwargs):
        raise error

    monkeypatch.setattr(importlib.import_module(module), name, broken)
    out = tmp_path / "run"
    result = runner.invoke(app, ["run", str(short_scenario), "-c", "nominal", "-o", str(out)])
    assert result.exit_code == 1 and "Traceback" not in result.output
    assert f"internal error during {during}: {type(error).__name__}" in result.output
    assert not out.exists()


def test_the_help_lists_every_registered_controller():
    from scenarios.loop.controllers import CONTROLLERS

    text = " ".join(runner.invoke(app, ["run", "--help"]).output.split()).replace("- ", "-")
    for name in CONTROLLERS:
        assert name in text
