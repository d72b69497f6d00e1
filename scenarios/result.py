"""The result of one closed-loop run: raw arrays, metrics, save/load, DataFrame.

Two time axes, each on the first axis of its arrays:

* plant steps ``k = 0..K`` (every ``h`` seconds): ``t``, ``x``, ``zone``;
* MPC instants ``j = 0..J-1`` (every ``m`` plant steps, ``K = J m``): everything else.

Saved as ``result.npz`` (arrays, loaded with ``allow_pickle=False``) plus ``result.json``
(metadata); never pickled.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from scenarios import metrics as _m
from scenarios.errors import ResultFormatError

__all__ = ["FORMAT_VERSION", "ClosedLoopResult"]

FORMAT_VERSION = 1
"""Version of the on-disk format written by :meth:`ClosedLoopResult.save`."""

_BINDING_TOL = 1e-3
"""A constraint counts as binding when the planned stage-1 position is within 1 mm of it."""

_META_FIELDS = ("scenario", "controller", "seed", "h", "steps_per_period", "body_radius",
                "beta", "goal", "goal_tolerance", "zone_names", "constraint_names",
                "run_wall_time", "info")


@dataclass(frozen=True, eq=False)
class ClosedLoopResult:
    """Raw arrays of a closed-loop run and the metrics computed from them.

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
    snapshot_atoms : numpy.ndarray, shape (S, T, 3)
    snapshot_center : numpy.ndarray, shape (S, 3)
    snapshot_radius : numpy.ndarray, shape (S,)
    constraint_names : list of str
        Label of each of the ``C`` constraints.
    run_wall_time : float
        Wall-clock time of the whole run, seconds.
    info : dict
        Free JSON-serializable metadata (the scenario as a dict, versions, ...).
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
    snapshot_atoms: np.ndarray
    snapshot_center: np.ndarray
    snapshot_radius: np.ndarray
    constraint_names: list[str] = field(default_factory=list)
    run_wall_time: float = float("nan")
    info: dict[str, Any] = field(default_factory=dict)

    # ---------------------------------------------------------------- derived arrays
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

    @cached_property
    def clearance(self) -> np.ndarray:
        """Body clearance to each obstacle and edge at each plant step, ``(K + 1, M + E)``."""
        return _m.clearance(self.x[:, :2], self.obstacles, self.edges, self.body_radius)

    @property
    def min_clearance_t(self) -> np.ndarray:
        """Smallest clearance over obstacles and edges at each plant step, ``(K + 1,)``."""
        c = self.clearance
        return c.min(axis=1) if c.shape[1] else np.full(len(self.t), np.inf)

    @cached_property
    def _violations(self) -> tuple[np.ndarray, np.ndarray]:
        bound = self.stage1_offsets + np.nan_to_num(self.stage1_tightening)
        return _m.constraint_violations(self.stage1_normals, bound, self.x_next_mpc[:, :2])

    @property
    def violated(self) -> np.ndarray:
        """Violations of the imposed chance constraints, bool ``(J, C)``."""
        return self._violations[0]

    @property
    def imposed(self) -> np.ndarray:
        """Where a chance constraint was imposed, bool ``(J, C)``."""
        return self._violations[1]

    @property
    def binding(self) -> np.ndarray:
        """Where the plan's stage-1 position sits on (or beyond) an imposed constraint.

        ``normal . plan_x[j, 1, :2] >= offset - 1 mm``: the controller relied on that
        constraint at that instant. Bool, shape ``(J, C)``.
        """
        p1 = self.plan_x[:, 1, :2] if self.plan_x.shape[1] > 1 else np.full((self.n_solves, 2),
                                                                              np.nan)
        lhs = np.einsum("jkc,jc->jk", np.nan_to_num(self.stage1_normals), np.nan_to_num(p1))
        ok = self.imposed & np.all(np.isfinite(p1), axis=1)[:, None]
        return ok & (lhs >= np.nan_to_num(self.stage1_offsets) - _BINDING_TOL)

    @property
    def alpha_error(self) -> np.ndarray:
        """``||alpha - alpha*||_inf`` at each MPC instant, shape ``(J,)``."""
        return np.max(np.abs(self.alpha - self.alpha_star), axis=1)

    # ---------------------------------------------------------------- metrics
    @property
    def collision(self) -> bool:
        """Whether the body penetrated an obstacle or a road edge at any plant step."""
        return bool(np.any(self.min_clearance_t < 0.0))

    @property
    def min_clearance(self) -> float:
        """Smallest body clearance over the run, metres (negative: penetration)."""
        return float(np.min(self.min_clearance_t))

    @property
    def violation_rates(self) -> np.ndarray:
        """Per-constraint violation rate over the MPC instants, shape ``(C,)``."""
        return _m.violation_rates(self.violated, self.imposed)

    @property
    def max_violation_rate(self) -> float:
        """Largest per-constraint violation rate (0 if no constraint was ever imposed)."""
        rates = self.violation_rates
        rates = rates[np.isfinite(rates)]
        return float(rates.max()) if rates.size else 0.0

    @property
    def time_to_goal(self) -> float | None:
        """First time (s) the centre is within ``goal_tolerance`` of the goal, or None."""
        return _m.time_to_goal(self.t, self.x[:, :2], self.goal, self.goal_tolerance)

    @property
    def path_length(self) -> float:
        """Length of the driven path, metres."""
        return _m.path_length(self.x[:, :2])

    @property
    def control_effort(self) -> float:
        """``sum_j ||d_j||^2 * period``, (rad/s)^2 s."""
        return float(np.sum(self.d ** 2) * self.h * self.steps_per_period)

    @property
    def metrics(self) -> dict[str, Any]:
        """All scalar metrics as a JSON-serializable dict."""
        viol, imp = self.violated, self.imposed
        ttg = self.time_to_goal
        collision_steps = np.flatnonzero(self.min_clearance_t < 0.0)
        statuses, counts = np.unique(self.status.astype(str), return_counts=True)
        out: dict[str, Any] = {
            "scenario": self.scenario,
            "controller": self.controller,
            "seed": int(self.seed),
            "collision": self.collision,
            "collision_time": float(self.t[collision_steps[0]]) if collision_steps.size
            else None,
            "min_clearance": self.min_clearance,
            "max_violation_rate": self.max_violation_rate,
            "violation_rates": [None if not np.isfinite(r) else float(r)
                                for r in self.violation_rates],
            "violation_count": int(viol.sum()),
            "violation_trials": int(imp.sum()),
            "violation_count_per_constraint": [int(v) for v in viol.sum(axis=0)],
            "binding_count": int(self.binding.sum()),
            "binding_violation_count": int((viol & self.binding).sum()),
            "binding_violation_rate": float((viol & self.binding).sum() / self.binding.sum())
            if self.binding.any() else None,
            "violation_trials_per_constraint": [int(v) for v in imp.sum(axis=0)],
            "reached_goal": ttg is not None,
            "time_to_goal": ttg,
            "path_length": self.path_length,
            "duration": float(self.t[-1]),
            "cost": float(np.nansum(self.cost)),
            "control_effort": self.control_effort,
            "n_solves": self.n_solves,
            "fallback_count": int(np.sum(self.fallback)),
            "status_counts": {str(s): int(c) for s, c in zip(statuses, counts, strict=True)},
            "max_slack": float(np.max(self.max_slack[np.isfinite(self.max_slack)]))
            if np.isfinite(self.max_slack).any() else None,
            "run_wall_time": float(self.run_wall_time),
            "realtime_factor": float(self.run_wall_time / self.t[-1]) if self.t[-1] > 0
            else None,
        }
        out.update(_m.summary_stats(self.solve_time, "solve_time"))
        out.update(_m.summary_stats(self.wall_time, "wall_time"))
        out.update(_m.summary_stats(self.alpha_error, "alpha_error"))
        out.update(_m.summary_stats(self.eps_hat, "eps_hat"))
        return _jsonable(out)

    # ---------------------------------------------------------------- tables
    def to_dataframe(self) -> pd.DataFrame:
        """One row per MPC instant: time, state, input, learning, solver and clearance.

        Returns
        -------
        pandas.DataFrame
            Columns ``t, p_x, p_y, theta, v_l, v_r, alpha_1..p, alpha_star_1..p,
            alpha_error, eps_hat, eps, gamma, H, confidence, cost, solve_time, wall_time,
            iterations, status, fallback, max_slack, n_violated, min_clearance`` indexed by
            the MPC instant ``j``.
        """
        xm = self.x_mpc
        cols: dict[str, Any] = {"t": self.t_mpc, "p_x": xm[:, 0], "p_y": xm[:, 1],
                                "theta": xm[:, 2], "v_l": self.d[:, 0], "v_r": self.d[:, 1]}
        for i in range(self.alpha.shape[1]):
            cols[f"alpha_{i + 1}"] = self.alpha[:, i]
        for i in range(self.alpha_star.shape[1]):
            cols[f"alpha_star_{i + 1}"] = self.alpha_star[:, i]
        cols["alpha_error"] = self.alpha_error
        for name in ("eps_hat", "eps", "gamma", "H", "confidence", "cost", "solve_time",
                     "wall_time", "iterations", "status", "fallback", "max_slack"):
            cols[name] = getattr(self, name)
        cols["n_violated"] = self.violated.sum(axis=1)
        m = self.steps_per_period
        mc = self.min_clearance_t[: self.n_solves * m].reshape(self.n_solves, m).min(axis=1) \
            if self.n_solves else np.zeros(0)
        cols["min_clearance"] = mc
        df = pd.DataFrame(cols)
        df.index.name = "j"
        return df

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
            if f.name in _META_FIELDS:
                continue
            value = getattr(self, f.name)
            arrays[f.name] = np.asarray(value).astype(str) if f.name == "status" \
                else np.asarray(value)
        np.savez_compressed(directory / "result.npz", **arrays)
        meta = {name: getattr(self, name) for name in _META_FIELDS}
        meta["format_version"] = FORMAT_VERSION
        (directory / "result.json").write_text(json.dumps(_jsonable(meta), indent=2))
        return directory

    @classmethod
    def load(cls, directory: str | Path) -> ClosedLoopResult:
        """Read a result written by :meth:`save`.

        Raises
        ------
        ResultFormatError
            If a file is missing or was written by an incompatible version.
        """
        directory = Path(directory)
        try:
            meta = json.loads((directory / "result.json").read_text())
            with np.load(directory / "result.npz", allow_pickle=False) as npz:
                arrays = {k: npz[k] for k in npz.files}
        except (OSError, ValueError) as err:
            raise ResultFormatError(f"{directory}: cannot read a closed-loop result: {err}") \
                from None
        if meta.pop("format_version", None) != FORMAT_VERSION:
            raise ResultFormatError(f"{directory}: result written by another format version")
        meta["goal"] = np.asarray(meta["goal"], dtype=float)
        if meta.get("run_wall_time") is None:  # NaN is stored as JSON null
            meta["run_wall_time"] = float("nan")
        names = {f.name for f in fields(cls)}
        missing = names - set(meta) - set(arrays)
        if missing:
            raise ResultFormatError(f"{directory}: missing fields {sorted(missing)}")
        return cls(**meta, **{k: v for k, v in arrays.items() if k in names})


def _jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays and non-finite floats into plain JSON values."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.bool_ | bool):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating | float):
        value = float(obj)
        return value if np.isfinite(value) else None
    return obj
