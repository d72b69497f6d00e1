"""Checks of a campaign folder: which runs are there, valid, current; quarantine; manifest.

The promises (``docs/reliability.md``):

* a table is built only from runs whose key ``(scenario digest, controller, seed)`` and
  code version match the campaign's (:func:`inspect_runs`);
* a run folder whose files cannot be read (truncated JSON, a broken ``.npz``, an old format)
  is moved to ``<out>/quarantine/`` with a ``reason.txt`` and a warning that names the bad
  file; the campaign carries on with the rest, and the next ``drmpc compare`` recomputes it;
* ``<out>/campaign.json`` (the manifest) lists the runs of the last campaign, so that
  ``drmpc report`` rebuilds exactly its tables;
* one campaign at a time writes to a folder (:func:`campaign_lock`).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import os
import time
import uuid
import zipfile
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scenarios.campaigns.campaign_folder import (
    check_manifest_header,
    check_manifest_record,
    check_metrics,
)
from scenarios.campaigns.runspec import RunSpec, run_dir
from scenarios.errors import CampaignError, ResultFormatError
from scenarios.io.safe_io import (
    MAX_JSON_BYTES,
    MAX_MANIFEST_BYTES,
    MAX_NPZ_BYTES,
    UnsafeFolderError,
    check_output_paths,
    check_regular,
    inside,
    read_json_bounded,
)
from scenarios.loop.result import ClosedLoopResult

__all__ = ["LOCK_FILE", "MANIFEST", "QUARANTINE_DIR", "Inspection", "Manifest",
           "campaign_lock", "check_run_files", "discover_specs", "inspect_runs", "load_result",
           "quarantine", "read_json", "read_manifest", "split_timed_out", "timed_out_retry",
           "write_json_atomic", "write_manifest"]

log = logging.getLogger(__name__)

MANIFEST = "campaign.json"
"""File of the campaign's manifest in the campaign folder."""
MANIFEST_FORMAT = 1
QUARANTINE_DIR = "quarantine"
"""Folder (in the campaign folder) where unreadable runs are moved."""
LOCK_FILE = ".lock"
"""File locked (``flock``) while a campaign writes to the folder."""
REQUIRED_KEYS = {"scenario": str, "controller": str, "seed": int, "scenario_digest": str,
                 "code_version": str}
"""Fields every ``metrics.json`` of a keyed run has, with their types."""


def read_json(path: Path, root: Path | None = None) -> Any:
    """Read a JSON file, raising :class:`ResultFormatError` that names it.

    Only a regular file of at most :data:`scenarios.io.safe_io.MAX_JSON_BYTES` is read, without
    blocking (:func:`scenarios.io.safe_io.read_json_bounded`).

    Parameters
    ----------
    path : pathlib.Path
    root : pathlib.Path, optional
        The campaign folder the file must stay inside.

    Returns
    -------
    object

    Raises
    ------
    ResultFormatError
        If the file is missing, unreadable or not JSON.
    scenarios.io.safe_io.UnsafeFolderError
        If it leads outside ``root``, is not a regular file or is too large.
    """
    return read_json_bounded(path, MAX_JSON_BYTES, root)


def write_json_atomic(path: Path, data: Any) -> None:
    """Write JSON to ``path`` through a temporary file and a rename (never half a file)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        tmp.write_text(json.dumps(data, indent=2), encoding="utf-8")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def check_run_files(directory: Path, root: Path | None = None) -> dict[str, Any]:
    """Read a run's ``metrics.json`` and check its other files cheaply.

    Every ``*.json`` must parse and every ``*.npz`` must have a readable zip directory
    (a truncated file has none) whose members add up to at most
    :data:`scenarios.io.safe_io.MAX_NPZ_BYTES`. ``metrics.json`` must hold
    :data:`REQUIRED_KEYS` and range-checked values
    (:func:`scenarios.campaigns.campaign_folder.check_metrics`).

    Parameters
    ----------
    directory : pathlib.Path
        The run folder.
    root : pathlib.Path, optional
        The campaign folder: the run folder and its files must stay inside it and be
        regular files of bounded size (else :class:`~scenarios.io.safe_io.UnsafeFolderError`).

    Returns
    -------
    dict
        The metrics.

    Raises
    ------
    ResultFormatError
        Naming the first bad file and what is wrong with it.
    scenarios.io.safe_io.UnsafeFolderError
        If a file leads outside ``root``, is not a regular file or is too large.
    """
    directory = Path(directory)
    if root is not None:
        inside(root, directory)
    path = directory / "metrics.json"
    metrics = read_json(path, root)
    if not isinstance(metrics, dict):
        raise ResultFormatError(f"{path}: not a JSON object")
    for key, kind in REQUIRED_KEYS.items():
        value = metrics.get(key)
        if not isinstance(value, kind) or isinstance(value, bool):
            what = "missing" if key not in metrics else f"not a {kind.__name__}"
            raise ResultFormatError(f"{path}: field {key!r} {what} (written by an older "
                                    "drmpc, or damaged)")
    check_metrics(path, metrics)
    for other in sorted(directory.glob("*.json")):
        if other.name != "metrics.json":
            read_json(other, root)
    for npz in sorted(directory.glob("*.npz")):
        check_regular(npz, MAX_NPZ_BYTES, root)
        try:
            with zipfile.ZipFile(npz) as z:
                unpacked = sum(info.file_size for info in z.infolist())
        except (zipfile.BadZipFile, OSError, EOFError, ValueError) as err:
            raise ResultFormatError(f"{npz}: not a readable .npz (truncated?): {err}") from None
        if unpacked > MAX_NPZ_BYTES:
            raise UnsafeFolderError(f"{npz}: its arrays unpack to {unpacked} bytes, more "
                                    f"than the {MAX_NPZ_BYTES} a run can have; it is not read")
    return metrics


def load_result(directory: Path):
    """Load a :class:`~scenarios.loop.result.ClosedLoopResult`; every failure a ResultFormatError.

    ``ClosedLoopResult.load`` raises ``ResultFormatError`` for the failures it expects; a
    damaged ``.npz`` can also raise ``BadZipFile``, ``EOFError``, ``KeyError`` or
    ``TypeError``. This wrapper names the folder in all of them.

    Parameters
    ----------
    directory : pathlib.Path

    Returns
    -------
    ClosedLoopResult
    """
    try:
        check_regular(Path(directory) / "result.json", MAX_JSON_BYTES)
        check_regular(Path(directory) / "result.npz", MAX_NPZ_BYTES)
        return ClosedLoopResult.load(directory)
    except ResultFormatError:
        raise
    except (zipfile.BadZipFile, EOFError, KeyError, TypeError, ValueError, OSError,
            AttributeError) as err:
        raise ResultFormatError(f"{directory}: cannot read a closed-loop result: "
                                f"{type(err).__name__}: {err}") from None


def quarantine(out: Path, directory: Path, reason: str) -> Path:
    """Move a run folder to ``<out>/quarantine/`` with a ``reason.txt``; log a warning.

    Parameters
    ----------
    out : pathlib.Path
        Campaign folder.
    directory : pathlib.Path
        The run folder (inside ``out``).
    reason : str
        What is wrong (names the bad file).

    Returns
    -------
    pathlib.Path
        Where the folder now is.
    """
    out, directory = Path(out), Path(directory)
    inside(out, directory)   # never move anything from outside the campaign
    if directory.is_symlink():
        raise UnsafeFolderError(f"{directory}: a symlink where a run folder belongs; the "
                                "folder was altered, nothing is moved")
    try:
        rel = directory.relative_to(out)
    except ValueError:
        rel = Path(directory.name)
    inside(out, out / QUARANTINE_DIR)
    stamp = time.strftime("%Y%m%d-%H%M%S") + "-" + uuid.uuid4().hex[:6]
    dest = out / QUARANTINE_DIR / stamp / rel
    dest.parent.mkdir(parents=True, exist_ok=True)
    os.replace(directory, dest)
    (dest / "reason.txt").write_text(reason + "\n", encoding="utf-8")
    log.warning("quarantined %s: %s; moved to %s (the next `drmpc compare` recomputes it)",
                rel, reason, dest)
    return dest


@dataclass
class Inspection:
    """What a campaign folder holds for a list of runs.

    Attributes
    ----------
    done : list of (RunSpec, dict)
        Valid runs of the current code version (timed-out records included), with metrics.
    missing : list of RunSpec
        Runs not on disk (never run, killed, or quarantined just now).
    stale : list of (RunSpec, str)
        Valid runs computed by another code version, with that version.
    retry : list of RunSpec
        Runs recorded as timed out under a smaller wall-time limit than the current one.
    quarantined : list of (pathlib.Path, str)
        Folders moved to quarantine by this inspection, with the reason.
    """

    done: list[tuple[RunSpec, dict]] = field(default_factory=list)
    missing: list[RunSpec] = field(default_factory=list)
    stale: list[tuple[RunSpec, str]] = field(default_factory=list)
    retry: list[RunSpec] = field(default_factory=list)
    quarantined: list[tuple[Path, str]] = field(default_factory=list)

    @property
    def todo(self) -> list[RunSpec]:
        """Runs to compute (missing, stale and to retry)."""
        return self.missing + [s for s, _ in self.stale] + self.retry


def timed_out_retry(metrics: dict, wall_limit: float | None) -> bool:
    """Whether a run recorded as timed out should run again under ``wall_limit``."""
    if not metrics.get("timed_out"):
        return False
    limit = metrics.get("wall_limit")
    return wall_limit is None or not isinstance(limit, int | float) or wall_limit > limit


def inspect_runs(out: str | Path, specs: Iterable[RunSpec], *, code_version: str | None,
                 wall_limit: float | None = None, retry_timeouts: bool = False,
                 quarantine_bad: bool = True) -> Inspection:
    """Sort the runs of ``specs`` into done, missing, stale and to retry.

    Parameters
    ----------
    out : str or pathlib.Path
        Campaign folder.
    specs : iterable of RunSpec
        Resolved specs (digest known).
    code_version : str or None
        The version a run must have been computed by to count as done (None: any).
    wall_limit : float, optional
        Current per-run wall-time limit, s (None: none).
    retry_timeouts : bool
        Put runs recorded as timed out under a smaller limit than ``wall_limit`` into
        ``retry`` (a campaign about to run); otherwise they count as done (tables).
    quarantine_bad : bool
        Move unreadable or mismatched run folders to quarantine (else only report them).

    Returns
    -------
    Inspection
    """
    out = Path(out)
    state = Inspection()
    bad: list[tuple[Path, str]] = []   # moved only once every run has been checked
    for spec in specs:
        d = inside(out, run_dir(out, spec))
        if not (d / "metrics.json").exists() and not (d / "metrics.json").is_symlink():
            if d.is_dir() and any(d.iterdir()):
                bad.append((d, f"{d / 'metrics.json'}: missing (the run folder is "
                            "incomplete)"))
            state.missing.append(spec)
            continue
        try:
            metrics = check_run_files(d, out)
        except ResultFormatError as err:
            bad.append((d, str(err)))
            state.missing.append(spec)
            continue
        found = (metrics["scenario_digest"], metrics["controller"], metrics["seed"])
        if found != spec.key or metrics.get("scenario") != spec.scenario_label:
            bad.append((d, f"{d / 'metrics.json'}: holds run {found[1]}/seed {found[2]} of "
                        f"scenario {str(metrics.get('scenario'))!r} (digest "
                        f"{found[0][:12]}), not this folder's run"))
            state.missing.append(spec)
        elif code_version is not None and metrics["code_version"] != code_version:
            state.stale.append((spec, metrics["code_version"]))
        elif retry_timeouts and timed_out_retry(metrics, wall_limit):
            state.retry.append(spec)
        else:
            state.done.append((spec, metrics))
    for d, reason in bad:
        _bad(out, d, reason, state, quarantine_bad)
    return state


def _bad(out: Path, d: Path, reason: str, state: Inspection, move: bool) -> None:
    if move:
        state.quarantined.append((quarantine(out, d, reason), reason))
    else:
        log.warning("unreadable run %s: %s", d, reason)
        state.quarantined.append((d, reason))


# --------------------------------------------------------------------------- manifest
@dataclass(frozen=True)
class Manifest:
    """The runs of the last campaign written to a folder.

    Attributes
    ----------
    specs : list of RunSpec
        Resolved (digest and name; no scenario object), in campaign order.
    code_version : str
        Code version of the campaign.
    wall_limit : float or None
        Per-run wall-time limit, s.
    legacy : tuple of pathlib.Path
        Run folders of an older layout (no run keys) found by :func:`discover_specs`,
        relative to the campaign folder; they are not in ``specs``.
    """

    specs: list[RunSpec]
    code_version: str
    wall_limit: float | None
    legacy: tuple[Path, ...] = ()


def write_manifest(out: Path, specs: Sequence[RunSpec], code_version: str,
                   wall_limit: float | None) -> None:
    """Write ``<out>/campaign.json`` atomically."""
    data = {
        "format": MANIFEST_FORMAT, "code_version": code_version, "wall_limit": wall_limit,
        "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "runs": [{"scenario": s.scenario, "name": s.scenario_label, "digest": s.key[0],
                  "controller": s.controller, "seed": s.seed}
                 | ({} if s.beta is None else {"beta": s.beta}) for s in specs],
    }
    write_json_atomic(Path(out) / MANIFEST, data)


def read_manifest(out: str | Path) -> Manifest | None:
    """Read ``<out>/campaign.json``; None if there is none.

    Raises
    ------
    CampaignError
        If the file exists but cannot be used (the message names it).
    """
    path = Path(out) / MANIFEST
    if not path.exists() and not path.is_symlink():
        return None
    try:
        data = read_json_bounded(path, MAX_MANIFEST_BYTES, out)
        if not isinstance(data, dict) or data.get("format") != MANIFEST_FORMAT:
            raise ResultFormatError(f"{path}: not a campaign manifest of format "
                                    f"{MANIFEST_FORMAT}")
    except ResultFormatError as err:
        raise CampaignError(f"{err}; run `drmpc compare` again to rewrite it") from None
    version, limit = check_manifest_header(path, data)
    specs = []
    for i, record in enumerate(data["runs"]):
        r = check_manifest_record(path, i, record)
        specs.append(RunSpec(r["scenario"], r["controller"], r["seed"], digest=r["digest"],
                             name=r["name"], beta=r["beta"]))
    return Manifest(specs, version, limit)


def discover_specs(out: str | Path) -> Manifest:
    """Build a manifest from the run folders when ``campaign.json`` is absent.

    Raises
    ------
    CampaignError
        If the folder holds runs of several code versions, or two different scenarios of
        one name, so that no single table can be built without choosing.
    """
    out = Path(out)
    specs, versions = [], set()
    names: dict[str, set[str]] = {}
    legacy = []
    if (out / "runs").exists():
        inside(out, out / "runs")
    for path in sorted((out / "runs").glob("*/*/seed_*/metrics.json")):
        try:
            m = check_run_files(path.parent, out)
        except ResultFormatError as err:
            if "older drmpc" in str(err):
                legacy.append(path.parent.relative_to(out))
            else:
                log.warning("skipped unreadable run: %s", err)
            continue
        beta = m.get("controller_beta") if "scenario_family" in m else None
        specs.append(RunSpec(m["scenario"], m["controller"], m["seed"],
                             digest=m["scenario_digest"], name=m["scenario"],
                             beta=float(beta) if isinstance(beta, int | float) else None))
        versions.add(m["code_version"])
        names.setdefault(m["scenario"], set()).add(m["scenario_digest"])
    if legacy and specs:
        log.warning("skipped %d run(s) written by an older drmpc without run keys (first: "
                    "%s)", len(legacy), legacy[0])
    if len(versions) > 1:
        raise CampaignError(f"{out}: no {MANIFEST}, and its runs come from "
                            f"{len(versions)} code versions; re-run `drmpc compare` to "
                            "choose the current one")
    twice = sorted(n for n, digests in names.items() if len(digests) > 1)
    if twice:
        raise CampaignError(f"{out}: no {MANIFEST}, and it holds runs of different "
                            f"scenarios named {', '.join(twice)}; re-run `drmpc compare` "
                            "to choose")
    return Manifest(specs, versions.pop() if versions else "", None, tuple(legacy))


# --------------------------------------------------------------------------- tables
def split_timed_out(rows: Iterable[dict]) -> tuple[list[dict], dict[tuple[str, str], int]]:
    """Separate timed-out records from finished runs.

    Parameters
    ----------
    rows : iterable of dict
        Metrics of the runs.

    Returns
    -------
    finished : list of dict
        Rows of runs that ran to the end.
    timed_out : dict
        ``(scenario, controller) -> number of timed-out runs``.
    """
    finished, timed_out = [], {}
    for r in rows:
        if r.get("timed_out"):
            key = (r.get("scenario"), r.get("controller"))
            timed_out[key] = timed_out.get(key, 0) + 1
        else:
            finished.append(r)
    return finished, timed_out


# --------------------------------------------------------------------------- lock
@contextlib.contextmanager
def campaign_lock(out: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``<out>/.lock`` (released when the process ends).

    Raises
    ------
    CampaignError
        If another process holds it.
    """
    path = Path(out) / LOCK_FILE
    check_output_paths(out, [LOCK_FILE])   # not a symlink to a file elsewhere, not a pipe
    with open(path, "a+") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise CampaignError(f"{out}: another drmpc campaign is writing to this folder; "
                                "wait for it or choose another --out") from None
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)
