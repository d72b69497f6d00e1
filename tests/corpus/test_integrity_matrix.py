"""Campaign integrity matrix: real ``drmpc compare`` / ``drmpc report`` processes.

Each case damages a campaign the way the issue found it damaged (two files with one stem,
repeated arguments, an edited scenario, a corrupt run file, another code version, a
SIGKILL at a random moment) and then checks that the final tables equal those of a clean
run, or that the command refused with a clear message. Tables are compared without their
timing columns (wall and solver times differ between two runs of the same computation).
"""

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

DRMPC = shutil.which("drmpc") or str(Path(sys.executable).with_name("drmpc"))
TIMING = re.compile(r"wall|solve_time|realtime|cpu_time")
SEEDS = "2"
CONTROLLERS = "nominal,drmpc"


def tiny_text(goal_x=2.0, name="tiny"):
    """A 0.3 s scenario (6 MPC periods) with an obstacle and road edges."""
    return f"""\
name = "{name}"
[road]
edges = [{{normal = [0.0, 1.0], offset = 1.0}}, {{normal = [0.0, -1.0], offset = 1.0}}]
[[obstacles]]
center = [0.6, 0.35]
radius = 0.2
[start]
pose = [0.0, 0.0, 0.0]
[goal]
position = [{goal_x}, 0.0]
[noise]
kind = "gaussian"
sigma = 0.5
[timing]
duration = 0.3
[controller]
horizon = 5
"""


def drmpc(args, cwd, timeout=600):
    return subprocess.run([DRMPC, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


def compare_args(scenario, out, *extra):
    return ["compare", str(scenario), "--controllers", CONTROLLERS, "--seeds", SEEDS,
            "--scheduler", "synchronous", "--out", str(out), *extra]


def tables(out: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """comparison.csv and summary.csv without timing columns, in a fixed order."""
    comp = pd.read_csv(out / "comparison.csv")
    summ = pd.read_csv(out / "summary.csv")
    comp = comp[[c for c in comp.columns if not TIMING.search(c)]]
    summ = summ[[c for c in summ.columns if not TIMING.search(c)]]
    comp = comp.sort_values(["scenario", "controller"]).reset_index(drop=True)
    summ = summ.sort_values(["scenario", "controller", "seed"]).reset_index(drop=True)
    return comp, summ


def assert_same_tables(out: Path, reference: Path) -> None:
    for got, want in zip(tables(out), tables(reference), strict=True):
        pd.testing.assert_frame_equal(got, want, check_exact=False, rtol=1e-12)


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """A clean campaign: the reference tables and its wall time."""
    work = tmp_path_factory.mktemp("clean")
    (work / "tiny.toml").write_text(tiny_text())
    t0 = time.perf_counter()
    proc = drmpc(compare_args(work / "tiny.toml", work / "out"), work)
    wall = time.perf_counter() - t0
    assert proc.returncode == 0, proc.stderr
    assert len(pd.read_csv(work / "out" / "summary.csv")) == 4
    return work, work / "out", wall


@pytest.fixture
def work(tmp_path):
    (tmp_path / "tiny.toml").write_text(tiny_text())
    return tmp_path


def test_two_files_with_one_stem(clean, work):
    _, ref, _ = clean
    (work / "other").mkdir()
    (work / "other" / "tiny.toml").write_text(tiny_text(goal_x=2.5))
    proc = drmpc(compare_args(work / "tiny.toml", work / "out") + [
        str(work / "other" / "tiny.toml")], work)
    assert proc.returncode == 2 and "both named 'tiny' but differ" in proc.stderr
    assert not (work / "out").exists()
    # with distinct names both are kept, and the first one's tables are the clean ones
    (work / "other" / "tiny.toml").write_text(tiny_text(goal_x=2.5, name="tiny_b"))
    proc = drmpc(compare_args(work / "tiny.toml", work / "out") + [
        str(work / "other" / "tiny.toml")], work)
    assert proc.returncode == 0, proc.stderr
    comp, summ = tables(work / "out")
    ref_comp, ref_summ = tables(ref)
    pd.testing.assert_frame_equal(summ[summ["scenario"] == "tiny"].reset_index(drop=True),
                                  ref_summ)
    assert (comp.set_index("scenario").loc["tiny_b", "n_runs"] == 2).all()


def test_repeated_arguments_are_counted_once(clean, work):
    _, ref, _ = clean
    proc = drmpc(["compare", str(work / "tiny.toml"), "./tiny.toml", "--controllers",
                  "nominal,drmpc,nominal", "--seeds", "0,1,1,0", "--scheduler", "synchronous",
                  "--out", str(work / "out")], work)
    assert proc.returncode == 0, proc.stderr
    for needle in ("same as", "--controllers: ignored 1 repeated", "--seeds: ignored 2"):
        assert needle in proc.stderr
    assert_same_tables(work / "out", ref)


def test_edit_then_resume(clean, work):
    _, ref, _ = clean
    path, out = work / "tiny.toml", work / "out"
    # a goal behind the start: the planned path (and so the run) differs from the first
    # 0.3 s on (goals at x = 1 and 2 share the planned path's first segment)
    path.write_text(tiny_text(goal_x=-1.0))
    assert drmpc(compare_args(path, out), work).returncode == 0
    edited = tables(out)[1]
    path.write_text(tiny_text())  # back to the clean content: the first runs are not served
    proc = drmpc(compare_args(path, out), work)
    assert proc.returncode == 0, proc.stderr
    assert_same_tables(out, ref)
    assert not np.allclose(edited["path_length"], tables(ref)[1]["path_length"])
    path.write_text(tiny_text(goal_x=-1.0))  # and the edited runs are reused, not recomputed
    stamps = sorted(p.stat().st_mtime_ns for p in out.glob("runs/*/*/seed_*/metrics.json"))
    assert drmpc(compare_args(path, out), work).returncode == 0
    assert sorted(p.stat().st_mtime_ns for p in out.glob("runs/*/*/seed_*/metrics.json")
                  ) == stamps
    pd.testing.assert_frame_equal(tables(out)[1], edited)


def test_corrupt_files_then_report_then_resume(clean, work):
    src, ref, _ = clean
    out = work / "out"
    shutil.copytree(ref, out)
    runs = sorted(out.glob("runs/*/*/seed_*"))
    metrics = runs[0] / "metrics.json"
    metrics.write_text(metrics.read_text()[:40])
    npz = runs[3] / "result.npz"
    npz.write_bytes(npz.read_bytes()[:200])
    proc = drmpc(["report", str(out)], work)
    assert proc.returncode == 0, proc.stderr
    quarantined = [line for line in proc.stderr.splitlines() if "quarantined" in line]
    assert len(quarantined) == 2
    assert any("metrics.json" in q and "not valid JSON" in q for q in quarantined)
    assert any("result.npz" in q and "not a readable .npz" in q for q in quarantined)
    assert "2 of 4 run(s) are not on disk" in proc.stderr
    summ = tables(out)[1]
    assert len(summ) == 2  # the two readable runs only, never a partial table of junk
    proc = drmpc(compare_args(src / "tiny.toml", out), work)
    assert proc.returncode == 0, proc.stderr
    assert_same_tables(out, ref)


def test_version_change_then_resume(clean, work):
    src, ref, _ = clean
    out = work / "out"
    shutil.copytree(ref, out)
    for m in out.glob("runs/*/*/seed_*/metrics.json"):
        data = json.loads(m.read_text())
        data["code_version"] = "0" * 16
        m.write_text(json.dumps(data))
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}
    proc = drmpc(compare_args(src / "tiny.toml", out), work)
    assert proc.returncode == 2
    assert "4 run(s) were computed by code version 0000000000000000" in proc.stderr
    assert "--recompute-stale" in proc.stderr
    assert {p: p.stat().st_mtime_ns for p in before} == before
    proc = drmpc(compare_args(src / "tiny.toml", out, "--recompute-stale"), work)
    assert proc.returncode == 0, proc.stderr
    assert_same_tables(out, ref)
    assert len(list(out.glob("quarantine/*/runs/*/*/seed_*/metrics.json"))) == 4


def _kill_then_resume(work, ref, delay, extra=()):
    out = work / f"out-{delay:.2f}"
    args = compare_args(work / "tiny.toml", out, *extra)
    p = subprocess.Popen([DRMPC, *args], cwd=work, stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL, start_new_session=True)
    time.sleep(delay)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    proc = drmpc(args, work)
    assert proc.returncode == 0, (delay, proc.stderr)
    assert_same_tables(out, ref)
    assert not list(out.glob("runs/*/*/.tmp-*")), "temporary run folders left behind"


# kill moments fixed before the first run: uniform over the clean run's wall time
KILL_FRACTIONS = np.random.default_rng(20261215).uniform(0.05, 1.0, size=5)


@pytest.mark.slow
def test_kill_at_random_moments_then_resume(clean, work):
    _, ref, wall = clean
    for fraction in KILL_FRACTIONS:
        _kill_then_resume(work, ref, float(fraction * wall))


@pytest.mark.slow
def test_kill_a_local_dask_cluster_campaign_then_resume(clean, work):
    _, ref, wall = clean
    out = work / "dask"
    args = ["compare", str(work / "tiny.toml"), "--controllers", CONTROLLERS, "--seeds", SEEDS,
            "--workers", "1", "--out", str(out)]
    p = subprocess.Popen([DRMPC, *args], cwd=work, stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL, start_new_session=True)
    time.sleep(wall)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    proc = drmpc(args, work)
    assert proc.returncode == 0, proc.stderr
    assert_same_tables(out, ref)
