"""Ctrl-C (SIGINT to the whole process group, as a terminal sends it) at awkward moments.

The command must exit with code 130 without a traceback on the terminal and leave no
process behind; a resumed campaign then completes.

The children get the default SIGINT disposition whatever the test runner inherited: a suite
started as a background job of a shell (``pytest ... &``, ``nohup``) has SIGINT ignored, and
a child would inherit that and never see the Ctrl-C (issue 21). Each test also runs beside a
CPU hog, so that the moments chosen hold on a loaded machine; the moments are measured in
the child's CPU time or by files it writes, not in wall time alone.
``benchmarks/interrupt_repeat.py`` runs this file many times, in the foreground and as a
background job, and prints the counts.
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


def _default_sigint() -> None:
    """In the child, before exec: SIGINT to its default (Python then installs its handler)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.fixture(autouse=True)
def cpu_hog():
    """A process that spins on one core for the length of the test (load)."""
    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"],
                           start_new_session=True)
    yield hog
    hog.kill()
    hog.wait()


def test_children_get_the_default_sigint_even_if_the_runner_ignores_it():
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)   # as in a background job
    try:
        code = ("import signal; h = signal.getsignal(signal.SIGINT); "
                "print(h is signal.default_int_handler)")
        inherited = subprocess.run([sys.executable, "-c", code], capture_output=True,
                                   text=True, timeout=60)
        ours = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              timeout=60, preexec_fn=_default_sigint)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert inherited.stdout.strip() == "False"     # the trap this file avoids
    assert ours.stdout.strip() == "True"


def interrupt(args, cwd, when, timeout=120):
    """Start ``drmpc args``, wait until ``when(p)`` is true, send SIGINT to its group."""
    p = subprocess.Popen([DRMPC, *args], cwd=cwd, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, start_new_session=True,
                         preexec_fn=_default_sigint)
    deadline = time.monotonic() + timeout
    while not when(p) and p.poll() is None and time.monotonic() < deadline:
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

    def started(_p):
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
    def running(p):  # imports and the build take 2-4 s of CPU; 900 s of driving far more
        try:
            cpu = psutil.Process(p.pid).cpu_times()
        except psutil.NoSuchProcess:
            return False
        return cpu.user + cpu.system > 6.0

    code, _, err, left = interrupt(["run", "long.toml", "-c", "nominal", "-o", str(out)],
                                   tmp_path, running)
    assert code == 130 and "Traceback" not in err and "interrupted" in err, err
    assert left == [] and not out.exists()
