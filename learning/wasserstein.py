"""Exact type-1 Wasserstein distances between two equally weighted point sets.

Used to check the ambiguity sets (coverage benchmarks and tests) and by the data-driven
radius. Between ``M`` and ``S`` equally weighted points with ``M = k S``, replicating each of the
``S`` points ``k`` times gives two sets of ``M`` points of mass ``1/M``; an optimal transport
plan between them can be taken to be a permutation (Birkhoff-von Neumann), so the exact W1 is an
assignment problem. In one dimension :func:`w1_1d` is ``scipy.stats.wasserstein_distance``.
"""

from __future__ import annotations

import numpy as np

from learning.errors import ShapeError
from learning.lazy_scipy import scipy_module

__all__ = ["w1_exact", "w1_1d"]


def _replicated(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(x, y)`` with the smaller set replicated to the size of the larger."""
    big, small, swapped = (x, y, False) if len(x) >= len(y) else (y, x, True)
    if len(small) == 0 or len(big) % len(small):
        raise ShapeError(f"point sets of sizes {len(x)} and {len(y)}: one size must be a "
                         "positive multiple of the other")
    small = np.repeat(small, len(big) // len(small), axis=0)
    return (small, big) if swapped else (big, small)


def w1_exact(x: np.ndarray, y: np.ndarray) -> float:
    """Exact W1 (Euclidean ground norm) between two equally weighted point sets.

    Parameters
    ----------
    x : numpy.ndarray, shape (M, n)
    y : numpy.ndarray, shape (S, n)
        ``M`` must be a multiple of ``S`` or ``S`` of ``M``. Units of the points.

    Returns
    -------
    float
        The distance, in the units of the points. Cost O(M^3) (an M x M assignment).
    """
    linear_sum_assignment = scipy_module("optimize").linear_sum_assignment

    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.ndim != 2 or y.ndim != 2 or x.shape[1] != y.shape[1]:
        raise ShapeError(f"point sets must have shapes (M, n) and (S, n), got {x.shape} and "
                         f"{y.shape}")
    x, y = _replicated(x, y)
    diff = x[:, None, :] - y[None, :, :]
    C = np.sqrt(np.einsum("ijn,ijn->ij", diff, diff))
    r, c = linear_sum_assignment(C)
    return float(C[r, c].mean())


def w1_1d(x: np.ndarray, y: np.ndarray) -> float:
    """Exact W1 between two equally weighted sets of reals: ``scipy.stats.wasserstein_distance``.

    Parameters
    ----------
    x : array_like, shape (M,)
    y : array_like, shape (S,)
        Any sizes (no multiple needed). Units of the points.

    Returns
    -------
    float
        The distance, in the units of the points.
    """
    wasserstein_distance = scipy_module("stats").wasserstein_distance

    return float(wasserstein_distance(np.asarray(x, dtype=float).reshape(-1),
                                      np.asarray(y, dtype=float).reshape(-1)))
