"""Worst-case CVaR over a type-1 Wasserstein ball: the closed form (paper rule).

For the loss ``l(xi) = a^T xi + c`` (``a`` fixed, ``xi`` in R^n with the Euclidean ground
norm, unbounded support) and the ball ``B_eps`` of radius ``eps`` around the empirical
distribution of atoms ``xi_1..xi_S``,

    sup_{Q in B_eps} CVaR_beta^Q(l) = CVaR_beta^{P_S}(l) + eps ||a||_2 / beta

(proved in ``docs/formulation.md``). The general form of Mohajerin Esfahani and Kuhn (2018,
Cor. 5.1 with Xi = R^n) is the conic program

    inf_{t, lam, s}  t + (eps lam + (1/S) sum_i s_i) / beta
    s.t.  s_i >= a^T xi_i + c - t,  s_i >= 0,  ||a||_2 <= lam,

whose size grows with ``S``; it remains valid when ``a`` depends on decisions. Its cvxpy forms,
the reference of the closed one, are :mod:`drmpc.backends.cvxpy_cvar` (beside the cvxpy backends).
"""

from __future__ import annotations

import numpy as np

from drmpc.cvar import empirical_cvar
from drmpc.errors import ConfigurationError


def worst_case_cvar(losses: np.ndarray, eps: float | np.ndarray, a_norm: float | np.ndarray,
                    beta: float) -> np.ndarray:
    """Closed-form worst-case CVaR of an affine loss over a Wasserstein ball.

    Parameters
    ----------
    losses : numpy.ndarray
        ``a^T xi_i + c`` at the atoms, shape ``(..., S)``.
    eps : float or numpy.ndarray
        Radius (units of ``xi``), broadcast against ``losses.shape[:-1]``.
    a_norm : float or numpy.ndarray
        Dual norm ``||a||_2`` of the loss gradient, broadcast likewise.
    beta : float
        Tail probability in (0, 1).

    Returns
    -------
    numpy.ndarray
        Worst-case CVaR, shape ``losses.shape[:-1]``.
    """
    if np.any(np.asarray(eps) < 0):
        raise ConfigurationError("the Wasserstein radius eps must be >= 0")
    return empirical_cvar(losses, beta) + np.asarray(eps) * np.asarray(a_norm) / beta


def closed_form_tightening(
    normals: np.ndarray, stage_atoms: np.ndarray, eps: np.ndarray, beta: float,
    position_components: tuple[int, ...] = (0, 1),
) -> np.ndarray:
    """Tightening ``tau_jk`` of every half-space constraint at every stage.

    The constraint ``a . p_j <= b`` on the true position ``p_j = pbar_j + e_j`` holds with
    worst-case CVaR <= 0 over the ball iff ``a . pbar_j <= b - tau_j`` with
    ``tau_j = CVaR_beta(a^T e_j) + eps_j ||a|| / beta`` (``a`` embedded in the state space on
    the position components, zero on the others).

    Parameters
    ----------
    normals : numpy.ndarray
        Constraint normals ``a_jk``, shape ``(N, K, 2)``.
    stage_atoms : numpy.ndarray
        Error atoms ``e_j^(s)`` of the state at stages 1..N (state units), shape
        ``(N, S, n)``.
    eps : numpy.ndarray
        Radius of each stage (m), shape ``(N,)``.
    beta : float
        Tail probability in (0, 1).
    position_components : tuple of int
        The two state components of the position (``(0, 1)`` for the unicycle).

    Returns
    -------
    numpy.ndarray
        ``tau`` (m), shape ``(N, K)``.
    """
    normals = np.asarray(normals, dtype=float)
    i, k = position_components
    pos = stage_atoms[..., i:k + 1] if k == i + 1 else stage_atoms[..., [i, k]]  # (N, S, 2)
    losses = np.matmul(normals, pos.transpose(0, 2, 1))  # (N, K, S)
    a_norm = np.linalg.norm(normals, axis=-1)
    return worst_case_cvar(losses, np.asarray(eps)[:, None], a_norm, beta)
