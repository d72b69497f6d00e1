"""Covariance bound of the period noise along the plan, and its standard deviation along a normal.

The plant adds independent noise ``w_k`` at each of the ``m`` plant steps of an MPC period
(Assumption "subG": independent components, each ``sigma``-sub-Gaussian, so of variance at
most ``sigma^2``). Injected at step ``k``, ``w_k`` reaches the end of the period through the
``m - 1 - k`` remaining steps. Their Jacobian is approximated by the interpolation
``J_k = I + s_k (A - I)``, ``s_k = (m - 1 - k) / m``, of the period Jacobian ``A``; it is exact
when the one-step Jacobians are equal to ``I + E`` with ``E^2 = 0`` (the unicycle driving
straight: ``(I + E)^q = I + q E``). The period noise ``nu = sum_k J_k w_k`` then has the
covariance bound

    Q(A) = sigma^2 sum_k J_k J_k^T = sigma^2 (m I + S_1 (D + D^T) + S_2 D D^T),
    D = A - I,  S_1 = sum_k s_k = (m - 1)/2,  S_2 = sum_k s_k^2 = (m - 1)(2m - 1)/(6m),

and ``a^T nu`` is ``sqrt(a^T Q a)``-sub-Gaussian (a sum of independent sub-Gaussian terms).
Stages beyond the first (``MPCConfig.stage_margins``, planning margins without guarantee):

* ``"propagated"`` (default): the open-loop covariance ``Sigma_1 = Q(A_0)``,
  ``Sigma_{j+1} = A_j Sigma_j A_j^T + Q(A_j)`` (a tube without feedback);
* ``"period"``: stage ``j`` gets the one-period bound at its own linearization, ``Q(A_{j-1})``
  (the margin that stage's constraint will have when it becomes the stage-1 constraint of a
  later call);
* ``"feedback"``: the covariance under the re-planning's ancillary feedback
  (:mod:`drmpc.risk.feedback`), ``Sigma_1 = Q(A_0)``,
  ``Sigma_{j+1} = (A_j + B_j K_j) Sigma_j (A_j + B_j K_j)^T + Q(A_j)`` (the input is held
  within a period, so ``Q`` keeps the open-loop ``A_j``).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

__all__ = ["period_covariance", "stage_covariances", "std_along"]


@lru_cache(maxsize=32)
def _interpolation_sums(m: int) -> tuple[float, float]:
    """``S_1 = sum_k s_k`` and ``S_2 = sum_k s_k^2`` for ``s_k = (m - 1 - k)/m``."""
    return (m - 1) / 2.0, (m - 1) * (2 * m - 1) / (6.0 * m)


def period_covariance(A: np.ndarray, sigma: float, m: int) -> np.ndarray:
    """Covariance bound ``Q(A)`` of the noise accumulated over one period.

    Parameters
    ----------
    A : numpy.ndarray
        Period Jacobians ``dF/dx``, shape ``(..., n, n)``.
    sigma : float
        Sub-Gaussian parameter (variance bound ``sigma^2``) of each component of the
        one-step noise (state units).
    m : int
        Plant steps per period.

    Returns
    -------
    numpy.ndarray
        Shape ``(..., n, n)``, squared state units.
    """
    A = np.asarray(A, dtype=float)
    eye = _identity(A.shape[-1])
    s1, s2 = _interpolation_sums(int(m))
    D = A - eye
    DT = np.swapaxes(D, -1, -2)
    return sigma * sigma * (m * eye + s1 * (D + DT) + s2 * (D @ DT))


@lru_cache(maxsize=8)
def _identity(n: int) -> np.ndarray:
    """Return a read-only identity matrix (``np.eye`` costs microseconds per call)."""
    eye = np.eye(n)
    eye.setflags(write=False)
    return eye


def stage_covariances(A: np.ndarray, sigma: float, m: int, mode: str,
                      A_cl: np.ndarray | None = None) -> np.ndarray:
    """Covariance bounds of the stage errors ``e_1..e_N`` along the plan.

    Parameters
    ----------
    A : numpy.ndarray
        Period Jacobians along the plan, shape ``(N, n, n)``.
    sigma : float
        One-step noise scale (state units).
    m : int
        Plant steps per period.
    mode : {"period", "propagated", "feedback"}
        See the module docstring.
    A_cl : numpy.ndarray or None
        For ``"feedback"``: the closed-loop Jacobians ``A_j + B_j K_j``, shape ``(N, n, n)``
        (:func:`drmpc.risk.feedback.closed_loop_dynamics`); ignored otherwise.

    Returns
    -------
    numpy.ndarray
        Shape ``(N, n, n)``; row ``j - 1`` is stage ``j``. Row 0 is ``Q(A_0)`` in every mode.
    """
    Q = period_covariance(A, sigma, m)
    if mode == "period":
        return Q
    T = A_cl if mode == "feedback" else A
    if T is None:
        raise ValueError("stage_margins = 'feedback' needs the closed-loop Jacobians A_cl")
    out = np.empty_like(Q)
    prev = out[0] = Q[0]
    matmul = np.matmul
    for j in range(1, Q.shape[0]):   # the same products as T[j] @ out[j-1] @ T[j].T + Q[j]
        Tj = T[j]
        prev = out[j] = matmul(matmul(Tj, prev), Tj.T) + Q[j]
    return out


def std_along(cov: np.ndarray, normals: np.ndarray,
              position_components: tuple[int, int]) -> np.ndarray:
    """Return the standard deviation bound ``sqrt(a_jk^T Sigma_j a_jk)`` of each constraint.

    Parameters
    ----------
    cov : numpy.ndarray
        Stage covariances, shape ``(N, n, n)``.
    normals : numpy.ndarray
        Normals on the position components, shape ``(N, K, 2)``.
    position_components : tuple of int

    Returns
    -------
    numpy.ndarray
        Shape ``(N, K)``, state units.
    """
    i, k = position_components
    P = cov[:, [i, k]][:, :, [i, k]]                      # (N, 2, 2)
    quad = np.einsum("jka,jab,jkb->jk", normals, P, normals)
    return np.sqrt(np.maximum(quad, 0.0))
