"""The run budget's per-instant charge on Python floats: the controller's hot path.

:func:`drmpc.risk.ledger.charge_split` on numpy costs some twenty array operations on arrays
of a few dozen numbers (six candidate levels times a few constraints), so its cost is their
fixed overhead. :func:`charge_split_fast` computes the same charge in the usual case, the
Gaussian tail with every standard deviation positive and every input finite, on Python
floats in the same order of operations, so it returns the same float bit for bit
(``tests/drmpc/test_ledger_fast.py`` checks it against :func:`charge_split`); any other case
is :func:`charge_split`'s.
"""

from __future__ import annotations

import math

import numpy as np

from drmpc.risk.ledger import charge_split

__all__ = ["charge_split_fast"]

_SQRT2 = math.sqrt(2.0)
_PAIRWISE = 8
"""From this many constraints on, numpy sums in another order (pairwise, unrolled by 8):
the charge is then :func:`charge_split`'s."""


def charge_split_fast(gaps: np.ndarray, model: np.ndarray, noise_std: np.ndarray,
                      model_levels: np.ndarray | float, tail: str) -> float:
    """Return :func:`~drmpc.risk.ledger.charge_split` of the same arguments.

    Parameters
    ----------
    gaps : numpy.ndarray
        Gap of the planned stage-1 position to each physical bound (m), shape ``(K,)``.
    model : numpy.ndarray
        Model-error margins (m) at each candidate level, shape ``(I, K)`` (or ``(K,)``).
    noise_std : numpy.ndarray
        Standard deviation bounds of the period noise along each normal (m), ``(K,)``.
    model_levels : numpy.ndarray or float
        The candidate levels, shape ``(I,)``.
    tail : str
        Noise tail of :func:`drmpc.risk.ledger.tail_probability`.

    Returns
    -------
    float
        ``c_t`` in ``[0, 1]`` (NaN if an input is NaN), the same float as
        :func:`~drmpc.risk.ledger.charge_split`.
    """
    if tail != "gaussian":
        return charge_split(gaps, model, noise_std, model_levels, tail)
    g = np.asarray(gaps, float).ravel().tolist()
    s = np.asarray(noise_std, float).ravel().tolist()
    levels = np.atleast_1d(np.asarray(model_levels, float)).tolist()
    k_count = len(g)
    if (k_count == 0 or k_count >= _PAIRWISE or len(s) != k_count
            or np.size(model) != len(levels) * k_count):
        return charge_split(gaps, model, noise_std, model_levels, tail)
    rows = np.asarray(model, float).reshape(len(levels), k_count).tolist()
    if not all(math.isfinite(v) for v in g) or not all(v > 0.0 and math.isfinite(v)
                                                        for v in s):
        return charge_split(gaps, model, noise_std, model_levels, tail)
    top = -math.inf          # the largest chosen level
    total = 0.0              # the sum of the chosen noise terms, in numpy's order (K < 8)
    for k in range(k_count):
        gk, sk = g[k], s[k]
        best_value = best_noise = best_level = math.nan
        for i, level in enumerate(levels):
            noise = 0.5 * math.erfc(((gk - rows[i][k]) / sk) / _SQRT2)
            if noise != noise or level != level:                 # NaN: numpy's answer
                return charge_split(gaps, model, noise_std, model_levels, tail)
            value = level + noise
            if i == 0 or value < best_value:                     # argmin: the first minimum
                best_value, best_noise, best_level = value, noise, level
        top = best_level if k == 0 or best_level > top else top
        total += best_noise
    return float(min(top + total, 1.0))
