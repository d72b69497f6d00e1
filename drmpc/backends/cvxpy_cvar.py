"""The conic form of the worst-case CVaR over a type-1 Wasserstein ball, in cvxpy.

Mohajerin Esfahani and Kuhn (2018, Cor. 5.1 with Xi = R^n): the general conic program whose
optimum the closed form of :func:`drmpc.risk.worst_case_cvar` equals (``docs/formulation.md``),
kept as its reference. With the cvxpy backends because it is written in cvxpy, which
:mod:`drmpc.backends` imports on first use.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np

__all__ = ["conic_worst_case_cvar", "conic_worst_case_cvar_constraint"]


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
