"""The body of ``drmpc export RUN_DIR [--out BAG]`` (registered in scenarios.cli).

The run is read first (a folder that is not a readable run is refused, nothing written);
the bag is written into a fresh folder beside ``BAG`` and moved into place, replacing an
older bag of that name only once the new one is complete.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from scenarios.bags.writer import write_run_bag
from scenarios.errors import CampaignError, printable
from scenarios.io.preflight import check_output_dir
from scenarios.io.safe_io import UnsafeFolderError, read_bounded
from scenarios.loop.result import ClosedLoopResult

__all__ = ["run_export"]


def run_export(run_dir: Path, out: Path | None = None) -> Path:
    """Write the run stored in ``run_dir`` as a bag folder (default ``run_dir / "bag"``).

    Returns
    -------
    pathlib.Path
        The bag folder.

    Raises
    ------
    scenarios.errors.ResultFormatError
        If ``run_dir`` holds no readable run.
    scenarios.errors.CampaignError
        If ``--out`` cannot be written.
    OSError
        If writing fails midway (nothing is left at ``out``).
    """
    if "\x00" in str(run_dir) or not run_dir.is_dir():
        raise CampaignError(f"{printable(str(run_dir))}: no such run folder (give the --out "
                            "of `drmpc run`)")
    result = ClosedLoopResult.load(run_dir)
    out = run_dir / "bag" if out is None else out
    if out.exists() and not out.is_dir():
        raise CampaignError(f"--out {printable(str(out))}: is a file, not a bag folder")
    if out.is_dir():
        _check_replaceable(out)
    check_output_dir(out.parent)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    old = None
    try:
        write_run_bag(result, staging / "bag")
        if out.exists():
            old = out.with_name(f".{out.name}.old-{os.getpid()}")
            os.replace(out, old)
        os.replace(staging / "bag", out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    return out


MAX_METADATA_BYTES = 4 << 20
"""Largest ``metadata.yaml`` of a bag that :func:`_check_replaceable` reads."""


def _check_replaceable(out: Path) -> None:
    """Refuse to replace ``out`` unless it is empty or a bag that drmpc wrote.

    The export replaces the whole folder; a folder with other files (a user's notes, a bag
    recorded on the robot) would be deleted with it.

    Raises
    ------
    CampaignError
        Naming the folder and the first entries that are not a drmpc bag's.
    """
    entries = sorted(p.name for p in out.iterdir())
    if not entries:
        return
    foreign = [n for n in entries if n != "metadata.yaml" and not n.endswith(".mcap")]
    ours = False
    if not foreign and "metadata.yaml" in entries:
        try:
            ours = b"drmpc.controller:" in read_bounded(out / "metadata.yaml",
                                                          MAX_METADATA_BYTES)
        except (OSError, UnsafeFolderError):
            ours = False
    if not ours:
        listed = ", ".join(printable(n) for n in (foreign or entries)[:3])
        raise CampaignError(f"--out {printable(str(out))}: holds {listed}, not a bag written "
                            "by drmpc; the export replaces the whole folder: choose a new "
                            "--out or move those files away")
