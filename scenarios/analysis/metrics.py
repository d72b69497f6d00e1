"""Closed-loop metrics computed from raw arrays (time on the first axis).

Free functions on plain arrays, so each can be tested against a hand computation and reused
by :class:`scenarios.loop.result.ClosedLoopResult` and the campaign summary.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "clearance",
    "constraint_violations",
    "moving_clearance",
    "path_length",
    "summary_stats",
    "time_to_goal",
    "violation_rates",
    "wilson_interval",
]


def clearance(positions: np.ndarray, obstacles: np.ndarray, edges: np.ndarray,
              body_radius: float) -> np.ndarray:
    """Signed clearance of the robot's body to every obstacle and road edge.

    Parameters
    ----------
    positions : numpy.ndarray, shape (K, 2)
        Positions of the robot's centre, metres.
    obstacles : numpy.ndarray, shape (M, 3)
        Circles ``(c_x, c_y, radius)``, metres.
    edges : numpy.ndarray, shape (E, 3)
        Half-planes ``(n_x, n_y, offset)`` with unit normal, admissible side
        ``n . p <= offset``.
    body_radius : float
        Radius of the robot's body, metres.

    Returns
    -------
    numpy.ndarray, shape (K, M + E)
        Distance from the body's boundary to each obstacle (first ``M`` columns) and edge
        (last ``E`` columns), metres; negative means penetration.
    """
    p = np.asarray(positions, dtype=float).reshape(-1, 2)
    obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 3)
    edges = np.asarray(edges, dtype=float).reshape(-1, 3)
    d_obs = (np.linalg.norm(p[:, None, :] - obstacles[None, :, :2], axis=2)
             - obstacles[None, :, 2] - body_radius)
    d_edge = edges[None, :, 2] - p @ edges[:, :2].T - body_radius
    return np.concatenate([d_obs, d_edge], axis=1)


def moving_clearance(positions: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                     edges: np.ndarray, body_radius: float) -> np.ndarray:
    """Signed clearance of the body to obstacles whose centres change with the step.

    Parameters
    ----------
    positions : numpy.ndarray, shape (K, 2)
        Positions of the robot's centre, metres.
    centers : numpy.ndarray, shape (K, M, 2)
        Centre of each obstacle at each step, metres.
    radii : numpy.ndarray, shape (M,)
        Radii, metres.
    edges : numpy.ndarray, shape (E, 3)
        As :func:`clearance`.
    body_radius : float

    Returns
    -------
    numpy.ndarray, shape (K, M + E)
        As :func:`clearance`, each obstacle at its step's centre.
    """
    p = np.asarray(positions, dtype=float).reshape(-1, 2)
    c = np.asarray(centers, dtype=float)[: len(p)]
    d_obs = (np.linalg.norm(p[:, None, :] - c, axis=2) - np.asarray(radii, dtype=float)[None]
             - body_radius)
    edges = np.asarray(edges, dtype=float).reshape(-1, 3)
    d_edge = edges[None, :, 2] - p @ edges[:, :2].T - body_radius
    return np.concatenate([d_obs, d_edge], axis=1)


def constraint_violations(normals: np.ndarray, offsets: np.ndarray,
                          p_next: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which imposed chance constraints the realized state broke.

    A (step ``j``, constraint ``k``) pair is a violation if
    ``normals[j, k] . p_next[j] > offsets[j, k]``; entries with a NaN offset (no constraint
    imposed at that step) are neither violations nor trials.

    Parameters
    ----------
    normals : numpy.ndarray, shape (J, K, 2)
        Constraint normals imposed on the robot centre at the next MPC instant.
    offsets : numpy.ndarray, shape (J, K)
        Constraint offsets, metres (NaN where absent).
    p_next : numpy.ndarray, shape (J, 2)
        Realized positions at the next MPC instant, metres.

    Returns
    -------
    violated : numpy.ndarray of bool, shape (J, K)
    imposed : numpy.ndarray of bool, shape (J, K)
        True where a constraint was imposed (a trial).
    """
    normals = np.asarray(normals, dtype=float)
    offsets = np.asarray(offsets, dtype=float)
    p_next = np.asarray(p_next, dtype=float)
    imposed = np.isfinite(offsets) & np.all(np.isfinite(normals), axis=-1)
    lhs = np.einsum("jkc,jc->jk", np.nan_to_num(normals), p_next)
    violated = imposed & (lhs > np.nan_to_num(offsets))
    return violated, imposed


def violation_rates(violated: np.ndarray, imposed: np.ndarray) -> np.ndarray:
    """Per-constraint violation rate: violations over trials along the time axis.

    Parameters
    ----------
    violated, imposed : numpy.ndarray of bool, shape (J, K)

    Returns
    -------
    numpy.ndarray, shape (K,)
        Rate of each constraint (NaN for a constraint never imposed).
    """
    trials = imposed.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(trials > 0, violated.sum(axis=0) / np.maximum(trials, 1), np.nan)


def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (``scipy.stats.binomtest``).

    Parameters
    ----------
    successes : int
        Number of events (e.g. violations), ``0 <= successes <= trials``.
    trials : int
        Number of trials.
    confidence : float
        Two-sided confidence level.

    Returns
    -------
    (float, float)
        Lower and upper bound; ``(nan, nan)`` when ``trials == 0``.
    """
    if trials <= 0:
        return (math.nan, math.nan)
    # on demand: scipy.stats costs 0.9 s CPU; a run's metrics and the workers never need it
    from scipy.stats import binomtest

    ci = binomtest(int(successes), int(trials)).proportion_ci(confidence_level=confidence,
                                                              method="wilson")
    return (float(ci.low), float(ci.high))


def time_to_goal(t: np.ndarray, positions: np.ndarray, goal: np.ndarray,
                 tolerance: float) -> float | None:
    """First time the centre is within ``tolerance`` of ``goal``.

    Parameters
    ----------
    t : numpy.ndarray, shape (K,)
        Times in seconds.
    positions : numpy.ndarray, shape (K, 2)
        Positions in metres.
    goal : numpy.ndarray, shape (2,)
    tolerance : float
        Metres.

    Returns
    -------
    float or None
        Seconds, or None if the goal is never reached.
    """
    dist = np.linalg.norm(np.asarray(positions)[:, :2] - np.asarray(goal)[None, :], axis=1)
    hit = np.flatnonzero(dist <= tolerance)
    return float(t[hit[0]]) if hit.size else None


def path_length(positions: np.ndarray) -> float:
    """Length of the polyline through ``positions`` (shape ``(K, 2)``), metres."""
    p = np.asarray(positions, dtype=float)
    if len(p) < 2:
        return 0.0
    return float(np.sum(np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1)))


def summary_stats(values: np.ndarray, prefix: str) -> dict[str, float | None]:
    """Median, mean, 95th percentile and maximum of the finite entries of ``values``.

    Returns a dict with keys ``<prefix>_median``, ``_mean``, ``_p95``, ``_max`` (None where
    there is no finite value).
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {f"{prefix}_{k}": None for k in ("median", "mean", "p95", "max")}
    return {
        f"{prefix}_median": float(np.median(v)),
        f"{prefix}_mean": float(np.mean(v)),
        f"{prefix}_p95": float(np.percentile(v, 95)),
        f"{prefix}_max": float(np.max(v)),
    }
