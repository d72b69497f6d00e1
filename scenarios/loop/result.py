"""The result of one closed-loop run: its raw arrays and their file format.

Two time axes, each on the first axis of its arrays:

* plant steps ``k = 0..K`` (every ``h`` seconds): ``t``, ``x``, ``zone``;
* MPC instants ``j = 0..J-1`` (every ``m`` plant steps, ``K = J m``): everything else.

Saved as ``result.npz`` (arrays, loaded with ``allow_pickle=False``) plus ``result.json``
(metadata); never pickled. What the arrays mean as metrics (collision, violations, ...) is
defined in :mod:`scenarios.analysis.evaluation`; the table of one row per MPC instant in
:mod:`scenarios.analysis.timeseries`.

File format versions: 2 (written) stores the ambiguity snapshots as residuals and has the
``extra`` arrays; 1 (read) stored atoms and centre, converted on load.
"""

from __future__ import annotations

import json
import os
import stat
import zipfile
import zlib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from scenarios.errors import ResultFormatError
from scenarios.io.safe_io import MAX_JSON_BYTES, UnsafeFolderError, read_bounded, unique_keys

__all__ = ["FORMAT_VERSION", "PER_INSTANT_FIELDS", "ClosedLoopResult", "jsonable"]

FORMAT_VERSION = 2
"""Version of the on-disk format written by :meth:`ClosedLoopResult.save`."""

READABLE_VERSIONS = (1, 2)
"""Versions :meth:`ClosedLoopResult.load` reads."""

_EXTRA_PREFIX = "extra."
"""Prefix of the ``extra`` arrays' names in ``result.npz``."""

_META_FIELDS = ("scenario", "controller", "seed", "h", "steps_per_period", "body_radius",
                "beta", "goal", "goal_tolerance", "zone_names", "constraint_names",
                "run_wall_time", "info")
"""Fields stored in ``result.json``; every other field is an array of ``result.npz``."""

PER_INSTANT_FIELDS = ("d", "alpha", "alpha_star", "eps_hat", "eps", "gamma", "H",
                      "confidence", "cost", "solve_time", "wall_time", "max_slack",
                      "iterations", "status", "fallback", "stage1_normals", "stage1_offsets",
                      "stage1_tightening", "plan_x", "solver_cpu_time")
"""Arrays with one row per MPC instant (the recorder fills them)."""

_OPTIONAL_ARRAYS = ("solver_cpu_time", "obstacle_track")
"""Arrays that may be absent: added after format 2 was written (absent from older files, read
as NaN), or present only where an obstacle moves (``obstacle_track``, else ``None``)."""


@dataclass(frozen=True, eq=False)
class ClosedLoopResult:
    """Raw arrays of a closed-loop run (time on the first axis) and their file format.

    Attributes
    ----------
    scenario, controller : str
        Names of the scenario and the controller.
    seed : int
        Seed of the noise realization (the same for every controller: paired runs).
    h : float
        Plant step, seconds.
    steps_per_period : int
        Plant steps per MPC period, ``m``.
    body_radius, beta : float
        Robot body radius (m) and risk level of the chance constraints.
    goal : numpy.ndarray, shape (2,)
    goal_tolerance : float
    obstacles : numpy.ndarray, shape (M, 3)
        ``(c_x, c_y, radius)``.
    edges : numpy.ndarray, shape (E, 3)
        ``(n_x, n_y, offset)``, unit normals, admissible side ``n . p <= offset``.
    zone_names : list of str
        Names of the zones; ``zone`` indexes this list (-1: default road).
    zone_e : numpy.ndarray, shape (Z, 2)
        Road parameter of each zone.
    t : numpy.ndarray, shape (K + 1,)
        Plant times, seconds.
    x : numpy.ndarray, shape (K + 1, 3)
        Realized states ``(p_x, p_y, theta)``.
    zone : numpy.ndarray of int, shape (K + 1,)
        Zone index at each plant step.
    d : numpy.ndarray, shape (J, 2)
        Wheel speeds applied over each MPC period, rad/s.
    alpha, alpha_star : numpy.ndarray, shape (J, p)
        Weights used by the controller and the true ``alpha*`` of the zone at each instant.
    eps_hat, eps, gamma, H, confidence : numpy.ndarray, shape (J,)
        Ambiguity-set radius and its parts at each instant (NaN if the controller used none).
    cost, solve_time, wall_time, max_slack : numpy.ndarray, shape (J,)
        Optimal cost, the solver's own time (s), end-to-end time of ``solve`` (s), largest
        constraint slack (m).
    iterations : numpy.ndarray of int, shape (J,)
    status : numpy.ndarray of str, shape (J,)
    fallback : numpy.ndarray of bool, shape (J,)
    stage1_normals : numpy.ndarray, shape (J, C, 2)
    stage1_offsets : numpy.ndarray, shape (J, C)
        Constraints ``normal . p <= offset`` imposed on the planned (mean) centre at instant
        ``j + 1``, tightening included (NaN where absent).
    stage1_tightening : numpy.ndarray, shape (J, C)
        The margin the controller subtracted at stage 1 (0 for nominal controllers). The
        chance constraint is ``P(normal . p <= offset + tightening) >= 1 - beta`` for the
        realized centre ``p``, so a violation is ``normal . p > offset + tightening``.
    plan_x : numpy.ndarray, shape (J, N + 1, 3)
        Planned states.
    snapshot_index : numpy.ndarray of int, shape (S,)
        MPC instants at which the ambiguity set was stored.
    snapshot_residuals : numpy.ndarray, shape (S, T0, 3)
        Its one-step residual atoms ``x_{k+1} - sum_i alpha_i f^(i)_k`` (metres, oldest
        first, NaN rows while the window is not full).
    snapshot_radius : numpy.ndarray, shape (S,)
        Its one-step radius ``eps_hat``, metres.
    constraint_names : list of str
        Label of each of the ``C`` constraints.
    run_wall_time : float
        Wall-clock time of the whole run, seconds.
    info : dict
        Free JSON-serializable metadata (the scenario as a dict, versions, ...).
    extra : dict of str to numpy.ndarray
        Further per-MPC-instant arrays, shape ``(J, ...)``, recorded from
        ``Decision.extra`` (float with NaN, or str with "", where an instant recorded none).
    obstacle_track : numpy.ndarray or None, shape (K + 1, M, 2)
        Centre of every obstacle at every plant step (m) when one moves
        (:mod:`scenarios.sim.traffic`); ``None``: every obstacle is static (at ``obstacles``).
        Stored in ``result.npz`` only when present.
    solver_cpu_time : numpy.ndarray, shape (J,)
        Thread CPU time of the solver call(s) of each solve (s,
        ``drmpc.MPCSolution.solver_cpu_time``); NaN where no solver ran, and for results
        written before it was recorded (``None`` given: all NaN).
    """

    scenario: str
    controller: str
    seed: int
    h: float
    steps_per_period: int
    body_radius: float
    beta: float
    goal: np.ndarray
    goal_tolerance: float
    obstacles: np.ndarray
    edges: np.ndarray
    zone_names: list[str]
    zone_e: np.ndarray
    t: np.ndarray
    x: np.ndarray
    zone: np.ndarray
    d: np.ndarray
    alpha: np.ndarray
    alpha_star: np.ndarray
    eps_hat: np.ndarray
    eps: np.ndarray
    gamma: np.ndarray
    H: np.ndarray
    confidence: np.ndarray
    cost: np.ndarray
    solve_time: np.ndarray
    wall_time: np.ndarray
    max_slack: np.ndarray
    iterations: np.ndarray
    status: np.ndarray
    fallback: np.ndarray
    stage1_normals: np.ndarray
    stage1_offsets: np.ndarray
    stage1_tightening: np.ndarray
    plan_x: np.ndarray
    snapshot_index: np.ndarray
    snapshot_residuals: np.ndarray
    snapshot_radius: np.ndarray
    constraint_names: list[str] = field(default_factory=list)
    run_wall_time: float = float("nan")
    info: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    obstacle_track: np.ndarray | None = None
    solver_cpu_time: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.solver_cpu_time is None:
            object.__setattr__(self, "solver_cpu_time", np.full(len(self.d), np.nan))

    # ---------------------------------------------------------------- time axes
    @property
    def n_solves(self) -> int:
        """Number of MPC instants ``J``."""
        return int(len(self.d))

    @property
    def t_mpc(self) -> np.ndarray:
        """Times of the MPC instants, shape ``(J,)``, seconds."""
        return self.t[: self.n_solves * self.steps_per_period: self.steps_per_period]

    @property
    def x_mpc(self) -> np.ndarray:
        """Measured states at the MPC instants, shape ``(J, 3)``."""
        return self.x[: self.n_solves * self.steps_per_period: self.steps_per_period]

    @property
    def x_next_mpc(self) -> np.ndarray:
        """Realized states at the instant after each solve, shape ``(J, 3)``."""
        m = self.steps_per_period
        return self.x[m: (self.n_solves + 1) * m: m]

    # ---------------------------------------------------------------- persistence
    def save(self, directory: str | Path) -> Path:
        """Write ``result.npz`` and ``result.json`` into ``directory`` (created if needed).

        Returns
        -------
        pathlib.Path
            The directory.
        """
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        arrays = {}
        for f in fields(self):
            if f.name in _META_FIELDS or f.name == "extra":
                continue
            value = getattr(self, f.name)
            if f.name in _OPTIONAL_ARRAYS and value is None:
                continue
            arrays[f.name] = np.asarray(value).astype(str) if f.name == "status" \
                else np.asarray(value)
        arrays.update({_EXTRA_PREFIX + k: np.asarray(v) for k, v in self.extra.items()})
        np.savez_compressed(directory / "result.npz", **arrays)
        meta = {name: getattr(self, name) for name in _META_FIELDS}
        meta["format_version"] = FORMAT_VERSION
        (directory / "result.json").write_text(json.dumps(jsonable(meta), indent=2))
        return directory

    @classmethod
    def load(cls, directory: str | Path) -> ClosedLoopResult:
        """Read a result written by :meth:`save` (format versions 1 and 2).

        Raises
        ------
        ResultFormatError
            Naming the file, if a file is missing, truncated, of another format version,
            lacks a field or holds arrays of inconsistent lengths.
        """
        directory = Path(directory)
        meta = _read_meta(directory / "result.json")
        arrays, extra = _read_arrays(directory / "result.npz")
        if "snapshot_residuals" not in arrays and {"snapshot_atoms",
                                                   "snapshot_center"} <= set(arrays):
            # format 1 stored atoms and their centre; the residuals are their difference
            arrays["snapshot_residuals"] = (arrays.pop("snapshot_atoms")
                                            - arrays.pop("snapshot_center")[:, None, :])
        array_names = [f.name for f in fields(cls) if f.name not in (*_META_FIELDS, "extra")]
        for name in _OPTIONAL_ARRAYS:
            arrays.setdefault(name, None)
        for name, present, wanted in (("result.json", meta, _META_FIELDS),
                                      ("result.npz", arrays, array_names)):
            missing = [n for n in wanted if n not in present]
            if missing:
                raise ResultFormatError(f"{directory / name}: missing fields {missing}")
        try:
            meta["goal"] = np.asarray(meta["goal"], dtype=float).reshape(2)
            for key, kind in (("seed", int), ("h", float), ("steps_per_period", int),
                              ("body_radius", float), ("beta", float),
                              ("goal_tolerance", float)):
                meta[key] = kind(meta[key])
            # NaN is stored as JSON null
            meta["run_wall_time"] = float("nan") if meta["run_wall_time"] is None \
                else float(meta["run_wall_time"])
        except (TypeError, ValueError) as err:
            raise ResultFormatError(f"{directory / 'result.json'}: bad metadata: {err}") \
                from None
        result = cls(**{k: meta[k] for k in _META_FIELDS},
                     **{k: arrays[k] for k in array_names}, extra=extra)
        _check_lengths(result, directory / "result.npz")
        return result


def _read_meta(path: Path) -> dict[str, Any]:
    """Read the metadata of ``result.json``, its format version checked and removed."""
    try:
        meta = json.loads(read_bounded(path, MAX_JSON_BYTES).decode("utf-8"),
                          object_pairs_hook=unique_keys)
    except (OSError, UnicodeDecodeError, ValueError, UnsafeFolderError) as err:
        raise ResultFormatError(f"{path}: cannot read a closed-loop result: {err}") from None
    if not isinstance(meta, dict):
        raise ResultFormatError(f"{path}: not a closed-loop result (a JSON object is needed)")
    version = meta.pop("format_version", None)
    if version not in READABLE_VERSIONS:
        raise ResultFormatError(f"{path}: result written by format version {version!r}; this "
                                f"version of drmpc reads {READABLE_VERSIONS}")
    return meta


def _read_arrays(path: Path) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Read the arrays of ``result.npz``: the fields, and the ``extra`` arrays."""
    try:
        regular = stat.S_ISREG(os.stat(path).st_mode)
    except OSError as err:
        raise ResultFormatError(f"{path}: cannot read a closed-loop result: {err}") from None
    if not regular:  # a pipe would block np.load, a device would not end
        raise ResultFormatError(f"{path}: cannot read a closed-loop result: not a regular file")
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as err:
        raise ResultFormatError(f"{path}: cannot read a closed-loop result: {err}") from None
    extra = {k[len(_EXTRA_PREFIX):]: arrays.pop(k) for k in list(arrays)
             if k.startswith(_EXTRA_PREFIX)}
    return arrays, extra


def _check_lengths(result: ClosedLoopResult, path: Path) -> None:
    """Check that every array has the length of its time axis (``K + 1`` or ``J``)."""
    K1, J = len(result.t), len(result.d)
    plant = {"x": result.x, "zone": result.zone}
    if result.obstacle_track is not None:
        plant["obstacle_track"] = result.obstacle_track
    per_instant = {f.name: getattr(result, f.name) for f in fields(result)
                   if f.name in PER_INSTANT_FIELDS}
    per_instant.update({f"extra.{k}": v for k, v in result.extra.items()})
    bad = [f"{k} has {len(v)} rows, not {K1}" for k, v in plant.items() if len(v) != K1]
    bad += [f"{k} has {len(np.atleast_1d(v))} rows, not {J}" for k, v in per_instant.items()
            if len(np.atleast_1d(v)) != J]
    if K1 != J * result.steps_per_period + 1:
        bad.append(f"t has {K1} plant steps, not J m + 1 = {J * result.steps_per_period + 1}")
    if bad:
        raise ResultFormatError(f"{path}: inconsistent arrays: {'; '.join(bad)}")


def jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays and non-finite floats into plain JSON values.

    NaN and infinities become ``None`` (JSON ``null``); tuples become lists.
    """
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.bool_ | bool):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating | float):
        value = float(obj)
        return value if np.isfinite(value) else None
    return obj
