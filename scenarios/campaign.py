"""Campaigns: many (scenario, controller, seed) runs on Dask, resumable.

Each run is written to ``<out>/runs/<scenario>/<controller>/seed_<seed>/`` the moment it
finishes, first into a temporary directory that is then renamed, so a directory holding
``metrics.json`` is always a complete run. Starting the same campaign again skips every run
already on disk: a killed campaign resumes without losing or recomputing anything.

The runs execute on a Dask cluster: a local cluster of ``n_workers`` processes by default,
an existing scheduler when given its address, or in this process (``"synchronous"``, for
tests and single runs).
"""

from __future__ import annotations

import json
import os
import shutil
import time
import uuid
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from scenarios.errors import CampaignError

__all__ = ["RunSpec", "load_run_metrics", "parse_seeds", "run_campaign", "run_dir",
           "run_one", "write_summary"]

RunFunction = Callable[["RunSpec", Path], dict[str, Any]]
"""Signature of a run function: ``(spec, directory) -> metrics``; it must write its
artefacts (at least nothing, at most anything) into ``directory``."""


@dataclass(frozen=True)
class RunSpec:
    """One run of a campaign.

    Attributes
    ----------
    scenario : str
        Library name or path of the scenario file.
    controller : str
        Controller name (see :func:`scenarios.controllers.controller_names`).
    seed : int
        Seed of the noise realization.
    """

    scenario: str
    controller: str
    seed: int

    @property
    def scenario_label(self) -> str:
        """Name used for the output directory (the file stem for a path)."""
        return Path(self.scenario).stem if self.scenario.endswith(".toml") else self.scenario


def run_dir(out: str | Path, spec: RunSpec) -> Path:
    """Directory of a finished run: ``<out>/runs/<scenario>/<controller>/seed_<seed>``."""
    return Path(out) / "runs" / spec.scenario_label / spec.controller / f"seed_{spec.seed:04d}"


def default_run_function(spec: RunSpec, directory: Path) -> dict[str, Any]:
    """Run one closed loop and save its arrays (no figures) into ``directory``."""
    from scenarios.closed_loop import run_scenario
    from scenarios.evaluation import run_metrics

    result = run_scenario(spec.scenario, spec.controller, spec.seed)
    result.save(directory)
    return run_metrics(result)


def run_one(spec: RunSpec, out: str | Path, run_function: RunFunction | None = None
            ) -> dict[str, Any]:
    """Execute one run and commit it atomically to :func:`run_dir`.

    The run writes into a fresh temporary sibling directory; ``metrics.json`` is written
    last and the directory is then renamed into place, so a partially written run is never
    mistaken for a finished one.

    Parameters
    ----------
    spec : RunSpec
    out : str or pathlib.Path
        Campaign directory.
    run_function : callable, optional
        ``(spec, directory) -> metrics``; default :func:`default_run_function`.

    Returns
    -------
    dict
        The run's metrics (as written to ``metrics.json``).
    """
    final = run_dir(out, spec)
    if (final / "metrics.json").is_file():
        return json.loads((final / "metrics.json").read_text())
    run_function = run_function or default_run_function
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.parent / f".tmp-{final.name}-{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    try:
        metrics = dict(run_function(spec, tmp))
        metrics.setdefault("scenario", spec.scenario_label)
        metrics["controller"] = spec.controller
        metrics["seed"] = spec.seed
        (tmp / "metrics.json").write_text(json.dumps(metrics, indent=2))
        if final.exists():  # a stale incomplete directory without metrics.json
            shutil.rmtree(final)
        os.replace(tmp, final)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return metrics


def _remove_stale_tmp(out: Path, spec: RunSpec) -> None:
    """Delete temporary directories left by a killed earlier attempt at ``spec``."""
    final = run_dir(out, spec)
    if final.parent.is_dir():
        for stale in final.parent.glob(f".tmp-{final.name}-*"):
            shutil.rmtree(stale, ignore_errors=True)


def parse_seeds(text: str) -> list[int]:
    """Parse a seed list: ``"50"`` (seeds 0..49), ``"10:20"`` (10..19) or ``"1,5,7"``.

    Raises
    ------
    CampaignError
        If the text is none of these forms.
    """
    text = text.strip()
    try:
        if "," in text:
            seeds = [int(s) for s in text.split(",") if s.strip()]
        elif ":" in text:
            lo, hi = (int(s) for s in text.split(":", 1))
            seeds = list(range(lo, hi))
        else:
            seeds = list(range(int(text)))
    except ValueError:
        raise CampaignError(f"--seeds {text!r}: expected a count (50), a range (10:20) or a "
                            "list (1,5,7)") from None
    if not seeds or any(s < 0 for s in seeds):
        raise CampaignError(f"--seeds {text!r}: need at least one non-negative seed")
    return seeds


def run_campaign(specs: Iterable[RunSpec], out: str | Path, *,
                 scheduler: str | None = None, n_workers: int = 2,
                 run_function: RunFunction | None = None,
                 on_done: Callable[[RunSpec, dict[str, Any]], None] | None = None
                 ) -> pd.DataFrame:
    """Run every spec not already on disk and return the summary of all of them.

    Parameters
    ----------
    specs : iterable of RunSpec
    out : str or pathlib.Path
        Campaign directory (created if needed).
    scheduler : str, optional
        ``None``: start a local Dask cluster of ``n_workers`` single-threaded processes;
        ``"synchronous"``: run in this process; anything else: address of a running Dask
        scheduler (``tcp://host:8786``).
    n_workers : int
        Workers of the local cluster.
    run_function : callable, optional
        ``(spec, directory) -> metrics``, a module-level function (it is shipped to the
        workers); default :func:`default_run_function`.
    on_done : callable, optional
        Called in this process as ``on_done(spec, metrics)`` for every run, including the
        ones found on disk (progress bars).

    Returns
    -------
    pandas.DataFrame
        One row per finished spec, from :func:`write_summary`.

    Raises
    ------
    CampaignError
        If some runs raised; every other run has finished and is saved first.
    """
    specs = list(dict.fromkeys(specs))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    todo = []
    for spec in specs:
        done = run_dir(out, spec) / "metrics.json"
        if done.is_file():
            if on_done is not None:
                on_done(spec, json.loads(done.read_text()))
        else:
            todo.append(spec)
            _remove_stale_tmp(out, spec)
    failures: list[tuple[RunSpec, BaseException]] = []
    if todo:
        if scheduler == "synchronous":
            for spec in todo:
                try:
                    metrics = run_one(spec, out, run_function)
                except Exception as err:  # reported below; the other runs go on
                    failures.append((spec, err))
                    continue
                if on_done is not None:
                    on_done(spec, metrics)
        else:
            failures = _run_on_dask(todo, out, scheduler, n_workers, run_function, on_done)
    summary = write_summary(out, specs)
    if failures:
        spec, err = failures[0]
        raise CampaignError(
            f"{len(failures)} of {len(todo)} runs failed (the others are saved; fix and run "
            f"again to resume); first: {spec.scenario_label}/{spec.controller}/seed "
            f"{spec.seed}: {type(err).__name__}: {err}")
    return summary


def _run_on_dask(todo: Sequence[RunSpec], out: Path, scheduler: str | None, n_workers: int,
                 run_function: RunFunction | None,
                 on_done: Callable[[RunSpec, dict[str, Any]], None] | None
                 ) -> list[tuple[RunSpec, BaseException]]:
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        if n_workers < 1:
            raise CampaignError(f"--workers must be >= 1, got {n_workers}")
        cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=40)
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout=10)
        except OSError as err:
            raise CampaignError(f"--scheduler {scheduler}: cannot connect: {err}") from None
    try:
        futures = {client.submit(run_one, spec, str(out.resolve()), run_function,
                                 key=f"run-{spec.scenario_label}-{spec.controller}-{spec.seed}-"
                                     f"{time.time_ns()}", pure=False): spec for spec in todo}
        failures = []
        for future in as_completed(futures):
            spec = futures[future]
            try:
                metrics = future.result()
            except Exception as err:  # reported by the caller
                failures.append((spec, err))
                continue
            if on_done is not None:
                on_done(spec, metrics)
        return failures
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def load_run_metrics(out: str | Path, specs: Iterable[RunSpec] | None = None) -> list[dict]:
    """Read ``metrics.json`` of the given specs (default: every finished run under ``out``)."""
    out = Path(out)
    if specs is None:
        paths = sorted((out / "runs").glob("*/*/seed_*/metrics.json"))
    else:
        paths = [run_dir(out, s) / "metrics.json" for s in specs]
    rows = []
    for path in paths:
        if path.is_file():
            rows.append(json.loads(path.read_text()))
    return rows


def write_summary(out: str | Path, specs: Iterable[RunSpec] | None = None) -> pd.DataFrame:
    """Write ``summary.csv`` (and ``summary.parquet`` if pyarrow is installed).

    Returns
    -------
    pandas.DataFrame
        One row per finished run; scalar metrics as columns (lists and dicts as JSON text).
    """
    out = Path(out)
    rows = []
    for metrics in load_run_metrics(out, specs):
        rows.append({k: (json.dumps(v) if isinstance(v, list | dict) else v)
                     for k, v in metrics.items()})
    df = pd.DataFrame(rows)
    if not df.empty:
        df = df.sort_values(["scenario", "controller", "seed"]).reset_index(drop=True)
    df.to_csv(out / "summary.csv", index=False)
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        pass
    else:
        df.to_parquet(out / "summary.parquet", index=False)
    return df
