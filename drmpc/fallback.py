"""Safe fallbacks used when the solver fails: the shifted previous plan, then braking.

Every fallback plan satisfies the hard input constraints of the MPC problem: the bounds
``v_min <= d <= v_max`` and the rate limit ``|d_j - d_{j-1}| <= dv_max`` relative to the input
``d_prev`` applied in the last period (:func:`rate_limited`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["brake_plan", "rate_limited", "shift_plan"]


def shift_plan(plan_d: np.ndarray) -> np.ndarray:
    """Previous plan shifted by one period, last input repeated.

    Parameters
    ----------
    plan_d : numpy.ndarray
        Previous input plan, shape ``(N, n_input)``.

    Returns
    -------
    numpy.ndarray
        ``(d_1, ..., d_{N-1}, d_{N-1})``, shape ``(N, n_input)``.
    """
    plan_d = np.asarray(plan_d, dtype=float)
    return np.concatenate((plan_d[1:], plan_d[-1:]))


def rate_limited(targets: np.ndarray, d_prev: np.ndarray, v_min: float, v_max: float,
                 dv_max: float) -> np.ndarray:
    """Follow ``targets`` as closely as the bounds and the rate limits allow.

    Row ``j`` is ``targets[j]`` clipped to ``[max(d_{j-1} - dv_max, v_min),
    min(d_{j-1} + dv_max, v_max)]`` with ``d_{-1} = d_prev``: the nearest admissible input
    (componentwise) given the previous one. The interval is never empty when ``d_prev`` lies
    within the bounds.

    Parameters
    ----------
    targets : numpy.ndarray
        Wanted inputs, shape ``(N, n_input)``.
    d_prev : numpy.ndarray
        Input applied in the last period, within ``[v_min, v_max]``, shape ``(n_input,)``.
    v_min, v_max : float
        Bounds of each input component.
    dv_max : float
        Largest change per period, > 0.

    Returns
    -------
    numpy.ndarray
        Shape ``(N, n_input)``.
    """
    targets = np.asarray(targets, dtype=float)
    prev = np.asarray(d_prev, dtype=float)
    steps = np.diff(np.concatenate((prev.reshape(1, -1), targets)), axis=0)
    if ((targets <= v_max).all() and (targets >= v_min).all()
            and (np.abs(steps) <= dv_max).all()):
        return targets.copy()  # already admissible (the usual shifted plan): nothing to clip
    out = np.empty_like(targets)
    for j in range(targets.shape[0]):
        prev = np.clip(targets[j], np.maximum(prev - dv_max, v_min),
                       np.minimum(prev + dv_max, v_max))
        out[j] = prev
    return out


def brake_plan(d_prev: np.ndarray, v_min: float, v_max: float, dv_max: float,
               horizon: int) -> np.ndarray:
    """Move the inputs to zero (or the bound nearest zero) as fast as the rate limits allow.

    Parameters
    ----------
    d_prev : numpy.ndarray
        Input applied in the last period, within the bounds, shape ``(n_input,)``.
    v_min, v_max : float
        Bounds of each input component.
    dv_max : float
        Largest change per period.
    horizon : int
        Number of periods ``N``.

    Returns
    -------
    numpy.ndarray
        Shape ``(N, n_input)``; with ``v_min <= 0 <= v_max`` row ``j`` is
        ``sign(d_prev) max(|d_prev| - (j + 1) dv_max, 0)``.
    """
    d_prev = np.asarray(d_prev, dtype=float).reshape(-1)
    rest = np.clip(np.zeros((horizon, d_prev.size)), v_min, v_max)
    return rate_limited(rest, d_prev, v_min, v_max, dv_max)
