"""ClosedLoopResult: the container and its file format (metrics: test_evaluation.py)."""

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from scenarios.analysis.evaluation import run_metrics
from scenarios.analysis.timeseries import to_dataframe
from scenarios.errors import ResultFormatError
from scenarios.loop.result import FORMAT_VERSION, ClosedLoopResult

V1 = Path(__file__).parents[1] / "data" / "result_v1"


def _assert_same_result(a: ClosedLoopResult, b: ClosedLoopResult) -> None:
    for f in dataclasses.fields(ClosedLoopResult):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "extra":
            assert x.keys() == y.keys()
            for k in x:
                np.testing.assert_array_equal(x[k], y[k])
        elif isinstance(x, np.ndarray):
            assert x.shape == y.shape, f.name
            np.testing.assert_array_equal(x, y, err_msg=f.name)
        else:
            assert x == y or (x != x and y != y), f.name     # NaN run_wall_time


def test_save_load_round_trip_keeps_every_field(tmp_path, synthetic_result):
    r = dataclasses.replace(synthetic_result, extra={
        "level": np.arange(20.0), "note": np.array(["a"] * 19 + [""])})
    r.save(tmp_path / "run")
    back = ClosedLoopResult.load(tmp_path / "run")
    _assert_same_result(back, r)
    assert back.extra["note"].dtype.kind == "U"
    written = json.loads((tmp_path / "run" / "result.json").read_text())["format_version"]
    assert written == FORMAT_VERSION == 2


def test_saved_result_contains_no_pickle(tmp_path, synthetic_result):
    synthetic_result.save(tmp_path)
    with np.load(tmp_path / "result.npz", allow_pickle=False) as npz:
        assert all(npz[k].dtype != object for k in npz.files)


def test_time_axes_index_the_plant_steps_at_the_mpc_instants(synthetic_result):
    r = synthetic_result            # J = 20 instants of m = 5 steps, h = 0.01 s
    assert r.n_solves == 20
    np.testing.assert_allclose(r.t_mpc, 0.05 * np.arange(20))
    np.testing.assert_array_equal(r.x_mpc, r.x[0:100:5])
    np.testing.assert_array_equal(r.x_next_mpc, r.x[5:101:5])


def test_a_format_1_file_of_the_previous_code_loads_with_the_same_metrics_and_table():
    """tests/scenarios/data/README.md: written by the code before format 2."""
    r = ClosedLoopResult.load(V1)
    assert json.loads((V1 / "result.json").read_text())["format_version"] == 1
    new, old_metrics = run_metrics(r), json.loads((V1 / "metrics.json").read_text())
    assert {k: new[k] for k in old_metrics} == old_metrics
    # keys added since (issue 22: the solver's CPU time, None for a file without it; issue 7:
    # constraint levels and margins; issue 8: the planner's groups; issue 18: moving
    # obstacles), in the order they come
    assert [k for k in new if k not in old_metrics] == [
        "constraint_level_counts", "stage1_level_counts", "binding_kept_count",
        "binding_kept_violation_count", "gave_way_count", "gave_way_violation_count",
        "stage1_margin_median", "stage1_margin_binding_median", "stage1_margin_binding_p95",
        "stage1_margin_model_median", "stage1_margin_noise_median", "solver_cpu_time_median",
        "solver_cpu_time_mean", "solver_cpu_time_p95", "solver_cpu_time_max", "progress",
        "stalled",
        "stalled_at", "planner", "plan_status", "replans",
        "plan_cpu_time", "plan_build_cpu_time", "collision_moving", "min_clearance_moving",
        "moving_violation_count", "moving_violation_trials", "moving_binding_count",
        "moving_binding_violation_count"]
    assert new["solver_cpu_time_median"] is None and np.isnan(r.solver_cpu_time).all()
    old = pd.read_csv(V1 / "timeseries.csv", index_col="j")
    table = to_dataframe(r)
    assert table.pop("solver_cpu_time").isna().all()     # the column added since
    pd.testing.assert_frame_equal(table, old, check_dtype=False)
    # format 1 stored atoms and their centre: the residuals are their difference
    assert r.snapshot_residuals.shape == (2, 300, 3)
    with np.load(V1 / "result.npz") as npz:
        expected = npz["snapshot_atoms"] - npz["snapshot_center"][:, None, :]
    np.testing.assert_array_equal(r.snapshot_residuals, expected)
    assert np.nanmax(np.abs(r.snapshot_residuals)) < 5e-3   # residuals are ~h * w, a few mm
    assert r.extra == {}


def _write(tmp_path, synthetic_result):
    d = tmp_path / "run"
    synthetic_result.save(d)
    return d


def _truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: len(path.read_bytes()) // 2])


def _edit_meta(d: Path, **changes) -> None:
    meta = json.loads((d / "result.json").read_text())
    meta.update(changes)
    meta = {k: v for k, v in meta.items() if v is not ...}
    (d / "result.json").write_text(json.dumps(meta))


def _drop_array(d: Path, name: str) -> None:
    with np.load(d / "result.npz") as npz:
        arrays = {k: npz[k] for k in npz.files if k != name}
    np.savez(d / "result.npz", **arrays)


def _shorten_array(d: Path, name: str) -> None:
    with np.load(d / "result.npz") as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays[name] = arrays[name][:-1]
    np.savez(d / "result.npz", **arrays)


@pytest.mark.parametrize(("damage", "file", "message"), [
    (lambda d: shutil.rmtree(d), "result.json", "cannot read"),
    (lambda d: (d / "result.npz").unlink(), "result.npz", "cannot read"),
    (lambda d: _truncate(d / "result.npz"), "result.npz", "cannot read"),
    (lambda d: _truncate(d / "result.json"), "result.json", "cannot read"),
    (lambda d: (d / "result.json").write_text("[1, 2]"), "result.json", "JSON object"),
    (lambda d: _edit_meta(d, format_version=99), "result.json", "format version 99"),
    (lambda d: _edit_meta(d, format_version=...), "result.json", "format version None"),
    (lambda d: _edit_meta(d, goal=...), "result.json", "missing fields ['goal']"),
    (lambda d: _edit_meta(d, seed="x"), "result.json", "bad metadata"),
    (lambda d: _drop_array(d, "stage1_offsets"), "result.npz",
     "missing fields ['stage1_offsets']"),
    (lambda d: _shorten_array(d, "cost"), "result.npz", "cost has 19 rows, not 20"),
    (lambda d: _shorten_array(d, "x"), "result.npz", "x has 100 rows, not 101"),
], ids=["no directory", "no npz", "truncated npz", "truncated json", "json list",
        "future version", "no version", "missing meta field", "bad seed", "missing array",
        "short per-instant array", "short plant array"])
def test_a_bad_result_raises_a_format_error_naming_the_file(tmp_path, synthetic_result,
                                                            damage, file, message):
    d = _write(tmp_path, synthetic_result)
    damage(d)
    with pytest.raises(ResultFormatError) as info:
        ClosedLoopResult.load(d)
    text = str(info.value)
    assert text.startswith(str(d / file)) and message in text, text

