"""Campaigns: many (scenario, controller, seed) runs on Dask, resumable, keyed by content.

Each run is keyed by ``(scenario digest, controller, seed)`` (:mod:`scenarios.campaigns.runspec`)
and
written to ``<out>/runs/<name>-<digest[:12]>/<controller>/seed_<seed>/`` the moment it
finishes, first into a temporary directory that is then renamed, so a directory holding
``metrics.json`` is always a complete run. Its ``metrics.json`` records the key and the
code version that computed it (:mod:`scenarios.campaigns.versioning`).

Starting the same campaign again skips every run already on disk with the same key and
code version: a killed campaign resumes without losing or recomputing anything. Runs of
another code version are never mixed in: the campaign refuses, or recomputes them with
``recompute_stale=True``. Unreadable run folders are quarantined and recomputed
(:mod:`scenarios.campaigns.integrity`). Repeated runs are run and counted once.

A campaign over several risk levels (``drmpc compare --betas 0.02,0.05,0.1``) runs every
(scenario, controller, seed) at each beta as the beta variant of its scenario
(:func:`scenarios.campaigns.runspec.with_beta`): each beta has its own digest and folder, and the
variant's ``metrics.json`` records ``controller_beta`` and ``scenario_family`` for the
risk-performance frontier (:mod:`scenarios.reporting.frontier`).

Each run can have a wall-time limit; a run past it is recorded as timed out (it appears in
the tables as such) and is retried only under a larger limit.

The runs execute on a Dask cluster: a local cluster of ``n_workers`` processes by default,
an existing scheduler when given its address, or in this process (``"synchronous"``, for
tests and single runs).
"""

from __future__ import annotations

import contextlib
import json
import logging
import math
import os
import shutil
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import dask
from distributed import Client, LocalCluster, as_completed
from distributed.gc import disable_gc_diagnosis

import scenarios.campaigns.versioning as versioning
from scenarios.analysis.evaluation import run_metrics
from scenarios.campaigns._quick_exit import QuickExit
from scenarios.campaigns.campaign_folder import MAX_SEED, check_campaign_outputs
from scenarios.campaigns.integrity import (
    campaign_lock,
    check_run_files,
    discover_specs,
    inspect_runs,
    quarantine,
    read_manifest,
    timed_out_retry,
    write_manifest,
)
from scenarios.campaigns.run_budget import run_level_keys
from scenarios.campaigns.runspec import RunSpec, dedupe, plan_runs, resolve, run_dir, with_beta
from scenarios.campaigns.versioning import scenario_digest
from scenarios.errors import CampaignError, ResultFormatError
from scenarios.io import interrupts
from scenarios.io.preflight import probe_scheduler
from scenarios.io.safe_io import inside
from scenarios.io.timeout import RunTimeout, deadline, progress_check
from scenarios.loop.closed_loop import run_scenario
from scenarios.schema.config import load_scenario

if TYPE_CHECKING:   # pandas is imported by write_summary only: a Dask worker does not need it
    import pandas as pd

__all__ = ["MAX_BETAS", "MAX_SEEDS", "CampaignCluster", "RunSpec", "load_run_metrics",
           "parse_betas", "parse_seeds", "plan_runs", "run_campaign", "run_dir", "run_one",
           "write_summary"]

log = logging.getLogger(__name__)

RunFunction = Callable[["RunSpec", Path], dict[str, Any]]
"""Signature of a run function: ``(spec, directory) -> metrics``; it must write its
artefacts (at least nothing, at most anything) into ``directory``. It may call
:func:`scenarios.io.timeout.check` to honour the run's wall-time limit."""

MAX_SEEDS = 100_000
"""Most seeds one ``--seeds`` argument may name (the list is built in memory)."""

MAX_BETAS = 100
"""Most risk levels one ``--betas`` argument may name (each multiplies the campaign)."""


def default_run_function(spec: RunSpec, directory: Path) -> dict[str, Any]:
    """Run one closed loop and save its arrays (no figures) into ``directory``."""
    scenario = spec.config
    if scenario is None:  # a spec read back from a manifest: the file must be unchanged
        scenario = load_scenario(spec.scenario)
        if spec.beta is not None:
            scenario = with_beta(scenario, spec.beta)
        if spec.digest is not None and scenario_digest(scenario) != spec.digest:
            raise CampaignError(f"{spec.scenario}: changed since the campaign was planned")
    result = run_scenario(scenario, spec.controller, spec.seed, progress=progress_check)
    result.save(directory)
    return run_metrics(result)


def _stored(final: Path, spec: RunSpec, version: str, wall_limit: float | None
            ) -> dict[str, Any] | None:
    """Metrics of a valid run of ``spec`` and ``version`` at ``final``, else None.

    A run recorded as timed out under a smaller limit than ``wall_limit`` does not count.
    """
    if not (final / "metrics.json").is_file():
        return None
    try:
        metrics = check_run_files(final)
    except ResultFormatError:
        return None
    found = (metrics["scenario_digest"], metrics["controller"], metrics["seed"])
    if found != spec.key or metrics["code_version"] != version or \
            timed_out_retry(metrics, wall_limit):
        return None
    return metrics


def run_one(spec: RunSpec, out: str | Path, run_function: RunFunction | None = None,
            wall_limit: float | None = None) -> dict[str, Any]:
    """Execute one run and commit it atomically to :func:`run_dir`.

    The run writes into a fresh temporary sibling directory; ``metrics.json`` is written
    last and the directory is then renamed into place, so a partially written run is never
    mistaken for a finished one. A valid run of the same key and code version already in
    place is returned without running; anything else in place is quarantined first.

    Parameters
    ----------
    spec : RunSpec
    out : str or pathlib.Path
        Campaign directory.
    run_function : callable, optional
        ``(spec, directory) -> metrics``; default :func:`default_run_function`.
    wall_limit : float, optional
        Wall-time limit of the run, s. A run past it is recorded as timed out:
        ``metrics.json`` with ``timed_out = true``, ``wall_limit`` and the periods done.

    Returns
    -------
    dict
        The run's metrics (as written to ``metrics.json``).
    """
    spec = resolve(spec)
    version = versioning.code_version()
    out = Path(out)
    final = run_dir(out, spec)
    stored = _stored(final, spec, version, wall_limit)
    if stored is not None:
        return stored
    run_function = run_function or default_run_function
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.parent / f".tmp-{final.name}-{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    try:
        start = time.perf_counter()
        with deadline(wall_limit):
            try:
                metrics = dict(run_function(spec, tmp))
                metrics["timed_out"] = False
            except RunTimeout as stop:
                shutil.rmtree(tmp)
                tmp.mkdir()
                metrics = {"timed_out": True, "wall_limit": stop.limit,
                           "run_wall_time": time.perf_counter() - start,
                           "periods_done": stop.done, "periods_total": stop.total}
                log.warning("%s timed out: %s", spec.describe(), stop)
        metrics["scenario"] = spec.scenario_label
        metrics["controller"] = spec.controller
        metrics["seed"] = spec.seed
        metrics["scenario_digest"] = spec.key[0]
        metrics["code_version"] = version
        if spec.beta is not None:  # a beta variant: where it belongs on the frontier
            metrics["controller_beta"] = float(spec.beta)
            metrics["scenario_family"] = spec.family
        if spec.config is not None:  # where it belongs on the run-level frontier

            metrics.update(run_level_keys(spec.config, spec.controller))
        (tmp / "metrics.json").write_text(json.dumps(metrics, indent=2))
        if final.exists():
            again = _stored(final, spec, version, wall_limit)
            if again is not None:  # the same run committed meanwhile (a retried task)
                return again
            quarantine(out, final, f"{final}: replaced by a new run of the same key")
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

    At most :data:`MAX_SEEDS` seeds. Repeated seeds are kept here (the campaign drops
    them with a warning).

    Raises
    ------
    CampaignError
        If the text is none of these forms, names no seed, a negative seed or too many.
    """
    raw = text
    text = text.strip()
    form = "expected a count (50), a range (10:20) or a list (1,5,7)"
    try:
        if "_" in text:     # int() reads "1_000" as 1000: not a form a user means
            raise ValueError
        if "," in text:
            parts = [s.strip() for s in text.split(",")]
            if len(parts) > MAX_SEEDS:
                raise OverflowError
            seeds = [int(s) for s in parts if s]
        elif ":" in text:
            lo, hi = (int(s) for s in text.split(":", 1))
            if hi - lo > MAX_SEEDS:
                raise OverflowError
            seeds = list(range(lo, hi))
        else:
            n = int(text)
            if n > MAX_SEEDS:
                raise OverflowError
            seeds = list(range(n))
    except ValueError:
        raise CampaignError(f"--seeds {raw!r}: {form}") from None
    except OverflowError:
        raise CampaignError(f"--seeds {raw!r}: more than {MAX_SEEDS} seeds") from None
    if not seeds:
        raise CampaignError(f"--seeds {raw!r}: names no seed ({form})")
    if any(s < 0 for s in seeds):
        raise CampaignError(f"--seeds {raw!r}: seeds must be non-negative")

    if max(seeds) > MAX_SEED:
        raise CampaignError(f"--seeds {raw!r}: seed {max(seeds)} is above the largest seed "
                            f"{MAX_SEED} (the same rule as `drmpc run --seed`)")
    return seeds


def parse_betas(text: str) -> list[float]:
    """Parse ``--betas``: comma-separated risk levels in (0, 1), e.g. ``"0.02,0.05,0.1"``.

    Repeated values are kept here (the campaign drops them with a warning).

    Raises
    ------
    CampaignError
        If the text names no beta, more than :data:`MAX_BETAS`, or one that is not a
        number strictly between 0 and 1.
    """
    parts = [p.strip() for p in text.split(",")]
    parts = [p for p in parts if p]
    form = "expected comma-separated risk levels in (0, 1), e.g. --betas 0.02,0.05,0.1"
    if not parts:
        raise CampaignError(f"--betas {text!r}: names no beta ({form})")
    if len(parts) > MAX_BETAS:
        raise CampaignError(f"--betas: {len(parts)} values, more than {MAX_BETAS}")
    betas = []
    for part in parts:
        try:
            if "_" in part:  # float() reads "0.0_5" as 0.05: not a form a user means
                raise ValueError
            beta = float(part)
        except ValueError:
            raise CampaignError(f"--betas {text!r}: {part!r} is not a number ({form})"
                                ) from None
        if not (math.isfinite(beta) and 0.0 < beta < 1.0):
            raise CampaignError(f"--betas {text!r}: {part} is not strictly between 0 and 1 "
                                "(beta is the probability a chance constraint may be violated)")
        betas.append(beta)
    return betas


def _stale_message(out: Path, stale: Sequence[tuple[RunSpec, str]], version: str) -> str:
    versions = sorted({v for _, v in stale})
    return (f"{out}: {len(stale)} run(s) were computed by code version "
            f"{', '.join(versions)}, not the installed {version} (first: "
            f"{stale[0][0].describe()}); they are not mixed with new runs. Run again with "
            "--recompute-stale to recompute them (the old ones move to quarantine/), or "
            "choose another --out")


def run_campaign(specs: Iterable[RunSpec], out: str | Path, *,
                 scheduler: str | None = None, n_workers: int = 2,
                 run_function: RunFunction | None = None,
                 on_done: Callable[[RunSpec, dict[str, Any]], None] | None = None,
                 wall_limit: float | None = None, recompute_stale: bool = False,
                 cluster: CampaignCluster | None = None) -> pd.DataFrame:
    """Run every spec not already on disk and return the summary of all of them.

    Parameters
    ----------
    specs : iterable of RunSpec
        Repeats (same key) are dropped with a warning.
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
    wall_limit : float, optional
        Per-run wall-time limit, s (None: none).
    recompute_stale : bool
        Recompute runs found on disk that another code version computed (default: refuse).
    cluster : CampaignCluster, optional
        Where to run (its ``scheduler`` and ``n_workers`` then replace the arguments), left
        open for the caller (e.g. to draw the report's figures on the same workers) and
        started only if some run is to be done. Default: a cluster of this call, closed
        before it returns.

    Returns
    -------
    pandas.DataFrame
        One row per finished spec, from :func:`write_summary`.

    Raises
    ------
    CampaignError
        If runs of another code version are on disk (and ``recompute_stale`` is False),
        another campaign holds the folder, or some runs raised (every other run has
        finished and is saved first).
    """
    specs = dedupe(specs)
    if not specs:
        raise CampaignError("no runs to do")

    out = Path(out)
    check_campaign_outputs(out, {s.scenario_label for s in specs} | {s.family for s in specs})
    out.mkdir(parents=True, exist_ok=True)
    version = versioning.code_version()
    with campaign_lock(out):
        state = inspect_runs(out, specs, code_version=version, wall_limit=wall_limit,
                             retry_timeouts=True)
        if state.stale and not recompute_stale:
            raise CampaignError(_stale_message(out, state.stale, version))
        for spec, old in state.stale:
            quarantine(out, run_dir(out, spec), f"computed by code version {old}, "
                       f"recomputed by {version}")
        write_manifest(out, specs, version, wall_limit)
        if on_done is not None:
            for spec, metrics in state.done:
                on_done(spec, metrics)
        todo = state.todo
        log.info("%s: %d run(s), %d on disk, %d to run%s (code version %s)", out, len(specs),
                 len(state.done), len(todo), "" if not todo else " on " + (
                     scheduler or f"a local cluster of {n_workers} worker(s)"), version)
        for spec in todo:
            _remove_stale_tmp(out, spec)
        failures: list[tuple[RunSpec, BaseException]] = []
        foreign: list[tuple[RunSpec, str]] = []

        def finished(spec: RunSpec, metrics: dict[str, Any]) -> None:
            if metrics.get("code_version") != version:
                foreign.append((spec, str(metrics.get("code_version"))))
            if on_done is not None:
                on_done(spec, metrics)

        if todo:
            if cluster is not None:
                scheduler = cluster.scheduler
            if scheduler == "synchronous":
                for spec in todo:
                    try:
                        metrics = run_one(spec, out, run_function, wall_limit)
                    except Exception as err:  # reported below; the other runs go on
                        interrupts.check()   # unless a Ctrl-C became this error (issue 21)
                        failures.append((spec, err))
                        continue
                    finished(spec, metrics)
            elif cluster is not None:
                failures = _run_on_dask(todo, out, cluster, run_function, finished,
                                        wall_limit)
            else:
                with CampaignCluster(out, scheduler, n_workers) as own:
                    failures = _run_on_dask(todo, out, own, run_function, finished,
                                            wall_limit)
        summary = write_summary(out, specs)
    if failures:
        spec, err = failures[0]
        raise CampaignError(
            f"{len(failures)} of {len(todo)} runs failed (the others are saved; fix and run "
            f"again to resume); first: {spec.describe()}: {type(err).__name__}: {err}")
    if foreign:
        raise CampaignError(
            f"{len(foreign)} run(s) were computed by workers running code version "
            f"{foreign[0][1]}, not this process's {version}: install the same drmpc on the "
            "workers (these runs are not in the tables)")
    return summary


WORKER_LOG = "workers.log"
"""File (in the campaign folder) that receives the local workers' stderr."""


@contextlib.contextmanager
def _stderr_to(log_path: Path):
    """Point this process's stderr (file descriptor 2) at ``log_path`` for the block.

    Dask's nannies live in this process and log to stderr while a cluster starts or closes
    (on Ctrl-C, with tracebacks of cancelled tasks); those lines belong in the workers' log.
    """
    sys.stderr.flush()
    saved = os.dup(2)
    with open(log_path, "ab") as log:
        os.dup2(log.fileno(), 2)
    try:
        yield
    finally:
        sys.stderr.flush()
        os.dup2(saved, 2)
        os.close(saved)


LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "200ms",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
}
"""Dask settings of the local cluster (its scheduler, nannies and workers).

Dask's defaults serve its dashboard and diagnostics, which a campaign does not show: a
statistical profiler sampling each worker's task thread every 10 ms (about 5 % of a run's
CPU), an event-loop tick every 20 ms, memory checks every 100 ms and system samples every
0.5 s in every process. Idle, a cluster of 2 workers cost 0.95 s of CPU per 10 s with them and
0.2 s with these (measured in this process and the workers)."""


def _start_local_cluster(n_workers: int, log_path: Path):
    """Start a local Dask cluster that a Ctrl-C can interrupt without tracebacks.

    A Ctrl-C in the terminal reaches the whole process group, the worker processes too,
    and a worker interrupted while it starts prints a traceback of its own. The workers
    are therefore spawned with their stderr on ``log_path`` (this process's stderr is
    pointed there while the cluster starts, and restored after). The cluster is built in
    a helper thread so that the main thread stays interruptible; on Ctrl-C it waits for
    the start to end, closes whatever started, and re-raises KeyboardInterrupt. The
    cluster's Dask settings are :data:`LOCAL_CLUSTER_CONFIG`.
    """
    box: dict[str, Any] = {}

    def build() -> None:
        try:
            with dask.config.set(LOCAL_CLUSTER_CONFIG):  # read as the servers are made
                box["cluster"] = LocalCluster(n_workers=n_workers, threads_per_worker=1,
                                              processes=True, dashboard_address=":0",
                                              silence_logs=40)
            # The in-process scheduler installs a garbage-collector callback (a diagnostic
            # that nothing here reads). A KeyboardInterrupt raised while a gc callback runs
            # is printed as "Exception ignored" and lost: `drmpc compare` then went on as if
            # no Ctrl-C had come (seen in about 1 of 10 interrupts, then a hang waiting on
            # the killed workers). Without the callback the interrupt reaches the command.

            disable_gc_diagnosis(force=True)
        except BaseException as err:  # noqa: BLE001  (reported by the main thread)
            box["error"] = err

    with _stderr_to(log_path):
        thread = threading.Thread(target=build, name="drmpc-cluster-start", daemon=True)
        thread.start()
        try:
            while thread.is_alive():
                thread.join(0.1)
        except KeyboardInterrupt:
            thread.join(60.0)
            if "cluster" in box:
                box["cluster"].close()
            raise
    if "error" in box:
        err = box["error"]
        if isinstance(err, KeyboardInterrupt):
            raise err
        raise CampaignError(f"the local Dask cluster did not start ({type(err).__name__}: "
                            f"{err}); see {log_path}") from None
    return box["cluster"]


class CampaignCluster:
    """Where a campaign's runs are computed: a Dask client, connected on first use.

    ``drmpc compare`` keeps it open after the runs and hands its workers the drawing of the
    report's figures (:meth:`executor`), so that they are drawn in parallel without starting
    new processes. Use it as a context manager, or call :meth:`close`.

    Parameters
    ----------
    out : str or pathlib.Path
        Campaign directory (a local cluster's workers write their stderr to
        ``out / WORKER_LOG``).
    scheduler : str, optional
        ``None``: a local cluster of ``n_workers`` single-threaded processes, started on the
        first call of :meth:`client`; ``"synchronous"``: none (runs go in this process);
        anything else: the address of a running Dask scheduler (``tcp://host:8786``).
    n_workers : int
        Workers of the local cluster.
    """

    def __init__(self, out: str | Path, scheduler: str | None = None,
                 n_workers: int = 2) -> None:
        self.out = Path(out)
        self.scheduler = scheduler
        self.n_workers = n_workers
        self._cluster = None
        self._client = None

    @property
    def started(self) -> bool:
        """Whether a client is connected (a local cluster started)."""
        return self._client is not None

    def client(self):
        """Return the ``distributed.Client``, starting or connecting on the first call.

        Raises
        ------
        CampaignError
            If ``scheduler`` is ``"synchronous"``, the local cluster does not start or the
            scheduler cannot be reached.
        """
        if self._client is not None:
            return self._client
        if self.scheduler == "synchronous":
            raise CampaignError("a synchronous campaign has no Dask client")

        if self.scheduler is None:
            if self.n_workers < 1:
                raise CampaignError(f"--workers must be >= 1, got {self.n_workers}")
            self.out.mkdir(parents=True, exist_ok=True)
            self._cluster = _start_local_cluster(self.n_workers, self.out / WORKER_LOG)
            self._client = Client(self._cluster)

            self._client.register_plugin(QuickExit())
        else:
            probe_scheduler(self.scheduler)
            try:
                self._client = Client(self.scheduler, timeout=10)
            except (OSError, MemoryError, ValueError, TypeError) as err:
                raise CampaignError(f"--scheduler {self.scheduler}: cannot connect: "
                                    f"{type(err).__name__}: {err}") from None
        return self._client

    def executor(self):
        """Return a ``concurrent.futures.Executor`` on the workers, or None if not started.

        The report's figures go to workers that are already up; a cluster is not started for
        them alone (a resumed campaign with every run on disk draws them in this process).
        """
        if self._client is None:
            return None
        return self._client.get_executor(pure=False)

    def close(self) -> None:
        """Close the client, and the local cluster if this object started it."""
        client, cluster = self._client, self._cluster
        self._client = self._cluster = None
        if cluster is None:
            if client is not None:
                client.close()
            return
        with _stderr_to(self.out / WORKER_LOG):  # the nannies log while they close
            if client is not None:
                client.close()
            cluster.close()

    def __enter__(self) -> CampaignCluster:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _run_on_dask(todo: Sequence[RunSpec], out: Path, cluster: CampaignCluster,
                 run_function: RunFunction | None,
                 finished: Callable[[RunSpec, dict[str, Any]], None],
                 wall_limit: float | None) -> list[tuple[RunSpec, BaseException]]:
    client = cluster.client()
    futures = {client.submit(run_one, spec, str(out.resolve()), run_function, wall_limit,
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
        finished(spec, metrics)
    return failures


def _specs_of(out: Path, specs: Iterable[RunSpec] | None) -> tuple[list[RunSpec], str | None]:
    """Return the specs and the code version the tables of ``out`` are built from."""
    manifest = read_manifest(out)
    if specs is None:
        manifest = manifest or discover_specs(out)
        return manifest.specs, manifest.code_version or None
    specs = dedupe(specs)
    if manifest is not None and {s.key for s in specs} <= {s.key for s in manifest.specs}:
        return specs, manifest.code_version

    return specs, versioning.code_version()


def check_campaign_folder(out: str | Path) -> None:
    """Check every run a report of ``out`` would read, moving and writing nothing.

    Damage a crash can cause (a truncated ``metrics.json``) passes: the report quarantines
    it. What a crash cannot cause does not (:class:`scenarios.io.safe_io.UnsafeFolderError`): a
    path that leads outside the folder, a pipe or a device, a file beyond its size bound.

    Raises
    ------
    CampaignError
        Naming the file and what is wrong with it.
    """
    out = Path(out)
    specs, _ = _specs_of(out, None)
    for spec in specs:
        d = inside(out, run_dir(out, spec))
        if (d / "metrics.json").exists() or (d / "metrics.json").is_symlink():
            try:
                check_run_files(d, out)
            except ResultFormatError:
                continue


def load_run_metrics(out: str | Path, specs: Iterable[RunSpec] | None = None) -> list[dict]:
    """Read the metrics of the valid, current runs of a campaign.

    Only runs whose key and code version match are returned; unreadable run folders are
    quarantined (with a warning naming the bad file), runs of another version or not on
    disk are left out with a warning.

    Parameters
    ----------
    out : str or pathlib.Path
        Campaign directory.
    specs : iterable of RunSpec, optional
        The runs (repeats dropped). Default: those of the folder's manifest
        (``campaign.json``), or, without one, every keyed run found under ``out/runs``.

    Returns
    -------
    list of dict
        One ``metrics.json`` per run, in the order of ``specs``.
    """
    out = Path(out)
    specs, version = _specs_of(out, specs)
    state = inspect_runs(out, specs, code_version=version)
    if state.stale:
        _warn_once(out, f"{len(state.stale)} run(s) of another code version are left out of "
                   f"the tables (first: {state.stale[0][0].describe()})")
    missing = len(state.missing) + len(state.retry)
    if missing:
        _warn_once(out, f"{missing} of {len(specs)} run(s) are not on disk and are left out "
                   "of the tables; run `drmpc compare` again to complete them")
    return [metrics for _, metrics in state.done]


_WARNED: set[tuple[str, str]] = set()


def _warn_once(out: Path, message: str) -> None:
    """Log a warning about ``out`` once per process (tables read the runs several times)."""
    key = (str(out.resolve()), message)
    if key not in _WARNED:
        _WARNED.add(key)
        log.warning("%s", message)


def write_summary(out: str | Path, specs: Iterable[RunSpec] | None = None) -> pd.DataFrame:
    """Write ``summary.csv`` and ``summary.parquet`` (one row per valid run).

    Returns
    -------
    pandas.DataFrame
        One row per valid run; scalar metrics as columns (lists and dicts as JSON text).
    """
    import pandas as pd  # on demand: a campaign's workers (run_one) never load pandas (0.4 s)

    out = Path(out)
    rows = []
    for metrics in load_run_metrics(out, specs):
        rows.append({k: (json.dumps(v) if isinstance(v, list | dict) else v)
                     for k, v in metrics.items()})
    df = pd.DataFrame(rows)
    if not df.empty:
        df = df.sort_values(["scenario", "controller", "seed"]).reset_index(drop=True)
    df.to_csv(out / "summary.csv", index=False)
    with open(out / "summary.parquet", "wb") as fh:   # pyarrow is a dependency; a file
        df.to_parquet(fh, index=False)                # object: pyarrow cannot open a path
    return df                                         # of undecodable bytes (LC_ALL=C)
