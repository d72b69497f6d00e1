import json
import logging
import os
import sys
import time

import cloudpickle
import pytest

from scenarios.campaigns.campaign import (
    MAX_SEEDS,
    RunSpec,
    load_run_metrics,
    parse_seeds,
    plan_runs,
    run_campaign,
    run_dir,
    run_one,
)
from scenarios.campaigns.integrity import MANIFEST, QUARANTINE_DIR, read_manifest
from scenarios.errors import CampaignError

TOY = """\
name = "{name}"
[start]
pose = [0.0, 0.0, 0.0]
[goal]
position = [{goal}, 0.0]
[noise]
kind = "gaussian"
sigma = 0.5
[timing]
duration = 0.5
"""


def toy_file(directory, name="toy", goal=2.0, stem=None):
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{stem or name}.toml"
    path.write_text(TOY.format(name=name, goal=goal))
    return path


@pytest.fixture
def toy(tmp_path):
    return str(toy_file(tmp_path / "scen"))


def trivial_run(spec, directory):
    """Deterministic fake run: metrics from the seed; leaves a marker of each execution."""
    (directory / "artefact.txt").write_text(f"{spec}")
    calls = directory.parents[3] / "calls.log"
    with calls.open("a") as f:
        f.write(f"{spec.controller}:{spec.seed}\n")
    if spec.seed == 99:
        raise RuntimeError("simulated crash")
    return {"collision": spec.seed % 2 == 0, "goal_x": spec.config.goal.position[0],
            "max_violation_rate": spec.seed / 100, "violation_rates": [0.1, 0.2]}


def slow_run(spec, directory):
    """A run that checks its wall-time limit like the closed loop does, every 10 ms."""
    from scenarios.io.timeout import check

    for j in range(100):
        time.sleep(0.01)
        check(j, 100)
    return trivial_run(spec, directory)


def _specs(scenario, seeds, controllers=("a", "b")):
    return [RunSpec(scenario, c, s) for c in controllers for s in seeds]


def _calls(out):
    path = out / "calls.log"
    return path.read_text().split() if path.exists() else []


def _worker_settings(dask_worker=None):
    """Run on a worker: its profiler setting, memory-check interval and profile callback."""
    import dask

    return (dask.config.get("distributed.worker.profile.enabled"),
            dask.config.get("distributed.worker.memory.monitor-interval"),
            "profile" in dask_worker.periodic_callbacks)


def test_parse_seeds_forms():
    assert parse_seeds("3") == [0, 1, 2]
    assert parse_seeds("10:13") == [10, 11, 12]
    assert parse_seeds("4,1") == [4, 1]
    for bad in ("a few", "0", "-3", "5:2", "1e3", ",", "1,-2", "1:2:3", "1_0", "1,2_0"):
        with pytest.raises(CampaignError, match="--seeds"):
            parse_seeds(bad)


def test_parse_betas_refuses_python_only_number_forms():
    from scenarios.campaigns.campaign import parse_betas

    assert parse_betas("0.02, 0.05") == [0.02, 0.05]
    for bad in ("0.0_5", "0.02,0.0_5"):
        with pytest.raises(CampaignError, match="--betas .* is not a number"):
            parse_betas(bad)


def test_parse_seeds_refuses_huge_lists_before_building_them():
    for huge in (str(10**12), f"0:{10**15}", ",".join(["1"] * (MAX_SEEDS + 1))):
        with pytest.raises(CampaignError, match=f"more than {MAX_SEEDS} seeds"):
            parse_seeds(huge)


def test_synchronous_campaign_writes_every_run_and_summary(tmp_path, toy):
    df = run_campaign(_specs(toy, range(3)), tmp_path / "out", scheduler="synchronous",
                      run_function=trivial_run)
    out = tmp_path / "out"
    assert len(df) == 6
    assert (out / "summary.csv").is_file()
    for spec in _specs(toy, range(3)):
        d = run_dir(out, spec)
        stored = json.loads((d / "metrics.json").read_text())
        assert stored["seed"] == spec.seed and stored["scenario"] == "toy"
        assert len(stored["scenario_digest"]) == 64 and stored["timed_out"] is False
        assert (d / "artefact.txt").is_file()
        assert d.parts[-3].startswith("toy-") and len(d.parts[-3]) == len("toy-") + 12
    assert sorted(df["seed"].tolist()) == [0, 0, 1, 1, 2, 2]
    manifest = read_manifest(out)
    assert [(s.controller, s.seed) for s in manifest.specs] == [
        (s.controller, s.seed) for s in _specs(toy, range(3))]


def test_resumed_campaign_recomputes_nothing(tmp_path, toy):
    out = tmp_path / "out"
    run_campaign(_specs(toy, range(3)), out, scheduler="synchronous", run_function=trivial_run)
    assert len(_calls(out)) == 6
    seen = []
    run_campaign(_specs(toy, range(4)), out, scheduler="synchronous", run_function=trivial_run,
                 on_done=lambda spec, m: seen.append(spec))
    assert sorted(_calls(out)[6:]) == ["a:3", "b:3"]  # only the new seed ran
    assert len(seen) == 8  # progress reports the runs found on disk too


def test_repeated_runs_are_run_and_counted_once_with_a_warning(tmp_path, toy, caplog):
    out = tmp_path / "out"
    specs = _specs(toy, [1, 1, 2]) + _specs(toy, [2])
    with caplog.at_level(logging.WARNING, logger="scenarios"):
        df = run_campaign(specs, out, scheduler="synchronous", run_function=trivial_run)
    assert sorted(_calls(out)) == ["a:1", "a:2", "b:1", "b:2"]
    assert len(df) == 4 and not df.duplicated(["controller", "seed"]).any()
    assert "ignored 4 repeated run(s)" in caplog.text


def test_the_same_scenario_by_name_and_by_file_is_one_scenario(tmp_path, caplog):
    from scenarios.schema.library import library_path

    with caplog.at_level(logging.WARNING, logger="scenarios"):
        specs = plan_runs(["three_zones", str(library_path("three_zones"))], ["a"], [0, 0, 1])
    assert [(s.scenario, s.seed) for s in specs] == [("three_zones", 0), ("three_zones", 1)]
    assert "same content" in caplog.text and "--seeds: ignored 1 repeated" in caplog.text


def test_two_files_with_one_stem_are_refused_if_they_differ(tmp_path):
    a = toy_file(tmp_path / "a", goal=2.0)
    b = toy_file(tmp_path / "b", goal=3.0)
    with pytest.raises(CampaignError, match="both named 'toy' but differ"):
        run_campaign(_specs(str(a), [0]) + _specs(str(b), [0]), tmp_path / "out",
                     scheduler="synchronous", run_function=trivial_run)
    assert not (tmp_path / "out").exists()


def test_two_files_with_one_stem_and_distinct_names_keep_distinct_runs(tmp_path):
    a = toy_file(tmp_path / "a", name="toy_a", stem="toy", goal=2.0)
    b = toy_file(tmp_path / "b", name="toy_b", stem="toy", goal=3.0)
    out = tmp_path / "out"
    df = run_campaign(_specs(str(a), [0]) + _specs(str(b), [0]), out, scheduler="synchronous",
                      run_function=trivial_run)
    assert sorted(zip(df["scenario"], df["goal_x"], strict=True)) == [
        ("toy_a", 2.0), ("toy_a", 2.0), ("toy_b", 3.0), ("toy_b", 3.0)]


def test_editing_the_scenario_gives_new_runs_and_the_old_ones_are_not_served(tmp_path):
    path = toy_file(tmp_path / "scen", goal=2.0)
    out = tmp_path / "out"
    first = run_campaign(_specs(str(path), [0, 1]), out, scheduler="synchronous",
                         run_function=trivial_run)
    assert set(first["goal_x"]) == {2.0}
    toy_file(tmp_path / "scen", goal=2.5)  # the same file, edited
    second = run_campaign(_specs(str(path), [0, 1]), out, scheduler="synchronous",
                          run_function=trivial_run)
    assert set(second["goal_x"]) == {2.5} and len(second) == 4
    assert len(_calls(out)) == 8
    assert set(load_run_metrics(out)[0]) >= {"goal_x"}
    assert {m["goal_x"] for m in load_run_metrics(out)} == {2.5}  # the manifest's runs


def test_runs_of_another_code_version_are_refused_then_recomputed(tmp_path, toy, monkeypatch):
    import scenarios.campaigns.versioning as versioning

    out = tmp_path / "out"
    run_campaign(_specs(toy, [0, 1]), out, scheduler="synchronous", run_function=trivial_run)
    monkeypatch.setattr(versioning, "code_version", lambda: "0123456789abcdef")
    with pytest.raises(CampaignError, match=r"4 run\(s\) were computed by code version .*"
                                            r"not the installed 0123456789abcdef"):
        run_campaign(_specs(toy, [0, 1]), out, scheduler="synchronous",
                     run_function=trivial_run)
    assert len(_calls(out)) == 4  # nothing ran
    df = run_campaign(_specs(toy, [0, 1]), out, scheduler="synchronous",
                      run_function=trivial_run, recompute_stale=True)
    assert len(_calls(out)) == 8 and set(df["code_version"]) == {"0123456789abcdef"}
    assert len(list((out / QUARANTINE_DIR).glob("*/runs/*/*/seed_*/metrics.json"))) == 4


@pytest.mark.parametrize("damage", ["truncate", "empty", "old-format", "not-an-object",
                                    "bad-npz", "no-metrics"])
def test_a_damaged_run_is_quarantined_named_and_recomputed(tmp_path, toy, damage, caplog):
    out = tmp_path / "out"
    specs = _specs(toy, [0, 1])
    run_campaign(specs, out, scheduler="synchronous", run_function=trivial_run)
    d = run_dir(out, specs[1])
    m = d / "metrics.json"
    if damage == "truncate":
        m.write_text(m.read_text()[:25])
    elif damage == "empty":
        m.write_text("")
    elif damage == "old-format":
        data = json.loads(m.read_text())
        del data["scenario_digest"]
        m.write_text(json.dumps(data))
    elif damage == "not-an-object":
        m.write_text("[1, 2]")
    elif damage == "bad-npz":
        (d / "result.npz").write_bytes(b"PK\x03\x04 truncated")
    else:
        m.unlink()
    with caplog.at_level(logging.WARNING, logger="scenarios"):
        rows = load_run_metrics(out)
    assert len(rows) == 3
    bad = "result.npz" if damage == "bad-npz" else "metrics.json"
    line = next(x for x in caplog.text.splitlines() if "quarantined" in x)
    assert str(d.relative_to(out)) in line and bad in line
    assert not d.exists() and len(list((out / QUARANTINE_DIR).glob("*/runs/*/*/seed_*"))) == 1
    df = run_campaign(specs, out, scheduler="synchronous", run_function=trivial_run)
    assert len(df) == 4 and _calls(out)[4:] == [f"{specs[1].controller}:{specs[1].seed}"]


def test_a_run_past_its_limit_is_recorded_as_timed_out_and_retried_under_a_larger_one(
        tmp_path, toy):
    out = tmp_path / "out"
    spec = RunSpec(toy, "a", 0)
    df = run_campaign([spec], out, scheduler="synchronous", run_function=slow_run,
                      wall_limit=0.1)
    stored = json.loads((run_dir(out, spec) / "metrics.json").read_text())
    assert stored["timed_out"] is True and stored["wall_limit"] == 0.1
    assert 0 < stored["periods_done"] < 100 and stored["periods_total"] == 100
    assert list(df["timed_out"]) == [True]
    assert _calls(out) == []
    run_campaign([spec], out, scheduler="synchronous", run_function=slow_run, wall_limit=0.1)
    assert _calls(out) == []  # the same limit: the record stands
    run_campaign([spec], out, scheduler="synchronous", run_function=slow_run, wall_limit=60)
    assert _calls(out) == ["a:0"]
    assert json.loads((run_dir(out, spec) / "metrics.json").read_text())["timed_out"] is False


def test_timed_out_runs_appear_in_the_comparison_table(tmp_path):
    from scenarios.reporting.tables import aggregate, markdown_table

    rows = [{"scenario": "s", "controller": "drmpc", "seed": 0, "timed_out": True},
            {"scenario": "s", "controller": "nominal", "seed": 0, "timed_out": True}]
    table = aggregate(rows)
    assert list(table["timed_out"]) == [1, 1] and list(table["n_runs"]) == [0, 0]
    assert markdown_table(table).splitlines()[2].startswith("| drmpc | 0 |")
    assert markdown_table(table).splitlines()[2].endswith("| 1 |")


def test_crashed_run_is_reported_after_the_others_finish_and_leaves_no_partial_run(
        tmp_path, toy):
    out = tmp_path / "out"
    specs = [RunSpec(toy, "a", 0), RunSpec(toy, "a", 99), RunSpec(toy, "a", 1)]
    with pytest.raises(CampaignError, match=r"1 of 3 runs failed.*seed 99.*simulated crash"):
        run_campaign(specs, out, scheduler="synchronous", run_function=trivial_run)
    assert (run_dir(out, specs[0]) / "metrics.json").is_file()
    assert (run_dir(out, specs[2]) / "metrics.json").is_file()
    assert not run_dir(out, specs[1]).exists()
    leftovers = [p for p in run_dir(out, specs[0]).parent.iterdir() if p.name.startswith(".")]
    assert leftovers == []
    # resume with the crashing seed removed: nothing is run again
    run_campaign([specs[0], specs[2]], out, scheduler="synchronous", run_function=trivial_run)
    assert _calls(out).count("a:0") == 1 and _calls(out).count("a:1") == 1


def test_run_one_returns_stored_metrics_without_rerunning(tmp_path, toy):
    spec = RunSpec(toy, "a", 5)
    first = run_one(spec, tmp_path, trivial_run)
    second = run_one(spec, tmp_path, trivial_run)
    assert first == second and _calls(tmp_path) == ["a:5"]


def test_a_second_campaign_on_a_locked_folder_is_refused(tmp_path, toy):
    from scenarios.campaigns.integrity import campaign_lock

    out = tmp_path / "out"
    out.mkdir()
    with campaign_lock(out), pytest.raises(CampaignError, match="another drmpc campaign"):
        run_campaign(_specs(toy, [0]), out, scheduler="synchronous", run_function=trivial_run)
    assert not (out / MANIFEST).exists()


def test_dask_local_cluster_runs_the_campaign(tmp_path, toy):
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    try:
        df = run_campaign(_specs(toy, range(2)), tmp_path, n_workers=2,
                          run_function=trivial_run)
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert len(df) == 4
    assert sorted(_calls(tmp_path)) == ["a:0", "a:1", "b:0", "b:1"]


def test_dask_campaign_reports_a_failed_run_after_the_others(tmp_path, toy):
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    specs = [RunSpec(toy, "a", 0), RunSpec(toy, "a", 99), RunSpec(toy, "b", 1)]
    try:
        with pytest.raises(CampaignError, match="simulated crash"):
            run_campaign(specs, tmp_path, n_workers=1, run_function=trivial_run)
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert (run_dir(tmp_path, specs[2]) / "metrics.json").is_file()


def test_unreachable_scheduler_is_a_campaign_error(tmp_path, toy):
    with pytest.raises(CampaignError, match="cannot connect"):
        run_campaign(_specs(toy, [0]), tmp_path, scheduler="tcp://127.0.0.1:1",
                     run_function=trivial_run)


def test_resume_removes_temporaries_of_killed_runs(tmp_path, toy):
    spec = RunSpec(toy, "a", 7)
    stale = run_dir(tmp_path, spec).parent / f".tmp-{run_dir(tmp_path, spec).name}-deadbeef"
    stale.mkdir(parents=True)
    (stale / "result.npz").write_bytes(b"partial")
    run_campaign([spec], tmp_path, scheduler="synchronous", run_function=trivial_run)
    assert not stale.exists()
    assert (run_dir(tmp_path, spec) / "metrics.json").is_file()


def test_dask_campaign_runs_real_closed_loops(tmp_path, short_scenario):
    from scenarios.loop.result import ClosedLoopResult

    specs = [RunSpec(str(short_scenario), "nominal", 0), RunSpec(str(short_scenario), "drmpc", 0)]
    df = run_campaign(specs, tmp_path / "out", n_workers=1)
    assert sorted(df["controller"]) == ["drmpc", "nominal"]
    for spec in specs:
        r = ClosedLoopResult.load(run_dir(tmp_path / "out", spec))
        assert r.controller == spec.controller and r.n_solves == 60


def test_the_closed_loop_stops_at_its_limit_through_the_progress_callback(tmp_path,
                                                                          short_scenario):
    spec = RunSpec(str(short_scenario), "nominal", 0)
    metrics = run_one(spec, tmp_path, wall_limit=1e-3)
    assert metrics["timed_out"] is True and metrics["periods_total"] == 60
    assert 1 <= metrics["periods_done"] < 60
    assert sorted(p.name for p in run_dir(tmp_path, spec).iterdir()) == ["metrics.json"]


def test_a_kept_cluster_runs_the_campaign_then_draws_the_report_on_its_workers(tmp_path, toy):
    # drmpc compare's path: one CampaignCluster for the runs and the report's drill-down
    # figures (the page equals the one drawn in this process); not started when nothing is
    # to run; closing it ends the worker processes (at once: QuickExit)
    from scenarios.campaigns.campaign import CampaignCluster
    from scenarios.reporting.report import write_campaign_outputs

    specs = _specs(toy, range(2), controllers=("nominal", "drmpc"))
    out = tmp_path / "out"
    with CampaignCluster(out, None, n_workers=2) as cluster:
        run_campaign(specs, out, cluster=cluster)
        assert cluster.started
        write_campaign_outputs(out, specs, "machine", executor=cluster.executor())
        workers = cluster.client().run(os.getpid)
        # the local cluster's settings reached the workers (no statistical profiler)
        settings = cluster.client().run(_worker_settings)
        assert len(settings) == 2 and all(v == (False, "1s", False) for v in settings.values())
    on_workers = (out / "report.html").read_bytes()
    write_campaign_outputs(out, specs, "machine")
    assert on_workers == (out / "report.html").read_bytes()
    assert on_workers.count(b"data:image/png;base64,") >= 4 * len(specs)
    for pid in workers.values():
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
    with CampaignCluster(out, None, n_workers=2) as again:   # every run on disk
        run_campaign(specs, out, cluster=again)
        assert not again.started and again.executor() is None
