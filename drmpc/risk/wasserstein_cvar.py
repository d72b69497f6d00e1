"""Worst-case CVaR over a type-1 Wasserstein ball: closed form and conic form (paper rule).

For the loss ``l(xi) = a^T xi + c`` (``a`` fixed, ``xi`` in R^n with the Euclidean ground
norm, unbounded support) and the ball ``B_eps`` of radius ``eps`` around the empirical
distribution of atoms ``xi_1..xi_S``,

    sup_{Q in B_eps} CVaR_beta^Q(l) = CVaR_beta^{P_S}(l) + eps ||a||_2 / beta

(proved in ``docs/formulation.md``). The general form of Mohajerin Esfahani and Kuhn (2018,
Cor. 5.1 with Xi = R^n) is the conic program

    inf_{t, lam, s}  t + (eps lam + (1/S) sum_i s_i) / beta
    s.t.  s_i >= a^T xi_i + c - t,  s_i >= 0,  ||a||_2 <= lam,

whose size grows with ``S``; it remains valid when ``a`` depends on decisions.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from drmpc.cvar import empirical_cvar
from drmpc.errors import ConfigurationError

if TYPE_CHECKING:  # cvxpy is imported by the conic forms only (0.6 s; the default path has none)
    import cvxpy as cp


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


def conic_worst_case_cvar_constraint(
    a: cp.Expression, atom_losses: cp.Expression, c: cp.Expression, eps: cp.Expression,
    beta: float, bound: cp.Expression, n_atoms: int,
) -> list[cp.Constraint]:
    """Constraints imposing ``sup_{Q in B_eps} CVaR_beta(a^T xi + c) <= bound`` (conic form).

    Mohajerin Esfahani and Kuhn (2018), Cor. 5.1 applied to the piecewise-affine loss
    ``(a^T xi + c - t)_+ = max(a^T xi + c - t, 0)`` with support R^n, then minimized over the
    CVaR threshold ``t``: the constraint holds iff there exist ``t``, ``lam``, ``s`` with
    ``t + (eps lam + mean(s)) / beta <= bound``, ``s_i >= a^T xi_i + c - t``, ``s >= 0`` and
    ``||a||_2 <= lam``.

    Parameters
    ----------
    a : cvxpy.Expression
        Loss gradient w.r.t. ``xi``, shape ``(n,)`` (a Parameter or an affine expression).
    atom_losses : cvxpy.Expression
        ``a^T xi_i`` at the atoms, shape ``(S,)``.
    c : cvxpy.Expression
        Scalar affine part of the loss.
    eps : cvxpy.Expression
        Scalar radius (>= 0).
    beta : float
        Tail probability in (0, 1).
    bound : cvxpy.Expression
        Scalar right-hand side (0 for a chance constraint, a slack for a soft one).
    n_atoms : int
        ``S``.

    Returns
    -------
    list of cvxpy.Constraint
    """
    import cvxpy as cp

    t = cp.Variable()
    lam = cp.Variable(nonneg=True)
    s = cp.Variable(n_atoms, nonneg=True)
    return [
        t + (eps * lam + cp.sum(s) / n_atoms) / beta <= bound,
        s >= atom_losses + c - t,
        cp.norm(a, 2) <= lam,
    ]


def conic_worst_case_cvar(
    atoms: np.ndarray, a: np.ndarray, c: float, eps: float, beta: float
) -> float:
    """Worst-case CVaR by solving the general conic program (reference, one loss).

    Parameters
    ----------
    atoms : numpy.ndarray
        Empirical atoms ``xi_i``, shape ``(S, n)``.
    a : numpy.ndarray
        Loss gradient, shape ``(n,)``.
    c : float
        Loss offset.
    eps : float
        Radius (>= 0).
    beta : float
        Tail probability in (0, 1).

    Returns
    -------
    float
        Optimal value of the conic program of Mohajerin Esfahani and Kuhn (2018, Cor. 5.1);
        ``nan`` if Clarabel does not report an optimal solution.
    """
    atoms = np.asarray(atoms, dtype=float)
    a = np.asarray(a, dtype=float)
    n_atoms = atoms.shape[0]
    import cvxpy as cp

    t = cp.Variable()
    lam = cp.Variable(nonneg=True)
    s = cp.Variable(n_atoms, nonneg=True)
    objective = t + (eps * lam + cp.sum(s) / n_atoms) / beta
    cons = [s >= atoms @ a + c - t, cp.norm(a, 2) <= lam]
    prob = cp.Problem(cp.Minimize(objective), cons)
    prob.solve(solver=cp.CLARABEL)
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        return float("nan")
    return float(prob.value)
