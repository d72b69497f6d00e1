"""The body of ``drmpc learn LOG --robot FILE.toml --out DIR`` (registered in scenarios.cli).

Everything is read, checked and learned before anything is written; the outputs are then
written into a fresh folder beside ``DIR`` and moved in (as ``drmpc run`` does), so that an
error or a Ctrl-C leaves ``DIR`` as it was.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import matplotlib

import scenarios.logs.outputs as log_outputs
from scenarios.errors import CampaignError, ResultFormatError, printable
from scenarios.io.preflight import check_output_dir
from scenarios.io.safe_io import UnsafeFolderError, read_json_bounded
from scenarios.logs.learn import LogLearning, learn_from_log

__all__ = ["run_learn", "stage_and_move"]


def stage_and_move(out: Path, write, owned=None) -> list[str]:
    """Call ``write(staging)`` on a fresh folder beside ``out``, then move its files into ``out``.

    Parameters
    ----------
    out : pathlib.Path
        The output folder (created if needed; files of the same names are replaced, a folder
        of the same name is replaced whole).
    write : callable
        ``write(folder) -> list of names written``.
    owned : callable, optional
        ``owned(out) -> bool``: whether ``out`` holds an earlier output of the command, whose
        files may be replaced. Without it (or if it says no), a name written that ``out``
        already holds is refused: a file drmpc did not write is never overwritten.

    Raises
    ------
    scenarios.errors.CampaignError
        If ``out`` holds a file of a written name and is not the command's earlier output.

    Returns
    -------
    list of str
        What ``write`` returned.
    """
    staging = None
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
        written = write(staging)
        taken = sorted(p.name for p in staging.iterdir() if os.path.lexists(out / p.name))
        if taken and not (owned is not None and owned(out)):
            raise CampaignError(f"--out {printable(str(out))}: holds {', '.join(taken[:3])}, "
                                "not written by an earlier `drmpc learn`; drmpc does not "
                                "overwrite them: choose another --out or move them away")
        out.mkdir(parents=True, exist_ok=True)
        for path in staging.iterdir():
            target = out / path.name
            if path.is_dir() and target.is_dir():
                shutil.rmtree(target)
            os.replace(path, target)
        return written
    finally:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)


def run_learn(log: Path, robot: Path, out: Path, *, pose_topic: str | None = None,
              cmd_topic: str | None = None, max_gap: float | None = None,
              figures: bool = True) -> tuple[LogLearning, list[str]]:
    """Learn from ``log`` and write the outputs into ``out``.

    Returns
    -------
    (LogLearning, list of str)
        The result and the names of the files written.

    Raises
    ------
    scenarios.logs.LogError
        For an unusable input (nothing is written).
    scenarios.errors.CampaignError
        For an ``--out`` that cannot be written (nothing is written).
    OSError
        If writing fails midway (``out`` is left as it was).
    """
    check_output_dir(out)
    res = learn_from_log(log, robot, pose_topic=pose_topic, cmd_topic=cmd_topic,
                         max_gap=max_gap)
    if figures:
        matplotlib.use("Agg")
    written = stage_and_move(
        out, lambda d: log_outputs.write_learning_outputs(res, d, figures=figures),
        owned=_earlier_learning)
    return res, written


def _earlier_learning(out: Path) -> bool:
    """Whether ``out`` holds the outputs of an earlier ``drmpc learn`` (its summary.json)."""
    try:
        info = read_json_bounded(out / "summary.json")
    except (ResultFormatError, UnsafeFolderError):
        return False
    return isinstance(info, dict) and {"learner_steps", "final_alpha", "robot_file"} <= set(info)
