"""Shared pieces of the third hostile corpus (``test_hostile_{manifest,rundirs,...}.py``).

A small real campaign (``drmpc compare`` of a 2 s scenario, 2 controllers x 2 seeds) is
built once per module; every case copies it, tampers with the copy and checks what the user
gets. Beside each copy is a folder of the user's own files (the victim), which no case may
change.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path

from typer.testing import CliRunner

from scenarios.cli import app

runner = CliRunner()

SCENARIO = """\
name = "tiny"
description = "tiny"
[road]
edges = [{normal = [0.0, 1.0], offset = 1.0}, {normal = [0.0, -1.0], offset = 1.0}]
[[zones]]
name = "slippery"
e = [4.0, 0.0]
rectangle = [0.5, 1.0, -1.0, 1.0]
[[obstacles]]
center = [1.0, 0.6]
radius = 0.2
[start]
pose = [0.0, 0.0, 0.0]
[goal]
position = [1.5, 0.0]
tolerance = 0.2
path = [[0.0, 0.0], [1.5, 0.0]]
[robot]
r = 0.15
R = 0.4
body_radius = 0.2
wheel_speed_max = 20.0
[noise]
kind = "gaussian"
sigma = 0.3
[timing]
h = 0.001
mpc_period = 0.05
duration = 0.5
[learner]
T0 = 100
[controller]
horizon = 5
cruise_speed = 1.0
"""


def build_campaign(root: Path, seeds: int = 2, controllers: str = "nominal,drmpc",
                   report: bool = True) -> Path:
    """Run ``drmpc compare`` (synchronous) of :data:`SCENARIO` into ``root/campaign``.

    With ``report=False`` only the runs, ``campaign.json`` and ``summary.csv`` are written
    (``run_campaign``, what ``drmpc compare`` does before its report), which is several
    seconds cheaper than the figures and pages.
    """
    (root / "tiny.toml").write_text(SCENARIO)
    out = root / "campaign"
    if not report:
        from scenarios.campaigns.campaign import RunSpec, run_campaign

        specs = [RunSpec(str(root / "tiny.toml"), c, s) for c in controllers.split(",")
                 for s in range(seeds)]
        run_campaign(specs, out, scheduler="synchronous", wall_limit=1800.0)
        return out
    result = runner.invoke(app, ["compare", str(root / "tiny.toml"), "--controllers",
                                 controllers, "--seeds", str(seeds), "--scheduler",
                                 "synchronous", "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out


def make_victim(root: Path) -> Path:
    """A folder of the user's own files, some of them with names drmpc writes."""
    victim = root / "home"
    victim.mkdir()
    (victim / "precious.txt").write_text("mine\n")
    (victim / "metrics.json").write_text('{"mine": true}\n')
    (victim / "summary.csv").write_text("my,own\n1,2\n")
    (victim / "notes").mkdir()
    (victim / "notes" / "a.md").write_text("# mine\n")
    return victim


def fingerprint(root: Path) -> dict:
    """Every entry under ``root``: its kind, size, time and, for small files, a hash."""
    out = {}
    if not os.path.lexists(root):
        return out
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            path = Path(dirpath) / name
            st = path.lstat()
            digest = None
            if path.is_file() and not path.is_symlink() and st.st_size < 1 << 20:
                digest = hashlib.sha1(path.read_bytes()).hexdigest()
            out[str(path.relative_to(root))] = (st.st_mode, st.st_size, st.st_mtime_ns, digest)
    return out


def a_run(out: Path, controller: str = "nominal", seed: int = 0) -> Path:
    """The folder of one run of the campaign ``out``."""
    return next((out / "runs").glob(f"*/{controller}/seed_{seed:04d}"))


def manifest(out: Path) -> dict:
    return json.loads((out / "campaign.json").read_text())


def write_text(path: Path, text: str | bytes) -> None:
    """Replace ``path`` (a file, a link, a pipe or a folder) by a file holding ``text``."""
    remove(path)
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)


def remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif os.path.lexists(path):
        path.unlink()


def error_lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.startswith(("error:", "Error:"))]


def assert_refused(result, needles: list[str], where: str) -> None:
    """Exit code 2, no traceback, and one error line that holds every needle."""
    text = result.output
    assert "Traceback" not in text, f"{where}: traceback\n{text}"
    assert result.exit_code == 2, f"{where}: exit {result.exit_code}\n{text}"
    lines = error_lines(text)
    assert lines, f"{where}: no error line\n{text}"
    assert any(all(n in line for n in needles) for line in lines), (
        f"{where}: no error line holds all of {needles}:\n{text}")
