"""Obstacles, road edges and the linearization of circular obstacles into half-spaces.

Every constraint on the robot centre ``p`` (m, shape ``(2,)``) is written as a half-space
``normal . p <= offset`` with a unit normal, the robot's body radius already included.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drmpc.errors import ConfigurationError
from robots.validation import finite_array, real


@dataclass(frozen=True)
class Obstacle:
    """A static circular obstacle.

    Attributes
    ----------
    center : tuple of float
        Centre ``(x, y)`` of the disk (m).
    radius : float
        Radius of the disk (m), without the robot's body radius.
    """

    center: tuple[float, float]
    radius: float

    def __post_init__(self) -> None:
        c = finite_array(self.center, (2,), "Obstacle.center (m)")
        radius = real(self.radius, "Obstacle.radius (m)", low=0.0, low_open=True)
        object.__setattr__(self, "center", (float(c[0]), float(c[1])))
        object.__setattr__(self, "radius", radius)


@dataclass(frozen=True)
class HalfSpace:
    """A road edge: the robot centre must satisfy ``normal . p <= offset``.

    The normal is normalized to unit length on construction (the offset is scaled with it),
    so two half-spaces describing the same set compare equal.

    Attributes
    ----------
    normal : tuple of float
        Outward normal ``(a_x, a_y)`` of the admissible side (dimensionless).
    offset : float
        Offset (m) after normalization.
    """

    normal: tuple[float, float]
    offset: float

    def __post_init__(self) -> None:
        a = finite_array(self.normal, (2,), "HalfSpace.normal")
        offset = real(self.offset, "HalfSpace.offset (m)")
        norm = float(np.linalg.norm(a))
        if norm == 0.0:
            raise ConfigurationError("HalfSpace.normal must be non-zero")
        object.__setattr__(self, "normal", (float(a[0] / norm), float(a[1] / norm)))
        object.__setattr__(self, "offset", offset / norm)

    def contains(self, p: np.ndarray) -> np.ndarray:
        """Whether points satisfy the half-space.

        Parameters
        ----------
        p : numpy.ndarray
            Points (m), shape ``(..., 2)``.

        Returns
        -------
        numpy.ndarray
            Booleans, shape ``(...)``.
        """
        return np.asarray(p, dtype=float) @ np.asarray(self.normal) <= self.offset


def linearize_obstacles(
    positions: np.ndarray, obstacles: tuple[Obstacle, ...], body_radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """Tangent half-spaces of inflated obstacles at linearization points.

    For an obstacle of centre ``c`` and inflated radius ``rho = radius + body_radius`` and a
    point ``q``, the unit normal is ``a = (c - q) / ||c - q||`` and the half-space
    ``a . p <= a . c - rho`` is tangent to the inflated disk at its point nearest ``q``. The
    half-space is disjoint from the disk, so satisfying it implies avoidance (it is an inner
    approximation of the free space, exact at the tangent point).

    Parameters
    ----------
    positions : numpy.ndarray
        Linearization points ``q_j`` (m), shape ``(N, 2)``.
    obstacles : tuple of Obstacle
        The ``K_o`` obstacles.
    body_radius : float
        Robot radius (m).

    Returns
    -------
    normals : numpy.ndarray
        Unit normals, shape ``(N, K_o, 2)``.
    offsets : numpy.ndarray
        Offsets (m), shape ``(N, K_o)``.
    """
    q = np.asarray(positions, dtype=float)
    n_stage = q.shape[0]
    if not obstacles:
        return np.zeros((n_stage, 0, 2)), np.zeros((n_stage, 0))
    centers = np.array([o.center for o in obstacles])  # (K, 2)
    rho = np.array([o.radius for o in obstacles]) + body_radius  # (K,)
    diff = centers[None, :, :] - q[:, None, :]  # (N, K, 2)
    dist = np.sqrt(np.add.reduce(diff * diff, axis=-1))   # np.linalg.norm(diff, axis=-1)
    degenerate = dist < 1e-9
    # A point exactly at the centre has no preferred side: push along +x (any unit vector works).
    diff = np.where(degenerate[..., None], np.array([1.0, 0.0]), diff)
    dist = np.where(degenerate, 1.0, dist)
    normals = diff / dist[..., None]
    offsets = np.einsum("nki,ki->nk", normals, centers) - rho[None, :]
    return normals, offsets


def edge_constraints(
    edges: tuple[HalfSpace, ...], body_radius: float, n_stage: int
) -> tuple[np.ndarray, np.ndarray]:
    """Road edges as stage constraints, the body radius included.

    Parameters
    ----------
    edges : tuple of HalfSpace
        The ``K_e`` road edges.
    body_radius : float
        Robot radius (m).
    n_stage : int
        Number of stages ``N``.

    Returns
    -------
    normals : numpy.ndarray
        Unit normals, shape ``(N, K_e, 2)``.
    offsets : numpy.ndarray
        Offsets (m), shape ``(N, K_e)``.
    """
    if not edges:
        return np.zeros((n_stage, 0, 2)), np.zeros((n_stage, 0))
    a = np.array([e.normal for e in edges])
    b = np.array([e.offset for e in edges]) - body_radius
    normals = np.broadcast_to(a, (n_stage, *a.shape)).copy()
    return normals, np.broadcast_to(b, (n_stage, b.size)).copy()
