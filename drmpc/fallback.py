"""Safe fallbacks used when the solver fails: the shifted previous plan, then braking."""

from __future__ import annotations

import numpy as np


def shift_plan(plan_d: np.ndarray) -> np.ndarray:
    """Previous plan shifted by one period, last input repeated.

    Parameters
    ----------
    plan_d : numpy.ndarray
        Previous wheel-speed plan (rad/s), shape ``(N, 2)``.

    Returns
    -------
    numpy.ndarray
        ``(d_1, ..., d_{N-1}, d_{N-1})``, shape ``(N, 2)``.
    """
    plan_d = np.asarray(plan_d, dtype=float)
    return np.vstack([plan_d[1:], plan_d[-1:]])


def brake_plan(d_prev: np.ndarray, dv_max: float, horizon: int) -> np.ndarray:
    """Wheel speeds decreasing to zero as fast as the rate limits allow.

    Parameters
    ----------
    d_prev : numpy.ndarray
        Wheel speeds applied in the last period (rad/s), shape ``(2,)``.
    dv_max : float
        Largest change per period (rad/s).
    horizon : int
        Number of periods ``N``.

    Returns
    -------
    numpy.ndarray
        Shape ``(N, 2)``; row ``j`` is ``sign(d_prev) max(|d_prev| - (j + 1) dv_max, 0)``.
    """
    d_prev = np.asarray(d_prev, dtype=float).reshape(2)
    steps = dv_max * np.arange(1, horizon + 1)[:, None]
    return np.sign(d_prev) * np.maximum(np.abs(d_prev) - steps, 0.0)
