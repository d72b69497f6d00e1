"""Ctrl-C (SIGINT to the whole process group, as a terminal sends it) at awkward moments.

The command must exit with code 130 without a traceback on the terminal and leave no
process behind; a resumed campaign then completes.
"""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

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


def group_alive(pgid: int) -> list[int]:
    alive = []
    for p in psutil.process_iter(["pid"]):
        try:
            if os.getpgid(p.pid) == pgid and p.status() != psutil.STATUS_ZOMBIE:
                alive.append(p.pid)
        except (ProcessLookupError, psutil.NoSuchProcess):
            continue
    return alive


def interrupt(args, cwd, when, timeout=120):
    """Start ``drmpc args``, wait until ``when()`` is true, send SIGINT to its group."""
    p = subprocess.Popen([DRMPC, *args], cwd=cwd, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + timeout
    while not when() and p.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert p.poll() is None, "finished before the moment to interrupt it"
    os.killpg(p.pid, signal.SIGINT)
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        raise AssertionError("hang after Ctrl-C") from None
    for _ in range(100):  # workers may take a moment to go
        if not group_alive(p.pid):
            break
        time.sleep(0.1)
    return p.returncode, out, err, group_alive(p.pid)


@pytest.mark.parametrize("delay", [0.0, 0.5, 1.5])
def test_ctrl_c_while_the_local_cluster_starts(tmp_path, delay):
    (tmp_path / "tiny.toml").write_text(TINY)
    out = tmp_path / "out"
    log = out / "workers.log"  # opened just before the cluster starts

    def started():
        if not log.exists():
            return False
        started.t = getattr(started, "t", time.monotonic())
        return time.monotonic() - started.t >= delay

    args = ["compare", "tiny.toml", "--controllers", "nominal", "--seeds", "2", "--workers",
            "2", "--out", str(out)]
    code, _, err, left = interrupt(args, tmp_path, started)
    assert code == 130, err
    assert "Traceback" not in err and "interrupted" in err, err
    assert left == [], f"processes left behind: {left}"
    resumed = subprocess.run([DRMPC, *args[:-2], "--scheduler", "synchronous", "--out",
                              str(out)], cwd=tmp_path, capture_output=True, text=True,
                             timeout=300)
    assert resumed.returncode == 0, resumed.stderr


def test_ctrl_c_during_a_single_run(tmp_path):
    (tmp_path / "long.toml").write_text(
        TINY.replace("duration = 0.2", "duration = 900.0\nstop_at_goal = false"))
    out = tmp_path / "run"
    start = time.monotonic()

    def running():  # imports and the build take 2-4 s; 900 s of driving takes far longer than 8 s
        return time.monotonic() - start > 8.0

    code, _, err, left = interrupt(["run", "long.toml", "-c", "nominal", "-o", str(out)],
                                   tmp_path, running)
    assert code == 130 and "Traceback" not in err and "interrupted" in err, err
    assert left == [] and not out.exists()
