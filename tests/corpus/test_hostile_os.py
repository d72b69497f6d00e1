"""Third hostile corpus, class "OS errors, environment and foreign files" (``reproduce-paper``
and ``learn`` overwrote a ``summary.csv`` or ``alpha.csv`` of the user's; they refuse now).

Written from the user's side (issue 21). In process: ``drmpc export`` of a run whose files
are a pipe, ``/dev/zero`` or JSON with a repeated key (export hung on the first two and
accepted the third), into a folder holding the user's files (export deleted the whole
folder with them), and ``drmpc learn`` into a folder holding a file of its names (it was
overwritten). As real processes (the streams and the locale are the process's): ``drmpc
run > /dev/full`` (it ended as "a defect of drmpc", exit 1) and ``drmpc compare`` into a
non-ASCII ``--out`` under ``LC_ALL=C`` without UTF-8 mode (a ``UnicodeEncodeError``
traceback from pyarrow's path, ``write_text``'s ASCII default and rich's stdout).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hostile_kit import SCENARIO, app, assert_refused, fingerprint, runner  # noqa: E402

DRMPC = str(Path(sys.executable).with_name("drmpc"))


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("os")
    (root / "tiny.toml").write_text(SCENARIO)
    result = runner.invoke(app, ["run", str(root / "tiny.toml"), "-c", "nominal", "-o",
                                 str(root / "run"), "--no-figures"])
    assert result.exit_code == 0, result.output
    return root / "run"


def copy_run(run_dir, tmp_path):
    r = tmp_path / "r"
    shutil.copytree(run_dir, r)
    return r


def replace(path, how):
    path.unlink()
    if how == "fifo":
        os.mkfifo(path)
    else:
        path.symlink_to(how)


EXPORTS = [
    ("result-json-a-pipe", lambda r: replace(r / "result.json", "fifo"), ["result.json", "pipe"]),
    ("result-json-dev-zero", lambda r: replace(r / "result.json", "/dev/zero"),
     ["result.json", "device"]),
    ("result-npz-a-pipe", lambda r: replace(r / "result.npz", "fifo"),
     ["result.npz", "regular"]),
    ("result-json-repeated-key", lambda r: (r / "result.json").write_text(
        (r / "result.json").read_text().replace('"seed": 0', '"seed": 0, "seed": 5', 1)),
     ["result.json", "twice"]),
]


@pytest.mark.parametrize(("tamper", "needles"), [c[1:] for c in EXPORTS],
                         ids=[c[0] for c in EXPORTS])
def test_export_of_a_trapped_run_is_refused_without_hanging(run_dir, tmp_path, tamper, needles):
    r = copy_run(run_dir, tmp_path)
    tamper(r)
    result = runner.invoke(app, ["export", str(r), "-o", str(tmp_path / "bag")])
    assert_refused(result, needles, "drmpc export")
    assert not (tmp_path / "bag").exists()


@pytest.mark.parametrize("foreign", [["notes.txt"], ["metadata.yaml", "bag.mcap"]])
def test_export_never_replaces_a_folder_of_the_users(run_dir, tmp_path, foreign):
    bag = tmp_path / "bag"
    bag.mkdir()
    for name in foreign:
        (bag / name).write_text("mine")
    before = fingerprint(bag)
    result = runner.invoke(app, ["export", str(run_dir), "-o", str(bag)])
    assert_refused(result, ["--out", foreign[0], "not a bag written by drmpc"], "drmpc export")
    assert fingerprint(bag) == before
    bag_of_drmpc = tmp_path / "ours"          # its own earlier bag is replaced, as before
    for _ in range(2):
        result = runner.invoke(app, ["export", str(run_dir), "-o", str(bag_of_drmpc)])
        assert result.exit_code == 0, result.output
    assert (bag_of_drmpc / "metadata.yaml").is_file()


def test_learn_never_overwrites_a_file_it_did_not_write(tmp_path):
    t = np.arange(300) * 1e-3
    rows = np.column_stack([t, 0.75 * t, 0 * t, 0 * t, 5 + 0 * t, 5 + 0 * t])
    np.savetxt(tmp_path / "log.csv", rows, delimiter=",", header="t,x,y,theta,v_left,v_right",
               comments="", fmt="%.6f")
    (tmp_path / "robot.toml").write_text("[robot]\nr = 0.15\nR = 0.4\n[timing]\nh = 0.001\n"
                                         "mpc_period = 0.05\n[learner]\nT0 = 100\n"
                                         "sigma = 5e-4\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / "alpha.csv").write_text("mine")
    args = ["learn", str(tmp_path / "log.csv"), "--robot", str(tmp_path / "robot.toml"), "-o",
            str(out), "--no-figures"]
    result = runner.invoke(app, args)
    assert_refused(result, ["--out", "alpha.csv", "drmpc learn"], "drmpc learn")
    assert (out / "alpha.csv").read_text() == "mine" and sorted(os.listdir(out)) == ["alpha.csv"]
    assert not [p for p in tmp_path.iterdir() if "partial" in p.name]
    (out / "alpha.csv").unlink()
    for _ in range(2):                          # its own earlier outputs are replaced
        result = runner.invoke(app, args)
        assert result.exit_code == 0, result.output


def _env(**extra):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("LC_", "PYTHONUTF8"))}
    env.update(MPLBACKEND="Agg", **extra)
    return env


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full on this system")
def test_run_with_stdout_on_a_full_device_is_one_line_and_writes_nothing(tmp_path):
    (tmp_path / "tiny.toml").write_text(SCENARIO)
    with open("/dev/full", "w") as full:
        proc = subprocess.run([DRMPC, "run", str(tmp_path / "tiny.toml"), "-o",
                               str(tmp_path / "out"), "--no-figures"], stdout=full,
                              stderr=subprocess.PIPE, text=True, env=_env(), timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "error: stdout: no space left on the device" in proc.stderr
    assert "Traceback" not in proc.stderr and "defect" not in proc.stderr
    assert not (tmp_path / "out").exists()


def test_compare_into_a_non_ascii_out_under_the_c_locale(tmp_path):
    (tmp_path / "tiny.toml").write_text(SCENARIO)
    out = os.fsencode(tmp_path) + "/résultats".encode()
    proc = subprocess.run([DRMPC, "compare", str(tmp_path / "tiny.toml"), "--scheduler",
                           "synchronous", "--seeds", "1", "--controllers", "nominal", "-o",
                           out], capture_output=True, env=_env(LC_ALL="C", LANG="C",
                                                               PYTHONUTF8="0", COLUMNS="100"),
                          timeout=300)
    stderr = proc.stderr.decode("utf-8", "replace")
    assert proc.returncode == 0, stderr
    assert "Traceback" not in stderr
    for name in ("summary.csv", "summary.parquet", "comparison.md", "report.md", "report.html"):
        assert os.path.isfile(out + b"/" + name.encode()), name
    assert out in proc.stdout            # the path printed as its own bytes


def test_the_stream_error_handler_keeps_path_bytes_and_escapes_the_rest():
    from scenarios.io.exits import ESCAPE

    text = "Δ " + os.fsdecode(b"r\xc3\xa9") if sys.getfilesystemencoding() == "ascii" \
        else "Δ r\udcc3\udca9"
    assert text.encode("ascii", ESCAPE) == b"\\u0394 r\xc3\xa9"


def test_reproduce_paper_never_overwrites_a_summary_it_did_not_write(tmp_path):
    out = tmp_path / "paper"
    out.mkdir()
    (out / "summary.csv").write_text("mine")
    args = ["reproduce-paper", "--out", str(out), "--seconds", "0.3", "--seeds", "1",
            "--modes", "default", "--no-figures"]
    result = runner.invoke(app, args)
    assert_refused(result, ["--out", "summary.csv", "reproduce-paper"], "reproduce-paper")
    assert sorted(os.listdir(out)) == ["summary.csv"] and (out / "summary.csv").read_text() \
        == "mine"
    (out / "summary.csv").unlink()
    for _ in range(2):                          # its own earlier outputs are replaced
        result = runner.invoke(app, args)
        assert result.exit_code == 0, result.output
