"""The ambiguity set of the next state returned by :meth:`learning.PLearner.ambiguity_set`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["AmbiguitySet"]


@dataclass(frozen=True, eq=False)
class AmbiguitySet:
    """Wasserstein ball around the empirical distribution of the next state.

    The ball ``{P : d_W(P, (1/T) sum_k delta_{atoms[k]}) <= radius}`` (type-1 Wasserstein,
    Euclidean ground norm on R^n) contains the law of ``x_{t+1}`` with probability at least
    ``confidence`` (Theorem "ambiguityP" with eq. "tractable_epsilon" / "modgua" in paper
    mode; docs/learning.md for the default mode).

    Attributes
    ----------
    atoms : numpy.ndarray, shape (T, n)
        Empirical atoms of eq. "empdistn", oldest window sample first:
        ``atoms[k] = center + x_hat_{k+1} - sum_i alpha_i f^(i)_k``. For T = 0 (no data)
        a single placeholder atom equal to ``center`` (shape (1, n)) with infinite radius.
    center : numpy.ndarray, shape (n,)
        Learned mean prediction ``sum_i alpha_i f^(i)(t, x_t, d)``, state units.
    radius : float
        ``eps_hat = eps + gamma * H`` (eq. "tractable_epsilon"), state units; ``inf`` when
        the window does not identify alpha along a direction that matters for this d.
    eps : float
        eps(T, beta) of Lemma "perfectenv", state units.
    gamma : float
        Bound on ``||alpha - alpha*||_inf`` (dimensionless).
    H : float
        H(t, T, d), state units (paper mode: Theorem "ambiguityP"; default mode: on
        predictor differences).
    alpha : numpy.ndarray, shape (p,)
        Weights used.
    confidence : float
        The theorem's lower bound on the probability that the ball contains the true law
        (paper mode: right-hand side of eq. "modgua"; default mode: ``1 - beta - delta``).
        It rests on eps of Lemma "perfectenv" with the appendix constant, which is too small
        at the paper's scale: measured coverage of the theorem radius is 0 % in default mode
        (``benchmarks/coverage_learning.py``, docs/learning.md), so read it as the
        theorem's claim, not as a measured frequency.
    T : int
        Number of window samples, ``min(t, T0)`` (accepted transitions).
    t : int
        Time index at which the set was built (predictor time argument).
    mode : str
        ``"paper"`` or ``"default"``.
    identifiable : bool
        Whether the window identified every direction of alpha.
    radius_rule : str
        ``"theorem"`` (radius = eps + gamma H) or ``"data"`` (data-driven radius of
        :func:`learning.radius.data_driven_radius`, no theorem guarantee).
    """

    atoms: np.ndarray
    center: np.ndarray
    radius: float
    eps: float
    gamma: float
    H: float
    alpha: np.ndarray
    confidence: float
    T: int
    t: int
    mode: str
    identifiable: bool = True
    radius_rule: str = "theorem"

    def __post_init__(self) -> None:
        for name in ("atoms", "center", "alpha"):
            arr = np.array(getattr(self, name), dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def residuals(self) -> np.ndarray:
        """One-step residuals ``atoms - center``, shape (T, n)."""
        return self.atoms - self.center[None, :]

    @property
    def model_term(self) -> float:
        """``gamma * H``, the model-error part of the radius (0 when H = 0)."""
        return 0.0 if self.H == 0.0 else self.gamma * self.H
