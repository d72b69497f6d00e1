"""Evaluation of a run: its metrics, from a :class:`~scenarios.loop.result.ClosedLoopResult`.

Two layers. The per-step quantities (:func:`body_clearance`, :func:`violations`,
:func:`binding`, :func:`alpha_error`) say what a collision, a violation and a binding
constraint are; they are built on the array formulas of :mod:`scenarios.analysis.metrics`. The
metric
groups turn them into the scalars of ``metrics.json``: each group is a function
``result -> dict`` and :func:`run_metrics` merges the groups of :data:`METRICS` in order.
Adding a metric is adding a group (or a key to one) and listing it in :data:`METRICS`; a
group may read ``result.extra`` for values that a feed or a policy recorded. The keys are
read by the campaign report and the command line: keep them stable.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from drmpc.planning import project_onto_path
from scenarios.analysis import metrics as _m
from scenarios.loop.result import ClosedLoopResult, jsonable
from scenarios.schema.robot_kinds import result_positions

__all__ = ["BINDING_TOL", "METRICS", "STALL_DISTANCE", "STALL_TIME", "alpha_error", "binding",
           "binding_kept", "body_clearance", "chance_constraint_metrics",
           "constraint_level_metrics", "drive_metrics", "gave_way", "goal_distance",
           "identity_metrics", "learning_metrics", "margin_metrics", "min_clearance_t",
           "moving_mask",
           "moving_obstacle_metrics", "moving_violations",
           "planner_metrics", "progress_metrics", "reference_path", "run_metrics",
           "safety_metrics", "solver_metrics", "stage1_levels", "violations"]

BINDING_TOL = 1e-3
"""A constraint is binding when the planned stage-1 position is within 1 mm of it (m)."""

STALL_TIME = 2.0
"""Window of the stall test, s: see :func:`progress_metrics`."""

STALL_DISTANCE = 0.1
"""Least improvement of the distance to the goal over :data:`STALL_TIME` that is progress, m
(an average of 5 cm/s; the library's cruise speeds are 1-1.5 m/s)."""

MetricGroup = Callable[[ClosedLoopResult], dict[str, Any]]
"""A function of a result returning some of the scalar metrics of ``metrics.json``."""


# ------------------------------------------------------------------ per-step quantities
def body_clearance(result: ClosedLoopResult) -> np.ndarray:
    """Body clearance to each obstacle and edge at each plant step, ``(K + 1, M + E)``, m.

    Moving obstacles (``result.obstacle_track``) are where they were at each step.
    """
    positions = result.x[:, result_positions(result)]
    if result.obstacle_track is None:
        return _m.clearance(positions, result.obstacles, result.edges, result.body_radius)
    return _m.moving_clearance(positions, result.obstacle_track, result.obstacles[:, 2],
                               result.edges, result.body_radius)


def moving_mask(result: ClosedLoopResult) -> np.ndarray:
    """Which of the result's obstacles move, bool ``(M,)`` (from the scenario stored with it)."""
    obstacles = ((result.info or {}).get("scenario") or {}).get("obstacles") or []
    mask = np.array([o.get("velocity") is not None for o in obstacles], dtype=bool)
    return mask if mask.shape == (len(result.obstacles),) else np.zeros(
        len(result.obstacles), dtype=bool)


def moving_violations(result: ClosedLoopResult) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Violations of the moving obstacles' chance constraints, on the realized relative position.

    The row of moving obstacle ``k`` imposed at instant ``j`` is ``a . p <= a . c - rho -
    tau`` with ``c`` the centre predicted for instant ``j + 1``; the chance constraint is on
    the relative position, ``P(a . (p - c*) > -rho) <= beta`` with ``c*`` the centre the
    obstacle really had at ``j + 1``: a violation is ``a . p_{j+1} > offset + tau + a .
    (c* - c)``. Binding as :func:`binding_kept`.

    Returns
    -------
    violated, imposed, binding : numpy.ndarray of bool, shape (J, K_m)
        ``K_m`` moving obstacles, in the order of their rows (scenario order).
    """
    J = result.n_solves
    moving = np.flatnonzero(moving_mask(result))
    centers = result.extra.get("moving_centers")
    empty = np.zeros((J, len(moving)), dtype=bool)
    if not moving.size or centers is None or result.obstacle_track is None:
        return empty, empty, empty
    cols = len(result.obstacles) - moving.size + np.arange(moving.size)   # static rows first
    m = result.steps_per_period
    true_next = result.obstacle_track[m: (J + 1) * m: m][:, moving]      # (J, K_m, 2)
    predicted = np.asarray(centers, dtype=float)[:, 0]                    # (J, K_m, 2)
    a = result.stage1_normals[:, cols]
    shift = np.einsum("jkc,jkc->jk", np.nan_to_num(a), np.nan_to_num(true_next - predicted))
    bound = result.stage1_offsets[:, cols] + np.nan_to_num(result.stage1_tightening[:, cols])
    p_next = result.x_next_mpc[:, result_positions(result)]
    violated, imposed = _m.constraint_violations(a, bound + shift, p_next)
    imposed &= np.all(np.isfinite(predicted), axis=-1)
    return violated & imposed, imposed, binding_kept(result)[:, cols] & imposed


def min_clearance_t(result: ClosedLoopResult) -> np.ndarray:
    """Smallest clearance over obstacles and edges at each plant step, ``(K + 1,)``, m.

    ``inf`` where the scenario has no obstacle and no edge; negative: penetration.
    """
    c = body_clearance(result)
    return c.min(axis=1) if c.shape[1] else np.full(len(result.t), np.inf)


def violations(result: ClosedLoopResult) -> tuple[np.ndarray, np.ndarray]:
    """Violations of the imposed chance constraints, and where they were imposed.

    The chance constraint imposed at instant ``j`` is ``P(normal . p <= offset +
    tightening) >= 1 - beta`` for the realized centre ``p`` at instant ``j + 1``, so a
    violation is ``normal . p > stage1_offsets + stage1_tightening``.

    Returns
    -------
    violated, imposed : numpy.ndarray of bool, shape (J, C)
    """
    bound = result.stage1_offsets + np.nan_to_num(result.stage1_tightening)
    return _m.constraint_violations(result.stage1_normals, bound,
                                    result.x_next_mpc[:, result_positions(result)])


def binding(result: ClosedLoopResult) -> np.ndarray:
    """Where the plan's stage-1 position sits on (or beyond) an imposed constraint.

    ``normal . plan_x[j, 1, :2] >= offset - BINDING_TOL``: the controller relied on that
    constraint at that instant. Bool, shape ``(J, C)``.
    """
    J = result.n_solves
    pos = result_positions(result)
    p1 = result.plan_x[:, 1, pos] if result.plan_x.shape[1] > 1 else np.full((J, 2), np.nan)
    lhs = np.einsum("jkc,jc->jk", np.nan_to_num(result.stage1_normals), np.nan_to_num(p1))
    imposed = violations(result)[1]
    ok = imposed & np.all(np.isfinite(p1), axis=1)[:, None]
    return ok & (lhs >= np.nan_to_num(result.stage1_offsets) - BINDING_TOL)


def _goal_info(result: ClosedLoopResult) -> dict[str, Any]:
    """Return the ``[goal]`` table stored with the result (empty for results without one)."""
    info = result.info if isinstance(result.info, dict) else {}
    goal = (info.get("scenario") or {}).get("goal")
    return goal if isinstance(goal, dict) else {}


def goal_distance(result: ClosedLoopResult) -> np.ndarray:
    """Distance of the centre to the goal set at each plant step, ``(K + 1,)``, m.

    For a finish line (``goal.finish_x``) ``max(finish_x - p_x, 0)``; for a point goal
    ``max(||p - goal|| - tolerance, 0)``. Zero exactly where the goal is reached.
    """
    finish_x = _goal_info(result).get("finish_x")
    p = result.x[:, result_positions(result)]
    if finish_x is not None:
        return np.maximum(float(finish_x) - p[:, 0], 0.0)
    return np.maximum(np.hypot(*(p - result.goal).T) - result.goal_tolerance, 0.0)


def reference_path(result: ClosedLoopResult) -> np.ndarray:
    """Return the reference path of a run, ``(W, 2)``, m: what ``progress`` is measured along.

    The first path the planner found (``info["planner"]``), else the drawn ``goal.path``,
    else the straight segment from the start to the goal.
    """
    info = result.info if isinstance(result.info, dict) else {}
    for plan in (info.get("planner") or {}).get("plans", []):
        if plan.get("status") == "ok" and len(plan.get("path", [])) >= 2:
            return np.asarray(plan["path"], dtype=float)
    drawn = _goal_info(result).get("path")
    if drawn is not None:
        return np.asarray(drawn, dtype=float)
    return np.vstack([result.x[0, result_positions(result)], result.goal])


def stage1_levels(result: ClosedLoopResult) -> np.ndarray:
    """Return the level of the stage-1 constraints each solve kept, shape ``(J,)`` (str).

    ``"tightened"``, ``"physical"``, ``"violated"``, ``"none"`` (a fallback) as recorded by
    the controller (``MPCSolution.stage1_level``, ``result.extra["stage1_level"]``); ``""``
    where nothing was solved or recorded (warm-up, open loop, a result without the record).
    """
    levels = result.extra.get("stage1_level")
    if levels is None:
        return np.full(result.n_solves, "", dtype="<U9")
    return np.asarray(levels).astype(str)


def binding_kept(result: ClosedLoopResult) -> np.ndarray:
    """Where the plan rode a stage-1 constraint whose margin it kept: the calibration event.

    ``|normal . plan_x[j, 1, :2] - offset| <= BINDING_TOL`` (the planned stage-1 position on
    the tightened bound, within 1 mm on either side) and the stage-1 constraints kept at the
    tightened level (:func:`stage1_levels`: no margin gave way at stage 1). At such an
    instant the chance constraint ``P(normal . p > offset + tightening) <= beta`` was
    imposed and binding. Bool, shape ``(J, C)``.
    """
    J = result.n_solves
    pos = result_positions(result)
    p1 = result.plan_x[:, 1, pos] if result.plan_x.shape[1] > 1 else np.full((J, 2), np.nan)
    lhs = np.einsum("jkc,jc->jk", np.nan_to_num(result.stage1_normals), np.nan_to_num(p1))
    imposed = violations(result)[1] & np.all(np.isfinite(p1), axis=1)[:, None]
    kept = (stage1_levels(result) == "tightened")[:, None]
    return imposed & kept & (np.abs(lhs - np.nan_to_num(result.stage1_offsets)) <= BINDING_TOL)


def gave_way(result: ClosedLoopResult) -> np.ndarray:
    """Return where a stage-1 margin gave way (``"physical"`` or ``"violated"``), ``(J,)``."""
    return np.isin(stage1_levels(result), ("physical", "violated"))


def alpha_error(result: ClosedLoopResult) -> np.ndarray:
    """``||alpha - alpha*||_inf`` at each MPC instant, shape ``(J,)``."""
    return np.max(np.abs(result.alpha - result.alpha_star), axis=1)


# ------------------------------------------------------------------ metric groups
def identity_metrics(result: ClosedLoopResult) -> dict[str, Any]:
    """``scenario``, ``controller``, ``seed``: the run's key."""
    return {"scenario": result.scenario, "controller": result.controller,
            "seed": int(result.seed)}


def safety_metrics(result: ClosedLoopResult) -> dict[str, Any]:
    """Return ``collision``, ``collision_time`` and ``min_clearance``.

    A collision is any plant step with the body in an obstacle or across an edge; its first
    time in seconds; the minimum clearance in metres (negative: penetration).
    """
    clearance = min_clearance_t(result)
    steps = np.flatnonzero(clearance < 0.0)
    return {"collision": bool(steps.size),
            "collision_time": float(result.t[steps[0]]) if steps.size else None,
            "min_clearance": float(np.min(clearance))}


def chance_constraint_metrics(result: ClosedLoopResult) -> dict[str, Any]:
    """Violations of the imposed chance constraints, per constraint and when binding.

    ``violation_rates`` per constraint (violations over the instants it was imposed; None if
    never), their maximum ``max_violation_rate`` (0 if none was imposed), the pooled counts,
    and the counts restricted to the instants where the plan rode the constraint.
    """
    viol, imp = violations(result)
    bind = binding(result)
    rates = _m.violation_rates(viol, imp)
    finite = rates[np.isfinite(rates)]
    n_bind = int(bind.sum())
    n_bind_viol = int((viol & bind).sum())
    return {
        "max_violation_rate": float(finite.max()) if finite.size else 0.0,
        "violation_rates": [float(r) if np.isfinite(r) else None for r in rates],
        "violation_count": int(viol.sum()),
        "violation_trials": int(imp.sum()),
        "violation_count_per_constraint": [int(v) for v in viol.sum(axis=0)],
        "binding_count": n_bind,
        "binding_violation_count": n_bind_viol,
        "binding_violation_rate": n_bind_viol / n_bind if n_bind else None,
        "violation_trials_per_constraint": [int(v) for v in imp.sum(axis=0)],
    }


def constraint_level_metrics(result: ClosedLoopResult) -> dict[str, Any]:
    """Which level of the constraints the solves kept, and what happened where a margin gave way.

    ``constraint_level_counts`` and ``stage1_level_counts`` (the whole plan, stage 1 only:
    :data:`drmpc.solution.CONSTRAINT_LEVELS` to counts), ``binding_kept_count`` and
    ``binding_kept_violation_count`` (:func:`binding_kept`, pooled over constraints),
    ``gave_way_count`` (instants whose stage-1 margin gave way) and
    ``gave_way_violation_count`` (those followed by a violation of a stage-1 constraint).
    """
    def counts(key: str) -> dict[str, int]:
        levels = np.asarray(result.extra.get(key, np.zeros(0, dtype=str))).astype(str)
        names, n = np.unique(levels[levels != ""], return_counts=True)
        return {str(a): int(b) for a, b in zip(names, n, strict=True)}

    viol, _ = violations(result)
    kept = binding_kept(result)
    gw = gave_way(result)
    return {
        "constraint_level_counts": counts("constraint_level"),
        "stage1_level_counts": counts("stage1_level"),
        "binding_kept_count": int(kept.sum()),
        "binding_kept_violation_count": int((kept & viol).sum()),
        "gave_way_count": int(gw.sum()),
        "gave_way_violation_count": int((gw & viol.any(axis=1)).sum()),
    }


def margin_metrics(result: ClosedLoopResult) -> dict[str, Any]:
    """Statistics of the stage-1 margins (m): all imposed constraints, the binding ones.

    ``stage1_margin_median`` over every imposed stage-1 constraint,
    ``stage1_margin_binding_median`` and ``..._p95`` over those of :func:`binding_kept`, and
    the medians of their model-error and noise parts (``stage1_margin_model_median``,
    ``stage1_margin_noise_median``) where the controller recorded them
    (``result.extra["tau_model"]``, ``["tau_noise"]``). None where there is nothing.
    """
    _, imposed = violations(result)
    tau = result.stage1_tightening
    kept = binding_kept(result)

    def stat(values: np.ndarray, q: float) -> float | None:
        values = values[np.isfinite(values)]
        return float(np.quantile(values, q)) if values.size else None

    out = {"stage1_margin_median": stat(tau[imposed], 0.5),
           "stage1_margin_binding_median": stat(tau[kept], 0.5),
           "stage1_margin_binding_p95": stat(tau[kept], 0.95)}
    for part in ("model", "noise"):
        arr = result.extra.get(f"tau_{part}")
        ok = arr is not None and np.shape(arr) == tau.shape
        out[f"stage1_margin_{part}_median"] = stat(np.asarray(arr)[kept], 0.5) if ok else None
    return out


def drive_metrics(result: ClosedLoopResult) -> dict[str, Any]:
    """Return the metrics of the drive.

    Reaching the goal (first time within tolerance of a point goal, or past a finish line,
    s), path length (m), duration (s),
    summed optimal cost, control effort ``sum_j ||d_j||^2 m h`` ((rad/s)^2 s).
    """
    if _goal_info(result).get("finish_x") is not None:
        hit = np.flatnonzero(goal_distance(result) <= 0.0)
        ttg = float(result.t[hit[0]]) if hit.size else None
    else:
        p = result.x[:, result_positions(result)]
        ttg = _m.time_to_goal(result.t, p, result.goal, result.goal_tolerance)
    return {
        "reached_goal": ttg is not None,
        "time_to_goal": ttg,
        "path_length": _m.path_length(result.x[:, result_positions(result)]),
        "duration": float(result.t[-1]),
        "cost": float(np.nansum(result.cost)),
        "control_effort": float(np.sum(result.d ** 2) * result.h * result.steps_per_period),
    }


def solver_metrics(result: ClosedLoopResult) -> dict[str, Any]:
    """Return the solver's metrics.

    Solves, fallbacks, statuses, the largest slack (m), the run's wall time (s), its
    real-time factor, and statistics of the solver's wall time (``solve_time``), of its
    thread CPU time (``solver_cpu_time``) and of ``solve``'s wall time (s).
    """
    statuses, counts = np.unique(result.status.astype(str), return_counts=True)
    slack = result.max_slack[np.isfinite(result.max_slack)]
    out: dict[str, Any] = {
        "n_solves": result.n_solves,
        "fallback_count": int(np.sum(result.fallback)),
        "status_counts": {str(s): int(c) for s, c in zip(statuses, counts, strict=True)},
        "max_slack": float(slack.max()) if slack.size else None,
        "run_wall_time": float(result.run_wall_time),
        "realtime_factor": float(result.run_wall_time / result.t[-1]) if result.t[-1] > 0
        else None,
    }
    out.update(_m.summary_stats(result.solve_time, "solve_time"))
    out.update(_m.summary_stats(result.solver_cpu_time, "solver_cpu_time"))
    out.update(_m.summary_stats(result.wall_time, "wall_time"))
    return out


def learning_metrics(result: ClosedLoopResult) -> dict[str, Any]:
    """Statistics of ``||alpha - alpha*||_inf`` and of the radius ``eps_hat`` (m)."""
    out = _m.summary_stats(alpha_error(result), "alpha_error")
    out.update(_m.summary_stats(result.eps_hat, "eps_hat"))
    return out


def progress_metrics(result: ClosedLoopResult) -> dict[str, Any]:
    """Return ``progress``, ``stalled`` and ``stalled_at``.

    ``progress``: the fraction of the reference path (:func:`reference_path`) covered, 1 if
    the goal was reached, else the largest arc length of the centre's projection onto the
    path over the run divided by the path's length, in ``[0, 1]``.

    ``stalled``: the run did not reach the goal, and there is a window of
    :data:`STALL_TIME` (2 s) over which the smallest distance to the goal so far
    (:func:`goal_distance`) improved by less than :data:`STALL_DISTANCE` (0.1 m): a
    deadlock (stopped, creeping, or oscillating in front of an obstacle), which never
    counts as a success. ``stalled_at``: the start of the first such window (s), None if the
    run did not stall. A run that reached the goal is not stalled, even if it paused; a run
    that moved on until its duration ran out is neither reached nor stalled.
    """
    reached = drive_metrics(result)["reached_goal"]
    path = reference_path(result)
    length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    if reached or length <= 0.0:
        progress = 1.0 if reached else 0.0
    else:
        _, s = project_onto_path(path, result.x[:, result_positions(result)])
        progress = float(np.clip(s.max() / length, 0.0, 1.0))
    stalled_at = None
    n = int(round(STALL_TIME / result.h))
    if not reached and len(result.t) > n:
        best = np.minimum.accumulate(goal_distance(result))
        stuck = np.flatnonzero(best[:-n] - best[n:] < STALL_DISTANCE)
        if stuck.size:
            stalled_at = float(result.t[stuck[0]])
    return {"progress": progress, "stalled": stalled_at is not None,
            "stalled_at": stalled_at}


def planner_metrics(result: ClosedLoopResult) -> dict[str, Any]:
    """Return the reference planner of the run and what it cost.

    ``planner``: ``"planned"`` (a goal-only scenario,
    :class:`scenarios.loop.reference.PlannerReference`), ``"drawn"`` (``goal.path``),
    ``"straight"`` (the goal itself), or
    None (no record, e.g. the open-loop policy); ``plan_status``: the first plan's status
    (``"ok"``, ``"no_path"``, ...; None without planning); ``replans``: plans made after the
    first because the robot stalled, strayed or found the path blocked (0 without planning);
    ``plan_cpu_time``: CPU time of the reference over the run (s: plans, replans, checks and
    the stage positions of every period; None without planning); ``plan_build_cpu_time``:
    CPU time of building the planner's graph (s, once per built controller).
    """
    info = result.info if isinstance(result.info, dict) else {}
    planner = info.get("planner") or {}
    plans = planner.get("plans", [])
    cpu = result.extra.get("plan_cpu_time")
    return {
        "planner": planner.get("kind"),
        "plan_status": plans[0]["status"] if plans else None,
        "replans": sum(1 for p in plans if p.get("reason") not in ("initial", "retry")),
        "plan_cpu_time": None if cpu is None else float(np.nansum(cpu)),
        "plan_build_cpu_time": planner.get("build_cpu_time"),
    }


def ledger_metrics(result: ClosedLoopResult) -> dict[str, Any]:
    """Return the run budget's ledger at the end of the run (empty without one).

    ``ledger_spent`` (total charged), ``ledger_remaining``, ``ledger_overspent`` (spent more
    than the budget: the promise is void for this run), ``ledger_exhausted_at`` (s, first
    instant at the floor; None if never) and ``ledger_max_charge``.
    """
    extra = result.extra
    if "ledger_spent" not in extra:
        return {}
    spent = np.asarray(extra["ledger_spent"], dtype=float)
    remaining = np.asarray(extra["ledger_remaining"], dtype=float)
    ok = np.isfinite(spent)
    if not ok.any():
        return {}
    last = int(np.flatnonzero(ok)[-1])
    delta = float(np.nanmax(spent + remaining))
    exhausted = np.flatnonzero(np.asarray(extra["ledger_exhausted"], dtype=float) > 0)
    t = result.t_mpc[:len(spent)]
    return {"ledger_spent": float(spent[last]), "ledger_remaining": float(remaining[last]),
            "ledger_overspent": bool(spent[last] > delta * (1 + 1e-9) or (
                exhausted.size > 0 and spent[last] >= delta * (1 - 1e-9))),
            "ledger_exhausted_at": float(t[exhausted[0]]) if exhausted.size else None,
            "ledger_max_charge": float(np.nanmax(extra["ledger_charge"]))}


def moving_obstacle_metrics(result: ClosedLoopResult) -> dict[str, Any]:
    """Collisions with moving obstacles and the calibration of their chance constraints.

    ``collision_moving``: the body penetrated a moving obstacle at some plant step (also
    counted in ``collision``); ``min_clearance_moving`` (m, None without moving
    obstacles); ``moving_binding_count`` and ``moving_binding_violation_count``: instants
    and moving rows where the plan rode the tightened row (:func:`binding_kept`) and how
    often the realized relative position broke it (:func:`moving_violations`);
    ``moving_violation_count`` and ``moving_violation_trials`` over every imposed row.
    """
    mask = moving_mask(result)
    if not mask.any():
        return {"collision_moving": False, "min_clearance_moving": None,
                "moving_violation_count": 0, "moving_violation_trials": 0,
                "moving_binding_count": 0, "moving_binding_violation_count": 0}
    c = body_clearance(result)[:, : len(mask)][:, mask]
    viol, imp, bind = moving_violations(result)
    return {"collision_moving": bool(np.any(c < 0.0)),
            "min_clearance_moving": float(c.min()),
            "moving_violation_count": int(viol.sum()),
            "moving_violation_trials": int(imp.sum()),
            "moving_binding_count": int(bind.sum()),
            "moving_binding_violation_count": int((bind & viol).sum())}


METRICS: tuple[MetricGroup, ...] = (identity_metrics, safety_metrics,
                                    chance_constraint_metrics, constraint_level_metrics,
                                    margin_metrics, drive_metrics, solver_metrics,
                                    learning_metrics, progress_metrics, planner_metrics,
                                    ledger_metrics, moving_obstacle_metrics)
"""The groups of ``metrics.json``, in the order of its keys."""


def run_metrics(result: ClosedLoopResult, groups: Sequence[MetricGroup] = METRICS
                ) -> dict[str, Any]:
    """All scalar metrics of a run as a JSON-serializable dict (``metrics.json``).

    Parameters
    ----------
    result : ClosedLoopResult
    groups : sequence of callables
        Metric groups, merged in order (default :data:`METRICS`).

    Returns
    -------
    dict
        NaN and infinities as None.

    Raises
    ------
    ValueError
        If two groups define the same key.
    """
    out: dict[str, Any] = {}
    for group in groups:
        values = group(result)
        clash = set(values) & set(out)
        if clash:
            raise ValueError(f"metric group {group.__name__} redefines {sorted(clash)}")
        out.update(values)
    return jsonable(out)
