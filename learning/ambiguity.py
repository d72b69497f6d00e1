"""The ambiguity set of the next state returned by :meth:`learning.PLearner.ambiguity_set`."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from learning.change_history import ChangeHistory
from learning.parameter_confidence import ParameterConfidence

__all__ = ["AmbiguitySet"]


def _frozen(value: object) -> np.ndarray:
    """Return a read-only float array (one that is read-only and owns its data is kept)."""
    arr = np.asarray(value, dtype=float)
    if arr.flags.writeable or arr.base is not None:
        arr = arr.copy()
        arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False, kw_only=True)
class AmbiguitySet:
    """Wasserstein ball around the empirical distribution of the next state.

    Built with keywords only (``AmbiguitySet(residuals=..., center=..., ...)``).

    The ball ``{P : d_W(P, (1/T) sum_k delta_{center + residuals[k]}) <= radius}`` (type-1
    Wasserstein, Euclidean ground norm on R^n), built at time t for the candidate input
    ``d``. A controller needs only :attr:`residuals` and :attr:`radius` (the centre is its
    own prediction); :attr:`atoms` and :attr:`center` are the paper's object (eq.
    "empdistn").

    Attributes
    ----------
    residuals : numpy.ndarray, shape (T, n)
        One-step residual atoms ``x_hat_{k+1} - sum_i alpha_i f^(i)_k`` over the window, oldest
        first, state units. They do not depend on ``d``. For T = 0 (no data) a single zero
        row (shape (1, n)) with an infinite radius.
    center : numpy.ndarray, shape (n,)
        Learned mean prediction ``sum_i alpha_i f^(i)(t, x_t, d)``, state units.
    d : numpy.ndarray, shape (m,)
        The input for which :attr:`center` and :attr:`radius` (through H) were computed. In
        the closed loop this is the previously applied input, not the one the controller is
        about to choose (:meth:`learning.PLearner.ambiguity_set` explains the lag).
    radius : float
        ``eps_hat = eps + gamma * H`` (eq. "tractable_epsilon") for ``radius_rule =
        "theorem"``, the data-driven radius for ``"data"``; state units; ``inf`` when the
        window does not identify alpha along a direction that matters for this d.
    eps : float
        eps(T, beta) of Lemma "perfectenv", state units.
    gamma : float
        Bound on ``||alpha - alpha*||_inf`` (dimensionless).
    H : float
        H(t, T, d), state units: Theorem "ambiguityP" in paper mode; in default mode an upper
        bound of H on predictor differences from the window sums (docs/learning.md).
    alpha : numpy.ndarray, shape (p,)
        Weights used.
    claimed_confidence : float
        What the theorem states for this radius: the law of ``x_{t+1}`` lies in the ball with
        probability at least this value (paper mode: eq. "modgua"; default mode:
        ``1 - beta - delta``). It rests on Lemma "perfectenv", which this library does not
        establish (docs/learning.md, "Coverage"). ``nan`` for ``radius_rule = "data"``
        (nothing is claimed for that radius), 0 for T = 0.
    gamma_confidence : float
        A proven lower bound on ``P(||alpha - alpha*||_inf <= gamma)`` under the noise
        assumption and a constant alpha* over the window (default mode: ``1 - delta``, the
        self-normalized bound; it also bounds the model term: the atoms lie within
        ``gamma * H`` of the perfect-information atoms). Paper mode: 0 (no valid proof,
        docs/learning.md).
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
        :func:`learning.radius.data_driven_radius`).
    sigma : float or None
        The learner's sub-Gaussian parameter of each component of the one-step additive noise
        (state units), what a risk layer needs for the noise part (``drmpc.risk``); ``None``
        when unknown (the one convention of the project, as ``drmpc.CalibratedAmbiguity``).
    parameter_confidence : ParameterConfidence or None
        The confidence ellipsoid of alpha* at the learner's ``delta``
        (:meth:`learning.PLearner.parameter_confidence`, same window); None in paper mode.
    change_history : ChangeHistory or None
        The changes the learner's detector has seen (:attr:`learning.PLearner.change_history`:
        times and jumps of the weights), what a risk layer reads to keep room for the next
        jump (``drmpc.risk.jumps``); None without change detection.
    """

    residuals: np.ndarray
    center: np.ndarray
    d: np.ndarray
    radius: float
    eps: float
    gamma: float
    H: float
    alpha: np.ndarray
    claimed_confidence: float
    gamma_confidence: float
    T: int
    t: int
    mode: str
    identifiable: bool = True
    radius_rule: str = "theorem"
    sigma: float | None = None
    parameter_confidence: ParameterConfidence | None = None
    change_history: ChangeHistory | None = None

    def __post_init__(self) -> None:
        for name in ("residuals", "center", "d", "alpha"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))

    @cached_property
    def atoms(self) -> np.ndarray:
        """Empirical atoms of eq. "empdistn": ``center + residuals``, shape (T, n), read-only."""
        out = self.center[None, :] + self.residuals
        out.setflags(write=False)
        return out

    @property
    def model_term(self) -> float:
        """``gamma * H``, the model-error part of the radius (0 when H = 0)."""
        return 0.0 if self.H == 0.0 else self.gamma * self.H
