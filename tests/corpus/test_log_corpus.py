"""The bad-log corpus: every case ends in one error line (exit code 2), and nothing is written.

The cases are those of ``make_log_corpus.py`` (at least 40), written at test time into a
folder of their own and run through ``drmpc learn`` in process (typer's CliRunner). Each must
exit with code 2 and print one line on stderr that names the file (or the option) and holds
the case's fragments; no traceback; the case's folder is left as it was (no ``out`` folder,
no staging folder; the probe of ``--out``, a folder made and removed in its parent, is not
counted: only the folders' names, and the files' sizes and times, are compared).
"""

import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from scenarios.cli import app

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from corpus_checks import assert_one_line, error_lines, snapshot  # noqa: E402
from make_log_corpus import CASES, write_case  # noqa: E402

runner = CliRunner()


def contents(root: Path) -> dict:
    """Every folder (by name) and file (size, modification time) under ``root``."""
    return {k: v if not v[0] else "folder" for k, v in snapshot(root).items()}


def test_the_corpus_has_at_least_40_cases_with_distinct_ids():
    ids = [c.id for c in CASES]
    assert len(ids) >= 40 and len(set(ids)) == len(ids)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_log_is_refused_in_one_line(case, tmp_path):
    log, robot = write_case(case, tmp_path / "case")
    out = tmp_path / "case" / "out"
    before = contents(tmp_path)
    result = runner.invoke(app, ["learn", str(log), "--robot", str(robot), "--out", str(out),
                                 *case.args])
    assert result.exit_code == 2, (case.id, result.output, result.exception)
    needles = ["error: "] + [n.format(log=log, robot=robot) for n in case.expect]
    assert_one_line(result.stderr, needles, case.id)
    assert len(error_lines(result.stderr)) == 1, result.stderr
    assert contents(tmp_path) == before, f"{case.id}: something was written"


@pytest.mark.parametrize("case_id", ["csv-nan-x", "bag-text-mcap", "robot-no-sigma"])
def test_bad_log_through_the_real_console_script(case_id, tmp_path):
    import shutil
    import subprocess

    drmpc = shutil.which("drmpc") or str(Path(sys.executable).with_name("drmpc"))
    case = next(c for c in CASES if c.id == case_id)
    log, robot = write_case(case, tmp_path / "case")
    before = contents(tmp_path)
    proc = subprocess.run([drmpc, "learn", str(log), "--robot", str(robot), "--out",
                           str(tmp_path / "case" / "out"), *case.args],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert_one_line(proc.stderr, ["error: "] + [n.format(log=log, robot=robot)
                                               for n in case.expect], case_id)
    assert len(error_lines(proc.stderr)) == 1, proc.stderr
    assert contents(tmp_path) == before
