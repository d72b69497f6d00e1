"""Radius of the ambiguity set: eps, gamma, H and the confidence.

eps is Lemma "perfectenv", gamma Theorem "proj" (and a self-normalized alternative), H
Theorem "ambiguityP", the confidence eq. "modgua".

Every function here is a pure function of its arguments (no learner state), so that each
formula can be tested against a hand computation. Units: ``sigma`` is the subGaussian
parameter of the whole additive term of the transition (metres for positions, radians
for the heading; for the paper's unicycle that is the sigma of ``h * w``, i.e. 5e-4);
eps and H are in the units of the state, gamma is dimensionless.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from learning.errors import ConfigurationError
from learning.wasserstein import w1_exact

if TYPE_CHECKING:                        # learning.ambiguity imports this module's users
    from learning.ambiguity import AmbiguitySet

__all__ = [
    "eps_constant",
    "eps_lemma",
    "sigma_min_rule",
    "c_proj",
    "gamma_paper",
    "confidence_proj",
    "confidence_modgua",
    "H_paper",
    "H_default",
    "H_default_bound",
    "selfnormalized_radius",
    "selfnormalized_shape_inverse",
    "gamma_selfnormalized",
    "split_sample_w1",
    "data_driven_radius",
]


def eps_constant(sigma: float, n: int) -> float:
    """Constant c of Step 1(c) of the proof of Lemma "perfectenv" (appendix), literal.

    ``c = 3**3.5 * 2**10 * sigma**3`` for n = 1 and
    ``c = (1 + sqrt 2)(1 + sqrt 3) * 3**(3.5 - 1/n) * 2**7 * sigma**3 * n**1.5`` for n > 3.
    The paper gives no value for n = 2 and n = 3; for every n >= 2 the n > 3 expression is
    evaluated at that n (documented in docs/learning.md). The sigma**3 is the paper's and is
    dimensionally inconsistent with a type-1 Wasserstein bound (which scales like sigma).

    Parameters
    ----------
    sigma : float
        SubGaussian parameter of the additive term, units of the state.
    n : int
        State dimension.

    Returns
    -------
    float
    """
    if n < 1:
        raise ConfigurationError(f"n must be >= 1, got {n}")
    if n == 1:
        return 3.0**3.5 * 2.0**10 * sigma**3
    return ((1.0 + math.sqrt(2.0)) * (1.0 + math.sqrt(3.0)) * 3.0 ** (3.5 - 1.0 / n)
            * 2.0**7 * sigma**3 * n**1.5)


def eps_lemma(T: int, beta: float, sigma: float, n: int) -> float:
    """Radius eps(T, beta) of Lemma "perfectenv" with the appendix constant.

    ``eps = sqrt(2 n sigma**2 / T * ln(1 / beta)) + c * rate(T)`` with ``rate(T) =
    T**(-1 / max(n, 2))`` for n != 2 and ``(T / ln T)**(-1/2)`` for n = 2 (footnote of
    Step 1(c)); c from :func:`eps_constant`.

    Parameters
    ----------
    T : int
        Number of samples in the window (``min(t, T0)``); ``T = 0`` gives ``inf``.
    beta : float
        Confidence parameter in (0, 1).
    sigma : float
        SubGaussian parameter of the additive term, units of the state.
    n : int
        State dimension.

    Returns
    -------
    float
        Radius in the units of the state (``inf`` when T = 0, or T = 1 with n = 2).
    """
    if not 0.0 < beta < 1.0:
        raise ConfigurationError(f"beta must lie in (0, 1), got {beta}")
    if T <= 0:
        return math.inf
    first = math.sqrt(2.0 * n * sigma**2 / T * math.log(1.0 / beta))
    if n == 2:
        if T < 2:
            return math.inf
        rate = (T / math.log(T)) ** -0.5
    else:
        rate = T ** (-1.0 / max(n, 2))
    return first + eps_constant(sigma, n) * rate


def sigma_min_rule(A: np.ndarray, sigma: float) -> tuple[float, np.ndarray]:
    """Smallest singular value of A that exceeds sigma (Remark "select_eps").

    Parameters
    ----------
    A : numpy.ndarray, shape (p, p)
        Data matrix of Theorem "proj".
    sigma : float
        Threshold: singular values at or below it are taken as noise-perturbed zeros.

    Returns
    -------
    sigma_min : float
        ``min {s_i : s_i > sigma}``, or ``nan`` if no singular value exceeds sigma.
    s : numpy.ndarray, shape (p,)
        All singular values, descending.
    """
    s = np.linalg.svd(np.asarray(A, dtype=float), compute_uv=False)
    kept = s[s > sigma]
    return (float(kept.min()) if kept.size else math.nan), s


def c_proj(sigma: float, eta: float, n: int, p: int, sigma_min: float) -> float:
    """Constant ``c = sigma * e * eta * sqrt(n p) / sigma_min(A)`` of Theorem "proj".

    Returns ``inf`` when ``sigma_min`` is not a positive finite number.
    """
    if not (sigma_min > 0.0 and math.isfinite(sigma_min)):
        return math.inf
    return sigma * math.e * eta * math.sqrt(n * p) / sigma_min


def gamma_paper(c: float, n: int, theta: float) -> float:
    """Gamma of the Simulations section: ``gamma = n c + theta``.

    Parameters
    ----------
    c : float
        Constant of :func:`c_proj`.
    n : int
        State dimension.
    theta : float
        Slack above the threshold n c (the paper uses 0.01).
    """
    return n * c + theta


def confidence_proj(c: float, gamma: float, n: int, T: int) -> float:
    """Lower bound on P(||alpha - alpha*||_inf <= gamma) of Theorem "proj".

    ``1 - exp(-(n c - gamma)**2 T**2 / (2 [(2T - 1) c gamma + n c**2]))`` for
    ``gamma >= n c``; 0 otherwise (the theorem gives nothing below n c) and 0 for T = 0.
    ``c = 0`` (noise-free) gives 1.
    """
    if T <= 0 or not math.isfinite(c) or gamma < n * c:
        return 0.0
    denom = 2.0 * ((2.0 * T - 1.0) * c * gamma + n * c * c)
    if denom <= 0.0:
        return 1.0
    return 1.0 - math.exp(-((n * c - gamma) ** 2) * T * T / denom)


def confidence_modgua(beta: float, c: float, gamma: float, n: int, T: int) -> float:
    """Right-hand side of eq. "modgua": ``(1 - beta) * confidence_proj(c, gamma, n, T)``."""
    return (1.0 - beta) * confidence_proj(c, gamma, n, T)


def H_paper(F_window: np.ndarray, F_t: np.ndarray) -> float:
    """H(t, T, d) of Theorem "ambiguityP".

    ``H = (1/T) sum_i sum_k || f^(i)_k - f^(i)(t, x_t, d) ||`` (Euclidean norm).

    Parameters
    ----------
    F_window : numpy.ndarray, shape (T, p, n)
        ``F_window[k, i] = f^(i)(k, x_k, d_k)`` over the window.
    F_t : numpy.ndarray, shape (p, n)
        ``F_t[i] = f^(i)(t, x_t, d)`` at the current state and candidate input.

    Returns
    -------
    float
        Units of the state; ``0.0`` for an empty window.
    """
    if F_window.shape[0] == 0:
        return 0.0
    diff = F_window - F_t[None]
    return float(np.sqrt(np.einsum("kin,kin->ki", diff, diff)).sum() / F_window.shape[0])


def H_default(F_window: np.ndarray, F_t: np.ndarray) -> float:
    """H of the default (sum-to-one) estimator, on predictor differences.

    ``H = (1/T) sum_{i >= 2} sum_k || (f^(i)_k - f^(1)_k) - (f^(i)_t - f^(1)_t) ||``.
    Valid in place of :func:`H_paper` when alpha and alpha* both sum to one
    (docs/learning.md, "Radius of the default mode").

    Parameters
    ----------
    F_window : numpy.ndarray, shape (T, p, n)
    F_t : numpy.ndarray, shape (p, n)

    Returns
    -------
    float
        Units of the state; ``0.0`` for an empty window or p = 1.
    """
    if F_window.shape[0] == 0 or F_window.shape[1] < 2:
        return 0.0
    G = F_window[:, 1:, :] - F_window[:, :1, :]
    G_t = F_t[1:, :] - F_t[:1, :]
    diff = G - G_t[None]
    return float(np.sqrt(np.einsum("kin,kin->ki", diff, diff)).sum() / F_window.shape[0])


def H_default_bound(M_diag: ArrayLike, G_sum: ArrayLike, T: int, G_t: ArrayLike) -> float:
    """Upper bound of :func:`H_default` from window sums (Cauchy-Schwarz), O(q n).

    For each predictor difference ``a_k = f^(i)_k - f^(1)_k`` (i >= 2) and its value
    ``b = f^(i)_t - f^(1)_t`` at the current state and candidate input, the mean of the
    norms is at most the root mean square (Cauchy-Schwarz, or Jensen for the concave
    square root):

        (1/T) sum_k ||a_k - b|| <= sqrt( (1/T) sum_k ||a_k||^2 - 2 b . (1/T) sum_k a_k
                                         + ||b||^2 ),

    and ``sum_k ||a_k||^2`` is the diagonal entry ``M_ii`` of the default estimator's Gram
    matrix, ``sum_k a_k`` a rolling sum. Summing over i bounds H_default. The expression
    under the root is evaluated with a relative guard of ``16 n`` units in the last place of
    its terms, so that rounding cannot make the computed value fall below the exact root
    mean square. Equality holds (up to the guard) when every ``||a_k - b||`` is the same.
    docs/learning.md ("H from rolling sums") gives the proof and what it costs in radius.

    Parameters
    ----------
    M_diag : array_like, shape (q,)
        ``sum_k ||f^(i)_k - f^(1)_k||^2`` for i = 2..p (squared state units).
    G_sum : array_like, shape (q, n)
        ``sum_k (f^(i)_k - f^(1)_k)`` for i = 2..p (state units); plain lists of floats
        (flattened, row-major) are used as they are.
    T : int
        Number of window samples.
    G_t : array_like, shape (q, n)
        ``f^(i)(t, x_t, d) - f^(1)(t, x_t, d)`` for i = 2..p (state units).

    Returns
    -------
    float
        State units; ``0.0`` for T = 0 or q = 0; ``inf`` if a term overflows.
    """
    M_diag, G_sum, G_t = (
        v if type(v) is list and (not v or type(v[0]) is float)      # flat lists: as they are
        else np.asarray(v, dtype=float).reshape(-1).tolist() for v in (M_diag, G_sum, G_t))
    q = len(M_diag)
    if T <= 0 or q == 0:
        return 0.0
    n = len(G_t) // q
    if len(G_t) != q * n or len(G_sum) != q * n:
        raise ConfigurationError(f"G_sum and G_t must have shape ({q}, n), got {len(G_sum)} and "
                                 f"{len(G_t)} values")
    rel = 16.0 * n * 2.220446049250313e-16
    total = 0.0
    try:
        for i in range(q):
            cross = 0.0
            cross_abs = 0.0
            c = 0.0
            for j in range(i * n, (i + 1) * n):
                g = G_t[j]
                prod = G_sum[j] * g
                cross += prod
                cross_abs += abs(prod)
                c += g * g
            a = M_diag[i] / T
            ms = a - 2.0 * cross / T + c
            guard = rel * (abs(a) + 2.0 * cross_abs / T + c)
            total += math.sqrt((ms if ms > 0.0 else 0.0) + guard)
    except OverflowError:
        return math.inf
    return total if math.isfinite(total) else math.inf


def selfnormalized_radius(M: np.ndarray, sigma: float, lam: float, delta: float,
                          eigenvalues: np.ndarray | None = None) -> float:
    """Bound on ``||S||_{V^{-1}}`` (Abbasi-Yadkori, Pal, Szepesvari 2011, Theorem 1).

    With probability at least 1 - delta,
    ``||S||^2_{V^{-1}} <= 2 sigma^2 log(det(I + M / lam)^{1/2} / delta)``, ``V = M + lam I``,
    for ``S = sum g_s w_s`` with predictable regressors g_s and conditionally
    sigma-subGaussian scalars w_s, ``M = sum g_s g_s^T``.

    Parameters
    ----------
    M : numpy.ndarray, shape (q, q)
        Gram matrix of the regressors.
    sigma : float
        SubGaussian parameter of the scalar noises.
    lam : float
        Regularization, fixed before seeing the data, units of M.
    delta : float
        Failure probability in (0, 1).
    eigenvalues : numpy.ndarray, shape (q,), optional
        The eigenvalues of M, when the caller has them already.

    Returns
    -------
    float
        The bound on ``||S||_{V^{-1}}``.
    """
    ev = (np.linalg.eigvalsh(np.asarray(M, dtype=float)) if eigenvalues is None
          else np.asarray(eigenvalues, dtype=float))
    logdet = float(np.sum(np.log1p(np.clip(ev, 0.0, None) / lam)))
    return sigma * math.sqrt(2.0 * (0.5 * logdet + math.log(1.0 / delta)))


def selfnormalized_shape_inverse(M: np.ndarray, lam: float) -> np.ndarray | None:
    """``M^{-1} + lam M^{-2} = (M V^{-1} M)^{-1}``, the inverse shape of the error ellipsoid.

    The least-squares error ``e = M^{-1} S`` satisfies ``e^T (M V^{-1} M) e = ||S||^2_{V^{-1}}``,
    so with :func:`selfnormalized_radius` ``r``, ``e`` lies in the ellipsoid
    ``{e : e^T (M V^{-1} M) e <= r^2}`` and ``max_e u^T e = r sqrt(u^T (M^{-1} + lam M^{-2}) u)``.

    Parameters
    ----------
    M : numpy.ndarray, shape (q, q)
        Gram matrix (symmetric positive semi-definite).
    lam : float
        Regularization, units of M.

    Returns
    -------
    numpy.ndarray, shape (q, q), or None
        None when M is singular (an eigenvalue ``<= 1e-12`` times the largest).
    """
    M = np.asarray(M, dtype=float)
    if M.shape[0] == 0:
        return np.zeros((0, 0))
    ev, Q = np.linalg.eigh(M)
    if ev.min() <= 1e-12 * max(ev.max(), 0.0) or ev.max() <= 0.0:
        return None
    return (Q * (1.0 / ev + lam / ev**2)) @ Q.T


def _gamma_selfnormalized_2x2(a: float, b: float, c: float, sigma: float, lam: float,
                              delta: float) -> float:
    """:func:`gamma_selfnormalized` for ``M = [[a, b], [b, c]]`` in closed form, plain floats.

    Deliberate hot-path copy of the general (``eigh``) path, for the unicycle's p = 3
    predictors: ``M^{-1} = [[c, -b], [-b, a]] / det``, ``M^{-2} = M^{-1} M^{-1}``,
    ``det(I + M / lam) = (det + lam (a + c) + lam^2) / lam^2``; same singularity rule
    (smallest eigenvalue ``<= 1e-12`` times the largest). Tested against the general path.
    """
    lmax = 0.5 * (a + c) + math.sqrt(0.25 * (a - c) * (a - c) + b * b)
    det = a * c - b * b
    if not lmax > 0.0 or det / lmax <= 1e-12 * lmax:
        return math.inf
    i11, i12, i22 = c / det, -b / det, a / det                  # M^{-1}
    s11 = i11 * i11 + i12 * i12                                 # M^{-2}
    s12 = i11 * i12 + i12 * i22
    s22 = i12 * i12 + i22 * i22
    w11, w12, w22 = i11 + lam * s11, i12 + lam * s12, i22 + lam * s22
    scale = math.sqrt(max(w11, w22, w11 + 2.0 * w12 + w22))
    logdet = math.log(det / (lam * lam) + (a + c) / lam + 1.0)
    return scale * sigma * math.sqrt(2.0 * (0.5 * logdet + math.log(1.0 / delta)))


def ellipsoid_2x2(a: float, b: float, c: float, sigma: float, lam: float, delta: float
                  ) -> tuple[np.ndarray, np.ndarray, float] | None:
    """Shape ``W = M (M + lam I)^{-1} M``, its inverse and the radius, for ``M`` 2 x 2.

    The closed form of :func:`selfnormalized_shape_inverse` and :func:`selfnormalized_radius`
    for ``M = [[a, b], [b, c]]`` (the unicycle's p = 3 predictors): ``W^{-1} = M^{-1} + lam
    M^{-2}`` and ``det(I + M / lam) = (det + lam (a + c) + lam^2) / lam^2``, in plain floats;
    the same singularity rule as :func:`_gamma_selfnormalized_2x2`. Tested against the
    general path.

    Returns
    -------
    tuple or None
        ``(W, W^{-1}, r)`` (2 x 2 arrays and the radius), None when M is singular.
    """
    lmax = 0.5 * (a + c) + math.sqrt(0.25 * (a - c) * (a - c) + b * b)
    det = a * c - b * b
    if not lmax > 0.0 or det / lmax <= 1e-12 * lmax:
        return None
    i11, i12, i22 = c / det, -b / det, a / det                  # M^{-1}
    w11 = i11 + lam * (i11 * i11 + i12 * i12)                   # M^{-1} + lam M^{-2}
    w12 = i12 + lam * (i11 * i12 + i12 * i22)
    w22 = i22 + lam * (i12 * i12 + i22 * i22)
    wdet = w11 * w22 - w12 * w12
    inv = np.array([[w11, w12], [w12, w22]])
    shape = np.array([[w22, -w12], [-w12, w11]]) / wdet
    logdet = math.log(det / (lam * lam) + (a + c) / lam + 1.0)
    return shape, inv, sigma * math.sqrt(2.0 * (0.5 * logdet + math.log(1.0 / delta)))


def gamma_selfnormalized(M: np.ndarray, sigma: float, lam: float, delta: float,
                         eig: tuple[np.ndarray, np.ndarray] | None = None) -> float:
    """Bound on ``||alpha - alpha*||_inf`` for the sum-to-one least-squares estimator.

    The estimator error of the tail weights is ``e = M^{-1} S``; for any direction u,
    ``|u^T e| <= ||V^{1/2} M^{-1} u|| ||S||_{V^{-1}}`` with
    ``||V^{1/2} M^{-1} u||^2 = u^T (M^{-1} + lam M^{-2}) u``. The directions are the unit
    vectors (tail weights alpha_2..alpha_p) and the all-ones vector (alpha_1 = 1 - sum of
    the tail). Holds with probability >= 1 - delta (simultaneously for all directions).
    It is the largest support value of the ellipsoid of
    :class:`learning.parameter_confidence.ParameterConfidence` in the directions
    ``+-e_i``.

    Parameters
    ----------
    M : numpy.ndarray, shape (p - 1, p - 1)
        Gram matrix of the predictor differences over the window.
    sigma : float
        SubGaussian parameter of the additive term (units of the state).
    lam : float
        Regularization fixed a priori (units of M).
    delta : float
        Failure probability.
    eig : tuple of numpy.ndarray, optional
        ``numpy.linalg.eigh(M)``, when the caller has it already.

    Returns
    -------
    float
        ``inf`` when M is singular (some direction of alpha not identified).
    """
    M = np.asarray(M, dtype=float)
    q = M.shape[0]
    if q == 0:
        return 0.0
    if q == 2 and eig is None:
        return _gamma_selfnormalized_2x2(float(M[0, 0]), float(M[0, 1]), float(M[1, 1]),
                                         sigma, lam, delta)
    ev, Q = np.linalg.eigh(M) if eig is None else eig
    if ev.min() <= 1e-12 * max(ev.max(), 0.0) or ev.max() <= 0.0:
        return math.inf
    w = 1.0 / ev + lam / ev**2
    U = np.vstack([np.eye(q), np.ones((1, q))])      # directions e_j and 1
    proj = U @ Q                                      # (q + 1, q)
    scale = np.sqrt((proj**2) @ w)
    return float(scale.max() * selfnormalized_radius(M, sigma, lam, delta, eigenvalues=ev))


def split_sample_w1(residuals: np.ndarray, max_atoms: int = 400) -> float:
    """Exact W1 between the even- and odd-indexed halves of a sample (Euclidean norm).

    A data-driven estimate of the typical W1 error of an empirical measure (Remark
    "select_eps"): for the T^(-1/n) regime it over-estimates ``E d_W(P_T, P)`` by roughly
    ``2^(1/n) * sqrt(2)``. At most ``max_atoms`` samples (evenly spaced) are used, so the
    cost is bounded (an assignment of size max_atoms / 2).

    Parameters
    ----------
    residuals : numpy.ndarray, shape (T, n)
    max_atoms : int

    Returns
    -------
    float
        ``nan`` when T < 2.
    """
    R = np.asarray(residuals, dtype=float)
    T = R.shape[0]
    if T < 2:
        return math.nan
    if T > max_atoms:
        R = R[np.linspace(0, T - 1, max_atoms).astype(int)]
    half = R.shape[0] // 2
    return w1_exact(R[0: 2 * half: 2], R[1: 2 * half: 2])


def data_driven_radius(amb: AmbiguitySet, beta: float, sigma: float) -> float:
    """Data-driven radius (Remark "select_eps"); carries NO theorem guarantee.

    ``split_sample_w1(residuals) + sqrt(2 n sigma^2 / T ln(1 / beta)) + gamma H``: the
    lemma's concentration term and the model-error term are kept, the expectation term
    ``c T^(-1/max(n,2))`` is replaced by the split-sample estimate. Its coverage is measured
    by ``benchmarks/coverage_learning.py``.

    Parameters
    ----------
    amb : learning.AmbiguitySet
        The set whose residuals are used.
    beta : float
        Confidence parameter.
    sigma : float
        SubGaussian parameter of the additive term.

    Returns
    -------
    float
        State units; ``inf`` for T < 4.
    """
    T = int(amb.T)
    if T < 4:
        return math.inf
    res = amb.residuals
    n = res.shape[1]
    conc = math.sqrt(2.0 * n * sigma**2 / T * math.log(1.0 / beta))
    return split_sample_w1(res) + conc + amb.model_term
