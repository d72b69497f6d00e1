"""What a campaign folder may hold: the checks of its names, numbers and outputs.

Every value read from a campaign folder (``campaign.json``, a run's ``metrics.json``) is
checked here before it is used to build a path or enters a table
(``docs/reliability.md``, "A campaign folder from someone else"):

* :func:`check_manifest_record`: a run of ``campaign.json`` has a scenario name and a
  controller that are single folder names (``scenarios.schema.schema_types.NAME_PATTERN``), a
  digest of 64 hex digits, an integer seed within :data:`MAX_SEED` (a fractional seed is
  refused, not truncated) and a beta in (0, 1);
* :func:`check_metrics`: a run's ``metrics.json`` holds finite numbers (``NaN`` is refused
  and named, never silently left out of a column), rates in [0, 1], counts that are
  non-negative integers, flags that are booleans;
* :func:`check_campaign_outputs`: the files ``drmpc compare`` and ``drmpc report`` write in
  the folder are absent or regular files inside it, and a folder that is not a campaign does
  not have its files overwritten.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from scenarios.errors import CampaignError, ResultFormatError
from scenarios.io.safe_io import (
    MAX_JSON_BYTES,
    UnsafeFolderError,
    check_output_paths,
    inside,
    read_json_bounded,
)

__all__ = ["CAMPAIGN_FILES", "MAX_SEED", "check_campaign_outputs", "check_manifest_record",
           "check_metrics", "check_seed", "find_nonfinite"]

MAX_SEED = 2**63 - 1
"""Largest seed of a run (``drmpc run --seed``, ``drmpc compare --seeds`` and the files of a
campaign folder: one rule)."""

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")
"""A scenario or controller name: one folder name (letters, digits, ``_ . -``, no ``..``
start, at most 64 characters)."""
_DIGEST = re.compile(r"^[0-9a-f]{64}$")
_VERSION = re.compile(r"^[0-9A-Za-z._+-]{1,64}$")
MAX_SCENARIO_TEXT = 4096
"""Longest ``scenario`` (the library name or file given to ``drmpc compare``) of a manifest."""

CAMPAIGN_FILES = ("campaign.json", "summary.csv", "summary.parquet", "comparison.csv",
                  "comparison.md", "report.md", "report.html", ".lock", "workers.log")
"""Files a campaign writes at the top of its folder (besides ``rates_<scenario>.png`` and
``frontier_<scenario>.png``)."""
CAMPAIGN_FOLDERS = ("runs", "figures", "quarantine")
"""Folders a campaign writes at the top of its folder."""
FIGURE_FILES = ("map.png", "clearance.png", "solve_times.png")
"""Files a campaign writes into ``figures/<scenario>/``."""
FOREIGN_CHECKED = ("summary.csv", "summary.parquet", "comparison.csv", "comparison.md",
                   "report.md", "report.html", "figures")
"""Names whose presence in a folder that is not a campaign (no ``campaign.json``, no
``runs/``) means the folder holds someone else's files, which a campaign would overwrite."""


def check_seed(value: Any, where: str) -> int:
    """Return ``value`` if it is an integer seed in ``[0, MAX_SEED]``, else refuse it.

    Raises
    ------
    CampaignError
        Naming ``where`` (a bool, a float such as 1.5 or 2.0, a negative or huge number).
    """
    if isinstance(value, bool) or not isinstance(value, int):
        raise CampaignError(f"{where}: seed {value!r} is not an integer")
    if not 0 <= value <= MAX_SEED:
        raise CampaignError(f"{where}: seed {value} is not in [0, {MAX_SEED}]")
    return value


def _name(value: Any, where: str, what: str) -> str:
    if not isinstance(value, str) or not _NAME.fullmatch(value):
        raise CampaignError(f"{where}: {what} {value!r} is not a plain name (letters, digits, "
                            "_ . - only, at most 64 characters; it names a folder)")
    return value


def check_manifest_record(path: Path, i: int, record: Any) -> dict[str, Any]:
    """Check run ``i`` of a manifest; return its fields as Python values.

    Returns
    -------
    dict
        ``scenario, name, digest, controller, seed, beta`` (beta None when absent).

    Raises
    ------
    CampaignError
        Naming the file, the run and the field.
    """
    where = f"{path}: runs[{i}]"
    if not isinstance(record, dict):
        raise CampaignError(f"{where}: not a JSON object")
    for key in ("scenario", "name", "digest", "controller", "seed"):
        if key not in record:
            raise CampaignError(f"{where}: field {key!r} missing")
    scenario = record["scenario"]
    if not isinstance(scenario, str) or not scenario or len(scenario) > MAX_SCENARIO_TEXT \
            or "\x00" in scenario:
        raise CampaignError(f"{where}.scenario: not a scenario name or file")
    name = _name(record["name"], f"{where}.name", "scenario name")
    controller = _name(record["controller"], f"{where}.controller", "controller")
    digest = record["digest"]
    if not isinstance(digest, str) or not _DIGEST.fullmatch(digest):
        raise CampaignError(f"{where}.digest: {str(digest)[:80]!r} is not a scenario digest "
                            "(64 hex digits)")
    seed = check_seed(record["seed"], f"{where}.seed")
    beta = record.get("beta")
    if beta is not None and (isinstance(beta, bool) or not isinstance(beta, int | float)
                             or not (math.isfinite(beta) and 0.0 < beta < 1.0)):
        raise CampaignError(f"{where}.beta: {beta!r} is not a risk level in (0, 1)")
    return {"scenario": scenario, "name": name, "digest": digest, "controller": controller,
            "seed": seed, "beta": None if beta is None else float(beta)}


def check_manifest_header(path: Path, data: dict) -> tuple[str, float | None]:
    """Check ``code_version`` and ``wall_limit`` of a manifest; return them."""
    version = data.get("code_version")
    if not isinstance(version, str) or not _VERSION.fullmatch(version):
        raise CampaignError(f"{path}: field 'code_version' {str(version)[:80]!r} is not a "
                            "code version")
    limit = data.get("wall_limit")
    if limit is not None and (isinstance(limit, bool) or not isinstance(limit, int | float)
                              or not (math.isfinite(limit) and limit >= 0)):
        raise CampaignError(f"{path}: field 'wall_limit' {limit!r} is not a number of "
                            "seconds >= 0 (or null)")
    if not isinstance(data.get("runs"), list):
        raise CampaignError(f"{path}: field 'runs' is not a list")
    return version, None if limit is None else float(limit)


def find_nonfinite(value: Any, where: str) -> str | None:
    """Return the dotted field of the first NaN or infinite number in ``value``, or None."""
    if isinstance(value, float) and not math.isfinite(value):
        return where
    if isinstance(value, dict):
        for k, v in value.items():
            found = find_nonfinite(v, f"{where}.{k}" if where else str(k))
            if found:
                return found
    elif isinstance(value, list):
        for i, v in enumerate(value):
            found = find_nonfinite(v, f"{where}[{i}]")
            if found:
                return found
    return None


FLAGS = ("collision", "reached_goal", "timed_out", "stalled")
"""Fields of ``metrics.json`` that are booleans."""
COUNTS = ("violation_count", "violation_trials", "binding_count", "binding_violation_count",
          "binding_kept_count", "binding_kept_violation_count", "gave_way_count",
          "gave_way_violation_count", "n_solves", "fallback_count", "replans",
          "periods_done", "periods_total")
"""Fields of ``metrics.json`` that are counts (non-negative integers)."""
RATES = ("max_violation_rate", "binding_violation_rate")
"""Fields of ``metrics.json`` that are rates in [0, 1] (or null)."""
FRACTIONS = ("progress",)
"""Fields of ``metrics.json`` that are fractions in [0, 1] (or null)."""
NON_NEGATIVE = ("time_to_goal", "path_length", "duration", "control_effort", "run_wall_time",
                "realtime_factor", "collision_time", "stalled_at", "plan_cpu_time",
                "plan_build_cpu_time")
"""Fields of ``metrics.json`` that are times, lengths or efforts (>= 0, or null)."""
NON_NEGATIVE_PREFIXES = ("solve_time_", "solver_cpu_time_", "wall_time_", "alpha_error_",
                         "eps_hat_")
"""Prefixes of the statistics of ``metrics.json`` that are times or norms (>= 0, or null)."""
MAX_METRIC = 1e15
"""Largest magnitude of any other number of ``metrics.json`` (a typo guard: the schema's
bounds keep every metric orders of magnitude below)."""


def _count(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def check_metrics(path: Path, metrics: dict[str, Any]) -> None:
    """Range-check the values of a run's ``metrics.json``.

    Raises
    ------
    ResultFormatError
        Naming the file and the field (the run is quarantined by the caller, and the next
        ``drmpc compare`` recomputes it).
    """
    def bad(field: str, what: str) -> ResultFormatError:
        return ResultFormatError(f"{path}: field {field!r}: {what}")

    nonfinite = find_nonfinite(metrics, "")
    if nonfinite:
        raise bad(nonfinite, "NaN or infinite (drmpc writes null for a missing number)")
    for key in ("scenario", "controller"):
        if key in metrics and (not isinstance(metrics[key], str)
                               or not _NAME.fullmatch(metrics[key])):
            raise bad(key, f"{str(metrics[key])[:80]!r} is not a plain name")
    if "seed" in metrics:
        try:
            check_seed(metrics["seed"], "seed")
        except CampaignError as err:
            raise bad("seed", str(err).removeprefix("seed: ")) from None
    for key in FLAGS:
        if metrics.get(key) is not None and not isinstance(metrics[key], bool):
            raise bad(key, f"{metrics[key]!r} is not true or false")
    for key in COUNTS:
        if metrics.get(key) is not None and not _count(metrics[key]):
            raise bad(key, f"{metrics[key]!r} is not a count (an integer >= 0)")
    for key in RATES + FRACTIONS:
        v = metrics.get(key)
        if v is not None and (isinstance(v, bool) or not isinstance(v, int | float)
                              or not 0.0 <= v <= 1.0):
            raise bad(key, f"{v!r} is not a rate in [0, 1]")
    for key, v in metrics.items():
        if (key in NON_NEGATIVE or key.startswith(NON_NEGATIVE_PREFIXES)) and v is not None \
                and (isinstance(v, bool) or not isinstance(v, int | float) or v < 0):
            raise bad(key, f"{v!r} is not a number >= 0 (a time, length or norm)")
    rates = metrics.get("violation_rates")
    if rates is not None and (not isinstance(rates, list) or not all(
            isinstance(r, int | float) and not isinstance(r, bool) and 0.0 <= r <= 1.0
            for r in rates)):
        raise bad("violation_rates", "not a list of rates in [0, 1]")
    lists = [metrics.get(k) for k in ("violation_count_per_constraint",
                                      "violation_trials_per_constraint")]
    for key, v in zip(("violation_count_per_constraint", "violation_trials_per_constraint"),
                      lists, strict=True):
        if v is not None and (not isinstance(v, list) or not all(_count(x) for x in v)):
            raise bad(key, "not a list of counts")
    if all(isinstance(v, list) for v in lists):
        counts, trials = lists
        if len(counts) != len(trials) or any(c > t for c, t in zip(counts, trials,
                                                                     strict=True)):
            raise bad("violation_count_per_constraint", "more violations than trials, or "
                      "not one entry per constraint")
        if isinstance(rates, list) and len(rates) != len(counts):
            raise bad("violation_rates", f"{len(rates)} entries, not one per constraint "
                      f"({len(counts)})")
    if _count(metrics.get("violation_count")) and _count(metrics.get("violation_trials")) \
            and metrics["violation_count"] > metrics["violation_trials"]:
        raise bad("violation_count", "more violations than trials")
    counts = metrics.get("status_counts")
    if counts is not None and (not isinstance(counts, dict)
                               or not all(_count(v) for v in counts.values())):
        raise bad("status_counts", "not a table of counts")
    for key, v in metrics.items():
        if isinstance(v, int | float) and not isinstance(v, bool) and abs(v) > MAX_METRIC \
                and key != "seed":
            raise bad(key, f"{v!r} is beyond any value a run can have (|x| <= {MAX_METRIC:g})")


def check_campaign_outputs(out: Path, labels: Iterable[str] = ()) -> None:
    """Check that a campaign may write its outputs into ``out``.

    ``out`` must be a new or empty folder, or a campaign (it holds ``campaign.json`` or
    ``runs/``); its output files must be absent or regular files, its output folders absent
    or folders, none leading outside ``out``.

    Parameters
    ----------
    out : pathlib.Path
        The campaign folder (need not exist).
    labels : iterable of str
        Scenario names of the campaign (``rates_<name>.png``, ``figures/<name>/``).

    Raises
    ------
    UnsafeFolderError
        Naming the path in the way; nothing has been written.
    """
    out = Path(out)
    if not out.is_dir():
        return
    is_campaign = (out / "campaign.json").exists() or (out / "runs").is_dir()
    if not is_campaign:
        foreign = sorted(n for n in FOREIGN_CHECKED if (out / n).exists()
                         or (out / n).is_symlink())
        foreign += sorted(p.name for p in out.glob("rates_*.png"))[:3]
        if foreign:
            raise UnsafeFolderError(
                f"{out}: not a campaign folder (no campaign.json, no runs/) but it holds "
                f"{', '.join(foreign)}, which a campaign would overwrite; choose a new or "
                "empty --out, or move those files away")
    labels = list(labels)
    files = list(CAMPAIGN_FILES) + ["ledger.png"] + [
        f"{p}_{label}.png" for label in labels for p in ("rates", "frontier", "run_frontier")]
    files += [f"figures/{label}/{name}" for label in labels for name in FIGURE_FILES]
    folders = list(CAMPAIGN_FOLDERS) + [f"figures/{label}" for label in labels]
    check_output_paths(out, files, folders)


RUN_OUTPUTS = ("result.npz", "result.json", "timeseries.csv", "metrics.json", "map.png",
               "ambiguity.png", "learning.png", "clearance.png", "solve_times.png", "run.gif")
"""Files ``drmpc run`` writes into its ``--out``."""


def check_run_outputs(out: Path) -> None:
    """Check that ``drmpc run`` may write its files into ``out`` (see :data:`RUN_OUTPUTS`).

    ``out`` may hold other files (the run's are written beside them); a file of the run's
    names is overwritten only if ``out`` holds an earlier run (a ``result.json`` that drmpc
    wrote), and only if it is a regular file.

    Raises
    ------
    UnsafeFolderError
        If a file of the run's names is in ``out`` and ``out`` holds no earlier run, or one
        of those names is a folder, a pipe or a device.
    """
    out = Path(out)
    if not out.is_dir():
        return
    taken = [n for n in RUN_OUTPUTS if os.path.lexists(out / n)]
    if not taken:
        return
    ours = False
    try:
        meta = read_json_bounded(out / "result.json", MAX_JSON_BYTES)
        ours = isinstance(meta, dict) and "format_version" in meta and "controller" in meta
    except (ResultFormatError, UnsafeFolderError):
        ours = False
    if not ours:
        raise UnsafeFolderError(
            f"--out {out}: holds {', '.join(taken)}, not written by `drmpc run` (no "
            "result.json of an earlier run); drmpc does not overwrite them: choose another "
            "--out or move them away")
    for name in taken:
        path = out / name
        if not path.is_file() or path.is_symlink():
            raise UnsafeFolderError(f"--out {out}: {name} is not a regular file; drmpc "
                                    "writes a file there: move it away")



_KEYED_FOLDER = re.compile(r"-[0-9a-f]{12}$")
MAX_LEGACY_SCAN = 10_000
"""Most run folders :func:`legacy_runs` looks at."""


def legacy_runs(out: Path) -> list[Path]:
    """Run folders of the older layout in ``out`` (relative paths), at most a few thousand.

    The older layout is ``runs/<scenario>/<controller>/seed_<seed>/`` with a ``metrics.json``
    that has no run key (``scenario_digest``, ``code_version``); the current one names the
    scenario folder ``<name>-<digest[:12]>``.
    """
    out = Path(out)
    found = []
    if not (out / "runs").is_dir():
        return found
    inside(out, out / "runs")
    for i, path in enumerate(sorted((out / "runs").glob("*/*/seed_*/metrics.json"))):
        if i >= MAX_LEGACY_SCAN:
            break
        try:
            data = read_json_bounded(path, MAX_JSON_BYTES, out)
        except (ResultFormatError, UnsafeFolderError):
            continue
        keyed = isinstance(data, dict) and "scenario_digest" in data and "code_version" in data
        if not keyed or not _KEYED_FOLDER.search(path.parent.parent.parent.name):
            found.append(path.parent.relative_to(out))
    return found


def legacy_message(out: Path, legacy: list[Path] | tuple[Path, ...],
                   n_listed: int | None = None) -> str:
    """Return the line ``drmpc report`` prints for a folder of older-layout runs only."""
    listed = ("" if n_listed is None else
              f"none of the {n_listed} runs of its campaign.json is on disk, and ")
    return (f"{out}: {listed}it holds {len(legacy)} run folder(s) of an older drmpc layout "
            f"(runs/<scenario>/<controller>/seed_<seed> without run keys, e.g. {legacy[0]}); "
            "they cannot be matched to a scenario's content or a code version, so they are "
            "not reported: run `drmpc compare` with the campaign's scenarios and --out "
            f"{out} to recompute them (the old folders are left as they are)")
