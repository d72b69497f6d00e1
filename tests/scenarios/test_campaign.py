import json
import sys

import cloudpickle
import pytest

from scenarios.campaign import RunSpec, parse_seeds, run_campaign, run_dir, run_one
from scenarios.errors import CampaignError


def trivial_run(spec, directory):
    """Deterministic fake run: metrics from the seed; leaves a marker of each execution."""
    (directory / "artefact.txt").write_text(f"{spec}")
    calls = directory.parents[3] / "calls.log"
    with calls.open("a") as f:
        f.write(f"{spec.controller}:{spec.seed}\n")
    if spec.seed == 99:
        raise RuntimeError("simulated crash")
    return {"scenario": spec.scenario, "collision": spec.seed % 2 == 0,
            "max_violation_rate": spec.seed / 100, "violation_rates": [0.1, 0.2]}


def _specs(seeds, controllers=("a", "b")):
    return [RunSpec("toy", c, s) for c in controllers for s in seeds]


def _calls(out):
    path = out / "calls.log"
    return path.read_text().split() if path.exists() else []


def test_parse_seeds_forms():
    assert parse_seeds("3") == [0, 1, 2]
    assert parse_seeds("10:13") == [10, 11, 12]
    assert parse_seeds("4,1") == [4, 1]
    with pytest.raises(CampaignError, match="--seeds"):
        parse_seeds("a few")
    with pytest.raises(CampaignError):
        parse_seeds("0")


def test_synchronous_campaign_writes_every_run_and_summary(tmp_path):
    df = run_campaign(_specs(range(3)), tmp_path, scheduler="synchronous",
                      run_function=trivial_run)
    assert len(df) == 6
    assert (tmp_path / "summary.csv").is_file()
    for spec in _specs(range(3)):
        d = run_dir(tmp_path, spec)
        assert json.loads((d / "metrics.json").read_text())["seed"] == spec.seed
        assert (d / "artefact.txt").is_file()
    assert sorted(df["seed"].tolist()) == [0, 0, 1, 1, 2, 2]


def test_resumed_campaign_recomputes_nothing(tmp_path):
    run_campaign(_specs(range(3)), tmp_path, scheduler="synchronous", run_function=trivial_run)
    assert len(_calls(tmp_path)) == 6
    seen = []
    run_campaign(_specs(range(4)), tmp_path, scheduler="synchronous", run_function=trivial_run,
                 on_done=lambda spec, m: seen.append(spec))
    assert sorted(_calls(tmp_path)[6:]) == ["a:3", "b:3"]  # only the new seed ran
    assert len(seen) == 8  # progress reports the runs found on disk too


def test_crashed_run_is_reported_after_the_others_finish_and_leaves_no_partial_run(tmp_path):
    specs = [RunSpec("toy", "a", 0), RunSpec("toy", "a", 99), RunSpec("toy", "a", 1)]
    with pytest.raises(CampaignError, match=r"1 of 3 runs failed.*seed 99.*simulated crash"):
        run_campaign(specs, tmp_path, scheduler="synchronous", run_function=trivial_run)
    assert (run_dir(tmp_path, specs[0]) / "metrics.json").is_file()
    assert (run_dir(tmp_path, specs[2]) / "metrics.json").is_file()
    assert not run_dir(tmp_path, specs[1]).exists()
    leftovers = [p for p in run_dir(tmp_path, specs[0]).parent.iterdir() if p.name.startswith(".")]
    assert leftovers == []
    # resume with the crashing seed removed: nothing is run again
    run_campaign([specs[0], specs[2]], tmp_path, scheduler="synchronous",
                 run_function=trivial_run)
    assert _calls(tmp_path).count("a:0") == 1 and _calls(tmp_path).count("a:1") == 1


def test_run_one_returns_stored_metrics_without_rerunning(tmp_path):
    spec = RunSpec("toy", "a", 5)
    first = run_one(spec, tmp_path, trivial_run)
    second = run_one(spec, tmp_path, trivial_run)
    assert first == second and _calls(tmp_path) == ["a:5"]


def test_dask_local_cluster_runs_the_campaign(tmp_path):
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    try:
        df = run_campaign(_specs(range(2)), tmp_path, n_workers=2, run_function=trivial_run)
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert len(df) == 4
    assert sorted(_calls(tmp_path)) == ["a:0", "a:1", "b:0", "b:1"]


def test_dask_campaign_reports_a_failed_run_after_the_others(tmp_path):
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    specs = [RunSpec("toy", "a", 0), RunSpec("toy", "a", 99), RunSpec("toy", "b", 1)]
    try:
        with pytest.raises(CampaignError, match="simulated crash"):
            run_campaign(specs, tmp_path, n_workers=1, run_function=trivial_run)
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert (run_dir(tmp_path, specs[2]) / "metrics.json").is_file()


def test_unreachable_scheduler_is_a_campaign_error(tmp_path):
    with pytest.raises(CampaignError, match="cannot connect"):
        run_campaign(_specs([0]), tmp_path, scheduler="tcp://127.0.0.1:1",
                     run_function=trivial_run)


def test_resume_removes_temporaries_of_killed_runs(tmp_path):
    spec = RunSpec("toy", "a", 7)
    stale = run_dir(tmp_path, spec).parent / f".tmp-{run_dir(tmp_path, spec).name}-deadbeef"
    stale.mkdir(parents=True)
    (stale / "result.npz").write_bytes(b"partial")
    run_campaign([spec], tmp_path, scheduler="synchronous", run_function=trivial_run)
    assert not stale.exists()
    assert (run_dir(tmp_path, spec) / "metrics.json").is_file()


def test_dask_campaign_runs_real_closed_loops(tmp_path, short_scenario):
    from scenarios.result import ClosedLoopResult

    specs = [RunSpec(str(short_scenario), "nominal", 0), RunSpec(str(short_scenario), "drmpc", 0)]
    df = run_campaign(specs, tmp_path / "out", n_workers=1)
    assert sorted(df["controller"]) == ["drmpc", "nominal"]
    for spec in specs:
        r = ClosedLoopResult.load(run_dir(tmp_path / "out", spec))
        assert r.controller == spec.controller and r.n_solves == 60
