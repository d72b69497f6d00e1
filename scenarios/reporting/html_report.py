"""The campaign report as one self-contained HTML page, ``report.html``.

Written by :func:`write_html_report` beside ``report.md`` (``drmpc compare`` and ``drmpc
report`` call it through :func:`scenarios.reporting.report.write_campaign_outputs`). The page opens
from
the file system without a server or network: the figures are embedded as PNG data URIs, the
style and the script (sorting, drill-down) are inline, and nothing is fetched. It is rendered
by jinja2 from ``scenarios/reporting/templates/``.

For each scenario the page shows the summary sentences, the comparison table (sortable; the
rates with their Wilson 95% intervals), the rate figure, the map with every controller's path
(first seed), the sections that the slots return, the first seed's clearance and solve-time
comparisons, and the table of runs. Clicking a run opens its drill-down: its metrics and its
map, clearance, learning and solve-time figures (and the moving obstacles' predicted sets
for a run that has some). Those figures are drawn for at most
:data:`DRILLDOWN_MAX_RUNS` runs of the campaign (:func:`drilldown_runs`: notable runs first,
then the lowest seeds), at :data:`DRILLDOWN_DPI`; the other runs show the ``drmpc run``
command that draws them. Each drilled-down run costs about 0.4 s of CPU (matplotlib) and
90 KB of page; the README's campaign (5 controllers x 10 seeds) gives a page of about 2.5 MB.
Given an executor (:class:`DrilldownFigures`; ``drmpc compare`` passes its Dask workers,
``drmpc report`` a pool of processes), the runs' figures are drawn in parallel, in other
processes, while this one draws and writes the rest; the page is the same byte for byte.
``drmpc compare`` submits them even earlier, as its last runs finish
(:class:`DrilldownPrefetch`), so that a worker with no run left draws instead of waiting.

Slots (each returns nothing until the feature it shows exists; the page renders whatever they
return, in place, see :class:`ReportSection`):

* :func:`calibration_section` (issue 7): violation rate when binding against beta, per
  controller, and the margin ratio;
* :func:`frontier_section` (issue 7): the risk-performance frontier of a campaign over several
  betas (``drmpc compare ... --betas``);
* :func:`planned_path_of` (issue 8): the reference planner's path of a run, drawn on the
  run's map in the drill-down (the campaign map is :func:`scenarios.reporting.plots.plot_map`'s,
  which
  draws the planned path itself once it has one).
"""

from __future__ import annotations

import logging
import math
import re
import shlex
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import jinja2
import matplotlib
import numpy as np
import pandas as pd

from scenarios.analysis.metrics import wilson_interval
from scenarios.campaigns.campaign import RunSpec, run_dir
from scenarios.campaigns.integrity import load_result, read_manifest
from scenarios.errors import ResultFormatError, ScenarioPackageError
from scenarios.loop.controllers import CONTROLLERS
from scenarios.reporting.frontier import frontier_section as _frontier_section
from scenarios.reporting.plots import plot_clearance, plot_learning, plot_map, plot_solve_times
from scenarios.reporting.plots._style import FAST_RC
from scenarios.reporting.plots.forecast import plot_predicted_sets
from scenarios.reporting.plots.map import planned_paths
from scenarios.reporting.run_frontier import run_budget_section as _run_budget_section
from scenarios.reporting.sections import ReportFigure, ReportSection, png_bytes
from scenarios.reporting.tables import COMPARISON_COLUMNS, summary_lines
from scenarios.schema.library import list_scenarios

if TYPE_CHECKING:   # not imported at run time: a worker drawing figures does not need pandas
    import pandas as pd

__all__ = [
    "DRILLDOWN_DPI",
    "DRILLDOWN_MAX_RUNS",
    "CampaignView",
    "DrilldownFigures",
    "DrilldownPrefetch",
    "calibration_section",
    "drilldown_runs",
    "frontier_section",
    "planned_path_of",
    "write_html_report",
]

DRILLDOWN_MAX_RUNS = 20
"""Runs of a campaign whose drill-down figures are drawn and embedded."""

DRILLDOWN_DPI = 55
"""Resolution of the drill-down figures, dots per inch (about 80 KB per run in PNG)."""

RUN_COLUMNS = (
    ("controller", "controller", "{}", 1.0),
    ("scenario", "scenario", "{}", 1.0),
    ("seed", "seed", "{:d}", 1.0),
    ("collision", "collision", "{}", 1.0),
    ("min_clearance", "min clearance (cm)", "{:.1f}", 100.0),
    ("max_violation_rate", "max violation rate", "{:.4f}", 1.0),
    ("binding_count", "binding steps", "{:d}", 1.0),
    ("binding_violation_count", "violations when binding", "{:d}", 1.0),
    ("reached_goal", "reached goal", "{}", 1.0),
    ("time_to_goal", "time to goal (s)", "{:.2f}", 1.0),
    ("path_length", "path length (m)", "{:.2f}", 1.0),
    ("stalled", "stalled", "{}", 1.0),
    ("progress", "progress", "{:.2f}", 1.0),
    ("replans", "replans", "{:d}", 1.0),
    ("solve_time_median", "solver time (ms)", "{:.2f}", 1e3),
    ("solver_cpu_time_median", "solver CPU (ms)", "{:.2f}", 1e3),
    ("wall_time_median", "solve wall (ms)", "{:.2f}", 1e3),
    ("wall_time_p95", "solve wall p95 (ms)", "{:.2f}", 1e3),
    ("fallback_count", "fallbacks", "{:d}", 1.0),
    ("eps_hat_median", "median eps_hat (mm)", "{:.3f}", 1e3),
)
"""Columns of the table of runs: metric key, header, format, scale. Keys absent from every
run's ``metrics.json`` are left out (``stalled``, ``progress``, ``replans`` arrive with issue 8)."""


@dataclass(frozen=True)
class CampaignView:
    """What a slot is given: one scenario of a finished campaign.

    Attributes
    ----------
    out : pathlib.Path
        Campaign directory (runs under ``out/runs/<scenario>/<controller>/seed_<seed>``,
        see :func:`scenarios.campaigns.campaign.run_dir`).
    scenario : str
        Scenario label.
    rows : list of dict
        ``metrics.json`` of every finished run of this scenario.
    table : pandas.DataFrame
        This scenario's rows of :func:`scenarios.reporting.tables.aggregate`.
    beta : float or None
        Risk level of the chance constraints of the runs (None if unknown).
    figure_dir : pathlib.Path or None
        Folder of this scenario's first-seed comparison figures.
    """

    out: Path
    scenario: str
    rows: list[dict[str, Any]]
    table: pd.DataFrame
    beta: float | None = None
    figure_dir: Path | None = None


def calibration_section(view: CampaignView) -> ReportSection | None:
    """Slot (issue 7): the calibration of the stage-1 chance constraints, per controller.

    Pooled over the scenario's runs (``metrics.json``, groups
    :func:`~scenarios.analysis.evaluation.constraint_level_metrics` and
    :func:`~scenarios.analysis.evaluation.margin_metrics`): the instants
    where the plan kept its stage-1 margins and rode one (``binding_kept_count``), the
    violations that followed, their rate with its Wilson 95 % interval against beta, the
    instants where a margin gave way and the violations after them, and the median stage-1
    margin (with its model-error part where the construction splits it). The ratio of the
    margin to the oracle-needed one is measured by ``benchmarks/calibration.py`` (it needs a
    Monte Carlo of the plant): it is not on this page.

    Parameters
    ----------
    view : CampaignView

    Returns
    -------
    ReportSection or None
        None where no run recorded the calibration event (runs of an older code version,
        the open-loop policy) or where no controller rode a constraint.
    """
    records = []
    for controller in dict.fromkeys(str(r.get("controller")) for r in view.rows):
        runs = [r for r in view.rows if str(r.get("controller")) == controller
                and r.get("binding_kept_count") is not None]
        if not runs:
            continue
        kept = sum(int(r["binding_kept_count"]) for r in runs)
        viol = sum(int(r.get("binding_kept_violation_count") or 0) for r in runs)
        gave = sum(int(r.get("gave_way_count") or 0) for r in runs)
        gave_viol = sum(int(r.get("gave_way_violation_count") or 0) for r in runs)
        lo, hi = wilson_interval(viol, kept) if kept else (math.nan, math.nan)
        margins = [float(r["stage1_margin_median"]) for r in runs
                   if _finite(r.get("stage1_margin_median"))]
        model = [float(r["stage1_margin_model_median"]) for r in runs
                 if _finite(r.get("stage1_margin_model_median"))]
        records.append({
            "controller": controller, "scenario": view.scenario, "runs": len(runs),
            "binding (margin kept)": kept,
            "violations": viol, "rate": viol / kept if kept else math.nan,
            "Wilson low": lo, "Wilson high": hi, "margin gave way": gave,
            "violations after": gave_viol,
            "median margin (mm)": 1e3 * float(np.median(margins)) if margins else math.nan,
            "model part (mm)": 1e3 * float(np.median(model)) if model else math.nan})
    if not records or not any(r["binding (margin kept)"] for r in records):
        return None
    beta = "beta" if view.beta is None else f"beta = {view.beta:g}"
    text = [f"At the instants where a controller kept its stage-1 margins and its planned "
            f"position rode a constraint (within 1 mm of the tightened bound), the chance "
            f"constraint P(violation) <= beta was imposed and binding: a calibrated "
            f"controller's violation rate there sits near {beta}, and its Wilson interval "
            f"is not above it (steps of a run are correlated: the interval is optimistic). "
            f"Instants where a margin gave way (the plan could not keep it and held the "
            f"physical bound instead) are counted apart; the nominal MPC has no margin, so "
            f"every binding instant of it is on the physical bound."]
    return ReportSection("calibration of the chance constraints", text,
                         table=pd.DataFrame(records).set_index("controller"))


def frontier_section(view: CampaignView) -> ReportSection | None:
    """Slot (issue 7): the risk-performance frontier of a campaign over several betas.

    Collision rate, violation rate when binding and time to goal against beta for each
    controller, from campaigns run with ``drmpc compare ... --betas 0.02,0.05,0.1``: see
    :func:`scenarios.reporting.frontier.frontier_section`.

    Parameters
    ----------
    view : CampaignView

    Returns
    -------
    ReportSection or None
        None: the block is left out of the page (a scenario that is no beta variant).
    """
    return _frontier_section(view)


def run_budget_section(view: CampaignView) -> ReportSection | None:
    """Slot (issue 17): per-run collision rates against the run budget, the ledger.

    See :func:`scenarios.reporting.run_frontier.run_budget_section`; None without run budgets.
    """
    return _run_budget_section(view)


SLOTS: tuple[Callable[[CampaignView], ReportSection | None], ...] = (
    calibration_section, frontier_section, run_budget_section)
"""The slot functions, in the order their blocks appear (after the map)."""


def _result(future: Any, poll: float = 0.2) -> Any:
    """Return ``future.result()``, waking every ``poll`` seconds while waiting.

    Python runs a signal's handler in the main thread, when it next executes bytecode; a
    Ctrl-C that the system delivers to another thread (a Dask client runs its event loop in
    one) does not wake a wait without a timeout. Polling lets the KeyboardInterrupt through
    within ``poll`` seconds.
    """
    while True:
        try:
            return future.result(timeout=poll)
        except TimeoutError:
            if future.done():   # the drawing itself raised TimeoutError
                raise


def planned_path_of(result) -> np.ndarray | None:
    """Slot (issue 8): the reference planner's path of a run, or None.

    Parameters
    ----------
    result : scenarios.loop.result.ClosedLoopResult

    Returns
    -------
    numpy.ndarray of shape (P, 2), or None
        Waypoints in metres of the last path the planner made after a replan
        (:func:`scenarios.reporting.plots.map.planned_paths`), drawn dashed on the run's map in the
        drill-down; None for a run without replans or without planner (the map itself draws
        the first planned path and every replan).
    """
    paths = planned_paths(result)
    return paths[-1][2] if len(paths) > 1 else None


def _finite(value) -> bool:
    try:
        return value is not None and math.isfinite(float(value))
    except (TypeError, ValueError):
        return False


def _cell(value, fmt: str, scale: float = 1.0) -> dict[str, str]:
    """Return a table cell: the text shown and the key it sorts by (blank sorts last)."""
    if isinstance(value, bool | np.bool_):
        return {"text": "yes" if value else "no", "sort": "1" if value else "0"}
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return {"text": "–", "sort": ""}
    if isinstance(value, int | float | np.integer | np.floating):
        scaled = float(value) * scale
        try:
            text = fmt.format(int(round(scaled)) if fmt.endswith("d}") else scaled)
        except (ValueError, TypeError):
            text = str(value)
        return {"text": text, "sort": repr(scaled)}
    return {"text": str(value), "sort": str(value)}


def comparison_columns(table: pd.DataFrame) -> list[tuple[str, str, str, str | None]]:
    """Columns of the HTML table, from :data:`~scenarios.reporting.tables.COMPARISON_COLUMNS`.

    The ``*_ci`` text columns are dropped; a rate ``<name>_rate`` whose table has
    ``<name>_ci_low`` and ``<name>_ci_high`` shows its interval in the same cell.

    Returns
    -------
    list of tuple
        ``(key, header, format, interval_base or None)``.
    """
    out = []
    for key, head, fmt in COMPARISON_COLUMNS:
        if key.endswith("_ci") or key not in table.columns:
            continue
        if key != "controller" and "scenario" in table.columns and not any(
                c[0] == "scenario" for c in out):   # second: which scenario the row is
            out.append(("scenario", "scenario", "{}", None))
        base = key.removesuffix("_rate") if key.endswith("_rate") else None
        if base is not None and not {f"{base}_ci_low", f"{base}_ci_high"} <= set(table.columns):
            base = None
        out.append((key, head + (" [95% CI]" if base else ""), fmt, base))
    return out


def _comparison_rows(table: pd.DataFrame, columns) -> list[list[dict[str, str]]]:
    rows = []
    for _, r in table.iterrows():
        cells = []
        for key, _head, fmt, base in columns:
            cell = _cell(r[key], fmt)
            if base is not None and _finite(r[key]):
                lo, hi = r[f"{base}_ci_low"], r[f"{base}_ci_high"]
                if _finite(lo) and _finite(hi):
                    digits = max(3, len(fmt.format(0.0).split(".")[-1]))
                    cell["interval"] = f"[{lo:.{digits}f}, {hi:.{digits}f}]"
            cells.append(cell)
        rows.append(cells)
    return rows


def _generic_table(frame: pd.DataFrame) -> dict[str, Any]:
    """Return a slot's DataFrame as headers and cells (4 significant digits).

    A named index (e.g. ``controller``) becomes the first column: it is what tells the rows
    apart.
    """
    if any(name is not None for name in frame.index.names):
        frame = frame.reset_index()
    heads = [str(c) for c in frame.columns]
    rows = [[_cell(v, "{:.4g}") for v in r] for r in frame.itertuples(index=False)]
    return {"heads": heads, "rows": rows}


def run_argument(out: Path, label: str) -> str:
    """Return the SCENARIO argument of ``drmpc run`` that reruns scenario ``label``.

    A library scenario is named; a scenario given to ``drmpc compare`` as a file is that
    file's path, as given (shell-quoted), read from the folder's ``campaign.json``; without
    a manifest, the label.
    """
    try:
        manifest = read_manifest(out)
    except ScenarioPackageError:
        manifest = None
    for spec in manifest.specs if manifest is not None else ():
        if spec.scenario_label == label:
            source = spec.scenario
            if source in {e.name for e in list_scenarios()}:
                return source
            return shlex.quote(source)
    return shlex.quote(label)


def run_id(scenario: str, controller: str, seed: int) -> str:
    """HTML id of a run's drill-down (``run-three_zones-drmpc-3``)."""
    return "run-" + re.sub(r"[^A-Za-z0-9_-]+", "_", f"{scenario}-{controller}-{seed}")


def _notable(row: dict[str, Any]) -> bool:
    return bool(row.get("collision")) or not bool(row.get("reached_goal", True)) or bool(
        row.get("stalled")) or int(row.get("fallback_count") or 0) > 0


def drilldown_runs(rows: Sequence[dict[str, Any]], limit: int = DRILLDOWN_MAX_RUNS
                   ) -> set[tuple[str, str, int]]:
    """Choose the runs whose drill-down figures are drawn.

    Notable runs first (a collision, the goal not reached, stalled, a fallback), at most half
    of ``limit``, lowest seeds first; then every run of the lowest seeds, seed by seed, while
    a whole seed (all its controllers) still fits.

    Parameters
    ----------
    rows : sequence of dict
        Per-run metrics (``scenario``, ``controller``, ``seed``, ...).
    limit : int
        Largest number of runs chosen.

    Returns
    -------
    set of tuple
        ``(scenario, controller, seed)``.
    """
    def key(r):
        return (str(r["scenario"]), str(r["controller"]), int(r["seed"]))

    chosen: set[tuple[str, str, int]] = set()
    notable = sorted((r for r in rows if _notable(r)), key=lambda r: (int(r["seed"]), key(r)))
    for r in notable[: limit // 2]:
        chosen.add(key(r))
    by_seed: dict[int, list] = {}
    for r in rows:
        by_seed.setdefault(int(r["seed"]), []).append(key(r))
    for seed in sorted(by_seed):
        new = [k for k in by_seed[seed] if k not in chosen]
        if len(chosen) + len(new) > limit:
            break
        chosen.update(new)
    return chosen


def _run_pngs(out: str | Path, row: dict[str, Any], dpi: float) -> list[tuple[str, bytes]]:
    """Map, clearance, learning and solve-time PNGs of one run (empty if unreadable).

    A run with moving obstacles gets a fifth, their predicted sets before the closest
    approach (:func:`scenarios.reporting.plots.forecast.plot_predicted_sets`).

    Module level and given plain data, so that an executor can run it in another process.
    """
    name = str(row["scenario"])
    digest = row.get("scenario_digest")
    spec = RunSpec(name, str(row["controller"]), int(row["seed"]),
                   digest=None if digest is None else str(digest), name=name)
    try:
        result = load_result(run_dir(Path(out), spec))
    except (ResultFormatError, OSError):
        return []
    with matplotlib.rc_context(FAST_RC):
        fig = plot_map([result])
        planned = planned_path_of(result)
        if planned is not None:
            fig.axes[0].plot(planned[:, 0], planned[:, 1], ls="--", lw=1.2, color="k",
                             label="planned path")
        pngs = [("map", png_bytes(fig, dpi)),
                ("clearance", png_bytes(plot_clearance([result]), dpi)),
                ("learning", png_bytes(plot_learning(result), dpi)),
                ("solve times", png_bytes(plot_solve_times([result]), dpi))]
        sets = plot_predicted_sets(result)     # None without moving obstacles
        if sets is not None:
            pngs.append(("predicted sets", png_bytes(sets, dpi)))
        return pngs


def _run_pngs_in_worker(out: str, row: dict[str, Any], dpi: float
                        ) -> list[tuple[str, bytes]]:
    """:func:`_run_pngs` in an executor's process: draw with Agg, never with a window."""
    if "matplotlib.pyplot" not in sys.modules:   # a fresh worker: choose the file backend

        matplotlib.use("Agg")
    return _run_pngs(out, row, dpi)


def _row_key(row: dict[str, Any]) -> tuple[str, str, int]:
    return (str(row["scenario"]), str(row["controller"]), int(row["seed"]))


class DrilldownFigures:
    """The drill-down figures of a campaign's chosen runs (:func:`drilldown_runs`).

    With an ``executor`` (any :class:`concurrent.futures.Executor`, e.g. a Dask client's
    ``get_executor()`` or a ``ProcessPoolExecutor``) every chosen run is submitted at once
    and drawn in the executor's processes while the caller goes on; :meth:`figures` waits
    for a run's result. Without one, each run is drawn in this process when asked for. A
    task that fails in the executor (e.g. a lost worker) is drawn again here, with a
    warning. The PNGs are the same either way.

    Parameters
    ----------
    out : str or pathlib.Path
        Campaign directory (the runs are read from it).
    rows : sequence of dict
        Per-run metrics (``metrics.json`` of each finished run).
    max_runs : int
        At most this many runs get figures.
    dpi : float
        Resolution of the figures, dots per inch.
    executor : concurrent.futures.Executor, optional
        Where to draw them (None: in this process, on demand).
    prefetch : DrilldownPrefetch, optional
        Runs already submitted while the campaign finished (same ``out`` and ``dpi``): the
        chosen ones are taken from it, the others cancelled; the rest go to ``executor``.
    """

    def __init__(self, out: str | Path, rows: Sequence[dict[str, Any]],
                 max_runs: int = DRILLDOWN_MAX_RUNS, dpi: float = DRILLDOWN_DPI,
                 executor: Any = None, prefetch: DrilldownPrefetch | None = None) -> None:
        self.out, self.dpi = Path(out), float(dpi)
        self.chosen = drilldown_runs(rows, max_runs)
        self._rows = {_row_key(r): dict(r) for r in rows if _row_key(r) in self.chosen}
        self._futures: dict[tuple[str, str, int], Any] = {}
        early = {}
        if prefetch is not None:
            if prefetch.out != self.out or prefetch.dpi != self.dpi:
                raise ValueError("the prefetched drill-down figures are of another folder or "
                                 "resolution")
            early = prefetch.take()
        for key in sorted(self._rows, key=lambda k: (k[2], k)):   # the page's order
            future = early.pop(key, None)
            if future is None and executor is not None:
                future = executor.submit(_run_pngs_in_worker, str(self.out), self._rows[key],
                                         self.dpi)
            if future is not None:
                self._futures[key] = future
        for future in early.values():   # drawn for a run that is not chosen in the end
            future.cancel()

    def figures(self, key: tuple[str, str, int]) -> list[ReportFigure]:
        """Return the figures of run ``(scenario, controller, seed)`` (empty if not chosen)."""
        row = self._rows.get(key)
        if row is None:
            return []
        future = self._futures.pop(key, None)
        pngs = None
        if future is not None:
            try:
                pngs = _result(future)
            except Exception as err:  # noqa: BLE001  (drawn here instead)

                logging.getLogger(__name__).warning(
                    "drill-down figures of %s/%s/seed %d failed in the executor (%s: %s); "
                    "drawing them here", *key, type(err).__name__, err)
        if pngs is None:
            pngs = _run_pngs(self.out, row, self.dpi)
        return [ReportFigure.from_bytes(png, title) for title, png in pngs]

    def cancel(self) -> None:
        """Cancel the runs not yet asked for (e.g. on an error or Ctrl-C)."""
        for future in self._futures.values():
            future.cancel()
        self._futures.clear()


class DrilldownPrefetch:
    """Submit drill-down figures while a campaign's last runs are still computed.

    In a campaign's tail (at most ``idle_after`` runs left, i.e. some worker has nothing
    more to run) each finished run is added with :meth:`add`, and the runs that
    :func:`drilldown_runs` chooses among those finished so far are submitted to the
    executor, so that the workers draw them instead of waiting. :class:`DrilldownFigures`
    then takes the futures of the runs it chooses from all the rows (the choice can change
    with the last runs: a notable run may take a place) and cancels the others. An
    executor runs tasks in the order they were submitted, so these wait behind the runs
    submitted before them.

    Parameters
    ----------
    out : str or pathlib.Path
        Campaign directory.
    executor : concurrent.futures.Executor or callable
        Where to draw the figures (e.g. a Dask client's ``get_executor()``), or a function
        that returns it, or None while there is none yet (e.g.
        :meth:`scenarios.campaigns.campaign.CampaignCluster.executor`).
    total : int
        Number of runs of the campaign (finished ones included).
    idle_after : int
        Submit once at most this many runs are left (e.g. the number of workers).
    max_runs : int
        As in :func:`drilldown_runs`.
    dpi : float
        Resolution of the figures, dots per inch.
    """

    def __init__(self, out: str | Path, executor: Any, total: int, idle_after: int,
                 max_runs: int = DRILLDOWN_MAX_RUNS, dpi: float = DRILLDOWN_DPI) -> None:
        self.out, self.dpi = Path(out), float(dpi)
        self._executor, self._total, self._idle_after = executor, int(total), int(idle_after)
        self._max_runs = max_runs
        self._rows: list[dict[str, Any]] = []
        self._futures: dict[tuple[str, str, int], Any] = {}

    def add(self, row: dict[str, Any]) -> None:
        """Record a finished run (its metrics); in the tail, submit the runs chosen so far.

        Rows without ``scenario``, ``controller`` and ``seed`` (e.g. of a failed run) are
        ignored.
        """
        try:
            _row_key(row)
        except (KeyError, TypeError, ValueError):
            return
        self._rows.append(dict(row))
        if self._total - len(self._rows) > self._idle_after:
            return
        executor = self._executor() if callable(self._executor) else self._executor
        if executor is None:
            return
        chosen = drilldown_runs(self._rows, self._max_runs)
        for r in sorted(self._rows, key=lambda r: (_row_key(r)[2], _row_key(r))):
            key = _row_key(r)
            if key in chosen and key not in self._futures:
                self._futures[key] = executor.submit(_run_pngs_in_worker, str(self.out), r,
                                                     self.dpi)

    def take(self) -> dict[tuple[str, str, int], Any]:
        """Return the submitted futures by run key, and forget them."""
        futures, self._futures = self._futures, {}
        return futures

    def cancel(self) -> None:
        """Cancel what was submitted and not taken (e.g. on an error or Ctrl-C)."""
        for future in self.take().values():
            future.cancel()


def _run_metrics(row: dict[str, Any]) -> list[tuple[str, str]]:
    """Return the run's scalar metrics as (name, text) pairs for the drill-down."""
    out = []
    for name, value in row.items():
        if isinstance(value, list | dict) or name in ("scenario", "controller", "seed"):
            continue
        out.append((name, _cell(value, "{:.6g}")["text"]))
    return out


def _scenario_context(out: Path, label: str, rows: list[dict[str, Any]], table: pd.DataFrame,
                      figure_dir: Path | None, beta: float | None,
                      drilled: DrilldownFigures) -> dict[str, Any]:
    columns = comparison_columns(table)
    figures = []
    rates = out / f"rates_{label}.png"
    if rates.is_file():
        figures.append(ReportFigure.from_png(
            rates, "collision and violation rates (95% intervals)",
            "Collision rate over runs; per-step violation rates of the worst constraint and "
            "when binding, pooled over seeds; min clearance (median, bar to the worst run)."))
    first = {}
    if figure_dir is not None:
        for name, title in (("map.png", "map: every controller's path (first seed)"),
                            ("clearance.png", "clearance over time (first seed)"),
                            ("solve_times.png", "solve times (first seed)")):
            if (figure_dir / name).is_file():
                first[name] = ReportFigure.from_png(figure_dir / name, title)
    view = CampaignView(out, label, rows, table, beta, figure_dir)
    slots = [s for s in (slot(view) for slot in SLOTS) if s is not None]
    slot_blocks = [{"title": s.title, "text": list(s.text), "figures": list(s.figures),
                    "table": None if s.table is None else _generic_table(s.table)}
                   for s in slots]
    present = [c for c in RUN_COLUMNS if any(c[0] in r for r in rows)]
    scenario_arg = run_argument(out, label)
    order = {name: i for i, name in enumerate(table["controller"])}
    runs = []
    for r in sorted(rows, key=lambda r: (order.get(r["controller"], len(order)),
                                         int(r["seed"]))):
        key = (label, str(r["controller"]), int(r["seed"]))
        runs.append({
            "id": run_id(*key), "controller": r["controller"], "seed": int(r["seed"]),
            "cells": [_cell(r.get(k), fmt, scale) for k, _h, fmt, scale in present],
            "figures": drilled.figures(key),
            "metrics": _run_metrics(r),
            "command": f"drmpc run {scenario_arg} -c {r['controller']} -s {int(r['seed'])} "
                       f"-o results/{label}_{r['controller']}_{int(r['seed'])}",
        })
    summary = [line.removeprefix("- ") for line in summary_lines(table, beta) if line]
    return {
        "label": label, "anchor": "scenario-" + re.sub(r"[^A-Za-z0-9_-]+", "_", label),
        "n_seeds": len({int(r["seed"]) for r in rows}),
        "summary": summary,
        "comparison": {"heads": [c[1] for c in columns],
                       "rows": _comparison_rows(table, columns)},
        "rates": figures, "map": first.get("map.png"),
        "first_seed": [first[n] for n in ("clearance.png", "solve_times.png") if n in first],
        "slots": slot_blocks,
        "run_heads": [h for _k, h, _f, _s in present], "runs": runs,
        "n_drilled": sum(bool(run["figures"]) for run in runs),
    }


@dataclass
class _Page:
    title: str
    facts: list[str] = field(default_factory=list)
    scenarios: list[dict[str, Any]] = field(default_factory=list)


def write_html_report(out: str | Path, rows: Sequence[dict[str, Any]], table: pd.DataFrame,
                      figure_dirs: dict[str, Path], machine: str, beta: float | None = None,
                      *, max_drilldown_runs: int = DRILLDOWN_MAX_RUNS,
                      dpi: float = DRILLDOWN_DPI, executor: Any = None,
                      drilldown: DrilldownFigures | None = None) -> Path:
    """Write ``report.html``: one self-contained page for the campaign in ``out``.

    Parameters
    ----------
    out : str or pathlib.Path
        Campaign directory (``rates_<scenario>.png`` and the runs are read from it).
    rows : sequence of dict
        Per-run metrics (``metrics.json`` of each finished run).
    table : pandas.DataFrame
        From :func:`scenarios.reporting.tables.aggregate`.
    figure_dirs : dict
        Scenario label -> folder of its first-seed comparison figures.
    machine : str
        Description of the machine, shown in the header.
    beta : float, optional
        Risk level of the chance constraints.
    max_drilldown_runs : int
        At most this many runs get drill-down figures (:func:`drilldown_runs`).
    dpi : float
        Resolution of the drill-down figures.
    executor : concurrent.futures.Executor, optional
        Draws the drill-down figures in parallel (:class:`DrilldownFigures`); default: in
        this process.
    drilldown : DrilldownFigures, optional
        Figures already submitted (e.g. by
        :func:`scenarios.reporting.report.write_campaign_outputs`, before it draws the rest); then
        ``max_drilldown_runs``, ``dpi`` and ``executor`` are not used.

    Returns
    -------
    pathlib.Path
        ``out / "report.html"``.
    """
    out = Path(out)
    rows = list(rows)
    env = jinja2.Environment(loader=jinja2.PackageLoader("scenarios.reporting", "templates"),
                             autoescape=jinja2.select_autoescape(["html", "j2"]),
                             undefined=jinja2.StrictUndefined, trim_blocks=True,
                             lstrip_blocks=True)
    seeds = sorted({int(r["seed"]) for r in rows})
    controllers = list(dict.fromkeys(str(r["controller"]) for r in rows))
    page = _Page("drmpc campaign report")
    if rows:
        page.facts = [f"{len(rows)} runs: {len(controllers)} controllers "
                      f"({', '.join(controllers)}) × {len(seeds)} seeds "
                      f"({seeds[0]}..{seeds[-1]}), paired: every controller sees the same "
                      "noise for a given seed.", f"Machine: {machine}."]
        if beta is not None:
            page.facts.append(f"Chance constraints at beta = {beta:g}: a robust controller "
                              f"should violate at most a fraction {beta:g} of the time.")

        page.facts += [f"{c}: {CONTROLLERS[c].description}." for c in controllers
                       if c in CONTROLLERS]
    drilled = drilldown if drilldown is not None else DrilldownFigures(
        out, rows, max_drilldown_runs, dpi, executor)
    try:
        if not table.empty:
            for label, g in table.groupby("scenario", sort=False):
                mine = [r for r in rows if str(r["scenario"]) == label]
                d = figure_dirs.get(label)
                page.scenarios.append(_scenario_context(
                    out, str(label), mine, g.reset_index(drop=True),
                    None if d is None else Path(d), beta, drilled))
    finally:
        drilled.cancel()
    html = env.get_template("report.html.j2").render(page=page, beta=beta)
    path = out / "report.html"
    path.write_text(html, encoding="utf-8")
    return path
