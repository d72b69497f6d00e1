"""Exact conditional value-at-risk of discrete distributions.

For a loss ``l`` and level ``beta`` in (0, 1] (the admissible tail probability),

    CVaR_beta(l) = inf_t { t + E[(l - t)_+] / beta }              (Rockafellar and Uryasev 2000)

For ``S`` equally weighted atoms sorted in decreasing order ``l_(1) >= ... >= l_(S)``, with
``k = floor(beta S)``, the infimum is attained at ``t = l_(k+1)`` and

    CVaR_beta = ( sum_{i <= k} l_(i) + (beta S - k) l_(k+1) ) / (beta S),

i.e. the atom at the quantile enters with its fractional weight. The mean of the top
``ceil(beta S)`` atoms differs from this whenever ``beta S`` is not an integer.
"""

from __future__ import annotations

import numpy as np

from drmpc.errors import ConfigurationError


def empirical_cvar(losses: np.ndarray, beta: float) -> np.ndarray:
    """Exact CVaR of equally weighted atoms, along the last axis.

    Parameters
    ----------
    losses : numpy.ndarray
        Loss values of the ``S`` atoms, shape ``(..., S)``, ``S >= 1``.
    beta : float
        Tail probability in (0, 1].

    Returns
    -------
    numpy.ndarray
        ``CVaR_beta`` of each row, shape ``(...)`` (a 0-d array for 1-d input).
    """
    if not 0.0 < beta <= 1.0:
        raise ConfigurationError(f"beta must lie in (0, 1], got {beta}")
    losses = np.asarray(losses, dtype=float)
    n_atoms = losses.shape[-1]
    if n_atoms < 1:
        raise ConfigurationError("empirical_cvar needs at least one atom")
    mass = beta * n_atoms
    k = int(np.floor(mass + 1e-12))
    k = min(k, n_atoms)
    frac = mass - k
    if frac < 1e-12:
        frac = 0.0
    if k >= n_atoms:  # beta = 1: the mean
        return losses.sum(axis=-1) / mass
    # One partition of the S numbers, O(S): after it, entries [j+1:] are the k largest losses
    # (in any order) and entry j is the (k+1)-th largest. Measured ~75 us against ~120 us for
    # a full sort on (20, 5, 300) losses (numpy 2.4, this machine). numpy places NaN above
    # every number, so a NaN loss lands in the tail and the CVaR is NaN (the controllers then
    # fall back) instead of being silently dropped.
    j = n_atoms - k - 1
    part = np.partition(losses, j, axis=-1)
    total = part[..., j + 1:].sum(axis=-1)
    if frac > 0.0:
        total = total + frac * part[..., j]
    return total / mass


def empirical_cvar_weighted(losses: np.ndarray, weights: np.ndarray, beta: float) -> float:
    """Exact CVaR of a discrete distribution with arbitrary weights (reference implementation).

    Parameters
    ----------
    losses : numpy.ndarray
        Loss values, shape ``(S,)``.
    weights : numpy.ndarray
        Probabilities, shape ``(S,)``, non-negative, summing to one.
    beta : float
        Tail probability in (0, 1].

    Returns
    -------
    float
        ``CVaR_beta``: the mean of the upper ``beta`` tail, the atom at the quantile taking
        the fraction of its weight that completes the tail mass.
    """
    if not 0.0 < beta <= 1.0:
        raise ConfigurationError(f"beta must lie in (0, 1], got {beta}")
    losses = np.asarray(losses, dtype=float)
    weights = np.asarray(weights, dtype=float)
    order = np.argsort(-losses, kind="stable")
    remaining = beta
    total = 0.0
    for i in order:
        take = min(weights[i], remaining)
        total += take * losses[i]
        remaining -= take
        if remaining <= 0.0:
            break
    return total / beta
