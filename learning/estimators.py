"""Estimators of alpha: the paper's projection and the default sum-to-one least squares.

An estimator defines (i) the per-sample terms whose window sums are its sufficient
statistics (computed in plain floats on the update's hot path), (ii) how alpha, gamma and
the confidence follow from those sums, and (iii) its H term. The naive functions
``*_normal_equations`` recompute the statistics from a whole window with numpy and are the
reference the rolling sums are tested against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from learning.radius import (
    H_default_bound,
    H_paper,
    c_proj,
    confidence_modgua,
    gamma_paper,
    gamma_selfnormalized,
    selfnormalized_radius,
)

__all__ = [
    "Estimate",
    "Solution",
    "PaperEstimator",
    "DefaultEstimator",
    "paper_regularization",
    "paper_normal_equations",
    "default_normal_equations",
]


@dataclass(frozen=True)
class Estimate:
    """Weights and their error bound at one time.

    Attributes
    ----------
    alpha : numpy.ndarray, shape (p,)
        Estimated weights.
    gamma : float
        Bound on ``||alpha - alpha*||_inf`` (``inf`` when not identified).
    c : float
        Constant c of Theorem "proj" (paper mode); ``nan`` in default mode.
    sigma_min : float
        sigma_min(A) by the rule of Remark "select_eps" (paper mode); smallest eigenvalue
        of M (default mode); ``nan`` when undefined.
    eta : float
        ``max_{i,k} ||P_k f^(i)_k||`` over the window (paper mode); ``nan`` in default mode.
    identifiable : bool
        Whether the window determines alpha (no direction left to the prior).
    """

    alpha: np.ndarray
    gamma: float
    c: float
    sigma_min: float
    eta: float
    identifiable: bool


@dataclass(frozen=True)
class Solution:
    """Weights alone, as :attr:`learning.PLearner.alpha` needs them (no bound computed).

    Attributes
    ----------
    alpha : numpy.ndarray, shape (p,)
        Estimated weights.
    identifiable : bool
        Whether the window determines alpha.
    aux : object
        What the estimator keeps to compute gamma later without repeating the solve.
    """

    alpha: np.ndarray
    identifiable: bool
    aux: object = None


def _upper_pairs(q: int) -> list[tuple[int, int]]:
    return [(i, j) for i in range(q) for j in range(i, q)]


def _sym_from_upper(values: list[float], q: int) -> np.ndarray:
    out = np.empty((q, q))
    for (i, j), v in zip(_upper_pairs(q), values, strict=True):
        out[i, j] = v
        out[j, i] = v
    return out


def paper_regularization(F: np.ndarray, angle_components: tuple[int, ...] = ()) -> np.ndarray:
    """Diagonal of P_k (Remark "select_eps" and the Simulations section).

    ``P_k(j) = 1 / (sqrt(p) max_i |f^(i)_k(j)|)``, except ``P_k(j) = 1`` for the components
    in ``angle_components`` (the paper's choice for the heading) and ``P_k(j) = 0`` when
    every ``f^(i)_k(j)`` is zero (the component carries no information and the literal
    formula divides by zero).

    Parameters
    ----------
    F : numpy.ndarray, shape (T, p, n) or (p, n)
    angle_components : tuple of int

    Returns
    -------
    numpy.ndarray, shape (T, n) or (n,)
    """
    F = np.asarray(F, dtype=float)
    p = F.shape[-2]
    mx = np.abs(F).max(axis=-2)
    with np.errstate(divide="ignore"):
        P = np.where(mx > 0.0, 1.0 / (math.sqrt(p) * np.where(mx > 0.0, mx, 1.0)), 0.0)
    for j in angle_components:
        P[..., j] = 1.0
    return P


def paper_normal_equations(F_window: np.ndarray, Xn: np.ndarray,
                           angle_components: tuple[int, ...] = ()) -> tuple[np.ndarray,
                                                                            np.ndarray]:
    """Naive A and b of Theorem "proj" from a whole window.

    Parameters
    ----------
    F_window : numpy.ndarray, shape (T, p, n)
        ``f^(i)_k`` over the window.
    Xn : numpy.ndarray, shape (T, n)
        Measured next states ``x_hat_{k+1}``.
    angle_components : tuple of int
        Components with ``P_k(j) = 1``.

    Returns
    -------
    A : numpy.ndarray, shape (p, p)
        ``A(i, j) = (1/T) sum_k <f^(j)_k, P_k f^(i)_k>``.
    b : numpy.ndarray, shape (p,)
        ``b(i) = (1/T) sum_k <x_hat_{k+1}, P_k f^(i)_k>``.
    """
    T = F_window.shape[0]
    P = paper_regularization(F_window, angle_components)          # (T, n)
    PF = F_window * P[:, None, :]                                   # (T, p, n)
    A = np.einsum("kjn,kin->ij", F_window, PF) / T
    b = np.einsum("kn,kin->i", Xn, PF) / T
    return A, b


def default_normal_equations(F_window: np.ndarray, Xn: np.ndarray) -> tuple[np.ndarray,
                                                                              np.ndarray]:
    """Naive M and v of the default estimator from a whole window.

    With ``G_k = [f^(i)_k - f^(1)_k]_{i >= 2}`` (n x (p - 1)) and
    ``z_k = x_hat_{k+1} - f^(1)_k``: ``M = sum_k G_k^T G_k`` and ``v = sum_k G_k^T z_k``.

    Parameters
    ----------
    F_window : numpy.ndarray, shape (T, p, n)
    Xn : numpy.ndarray, shape (T, n)

    Returns
    -------
    M : numpy.ndarray, shape (p - 1, p - 1)
    v : numpy.ndarray, shape (p - 1,)
    """
    G = F_window[:, 1:, :] - F_window[:, :1, :]          # (T, p-1, n)
    z = Xn - F_window[:, 0, :]
    return np.einsum("kan,kbn->ab", G, G), np.einsum("kan,kn->a", G, z)


class PaperEstimator:
    """The literal recipe: ``alpha = pinv(A) b`` with the diagonal P_k (Theorem "proj").

    The pseudo-inverse drops the singular values at or below sigma, the same threshold
    the Remark uses for sigma_min(A); gamma is the Simulations section's
    ``n c + theta`` and the confidence eq. "modgua". A is symmetric positive semi-definite
    (``<f^(j), P f^(i)>`` with P diagonal and non-negative), so its singular values are the
    absolute values of its eigenvalues and its pseudo-inverse is taken from ``eigh``.

    Parameters
    ----------
    n, p : int
        State dimension and number of predictors.
    sigma : float
        SubGaussian parameter of the additive term.
    theta : float
        Slack of gamma.
    beta : float
        Confidence parameter of eps.
    angle_components : tuple of int
        Components with ``P_k(j) = 1``.
    alpha0 : numpy.ndarray, shape (p,)
        Weights returned while A has no singular value above sigma.
    """

    mode = "paper"

    def __init__(self, n: int, p: int, sigma: float, theta: float, beta: float,
                 angle_components: tuple[int, ...], alpha0: np.ndarray) -> None:
        self.n, self.p = n, p
        self.sigma, self.theta, self.beta = sigma, theta, beta
        self.angle = tuple(angle_components)
        self.alpha0 = alpha0
        self._pairs = _upper_pairs(p)
        self.n_sums = len(self._pairs) + p
        self.n_stat = self.n_sums
        self.extra_width = 1          # eta_k
        self._sqrtp = math.sqrt(p)

    def terms(self, F: list[float], xn: list[float]) -> tuple[tuple[float, ...], float]:
        """Per-sample terms (A upper triangle, then b) and ``eta_k``, in plain floats."""
        n, p = self.n, self.p
        P = []
        for j in range(n):
            if j in self.angle:
                P.append(1.0)
                continue
            mx = 0.0
            for i in range(p):
                a = abs(F[i * n + j])
                if a > mx:
                    mx = a
            P.append(1.0 / (self._sqrtp * mx) if mx > 0.0 else 0.0)
        PF = [F[i * n + j] * P[j] for i in range(p) for j in range(n)]
        out = []
        for i, k in self._pairs:
            s = 0.0
            for j in range(n):
                s += F[k * n + j] * PF[i * n + j]
            out.append(s)
        eta = 0.0
        for i in range(p):
            s = 0.0
            q = 0.0
            for j in range(n):
                v = PF[i * n + j]
                s += xn[j] * v
                q += v * v
            out.append(s)
            if q > eta:
                eta = q
        return tuple(out), math.sqrt(eta)

    def matrices(self, sums: list[float], T: int) -> tuple[np.ndarray, np.ndarray]:
        """Return A (p, p) and b (p,) from the rolling sums."""
        q = len(self._pairs)
        A = _sym_from_upper(sums[:q], self.p) / T
        b = np.array(sums[q:]) / T
        return A, b

    def solve_alpha(self, sums: list[float], T: int) -> Solution:
        """``alpha = pinv_sigma(A) b`` (singular values <= sigma dropped)."""
        if T == 0:
            return Solution(self.alpha0.copy(), False, None)
        A, b = self.matrices(sums, T)
        ev, Q = np.linalg.eigh(A)
        s = np.abs(ev)
        keep = s > self.sigma
        if not keep.any():
            return Solution(self.alpha0.copy(), False, None)
        Qk = Q[:, keep]
        alpha = Qk @ ((Qk.T @ b) / ev[keep])
        return Solution(alpha, bool(keep.all()), float(s[keep].min()))

    def estimate(self, sol: Solution, T: int, extra: np.ndarray) -> Estimate:
        """Compute gamma and c of the solution; ``extra`` is the (T,) column of eta_k."""
        if T == 0:
            return Estimate(sol.alpha, math.inf, math.inf, math.nan, math.nan, False)
        eta = float(extra.max())
        if sol.aux is None:
            return Estimate(sol.alpha, math.inf, math.inf, math.nan, eta, False)
        # the paper estimator's aux is sigma_min, a float (Solution.aux is typed object)
        sigma_min = float(sol.aux)  # type: ignore[arg-type]
        c = c_proj(self.sigma, eta, self.n, self.p, sigma_min)
        return Estimate(sol.alpha, gamma_paper(c, self.n, self.theta), c, sigma_min, eta,
                        sol.identifiable)

    def H(self, sums: list[float], T: int, ring_F: np.ndarray, F_t: np.ndarray) -> float:
        """H of Theorem "ambiguityP", exactly (O(T p n) over the window, literal)."""
        return H_paper(ring_F, F_t)

    def claimed_confidence(self, est: Estimate, T: int) -> float:
        """Eq. "modgua"."""
        return confidence_modgua(self.beta, est.c, est.gamma, self.n, T)

    def gamma_confidence(self, T: int) -> float:
        """0: Theorem "proj"'s proof does not hold for the rank-deficient A (docs)."""
        return 0.0


class DefaultEstimator:
    """Sum-to-one least squares on increments (the default mode).

    With ``sum_i alpha_i = 1``, ``f_alpha = f^(1) + sum_{i>=2} alpha_i (f^(i) - f^(1))``;
    the tail weights solve ``M alpha_tail = v`` (see :func:`default_normal_equations`) and
    ``alpha_1 = 1 - sum(alpha_tail)``. Gamma is the self-normalized bound of
    :func:`learning.radius.gamma_selfnormalized`; the claimed confidence is
    ``1 - beta - delta`` (union bound of the eps event and the gamma event).

    The per-sample terms are the upper triangle of ``G_k^T G_k`` and ``G_k^T z_k`` (the
    ``n_stat`` statistics of the estimate and of the change test), followed by the rows of
    ``G_k^T`` (``q n`` floats: ``f^(i)_k - f^(1)_k`` for i >= 2) whose window sums give the
    bound on H (:func:`learning.radius.H_default_bound`).

    Parameters
    ----------
    n, p : int
        State dimension and number of predictors (p >= 1).
    sigma : float
        SubGaussian parameter of the additive term.
    beta : float
        Confidence parameter of eps.
    delta : float
        Failure probability of the gamma bound.
    lam : float
        Regularization of the self-normalized bound, fixed a priori (units of M).
    alpha0 : numpy.ndarray, shape (p,)
        Prior weights (must sum to one): used along directions the window does not excite.
    """

    mode = "default"

    def __init__(self, n: int, p: int, sigma: float, beta: float, delta: float, lam: float,
                 alpha0: np.ndarray) -> None:
        self.n, self.p = n, p
        self.q = p - 1
        self.sigma, self.beta, self.delta, self.lam = sigma, beta, delta, lam
        self.alpha0 = alpha0
        self._pairs = _upper_pairs(self.q)
        self._k = len(self._pairs)
        self.n_stat = self._k + self.q
        self.n_sums = self.n_stat + self.q * n
        self.extra_width = 0
        self._diag = [idx for idx, (a, b) in enumerate(self._pairs) if a == b]
        #: The batch form of :meth:`terms` (``PLearner.update_many``), where there is one.
        self.terms_many = None
        if self.q == 2 and n == 3:          # the unicycle's shape: the unrolled hot-path copy
            # the instance's terms is the unrolled copy of the method (same signature)
            self.terms = self._terms_q2_n3  # type: ignore[method-assign]
            self.terms_many = self._terms_many_q2_n3

    @staticmethod
    def _terms_q2_n3(F: list[float], xn: list[float]) -> tuple[tuple[float, ...], None]:
        """Compute :meth:`terms` unrolled for p = 3, n = 3 (the unicycle).

        Deliberate hot-path copy of the general loop: the same operations in the same order,
        so bit-identical (tested); 0.4 us instead of 3 us.
        """
        f0, f1, f2, a0, a1, a2, b0, b1, b2 = F
        a0 -= f0
        a1 -= f1
        a2 -= f2
        b0 -= f0
        b1 -= f1
        b2 -= f2
        z0 = xn[0] - f0
        z1 = xn[1] - f1
        z2 = xn[2] - f2
        return ((a0 * a0 + a1 * a1 + a2 * a2, a0 * b0 + a1 * b1 + a2 * b2,
                 b0 * b0 + b1 * b1 + b2 * b2, a0 * z0 + a1 * z1 + a2 * z2,
                 b0 * z0 + b1 * z1 + b2 * z2, a0, a1, a2, b0, b1, b2), None)

    @staticmethod
    def _terms_many_q2_n3(F: np.ndarray, Xn: np.ndarray) -> np.ndarray:
        """:meth:`_terms_q2_n3` of K samples at once, shape ``(K, 11)``.

        The same operations elementwise in the same order, so row k equals
        ``_terms_q2_n3(F[k], Xn[k])[0]`` bit for bit (tested).
        """
        f0, f1, f2, a0, a1, a2, b0, b1, b2 = F.T
        a0 = a0 - f0
        a1 = a1 - f1
        a2 = a2 - f2
        b0 = b0 - f0
        b1 = b1 - f1
        b2 = b2 - f2
        z0 = Xn[:, 0] - f0
        z1 = Xn[:, 1] - f1
        z2 = Xn[:, 2] - f2
        return np.column_stack((a0 * a0 + a1 * a1 + a2 * a2, a0 * b0 + a1 * b1 + a2 * b2,
                                b0 * b0 + b1 * b1 + b2 * b2, a0 * z0 + a1 * z1 + a2 * z2,
                                b0 * z0 + b1 * z1 + b2 * z2, a0, a1, a2, b0, b1, b2))

    def terms(self, F: list[float], xn: list[float]) -> tuple[tuple[float, ...], None]:
        """Per-sample terms (upper triangle of G^T G, G^T z, then G), in plain floats."""
        n = self.n
        f1 = F[:n]
        G = [[F[(a + 1) * n + j] - f1[j] for j in range(n)] for a in range(self.q)]
        z = [xn[j] - f1[j] for j in range(n)]
        out = []
        for a, b in self._pairs:
            Ga, Gb = G[a], G[b]
            s = 0.0
            for j in range(n):
                s += Ga[j] * Gb[j]
            out.append(s)
        for a in range(self.q):
            Ga = G[a]
            s = 0.0
            for j in range(n):
                s += Ga[j] * z[j]
            out.append(s)
        for Ga in G:
            out.extend(Ga)
        return tuple(out), None

    def matrices(self, sums: list[float], T: int) -> tuple[np.ndarray, np.ndarray]:
        """Return M (p-1, p-1) and v (p-1,) from the rolling sums (plain sums, no 1/T)."""
        k = self._k
        return _sym_from_upper(sums[:k], self.q), np.array(sums[k: self.n_stat])

    def solve_alpha(self, sums: list[float], T: int) -> Solution:
        """Tail weights from ``M alpha_tail = v``; prior kept along unidentified directions.

        q = 1 and q = 2 are solved in closed form in plain floats (the hot path of
        :attr:`learning.PLearner.alpha`), with the same identifiability rule as the general
        path: the smallest eigenvalue of M must exceed ``1e-12`` times the largest.
        """
        q = self.q
        if q == 0:
            return Solution(np.ones(1), True, None)
        if T == 0:
            return Solution(self.alpha0.copy(), False, None)
        if q == 1:
            a, v1 = sums[0], sums[1]
            if a > 0.0:
                t1 = v1 / a
                return Solution(np.array([1.0 - t1, t1]), True, None)
        elif q == 2:
            a, b, c, v1, v2 = sums[0], sums[1], sums[2], sums[3], sums[4]
            lmax = 0.5 * (a + c) + math.sqrt(0.25 * (a - c) * (a - c) + b * b)
            if lmax > 0.0:
                det = a * c - b * b
                if det / lmax > 1e-12 * lmax:
                    t1 = (c * v1 - b * v2) / det
                    t2 = (a * v2 - b * v1) / det
                    return Solution(np.array([1.0 - t1 - t2, t1, t2]), True, None)
        M, v = self.matrices(sums, T)
        ev, Q = np.linalg.eigh(M)
        tol = 1e-12 * max(float(ev.max()), 0.0)
        keep = ev > tol
        tail0 = self.alpha0[1:]
        if keep.all() and ev.max() > 0.0:
            tail = Q @ ((Q.T @ v) / ev)
            identifiable = True
        else:
            r = v - M @ tail0
            Qk = Q[:, keep]
            tail = tail0 + (Qk @ ((Qk.T @ r) / ev[keep]) if keep.any() else 0.0)
            identifiable = False
        return Solution(np.concatenate([[1.0 - tail.sum()], tail]), identifiable, None)

    def estimate(self, sol: Solution, T: int, extra: np.ndarray, sums: list[float]
                 ) -> Estimate:
        """Compute gamma (the self-normalized bound) for the solution."""
        if self.q == 0:
            return Estimate(sol.alpha, 0.0, math.nan, math.nan, math.nan, True)
        if T == 0:
            return Estimate(sol.alpha, math.inf, math.nan, math.nan, math.nan, False)
        if self.q == 2:          # closed form (hot path of the ambiguity set)
            a, b, c = sums[0], sums[1], sums[2]
            lmax = 0.5 * (a + c) + math.sqrt(0.25 * (a - c) * (a - c) + b * b)
            lmin = (a * c - b * b) / lmax if lmax > 0.0 else 0.0
            gamma = (gamma_selfnormalized(np.array([[a, b], [b, c]]), self.sigma, self.lam,
                                          self.delta) if sol.identifiable else math.inf)
            return Estimate(sol.alpha, gamma, math.nan, lmin, math.nan, sol.identifiable)
        M, _ = self.matrices(sums, T)
        ev, Q = np.linalg.eigh(M)
        gamma = (gamma_selfnormalized(M, self.sigma, self.lam, self.delta, eig=(ev, Q))
                 if sol.identifiable else math.inf)
        return Estimate(sol.alpha, gamma, math.nan, float(ev.min()), math.nan,
                        sol.identifiable)

    def H(self, sums: list[float], T: int, ring_F: np.ndarray, F_t: np.ndarray) -> float:
        """Upper bound of H on predictor differences from the window sums, O(q n)."""
        if self.q == 0 or T == 0:
            return 0.0
        n = self.n
        Ft = F_t.reshape(-1).tolist()
        G_t = [Ft[o + j] - Ft[j] for o in range(n, self.p * n, n) for j in range(n)]
        return H_default_bound([sums[i] for i in self._diag], sums[self.n_stat:], T, G_t)

    def claimed_confidence(self, est: Estimate, T: int) -> float:
        """``1 - beta - delta`` once the window is non-empty, 0 before."""
        if T == 0:
            return 0.0
        return max(0.0, 1.0 - self.beta - self.delta)

    def gamma_confidence(self, T: int) -> float:
        """``1 - delta`` (self-normalized bound) once the window is non-empty, 0 before."""
        return 0.0 if T == 0 else 1.0 - self.delta

    def ellipsoid(self, sums: list[float], T: int, delta: float
                  ) -> tuple[np.ndarray, float]:
        """Shape ``M (M + lam I)^{-1} M`` (q, q) and radius of the tail-weight ellipsoid."""
        M, _ = self.matrices(sums, T)
        ev, Q = np.linalg.eigh(M)
        shape = (Q * (ev * ev / (ev + self.lam))) @ Q.T
        return shape, selfnormalized_radius(M, self.sigma, self.lam, delta, eigenvalues=ev)
