"""``benchmarks/campaign_library.py``: which scenarios it runs and how it judges the targets."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pandas as pd
import pytest

from scenarios.schema.library import DEFAULT_SCENARIO, list_scenarios

SCRIPT = Path(__file__).resolve().parents[3] / "benchmarks" / "campaign_library.py"


@pytest.fixture(scope="module")
def harness():
    spec = importlib.util.spec_from_file_location("campaign_library", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_it_takes_the_whole_library_but_the_open_loop_run_and_the_instruments(harness):
    names = harness.choose_scenarios(None, None)
    library = [e.name for e in list_scenarios()]
    assert names[0] == DEFAULT_SCENARIO
    instruments = {n for n in library if n.startswith("calibration_")}
    assert len(instruments) == 2
    assert set(names) == set(library) - {"paper_open_loop"} - instruments
    assert harness.choose_scenarios("calibration_*", None) == sorted(instruments)
    assert {"gap_after_change", "noisy_road", "slippery_uturn"} <= set(names)
    assert harness.choose_scenarios("three_zones,slip*", None) == [
        "three_zones", "slippery_uturn", "slippery_uturn_goal"]
    assert "noisy_road" not in harness.choose_scenarios(None, "noisy*")
    assert harness.choose_scenarios("paper_open_loop", None) == ["paper_open_loop"]
    with pytest.raises(SystemExit, match="match no library scenario"):
        harness.choose_scenarios("no_such_*", None)


def _rows(controller, collisions, reached, lengths):
    return [{"controller": controller, "seed": s, "collision": c, "reached_goal": r,
             "time_to_goal": 6.0 if r else None, "path_length": length, "min_clearance": 0.1,
             "binding_count": 3, "binding_violation_count": 0, "status_counts": {},
             "fallback_count": 0}
            for s, (c, r, length) in enumerate(zip(collisions, reached, lengths, strict=True))]


def test_targets_pass_and_fail_as_stated(harness):
    n = 50
    rows = pd.DataFrame(
        _rows("nominal", [False] * n, [True] * n, [12.0] * n)
        + _rows("drmpc", [False] * n, [True] * 48 + [False] * 2,
                [12.05] * 25 + [12.2] * 23 + [11.0, 11.0]))
    table = harness.scenario_table(rows, ["nominal", "drmpc"], "nominal")
    dr = table.set_index("controller").loc["drmpc"]
    # paired over the 48 seeds where both reached: 25 at +0.05, 23 at +0.2 -> median +0.05
    assert dr["paired_seeds"] == 48
    assert dr["paired_length_excess_median"] == pytest.approx(0.05)
    verdict = {t: ok for _, t, ok, _ in harness.check_targets(DEFAULT_SCENARIO, table,
                                                              "drmpc", "nominal")}
    assert verdict == {"drmpc collisions <= nominal": True,
                       "no drmpc collision where nominal has none": True,
                       "drmpc reaches the goal in >= 95%": True,     # 48/50 = 96%
                       "0 drmpc collisions in >= 50 seeds": True,
                       "price of robustness <= +0.10 m": True}
    # one collision where the nominal has none; 47/50 reached; price +0.2 m
    rows = pd.DataFrame(
        _rows("nominal", [False] * n, [True] * n, [12.0] * n)
        + _rows("drmpc", [True] + [False] * (n - 1), [True] * 47 + [False] * 3,
                [12.2] * n))
    table = harness.scenario_table(rows, ["nominal", "drmpc"], "nominal")
    verdict = {t: ok for _, t, ok, _ in harness.check_targets(DEFAULT_SCENARIO, table,
                                                              "drmpc", "nominal")}
    assert verdict == {"drmpc collisions <= nominal": False,
                       "no drmpc collision where nominal has none": False,
                       "drmpc reaches the goal in >= 95%": False,
                       "0 drmpc collisions in >= 50 seeds": False,
                       "price of robustness <= +0.10 m": False}
    # another scenario: no three_zones targets; the nominal collides: "none where" n/a
    rows = pd.DataFrame(_rows("nominal", [True] * 20, [True] * 20, [9.0] * 20)
                        + _rows("drmpc", [True] * 20, [True] * 20, [9.0] * 20))
    table = harness.scenario_table(rows, ["nominal", "drmpc"], "nominal")
    verdict = {t: ok for _, t, ok, _ in harness.check_targets("other", table, "drmpc",
                                                              "nominal")}
    assert verdict == {"drmpc collisions <= nominal": True,
                       "no drmpc collision where nominal has none": None,
                       "drmpc reaches the goal in >= 95%": True}
    # too few seeds (20) for the three_zones targets: not applicable, not passed
    checks = harness.check_targets(DEFAULT_SCENARIO, table, "drmpc", "nominal")
    assert [ok for _, t, ok, _ in checks if "50 seeds" in t or "price" in t] == [None, None]


def test_a_missing_controller_is_reported_not_judged(harness):
    rows = pd.DataFrame(_rows("nominal", [False] * 3, [True] * 3, [1.0] * 3))
    table = harness.scenario_table(rows, ["nominal", "drmpc"], "nominal")
    ((_, target, ok, detail),) = harness.check_targets("x", table, "drmpc", "nominal")
    assert ok is None and "nominal" in detail


def test_one_scenario_end_to_end(harness, tmp_path, capsys):
    status = harness.main(["--scenarios", "gap_after_change", "--seeds", "1", "--controllers",
                           "nominal,drmpc", "--scheduler", "synchronous", "--no-report",
                           "--out", str(tmp_path / "out")])
    text = capsys.readouterr().out
    assert "machine:" in text and "code version" in text and "gap_after_change: 1 paired" in text
    lines = [line for line in text.splitlines() if line.strip().startswith(("PASS", "FAIL",
                                                                            "n/a"))]
    assert len(lines) == 3
    failed = sum(line.strip().startswith("FAIL") for line in lines)
    assert status == (1 if failed else 0)
