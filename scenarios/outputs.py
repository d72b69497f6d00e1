"""What ``drmpc run`` writes, as a function a notebook can call.

* :func:`write_run`: one run's ``result.npz`` + ``result.json``, ``timeseries.csv``,
  ``metrics.json``, its figures and, optionally, an animated GIF and a ROS 2 bag. Everything
  is written into a fresh folder beside ``out`` and moved in at the end, so an error or a
  Ctrl-C while writing leaves ``out`` as it was, never half a run.
* :func:`scenarios.comparison.write_comparison` (its own module, so that ``drmpc run``
  imports no campaign or report library): a finished campaign's tables, figures and reports.

The command line prints what they return; they print nothing.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Callable
from contextlib import AbstractContextManager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from scenarios.analysis.evaluation import run_metrics
from scenarios.analysis.timeseries import to_dataframe
from scenarios.loop.result import ClosedLoopResult

__all__ = ["RunOutputs", "write_run"]

Status = Callable[[str], AbstractContextManager[Any]]
"""``status(text)``: a context manager shown around a slow stage (e.g. rich's
``Console.status``)."""


@dataclass(frozen=True)
class RunOutputs:
    """What :func:`write_run` wrote.

    Attributes
    ----------
    files : tuple of str
        Names of the files and folders written into ``out``, in the order written.
    metrics : dict
        The run's metrics (``metrics.json``).
    """

    files: tuple[str, ...]
    metrics: dict[str, Any]


def write_run(result: ClosedLoopResult, out: str | Path, *, figures: bool = True,
              gif: bool = False, bag: bool = False, status: Status | None = None
              ) -> RunOutputs:
    """Write one run's outputs into ``out``, all of them or none.

    Parameters
    ----------
    result : ClosedLoopResult
    out : str or pathlib.Path
        Output folder (created; other files in it are kept, a former run's replaced).
    figures : bool
        Write ``map.png``, ``ambiguity.png``, ``learning.png``, ``clearance.png``,
        ``solve_times.png`` (matplotlib's Agg backend is selected).
    gif : bool
        Also ``run.gif`` (with ``figures``).
    bag : bool
        Also ``bag/``, a ROS 2 bag (MCAP) of the run.
    status : callable, optional
        ``status(text)`` context manager around the figures (a progress display).

    Returns
    -------
    RunOutputs

    Raises
    ------
    OSError
        If a file cannot be written; ``out`` is then as it was.
    """
    out = Path(out)
    staging = None
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
        result.save(staging)
        to_dataframe(result).to_csv(staging / "timeseries.csv")
        metrics = run_metrics(result)
        (staging / "metrics.json").write_text(json.dumps(metrics, indent=2))
        written = ["result.npz", "result.json", "timeseries.csv", "metrics.json"]
        if figures:
            # on demand: matplotlib (0.5 s CPU) only when figures are asked for
            from scenarios.reporting import plots

            plots.use_file_backend()
            with status("drawing figures") if status else contextlib.nullcontext():
                written += [p.name for p in plots.save_run_figures(result, staging, gif=gif)]
        if bag:
            # on demand: rosbags and its message types only for --bag
            from scenarios.bags import write_run_bag

            written.append(write_run_bag(result, staging / "bag").name)
        out.mkdir(parents=True, exist_ok=True)
        for path in staging.iterdir():      # whatever was written, not a list kept in step
            if path.is_dir() and (out / path.name).is_dir():    # the bag of a previous run
                shutil.rmtree(out / path.name)
            os.replace(path, out / path.name)
    finally:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)
    return RunOutputs(tuple(written), metrics)
