"""The environment a user runs drmpc in (issue 21): full disks, odd files, streams, locales.

Every case: exit code 2 and one line naming the path (or stream) and what is wrong, no
traceback; a file the project did not write is never overwritten. Most cases run in process
(``CliRunner``); the ones about the standard streams and the locale need a real process.
Also here: unbounded work (``drmpc run`` bounded by ``--run-timeout``, one seed rule) and
controllers shared by threads.
"""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from typer.testing import CliRunner

from scenarios.cli import app

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from corpus_checks import assert_one_line, snapshot  # noqa: E402

runner = CliRunner()
DRMPC = shutil.which("drmpc") or str(Path(sys.executable).with_name("drmpc"))

TINY = """\
name = "tiny"
[start]
pose = [0.0, 0.0, 0.0]
[goal]
position = [2.0, 0.0]
[noise]
kind = "gaussian"
sigma = 0.5
[timing]
duration = 0.2
"""


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished campaign of the tiny scenario (nominal, seed 0), made once."""
    root = tmp_path_factory.mktemp("finished")
    (root / "tiny.toml").write_text(TINY)
    result = compare(root / "tiny.toml", root / "c")
    assert result.exit_code == 0, result.output
    return root / "c"


@pytest.fixture
def campaign(finished, tmp_path):
    """A copy of :func:`finished` for one test."""
    shutil.copytree(finished, tmp_path / "c")
    return tmp_path / "c"


def compare(scenario, out, *more):
    return run("compare", scenario, "--controllers", "nominal", "--seeds", "1",
               "--scheduler", "synchronous", "--out", out, *more)


def refused(result, needles, where="drmpc"):
    assert result.exit_code == 2, result.output
    assert_one_line(result.output, ["error:", *needles], where)


# ------------------------------------------------------------------ foreign files in --out
@pytest.mark.parametrize("name", ["report.md", "report.html", "summary.csv",
                                  "comparison.csv", "comparison.md", "summary.parquet",
                                  "rates_tiny.png"])
def test_compare_into_a_folder_of_the_users_files_overwrites_nothing(tiny, tmp_path, name):
    out = tmp_path / "my_paper"
    out.mkdir()
    (out / name).write_text("the user's own text")
    (out / "notes.txt").write_text("more")
    before = snapshot(out)
    refused(compare(tiny, out), [str(out), name])
    assert snapshot(out) == before


def test_compare_into_a_folder_with_a_users_figures_folder(tiny, tmp_path):
    out = tmp_path / "paper"
    (out / "figures").mkdir(parents=True)
    (out / "figures" / "fig1.pdf").write_text("%PDF")
    before = snapshot(out)
    refused(compare(tiny, out), ["figures"])
    assert snapshot(out) == before


def test_compare_into_a_folder_of_unrelated_files_writes_beside_them(tiny, tmp_path):
    out = tmp_path / "shared"
    out.mkdir()
    (out / "todo.txt").write_text("mine")
    assert compare(tiny, out).exit_code == 0
    assert (out / "todo.txt").read_text() == "mine" and (out / "report.html").is_file()


@pytest.mark.parametrize("name", ["metrics.json", "timeseries.csv", "result.json",
                                  "result.npz", "map.png"])
def test_run_into_a_folder_of_the_users_files_overwrites_nothing(tiny, tmp_path, name,
                                                                 monkeypatch):
    here = tmp_path / "cwd"
    here.mkdir()
    (here / name).write_text("the user's own file")
    monkeypatch.chdir(here)
    before = snapshot(here)
    refused(run("run", tiny, "-c", "nominal", "-o", ".", "--no-figures"), [name])
    assert snapshot(here) == before


def test_run_again_into_its_own_folder_replaces_its_files(tiny, tmp_path):
    out = tmp_path / "r"
    assert run("run", tiny, "-c", "nominal", "-o", out, "--no-figures").exit_code == 0
    (out / "notes.txt").write_text("mine")
    assert run("run", tiny, "-c", "nominal", "-s", "1", "-o", out, "--no-figures"
               ).exit_code == 0
    assert (out / "notes.txt").read_text() == "mine"
    assert '"seed": 1' in (out / "metrics.json").read_text()


def test_run_where_metrics_json_is_a_folder(tiny, tmp_path):
    out = tmp_path / "r"
    assert run("run", tiny, "-c", "nominal", "-o", out, "--no-figures").exit_code == 0
    (out / "metrics.json").unlink()
    (out / "metrics.json").mkdir()
    refused(run("run", tiny, "-c", "nominal", "-o", out, "--no-figures"), ["metrics.json"])


# ------------------------------------------------------------------ odd --out paths
def _loop(tmp_path):
    (tmp_path / "a").symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(tmp_path / "a")
    return tmp_path / "a"


def _dangling(tmp_path):
    (tmp_path / "gone").symlink_to(tmp_path / "nowhere" / "deeper")
    return tmp_path / "gone"


def _under_dangling(tmp_path):
    return _dangling(tmp_path) / "out"


def _under_loop(tmp_path):
    return _loop(tmp_path) / "out"


def _under_a_file(tmp_path):
    (tmp_path / "file").write_text("x")
    return tmp_path / "file" / "out"


ODD_OUT = [("symlink-loop", _loop, "loop"), ("dangling", _dangling, "does not exist"),
           ("under-dangling", _under_dangling, "does not exist"),
           ("under-loop", _under_loop, "loop"), ("under-a-file", _under_a_file, "file")]


@pytest.mark.parametrize(("make", "words"), [c[1:] for c in ODD_OUT],
                         ids=[c[0] for c in ODD_OUT])
@pytest.mark.parametrize("command", ["run", "compare", "reproduce-paper"])
def test_an_odd_out_is_exit_2_and_says_what(tiny, tmp_path, make, words, command):
    out = make(tmp_path)
    if command == "run":
        result = run("run", tiny, "-c", "nominal", "-o", out, "--no-figures")
    elif command == "compare":
        result = compare(tiny, out)
    else:
        result = run("reproduce-paper", "--out", out, "--seconds", "0.1", "--seeds", "1",
                     "--no-figures")
    refused(result, ["--out", words], command)


# ------------------------------------------------------------------ OS errors while writing
def _raise(err):
    def broken(*args, **kwargs):
        raise err
    return broken


def enospc(path):
    return OSError(errno.ENOSPC, "No space left on device", str(path))


def test_a_full_disk_while_run_writes(tiny, tmp_path, monkeypatch):
    import scenarios.loop.result

    out = tmp_path / "r"
    monkeypatch.setattr(scenarios.loop.result.ClosedLoopResult, "save",
                        _raise(enospc(tmp_path / "result.npz")))
    refused(run("run", tiny, "-c", "nominal", "-o", out, "--no-figures"),
            ["result.npz", "no space left"])
    assert not out.exists() and [p.name for p in tmp_path.iterdir()] == ["tiny.toml"]


def test_a_full_disk_while_compare_writes_its_manifest(tiny, tmp_path, monkeypatch):
    import scenarios.campaigns.integrity

    out = tmp_path / "c"
    monkeypatch.setattr(scenarios.campaigns.integrity, "write_json_atomic",
                        _raise(enospc(out / "campaign.json")))
    refused(compare(tiny, out), ["campaign.json", "no space left"])


def test_a_full_disk_while_compare_writes_the_summary(tiny, tmp_path, monkeypatch):
    import pandas as pd

    out = tmp_path / "c"
    monkeypatch.setattr(pd.DataFrame, "to_csv", _raise(enospc(out / "summary.csv")))
    refused(compare(tiny, out), ["summary.csv", "no space left"])


def test_a_full_disk_while_report_writes_the_html(campaign, monkeypatch):
    out = campaign
    import scenarios.reporting.html_report

    real = Path.write_text

    def write_text(self, *args, **kwargs):
        if self.name == "report.html":
            raise enospc(self)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(scenarios.reporting.html_report.Path, "write_text", write_text)
    refused(run("report", out), ["report.html", "no space left"])


def test_permission_denied_while_report_writes(campaign, monkeypatch):
    out = campaign
    import matplotlib.figure

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", _raise(PermissionError(
        errno.EACCES, "Permission denied", str(out / "rates_tiny.png"))))
    refused(run("report", out), ["rates_tiny.png", "permission denied"])


def test_a_read_only_file_system_while_paper_writes(tmp_path, monkeypatch):
    import scenarios.paper

    monkeypatch.setattr(scenarios.paper, "reproduce", _raise(OSError(
        errno.EROFS, "Read-only file system", str(tmp_path / "p" / "summary.csv"))))
    refused(run("reproduce-paper", "--out", tmp_path / "p", "--seconds", "0.1", "--seeds",
                "1", "--no-figures"), ["summary.csv", "read-only"])


def test_the_scenarios_listing_on_an_io_error(monkeypatch):
    import scenarios.schema.library

    monkeypatch.setattr(scenarios.schema.library, "list_scenarios", _raise(OSError(
        errno.EIO, "Input/output error", "/lib/scenarios")))
    refused(run("scenarios"), ["/lib/scenarios", "input/output error"])


@pytest.mark.parametrize(("name", "kind"), [("report.html", "dir"), ("summary.csv", "dir"),
                                             ("figures", "file"), ("comparison.csv", "dir")])
def test_an_output_of_the_wrong_kind_in_a_campaign(tiny, campaign, name, kind):
    out = campaign
    path = out / name
    shutil.rmtree(path) if path.is_dir() else path.unlink()
    path.mkdir() if kind == "dir" else path.write_text("x")
    refused(compare(tiny, out), [name])
    refused(run("report", out), [name])


def test_a_real_full_disk(tiny, tmp_path):
    mount = tmp_path / "small"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mount)],
                          capture_output=True)
    if done.returncode != 0:
        pytest.skip("cannot mount a small tmpfs here (not root)")
    try:
        result = run("run", tiny, "-c", "nominal", "-o", mount / "r")
        refused(result, ["no space left"])
        assert [p.name for p in mount.iterdir()] == []   # the staging folder is gone
    finally:
        subprocess.run(["umount", str(mount)], check=False)


# ------------------------------------------------------------------ streams and locale
def real(args, cwd, **kwargs):
    env = {k: v for k, v in os.environ.items() if k not in ("LC_ALL", "LANG", "PYTHONUTF8",
                                                            "PYTHONIOENCODING")}
    env.update(kwargs.pop("env", {}))
    return subprocess.run([DRMPC, *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=120, env=env | {"MPLBACKEND": "Agg"}, **kwargs)


def test_stdout_on_a_full_device(tmp_path):
    with open("/dev/full", "w") as full:
        done = subprocess.run([DRMPC, "scenarios"], stdout=full, stderr=subprocess.PIPE,
                              text=True, timeout=120)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert_one_line(done.stderr, ["error:", "stdout", "no space left"], "drmpc scenarios")


def test_stdout_closed(tmp_path):
    done = subprocess.run(f"{DRMPC} scenarios >&-", shell=True, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert_one_line(done.stderr, ["error:", "stdout is closed"], "drmpc scenarios")


def test_stdout_read_by_a_reader_that_leaves(tmp_path):
    done = subprocess.run(f"set -o pipefail; {DRMPC} scenarios | head -c 10",
                          shell=True, capture_output=True, text=True, timeout=120,
                          executable="/bin/bash")
    assert "Traceback" not in done.stderr and done.returncode in (0, 141), done.stderr


@pytest.mark.parametrize("env", [{"LC_ALL": "C", "PYTHONUTF8": "0"},
                                 {"PYTHONIOENCODING": "ascii"}, {"LC_ALL": "C"}],
                         ids=["c-locale", "ascii-io", "c-locale-utf8-mode"])
def test_a_non_ascii_out_in_a_poor_locale(tiny, tmp_path, env):
    done = real(["run", tiny, "-c", "nominal", "-o", tmp_path / "résumé", "--no-figures"],
                tmp_path, env=env)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr + done.stdout
    assert (tmp_path / "résumé" / "metrics.json").is_file()


def test_an_out_of_bytes_that_are_not_utf8(tiny, tmp_path):
    out = os.fsencode(tmp_path) + b"/bad\xff"
    done = subprocess.run([os.fsencode(DRMPC), b"run", os.fsencode(tiny), b"-c", b"nominal",
                           b"-o", out, b"--no-figures"], capture_output=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert os.path.isfile(out + b"/metrics.json")


# ------------------------------------------------------------------ unbounded work
def at_the_bounds(path: Path, duration: float = 3600.0) -> Path:
    """A scenario within every documented bound: 20,000 periods, horizon 100, 16 + 32."""
    import math

    edges = "\n".join(f"[[road.edges]]\nnormal = [{math.cos(a):.6f}, {math.sin(a):.6f}]\n"
                      "offset = 50.0" for a in (2 * math.pi * i / 16 for i in range(16)))
    obstacles = "\n".join(f"[[obstacles]]\ncenter = [{-20 + 1.25 * i:.2f}, 30.0]\n"
                          "radius = 0.5" for i in range(32))
    path.write_text(f"""name = "huge"
[start]
pose = [0.0, 0.0, 0.0]
[goal]
position = [20.0, 0.0]
[noise]
kind = "gaussian"
sigma = 0.01
[timing]
duration = {duration}
mpc_period = {duration / 20000}
h = {duration / 20000 / 10}
stop_at_goal = false
[controller]
horizon = 100
[road]
{edges}
{obstacles}
""")
    return path


def test_the_work_of_a_run_at_the_bounds_is_estimated():
    import tempfile

    from scenarios.loop.work import estimate_work
    from scenarios.schema.config import load_scenario

    with tempfile.TemporaryDirectory() as d:
        work = estimate_work(load_scenario(at_the_bounds(Path(d) / "huge.toml")))
    assert (work.periods, work.horizon, work.constraints) == (20000, 100, 48)
    assert work.units == 20000 * 100 * 48 and work.large
    assert "20000 periods x horizon 100 x 48 constraints" in work.describe()


def test_a_run_at_the_bounds_says_so_and_stops_at_its_timeout(tmp_path):
    import time

    scenario = at_the_bounds(tmp_path / "huge.toml")
    out = tmp_path / "r"
    start = time.monotonic()
    result = run("run", scenario, "-c", "nominal", "-o", out, "--no-figures",
                 "--run-timeout", "2")
    assert time.monotonic() - start < 120
    assert result.exit_code == 1, result.output
    assert "a large run: 20000 periods x horizon 100 x 48 constraints" in result.output
    assert_one_line(result.output, ["error:", "limit 2 s", "--run-timeout", "nothing was "
                                    "written"], "drmpc run")
    assert not out.exists()


@pytest.mark.parametrize("value", ["-1", "nan", "inf", "-inf"])
def test_run_timeout_must_be_seconds(tiny, tmp_path, value):
    refused(run("run", tiny, "-c", "nominal", "-o", tmp_path / "r", "--run-timeout", value),
            ["--run-timeout"])


@pytest.mark.parametrize("seeds", ["5,9223372036854775808", "9223372036854775807,"
                                   "9223372036854775808", "9223372036854775800:"
                                   "9223372036854775809"])
def test_compare_and_run_share_one_seed_rule(tiny, tmp_path, seeds):
    refused(run("compare", tiny, "--controllers", "nominal", "--seeds", seeds, "--scheduler",
                "synchronous", "--out", tmp_path / "c"), ["--seeds", "largest seed"])
    top = max(int(s) for s in seeds.replace(":", ",").split(","))
    assert run("run", tiny, "-c", "nominal", "-s", str(top), "-o", tmp_path / "r"
               ).exit_code == 2


def test_the_largest_seed_runs_in_both(tiny, tmp_path):
    top = str(2**63 - 1)
    assert run("run", tiny, "-c", "nominal", "-s", top, "-o", tmp_path / "r",
               "--no-figures").exit_code == 0
    result = run("compare", tiny, "--controllers", "nominal", "--seeds", top + ",",
                 "--scheduler", "synchronous", "--out", tmp_path / "c")
    assert result.exit_code == 0, result.output


# ------------------------------------------------------------------ threads
def test_one_controller_shared_by_two_threads_is_refused_clearly():
    from drmpc import ConcurrentUseError, DRMPCError
    from scenarios.loop.closed_loop import closed_loop
    from scenarios.loop.controllers import build_controller
    from scenarios.schema.config import load_scenario

    sc = load_scenario("three_zones")
    sc = sc.model_copy(update={"timing": sc.timing.model_copy(update={"duration": 1.0})})
    built = build_controller("drmpc", sc, seed=0)
    errors: list[BaseException] = []
    barrier = threading.Barrier(3)

    def loop(seed):
        barrier.wait()
        try:
            for _ in range(3):
                closed_loop(sc, built, seed)
        except BaseException as err:  # noqa: BLE001
            errors.append(err)

    threads = [threading.Thread(target=loop, args=(s,)) for s in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(300)
    assert errors, "three closed loops on one controller never overlapped"
    assert all(isinstance(e, ConcurrentUseError) and isinstance(e, DRMPCError)
               for e in errors), errors
    assert "not shared between threads" in str(errors[0])


def test_one_controller_per_thread_is_fine():
    from scenarios.loop.closed_loop import closed_loop
    from scenarios.loop.controllers import build_controller
    from scenarios.schema.config import load_scenario

    sc = load_scenario("three_zones")
    sc = sc.model_copy(update={"timing": sc.timing.model_copy(update={"duration": 1.0})})
    results, errors = {}, []

    def loop(seed):
        try:
            results[seed] = closed_loop(sc, build_controller("drmpc", sc, seed=seed), seed)
        except BaseException as err:  # noqa: BLE001
            errors.append(err)

    threads = [threading.Thread(target=loop, args=(s,)) for s in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(300)
    assert not errors and len(results) == 2
    alone = closed_loop(sc, build_controller("drmpc", sc, seed=1), 1)
    assert (alone.x == results[1].x).all()     # no thread disturbed another's loop
