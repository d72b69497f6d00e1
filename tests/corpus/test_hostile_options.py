"""Third hostile corpus, class "command-line options": every command's options, misused.

Written from the user's side (issue 21): out-of-range, empty, huge, repeated and conflicting
values of the options of ``drmpc run``, ``compare``, ``report``, ``learn``, ``export`` and
``reproduce-paper``, run in process. What must hold: exit code 2 with one error line naming
the option (or the file), no traceback, and nothing written where the user's files are.
Regression of this pass: ``--out ""`` (an unset shell variable) was read as ``.`` and the
command wrote into the current folder.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hostile_kit import (  # noqa: E402
    SCENARIO,
    app,
    assert_refused,
    fingerprint,
    make_victim,
    runner,
)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A scenario file, a finished run folder and a drive log with its robot file."""
    import numpy as np

    root = tmp_path_factory.mktemp("options")
    (root / "tiny.toml").write_text(SCENARIO)
    result = runner.invoke(app, ["run", str(root / "tiny.toml"), "-c", "nominal", "-o",
                                 str(root / "run"), "--no-figures"])
    assert result.exit_code == 0, result.output
    t = np.arange(400) * 1e-3
    rows = np.column_stack([t, 0.75 * t, 0 * t, 0 * t, 5 + 0 * t, 5 + 0 * t])
    np.savetxt(root / "log.csv", rows, delimiter=",", header="t,x,y,theta,v_left,v_right",
               comments="", fmt="%.6f")
    (root / "robot.toml").write_text("[robot]\nr = 0.15\nR = 0.4\n[timing]\nh = 0.001\n"
                                     "mpc_period = 0.05\n[learner]\nT0 = 100\nsigma = 5e-4\n")
    return root


R = ["run", "{tiny}", "-o", "{wd}/out", "--no-figures"]
CM = ["compare", "{tiny}", "--scheduler", "synchronous", "-o", "{wd}/cmp", "--controllers",
      "nominal"]
LEARN = ["learn", "{files}/log.csv", "--robot", "{files}/robot.toml", "--no-figures"]

# (id, arguments, words of the error line)
CASES = [
    ("run-seed-negative", R + ["-s", "-1"], ["--seed"]),
    ("run-seed-2-to-the-64", R + ["-s", str(2**64)], ["--seed"]),
    ("run-seed-fraction", R + ["-s", "1.5"], ["--seed"]),
    ("run-seed-empty", R + ["-s", ""], ["--seed"]),
    ("run-controller-unknown", R + ["-c", "magic"], ["magic"]),
    ("run-controller-empty", R + ["-c", ""], []),
    ("run-controller-a-path", R + ["-c", "../../home"], ["controller"]),
    ("run-timeout-negative", R + ["--run-timeout", "-1"], ["--run-timeout"]),
    ("run-timeout-nan", R + ["--run-timeout", "nan"], ["--run-timeout"]),
    ("run-out-empty", ["run", "{tiny}", "-o", "", "--no-figures"], ["--out", "empty"]),
    ("run-out-blank", ["run", "{tiny}", "-o", "   ", "--no-figures"], ["--out", "empty"]),
    ("run-out-a-users-file", ["run", "{tiny}", "-o", "{home}/precious.txt"], ["precious.txt"]),
    ("run-out-under-a-file", ["run", "{tiny}", "-o", "{home}/precious.txt/sub"],
     ["precious.txt"]),
    ("run-out-holds-a-users-metrics", ["run", "{tiny}", "-o", "{home}", "--no-figures"],
     ["metrics.json"]),
    ("run-scenario-missing", ["run", "{wd}/nope.toml", "-o", "{wd}/out"], ["nope.toml"]),
    ("run-scenario-a-folder", ["run", "{home}", "-o", "{wd}/out"], ["home"]),
    ("run-scenario-dev-zero", ["run", "/dev/zero", "-o", "{wd}/out"], ["/dev/zero"]),
    ("run-scenario-a-pipe", ["run", "{wd}/pipe.toml", "-o", "{wd}/out"], ["pipe.toml"]),
    ("run-scenario-unknown-name", ["run", "no_such_scenario", "-o", "{wd}/out"],
     ["no_such_scenario"]),
    ("run-two-scenarios", ["run", "{tiny}", "{tiny}", "-o", "{wd}/out"], []),
    ("run-bag-of-a-bicycle", ["run", "bicycle_sand", "-o", "{wd}/out", "--bag"], ["bicycle"]),
    ("compare-seeds-zero", CM + ["--seeds", "0"], ["--seeds"]),
    ("compare-seeds-negative", CM + ["--seeds", "-3"], ["--seeds"]),
    ("compare-seeds-reversed-range", CM + ["--seeds", "5:2"], ["--seeds"]),
    ("compare-seeds-beyond-2-to-the-63", CM + ["--seeds", "9223372036854775808,1"],
     ["--seeds"]),
    ("compare-seeds-garbage", CM + ["--seeds", "1,,x"], ["--seeds"]),
    ("compare-seeds-empty", CM + ["--seeds", ""], ["--seeds"]),
    ("compare-seeds-fraction", CM + ["--seeds", "1.5"], ["--seeds"]),
    ("compare-seeds-100-billion", CM + ["--seeds", "0:100000000000"], []),
    ("compare-controllers-empty", CM[:-1] + [""], ["--controllers"]),
    ("compare-controllers-commas", CM[:-1] + [",,,"], ["--controllers"]),
    ("compare-controllers-unknown", CM[:-1] + ["nominal,magic"], ["magic"]),
    ("compare-betas-zero", CM + ["--seeds", "1", "--betas", "0"], ["--betas"]),
    ("compare-betas-nan", CM + ["--seeds", "1", "--betas", "nan"], ["--betas"]),
    ("compare-betas-one", CM + ["--seeds", "1", "--betas", "1"], ["--betas"]),
    ("compare-run-risks-nan", CM + ["--seeds", "1", "--run-risks", "nan"], ["--run-risks"]),
    ("compare-clearances-negative", CM + ["--seeds", "1", "--clearances", "-0.1"],
     ["--clearances"]),
    ("compare-workers-zero", CM + ["--workers", "0"], ["--workers"]),
    ("compare-max-runs-exceeded", CM + ["--seeds", "100", "--max-runs", "5"], ["--max-runs"]),
    ("compare-59-run-risks", CM + [
        "--seeds", "10", "--betas", ",".join(f"0.{i:02d}" for i in range(1, 60)),
        "--run-risks", ",".join(f"0.{i:02d}" for i in range(1, 60))], ["--run-risks"]),
    ("compare-variants-beyond-max-runs", CM[:-1] + [
        "drmpc", "--seeds", "1000", "--betas", ",".join(f"0.{i:02d}" for i in range(1, 16))],
     ["--max-runs", "15000"]),
    ("compare-scheduler-garbage", CM + ["--seeds", "1", "--scheduler", "not a url"],
     ["--scheduler"]),
    ("compare-run-timeout-negative", CM + ["--seeds", "1", "--run-timeout", "-5"],
     ["--run-timeout"]),
    ("compare-scenario-missing", ["compare", "{wd}/none.toml", "--scheduler", "synchronous",
                                  "-o", "{wd}/cmp"], ["none.toml"]),
    ("compare-scenario-a-pipe", ["compare", "{wd}/pipe.toml", "--scheduler", "synchronous",
                                 "-o", "{wd}/cmp"], ["pipe.toml"]),
    ("compare-out-empty", CM[:4] + ["-o", "", "--seeds", "1"], ["--out", "empty"]),
    ("compare-out-holds-a-users-summary", CM[:4] + ["-o", "{home}", "--seeds", "1"],
     ["summary.csv"]),
    ("report-missing", ["report", "{wd}/nothing"], ["nothing"]),
    ("report-a-file", ["report", "{home}/precious.txt"], ["precious.txt"]),
    ("report-an-empty-folder", ["report", "{wd}/empty"], ["empty"]),
    ("report-a-run-folder", ["report", "{files}/run"], ["run"]),
    ("report-a-users-folder", ["report", "{home}"], ["home"]),
    ("reproduce-seconds-zero", ["reproduce-paper", "--out", "{wd}/p", "--seconds", "0"],
     ["--seconds"]),
    ("reproduce-seconds-nan", ["reproduce-paper", "--out", "{wd}/p", "--seconds", "nan"],
     ["--seconds"]),
    ("reproduce-seconds-1e12", ["reproduce-paper", "--out", "{wd}/p", "--seconds", "1e12"],
     ["--seconds"]),
    ("reproduce-modes-unknown", ["reproduce-paper", "--out", "{wd}/p", "--modes", "fast"],
     ["--modes"]),
    ("reproduce-modes-empty", ["reproduce-paper", "--out", "{wd}/p", "--modes", ""],
     ["--modes"]),
    ("reproduce-out-empty", ["reproduce-paper", "--out", "", "--seconds", "0.5"],
     ["--out", "empty"]),
    ("learn-out-empty", LEARN + ["-o", ""], ["--out", "empty"]),
    ("learn-max-gap-negative", LEARN + ["-o", "{wd}/l", "--max-gap", "-1"], ["--max-gap"]),
    ("learn-max-gap-nan", LEARN + ["-o", "{wd}/l", "--max-gap", "nan"], ["--max-gap"]),
    ("learn-robot-a-pipe", ["learn", "{files}/log.csv", "--robot", "{wd}/pipe.toml", "-o",
                            "{wd}/l"], ["pipe.toml"]),
    ("learn-robot-dev-zero", ["learn", "{files}/log.csv", "--robot", "/dev/zero", "-o",
                              "{wd}/l"], ["/dev/zero"]),
    ("learn-out-a-device", LEARN + ["-o", "/dev/null"], ["/dev/null"]),
    ("export-not-a-run", ["export", "{home}"], ["home"]),
    ("export-out-a-users-file", ["export", "{files}/run", "-o", "{home}/precious.txt"],
     ["precious.txt"]),
    ("export-out-empty", ["export", "{files}/run", "-o", ""], ["--out", "empty"]),
    ("unknown-option", ["--frobnicate"], ["--frobnicate"]),
    ("unknown-command", ["frobnicate"], ["frobnicate"]),
]


@pytest.mark.parametrize(("args", "needles"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_a_misused_option_is_refused_by_name_and_nothing_is_written(files, tmp_path, args,
                                                                    needles, monkeypatch):
    home = make_victim(tmp_path)
    (tmp_path / "empty").mkdir()
    os.mkfifo(tmp_path / "pipe.toml")
    monkeypatch.chdir(tmp_path)        # an empty --out must not write here either
    names = {"tiny": str(files / "tiny.toml"), "wd": str(tmp_path), "home": str(home),
             "files": str(files)}
    argv = [a.format(**names) for a in args]
    before = fingerprint(tmp_path)
    result = runner.invoke(app, argv)
    assert_refused(result, needles, " ".join(argv)[:80])
    assert fingerprint(tmp_path) == before


def test_an_empty_out_is_refused_by_every_command_that_writes(files, tmp_path, monkeypatch):
    """The regression alone: ``-o ""`` wrote the run's files into the current folder."""
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, ["run", str(files / "tiny.toml"), "-o", "", "--no-figures"])
    assert result.exit_code == 2 and "an empty path" in result.output
    assert list(tmp_path.iterdir()) == []
    from scenarios.cli.out_option import out_path

    assert out_path(Path("results/run")) == Path("results/run")   # a default passes
    assert out_path("a b") == Path("a b")
    shutil.rmtree(tmp_path, ignore_errors=True)
