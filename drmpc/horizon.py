"""From a one-step ambiguity set to error atoms and radii over the MPC horizon.

The learner (any source) provides ``T`` one-step residual atoms ``rho_k`` (plant step ``h``,
oldest first, state units) and a one-step radius ``eps_hat``. This module builds, for an
``N``-stage horizon whose MPC period holds the input for ``q = steps_per_period`` plant steps:

1. period-noise atoms ``omega_s = sum_{l<q} rho_{s+l}``, ``s = 0..T-q`` (overlapping q-block
   sums); with ``T < q`` the warm-up rule ``omega_k = q mean(rho) + sqrt(q) (rho_k - mean(rho))``;
2. stage error atoms ``e_j^(s) = sum_{l<j} Phi(j, l+1) omega^(pi_l(s))`` through the
   linearized error dynamics, ``pi_0`` the identity and ``pi_l`` (l >= 1) independent seeded
   bootstrap resamplings;
3. radii ``eps_1 = q eps_hat`` and, for ``j > 1``, ``eps_j = eps_1`` (default), or
   ``eps_1 sqrt(sum_l ||Phi(j,l+1)||^2)`` (CLT-like planning margin), or
   ``eps_1 sum_l ||Phi(j,l+1)||`` (triangle inequality), spectral norms.

See ``docs/formulation.md`` for what is exact and what is conservative.
"""


from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from drmpc.errors import ConfigurationError

__all__ = ["StageAmbiguity", "convolution_atoms", "period_atoms", "stage_ambiguity"]


@dataclass(frozen=True)
class StageAmbiguity:
    """Error atoms and Wasserstein radii of the state at stages 1..N.

    Attributes
    ----------
    atoms : numpy.ndarray
        ``e_j^(s)``, shape ``(N, S, n)`` (state units); row ``j - 1`` is stage ``j``.
    eps : numpy.ndarray
        Radius of each stage (m), shape ``(N,)``; only ``eps[0]`` carries the learner's
        guarantee, see ``docs/formulation.md``.
    period_atoms : numpy.ndarray
        ``omega_s``, shape ``(S, n)``.
    """

    atoms: np.ndarray
    eps: np.ndarray
    period_atoms: np.ndarray

    @property
    def n_atoms(self) -> int:
        """Number ``S`` of atoms per stage."""
        return int(self.atoms.shape[1])


def period_atoms(rho: np.ndarray, steps_per_period: int) -> np.ndarray:
    """Period-noise atoms from one-step residuals.

    Parameters
    ----------
    rho : numpy.ndarray
        One-step residuals in time order, shape ``(T, n)``.
    steps_per_period : int
        Plant steps ``q`` per MPC period.

    Returns
    -------
    numpy.ndarray
        For ``T >= q`` the ``T - q + 1`` overlapping block sums
        ``omega_s = sum_{l<q} rho_{s+l}``; for ``T < q`` the ``T`` atoms
        ``q mean(rho) + sqrt(q) (rho_k - mean(rho))`` (mean scaled like a bias, spread like a
        sum of ``q`` independent terms). Shape ``(S, n)``.
    """
    q = steps_per_period
    rho = np.asarray(rho, dtype=float)
    if rho.shape[0] >= q:
        csum = np.vstack([np.zeros((1, rho.shape[1])), np.cumsum(rho, axis=0)])
        return csum[q:] - csum[:-q]
    mean = rho.mean(axis=0)
    return q * mean + np.sqrt(q) * (rho - mean)


def convolution_atoms(rho: np.ndarray, steps_per_period: int, n_atoms: int | None = None,
                      seed: int = 0) -> np.ndarray:
    """Period-noise atoms sampled from the q-fold convolution of the one-step empirical law.

    Parameters
    ----------
    rho : numpy.ndarray
        One-step residuals, shape ``(T, n)``.
    steps_per_period : int
        Plant steps ``q`` per MPC period.
    n_atoms : int or None
        Number ``S`` of atoms; ``None`` uses ``T``.
    seed : int
        Seed of the resampling (the same indices at every call with the same sizes).

    Returns
    -------
    numpy.ndarray
        ``omega_s = sum_{l<q} rho_{I(s, l)}`` with ``I`` i.i.d. uniform indices, shape
        ``(S, n)``: a sample of the law of a sum of ``q`` independent draws from the empirical
        one-step distribution, the law to which the triangle-inequality radius ``q eps_hat``
        refers (see ``docs/formulation.md``).
    """
    rho = np.asarray(rho, dtype=float)
    T = rho.shape[0]
    S = T if n_atoms is None else int(n_atoms)
    idx = _convolution_indices(T, steps_per_period, S, seed)
    return rho[idx].sum(axis=1)


@lru_cache(maxsize=16)
def _convolution_indices(T: int, steps_per_period: int, S: int, seed: int) -> np.ndarray:
    idx = np.random.default_rng([seed, 7]).integers(0, T, size=(S, steps_per_period))
    idx.setflags(write=False)
    return idx


@lru_cache(maxsize=64)
def _bootstrap_indices(n_atoms: int, horizon: int, seed: int) -> np.ndarray:
    """Resampling indices ``pi_l(s)``, shape ``(N, S)``; row 0 is the identity (cached)."""
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, n_atoms, size=(horizon, n_atoms))
    idx[0] = np.arange(n_atoms)
    idx.setflags(write=False)
    return idx


def stage_ambiguity(
    rho: np.ndarray | None,
    eps_hat: float,
    A: np.ndarray,
    steps_per_period: int,
    *,
    radius_growth: str = "constant",
    period: str = "blocks",
    seed: int = 0,
) -> StageAmbiguity:
    """Propagate period-noise atoms and the radius over the horizon.

    Parameters
    ----------
    rho : numpy.ndarray or None
        One-step residuals, shape ``(T, n)``; ``None`` means a single zero atom.
    eps_hat : float
        One-step radius (m), >= 0.
    A : numpy.ndarray
        State Jacobians of the period map along the nominal plan, shape ``(N, n, n)``;
        ``A[j]`` maps the error at stage ``j`` to stage ``j + 1``.
    steps_per_period : int
        Plant steps ``q`` per MPC period.
    radius_growth : {"sqrt", "linear", "constant"}
        Growth rule of the radius beyond stage 1.
    period : {"blocks", "convolution"}
        Period atoms from overlapping q-block sums of the residuals (:func:`period_atoms`) or
        sampled from the q-fold convolution of their empirical law (:func:`convolution_atoms`).
    seed : int
        Seed of the bootstrap resampling (the same indices at every call with the same ``S``).

    Returns
    -------
    StageAmbiguity
    """
    if eps_hat < 0:
        raise ConfigurationError(f"the one-step radius must be >= 0, got {eps_hat}")
    A = np.asarray(A, dtype=float)
    horizon, n = A.shape[0], A.shape[1]
    if rho is None:
        omega = np.zeros((1, n))
    elif period == "blocks":
        omega = period_atoms(rho, steps_per_period)
    elif period == "convolution":
        omega = convolution_atoms(rho, steps_per_period, seed=seed)
    else:
        raise ConfigurationError(f"period must be 'blocks' or 'convolution', got {period!r}")
    n_atoms = omega.shape[0]
    idx = _bootstrap_indices(n_atoms, horizon, seed)
    # e_1 = omega^(pi_0); e_{j+1} = A_j e_j + omega^(pi_j)  (row-vector form: e A_j^T)
    atoms = np.take(omega, idx, axis=0)  # (N, S, n), a fresh array (take: faster than [idx])
    for j in range(1, horizon):
        atoms[j] += atoms[j - 1] @ A[j].T
    eps = float(steps_per_period * eps_hat) * _radius_gain(A, radius_growth)
    return StageAmbiguity(atoms=atoms, eps=eps, period_atoms=omega)


def _radius_gain(A: np.ndarray, radius_growth: str) -> np.ndarray:
    """Gain ``g_j`` with ``eps_j = eps_1 g_j``: ``g_1 = 1``, then norms of ``Phi(j, l+1)``.

    Parameters
    ----------
    A : numpy.ndarray
        Period Jacobians, shape ``(N, n, n)``.
    radius_growth : {"sqrt", "linear", "constant"}
        ``sqrt(sum_l ||Phi(j,l+1)||_2^2)``, ``sum_l ||Phi(j,l+1)||_2`` or 1.

    Returns
    -------
    numpy.ndarray
        Shape ``(N,)``.
    """
    if radius_growth not in ("sqrt", "linear", "constant"):
        raise ConfigurationError(
            f"radius_growth must be 'sqrt', 'linear' or 'constant', got {radius_growth!r}")
    horizon = A.shape[0]
    if radius_growth == "constant":
        return np.ones(horizon)
    # Row block j holds Phi(j+1, l+1), l = 0..j (stage j+1, 0-based), built by one matmul each.
    starts = np.concatenate([[0], np.cumsum(np.arange(1, horizon + 1))])
    n = A.shape[1]
    phis = np.empty((starts[-1], n, n))
    phis[0] = np.eye(n)
    for j in range(1, horizon):
        lo, hi = starts[j - 1], starts[j]
        np.matmul(A[j], phis[lo:hi], out=phis[starts[j]:starts[j] + j])
        phis[starts[j] + j] = np.eye(n)
    # Squared spectral norms: the largest eigenvalue of Phi^T Phi (batched, ascending order).
    sq_norms = np.linalg.eigvalsh(np.matmul(phis.transpose(0, 2, 1), phis))[:, -1]
    if radius_growth == "sqrt":
        return np.sqrt(np.add.reduceat(sq_norms, starts[:-1]))
    return np.add.reduceat(np.sqrt(sq_norms), starts[:-1])
