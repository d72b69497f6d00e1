"""Moving obstacles as solve-time data: the forecast type, its validation, its half-spaces.

A controller is built once with its static obstacles (:class:`drmpc.Obstacle`) and a
capacity ``max_moving`` for moving ones; every call of ``solve(..., obstacles=forecast)``
passes an :class:`ObstacleForecast`: the predicted centre of each moving obstacle at every
stage, its radius, the covariance of the predicted centre and an optional bound on the
error of the mean prediction. The problem is not rebuilt: the moving obstacles' rows are
stage constraints like any other, whose normals and offsets are data of every solve
(:class:`drmpc.backend.StepData`). Slots the forecast does not fill (fewer obstacles than
the capacity, or ``active`` false) get an inactive row, a half-space
:data:`INACTIVE_GAP` metres beyond the linearization point, which never binds.

Each moving obstacle's row at stage ``j`` is the plain tangent half-space of the inflated
disk at its predicted centre ``c_j`` (:func:`moving_halfspaces`, the formula of
:func:`drmpc.geometry.linearize_obstacles` with a centre per stage): ``a . p <= a . c_j -
rho``, ``a = (c_j - q_j) / ||c_j - q_j||``. The true centre is ``c_j + e_j`` with
``e_j`` the prediction error, so the constraint on the relative position is ``a . (p -
c_j - e_j) <= -rho``: the robot's and the obstacle's errors enter with opposite signs and,
being independent, their variances add (:func:`moving_std`, used by the DR-MPC's
tightening; ``docs/formulation.md``, "Moving obstacles").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import numpy as np

from drmpc.errors import ConfigurationError, ShapeError

__all__ = ["INACTIVE_GAP", "MIN_SIDE_ANGLE", "ObstacleForecast", "moving_halfspaces",
           "moving_std"]

MIN_SIDE_ANGLE = math.radians(30.0)
"""Least angle (rad) between a moving obstacle's normal and the plan's direction of motion
(:func:`moving_halfspaces`): a normal met more head on is turned to it on the obstacle's side."""

INACTIVE_GAP = 100.0
"""Distance (m) beyond the linearization point of the half-space of an inactive slot: a row
that keeps the problem's shape and never binds (no plan moves 100 m in one horizon)."""


def _array(value: object, shape: tuple[int | None, ...], name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != len(shape) or any(s is not None and a != s
                                     for a, s in zip(arr.shape, shape, strict=True)):
        want = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        raise ShapeError(f"ObstacleForecast.{name} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ShapeError(f"ObstacleForecast.{name} has a non-finite entry")
    return arr


@dataclass(frozen=True, eq=False)
class ObstacleForecast:
    """Predicted moving obstacles over the horizon, the data of one ``solve``.

    Attributes
    ----------
    centers : numpy.ndarray
        Predicted (mean) centre of each of the ``K_m`` obstacles at stages ``1..N`` (m),
        shape ``(N, K_m, 2)``.
    radii : numpy.ndarray
        Radii (m), without the robot's body radius, shape ``(K_m,)``, each > 0.
    covariances : numpy.ndarray or None
        Covariance of the true centre around the predicted one at each stage (m^2), shape
        ``(N, K_m, 2, 2)``, symmetric positive semi-definite; ``None``: zeros (the centres
        are known). The nominal MPC ignores it; the DR-MPC adds it to the robot's noise
        under one quantile; the sample-average MPC draws samples of it.
    translation : numpy.ndarray or None
        A bound (m) on the error of the mean prediction along any unit direction, shape
        ``(N, K_m)``, >= 0 (e.g. from a confidence set of the learned motion); the DR-MPC
        adds it to the margin like the robot's model error. ``None``: zeros.
    active : numpy.ndarray or None
        Which slots hold an obstacle, bool, shape ``(K_m,)``; ``None``: all.

    Raises
    ------
    ShapeError
        On a wrong shape or a non-finite entry.
    ConfigurationError
        On a radius <= 0, a negative translation or a covariance that is not symmetric
        positive semi-definite.
    """

    centers: np.ndarray
    radii: np.ndarray
    # the constructor takes None for each of these three and stores the array it stands
    # for (zeros, zeros, all True): readers see arrays
    covariances: np.ndarray = None  # type: ignore[assignment]
    translation: np.ndarray = None  # type: ignore[assignment]
    active: np.ndarray = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        c = _array(self.centers, (None, None, 2), "centers")
        N, K = c.shape[:2]
        r = _array(self.radii, (K,), "radii")
        if np.any(r <= 0.0):
            raise ConfigurationError("ObstacleForecast.radii must be > 0 (m)")
        cov = (np.zeros((N, K, 2, 2)) if self.covariances is None
               else _array(self.covariances, (N, K, 2, 2), "covariances"))
        if not np.allclose(cov, np.swapaxes(cov, -1, -2), rtol=1e-9, atol=1e-12):
            raise ConfigurationError("ObstacleForecast.covariances must be symmetric")
        if cov.size and np.min(np.linalg.eigvalsh(cov)) < -1e-12:
            raise ConfigurationError("ObstacleForecast.covariances must be positive "
                                     "semi-definite")
        t = (np.zeros((N, K)) if self.translation is None
             else _array(self.translation, (N, K), "translation"))
        if np.any(t < 0.0):
            raise ConfigurationError("ObstacleForecast.translation must be >= 0 (m)")
        act = np.ones(K, dtype=bool) if self.active is None else np.asarray(self.active)
        if act.shape != (K,) or act.dtype != bool:
            raise ShapeError(f"ObstacleForecast.active must be a bool array of shape ({K},), "
                             f"got {act.dtype} {act.shape}")
        for name, value in (("centers", c), ("radii", r), ("covariances", cov),
                            ("translation", t), ("active", act)):
            object.__setattr__(self, name, value)

    @property
    def horizon(self) -> int:
        """Stages ``N`` of the forecast."""
        return int(self.centers.shape[0])

    @property
    def n_obstacles(self) -> int:
        """Slots ``K_m``."""
        return int(self.centers.shape[1])

    @classmethod
    def empty(cls, horizon: int) -> ObstacleForecast:
        """Return a forecast without obstacles (every slot of a controller inactive)."""
        return cls(centers=np.zeros((horizon, 0, 2)), radii=np.zeros(0))

    def checked(self, horizon: int, capacity: int) -> ObstacleForecast:
        """Return the forecast padded with inactive slots to ``capacity``.

        Raises
        ------
        ConfigurationError
            If its horizon is not ``horizon`` or it holds more than ``capacity`` slots.
        """
        if self.horizon != horizon:
            raise ConfigurationError(f"obstacles: the forecast has {self.horizon} stages, the "
                                     f"controller's horizon is {horizon}")
        K = self.n_obstacles
        if K > capacity:
            raise ConfigurationError(f"obstacles: the forecast has {K} moving obstacles, the "
                                     f"controller was built for at most {capacity} "
                                     "(max_moving)")
        if K == capacity:
            return self
        pad = capacity - K
        N = horizon
        return ObstacleForecast(
            centers=np.concatenate([self.centers, np.zeros((N, pad, 2))], axis=1),
            radii=np.concatenate([self.radii, np.ones(pad)]),
            covariances=np.concatenate([self.covariances, np.zeros((N, pad, 2, 2))], axis=1),
            translation=np.concatenate([self.translation, np.zeros((N, pad))], axis=1),
            active=np.concatenate([self.active, np.zeros(pad, dtype=bool)]))


def moving_halfspaces(positions: np.ndarray, forecast: ObstacleForecast | None,
                      body_radius: float, capacity: int) -> tuple[np.ndarray, np.ndarray]:
    """Tangent half-spaces of the moving obstacles at their predicted centres.

    Stage ``j``'s row of obstacle ``k`` is tangent to the disk of centre ``c_jk`` and
    radius ``rho_k = radius_k + body_radius`` at its point nearest the linearization point
    ``q_j`` (:func:`drmpc.geometry.linearize_obstacles` with ``c_jk`` for the centre),
    except where that normal is within :data:`MIN_SIDE_ANGLE` of the plan's direction of
    motion: it is then turned aside (:func:`_turned_aside`); inactive slots get
    ``a = (1, 0)``, ``b = a . q_j + INACTIVE_GAP``.

    Parameters
    ----------
    positions : numpy.ndarray
        Linearization points (m), shape ``(N_s, 2)``.
    forecast : ObstacleForecast or None
        Already padded to ``capacity`` (:meth:`ObstacleForecast.checked`), with at least
        ``N_s`` stages; ``None``: every slot inactive.
    body_radius : float
        Robot radius (m).
    capacity : int
        Slots ``K_m``.

    Returns
    -------
    normals : numpy.ndarray
        Shape ``(N_s, K_m, 2)``.
    offsets : numpy.ndarray
        Shape ``(N_s, K_m)`` (m).
    """
    q = np.asarray(positions, dtype=float)
    n_stage = q.shape[0]
    inactive_n = np.broadcast_to(np.array([1.0, 0.0]), (n_stage, capacity, 2)).copy()
    inactive_b = np.repeat(q[:, :1] + INACTIVE_GAP, capacity, axis=1)
    if forecast is None or capacity == 0:
        return inactive_n, inactive_b
    centers = forecast.centers[:n_stage]                       # (N_s, K, 2)
    rho = forecast.radii + body_radius                         # (K,)
    diff = centers - q[:, None, :]
    dist = np.linalg.norm(diff, axis=-1)
    degenerate = dist < 1e-9
    diff = np.where(degenerate[..., None], np.array([1.0, 0.0]), diff)
    dist = np.where(degenerate, 1.0, dist)
    normals = _turned_aside(diff / dist[..., None], q)
    offsets = np.einsum("nki,nki->nk", normals, centers) - rho[None, :]
    act = cast(np.ndarray, forecast.active)[None, :]
    return (np.where(act[..., None], normals, inactive_n),
            np.where(act, offsets, inactive_b))


def _turned_aside(normals: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Turn the normals met head on aside (:data:`MIN_SIDE_ANGLE` from the motion).

    A tangent half-space whose normal is the direction the plan moves in stops the plan in
    front of the obstacle (nothing in the convex problem prefers a side; section 9 of
    ``docs/formulation.md``), and an oncoming obstacle then pushes the robot back. Where the
    angle between the normal ``a`` and the plan's direction ``u_j`` (``q_{j+1} - q_j``, the
    last stage's repeated) is below the threshold, ``a`` is turned to that angle on the side
    of the obstacle, so that the half-space opens towards the other side. Any unit normal
    with the offset ``a . c - rho`` keeps the half-space disjoint from the disk: the turn
    changes which side is kept, never safety.
    """
    if q.shape[0] < 2:
        return normals
    u = np.diff(q, axis=0)
    u = np.concatenate([u, u[-1:]], axis=0)                       # (N, 2)
    speed = np.linalg.norm(u, axis=1)
    moving = speed > 1e-6
    u = np.where(moving[:, None], u / np.where(moving, speed, 1.0)[:, None], 0.0)
    cos_t = np.einsum("nki,ni->nk", normals, u)
    cross = u[:, None, 0] * normals[..., 1] - u[:, None, 1] * normals[..., 0]
    side = np.where(cross >= 0.0, 1.0, -1.0)                      # obstacle left: +1
    c, s = math.cos(MIN_SIDE_ANGLE), math.sin(MIN_SIDE_ANGLE)
    turned = np.stack([c * u[:, None, 0] - side * s * u[:, None, 1],
                       side * s * u[:, None, 0] + c * u[:, None, 1]], axis=-1)
    head_on = moving[:, None] & (cos_t > c)
    return np.where(head_on[..., None], turned, normals)


def moving_std(normals: np.ndarray, forecast: ObstacleForecast | None) -> np.ndarray:
    """Return the standard deviation ``sqrt(a^T Sigma_jk a)`` of the obstacle error by row.

    Parameters
    ----------
    normals : numpy.ndarray
        The moving obstacles' normals, shape ``(N, K_m, 2)``.
    forecast : ObstacleForecast or None
        Padded to ``K_m`` slots; ``None``: zeros.

    Returns
    -------
    numpy.ndarray
        Shape ``(N, K_m)`` (m); 0 for inactive slots.
    """
    if forecast is None or normals.shape[1] == 0:
        return np.zeros(normals.shape[:2])
    cov = cast(np.ndarray, forecast.covariances)[:normals.shape[0]]
    quad = np.einsum("jka,jkab,jkb->jk", normals, cov, normals)
    active = cast(np.ndarray, forecast.active)
    return np.where(active[None, :], np.sqrt(np.maximum(quad, 0.0)), 0.0)
