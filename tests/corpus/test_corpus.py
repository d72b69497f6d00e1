"""The reliability corpus: malformed scenario files and command-line misuses.

For every case: exit code 2, one line on stderr that names the file and the field (or the
option) and what is wrong, no traceback, and nothing written. Every case runs in process
through the command line (``drmpc run`` and ``drmpc compare`` for the files); a
representative subset also runs as a real ``drmpc`` subprocess.
"""

import http.server
import os
import shutil
import socket
import socketserver
import subprocess
import sys
import threading
import tomllib
from pathlib import Path

import pytest
from typer.testing import CliRunner

from scenarios.cli import app
from scenarios.errors import ScenarioError
from scenarios.schema.config import load_scenario

HERE = Path(__file__).resolve().parent
SCENARIO_DIR = HERE / "scenarios"
SCENARIO_CASES = tomllib.loads((SCENARIO_DIR / "index.toml").read_text())["case"]
CLI_CASES = tomllib.loads((HERE / "cli" / "cases.toml").read_text())["case"]

sys.path.insert(0, str(HERE))
from corpus_checks import assert_one_line, snapshot  # noqa: E402

DRMPC = shutil.which("drmpc") or str(Path(sys.executable).with_name("drmpc"))

TINY = """\
name = "tiny"
[start]
pose = [0.0, 0.0, 0.0]
[goal]
position = [{goal}, 0.0]
[noise]
kind = "gaussian"
sigma = 0.5
[timing]
duration = 0.1
"""

runner = CliRunner()


# ------------------------------------------------------------------------- helpers
class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@pytest.fixture(scope="module")
def services():
    """A plain HTTP server, a banner service and a closed port (addresses)."""
    httpd = socketserver.TCPServer(("127.0.0.1", 0), _Quiet)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    banner = socket.socket()
    banner.bind(("127.0.0.1", 0))
    banner.listen()

    def greet():
        while True:
            try:
                conn, _ = banner.accept()
            except OSError:
                return
            with conn:
                conn.sendall(b"SSH-2.0-OpenSSH_9.6\r\n")

    threading.Thread(target=greet, daemon=True).start()
    probe = socket.socket()
    probe.bind(("127.0.0.1", 0))
    closed = probe.getsockname()[1]
    probe.close()
    yield {"http": f"tcp://127.0.0.1:{httpd.server_address[1]}",
           "banner": f"tcp://127.0.0.1:{banner.getsockname()[1]}",
           "closed": f"tcp://127.0.0.1:{closed}"}
    httpd.shutdown()
    httpd.server_close()
    banner.close()


@pytest.fixture
def sandbox(tmp_path, monkeypatch, services):
    """A working folder with the placeholders of ``cli/cases.toml``."""
    work = tmp_path / "work"
    work.mkdir()
    (work / "tiny.toml").write_text(TINY.format(goal=2.0))
    (work / "twin").mkdir()
    (work / "twin" / "tiny.toml").write_text(TINY.format(goal=3.0))
    (work / "afile").write_text("not a folder\n")
    (work / "empty").mkdir()
    (work / "badjson").mkdir()
    (work / "badjson" / "campaign.json").write_text('{"format": 1, "runs": [')
    if os.geteuid() == 0:
        ro = Path("/sys/drmpc-corpus")  # read-only even for root
    else:
        ro = work / "readonly"
        ro.mkdir()
        ro.chmod(0o555)
    monkeypatch.chdir(work)
    values = {"tiny": str(work / "tiny.toml"), "twin": str(work / "twin" / "tiny.toml"),
              "out": str(work / "out"), "file": str(work / "afile"),
              "ro": str(ro), "empty": str(work / "empty"), "badjson": str(work / "badjson"),
              **services}
    yield work, values
    if ro.parent == work:
        ro.chmod(0o755)


def fill(text: str, values: dict) -> str:
    for key, value in values.items():
        text = text.replace("{" + key + "}", value)
    return text


# ------------------------------------------------------------------------- the corpus
def test_the_corpus_is_complete_and_reproducible():
    """>= 100 files, each listed once in the index; the generator writes exactly them."""
    sys.path.insert(0, str(HERE))
    from make_corpus import generate

    files = {p.relative_to(SCENARIO_DIR).as_posix() for p in SCENARIO_DIR.rglob("*.toml")}
    listed = [c["file"] for c in SCENARIO_CASES]
    assert len(listed) == len(set(listed)) >= 100
    assert files - {"index.toml"} == set(listed)
    generated = generate()
    assert set(generated) == files
    for rel, content in generated.items():
        assert (SCENARIO_DIR / rel).read_bytes() == content, rel
    assert len(CLI_CASES) >= 30 and len({c["id"] for c in CLI_CASES}) == len(CLI_CASES)


@pytest.mark.parametrize("case", SCENARIO_CASES, ids=[c["file"] for c in SCENARIO_CASES])
def test_malformed_scenario_file(case, sandbox):
    work, _ = sandbox
    path = SCENARIO_DIR / case["file"]
    field = "" if case["field"] == "-" else f"field '{case['field']}'"
    # the loader: one line names the file, the field and the problem
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert_one_line(str(err.value), [str(path), field, case["message"]], case["file"])
    # the command line: exit code 2, the same line, no traceback, nothing written
    before = snapshot(work)
    for args in (["run", str(path), "-o", str(work / "out")],
                 ["compare", str(path), "--seeds", "2", "--scheduler", "synchronous",
                  "--out", str(work / "out")]):
        result = runner.invoke(app, args)
        assert result.exit_code == 2, (args, result.output, result.exception)
        assert result.exception is None or isinstance(result.exception, SystemExit)
        assert_one_line(result.stderr, ["error: ", str(path), field, case["message"]],
                        f"{args[0]} {case['file']}")
        assert snapshot(work) == before, f"{args[0]} {case['file']} wrote something"


@pytest.mark.parametrize("case", CLI_CASES, ids=[c["id"] for c in CLI_CASES])
def test_command_line_misuse(case, sandbox):
    work, values = sandbox
    args = [fill(a, values) for a in case["args"]]
    expect = [fill(e, values) for e in case["expect"]]
    before = snapshot(work)
    result = runner.invoke(app, args)
    assert result.exit_code == 2, (args, result.output, result.exception)
    assert result.exception is None or isinstance(result.exception, SystemExit)
    assert_one_line(result.stderr, expect, case["id"])
    assert snapshot(work) == before, f"{case['id']} wrote something"
    assert not Path(values["out"]).exists()


# a representative subset as real processes: exit status, stderr and the file system as a
# user sees them (one file per class, and the misuses that involve sockets or devices)
SUBPROCESS_FILES = ["nonfinite/timing-duration-minus-inf.toml",
                    "strict/controller-horizon-bool.toml", "bounds/obstacles-10000.toml",
                    "geometry/goal-outside-road-no-path.toml",
                    "names/name-climb.toml", "structure/misspelt-field.toml",
                    "files/deeply-nested.toml"]
SUBPROCESS_CLI = ["compare-scheduler-plain-http-server", "compare-scheduler-non-dask-service",
                  "compare-controllers-only-commas", "run-out-read-only",
                  "run-scenario-is-a-device"]


def _run_drmpc(args, cwd):
    return subprocess.run([DRMPC, *args], cwd=cwd, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "COLUMNS": "80"})


@pytest.mark.parametrize("rel", SUBPROCESS_FILES)
def test_malformed_scenario_file_in_a_real_process(rel, sandbox):
    work, _ = sandbox
    case = next(c for c in SCENARIO_CASES if c["file"] == rel)
    path = SCENARIO_DIR / rel
    field = "" if case["field"] == "-" else f"field '{case['field']}'"
    before = snapshot(work)
    proc = _run_drmpc(["run", str(path)], work)  # default --out results/run, in cwd
    assert proc.returncode == 2, proc.stderr
    assert_one_line(proc.stderr, ["error: ", str(path), field, case["message"]], rel)
    assert proc.stdout == "" and snapshot(work) == before


@pytest.mark.parametrize("case_id", SUBPROCESS_CLI)
def test_command_line_misuse_in_a_real_process(case_id, sandbox):
    work, values = sandbox
    case = next(c for c in CLI_CASES if c["id"] == case_id)
    before = snapshot(work)
    proc = _run_drmpc([fill(a, values) for a in case["args"]], work)
    assert proc.returncode == 2, proc.stderr
    assert_one_line(proc.stderr, [fill(e, values) for e in case["expect"]], case_id)
    assert snapshot(work) == before
