"""What every risk construction reads and returns (the registry is :data:`drmpc.risk.RULES`).

A construction (:class:`RiskRule`) turns the data of one MPC call (:class:`RiskContext`: the
linearization along the nominal plan, the constraint normals, the ambiguity set's contents
:class:`RiskInputs` and the configuration) into the margins ``tau_jk`` of every stage
constraint, a :class:`~drmpc.backend.Tightening`. The constructions are stateless; what
depends only on the configuration (quantiles, constants) is cached.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from drmpc.ambiguity import (
    ChangeHistoryLike,
    ParameterSet,
    change_history_of,
    is_calibrated,
    is_parameter_set,
    read_ambiguity,
)
from drmpc.backend import Tightening
from drmpc.errors import ConfigurationError
from drmpc.model import Linearization

if TYPE_CHECKING:   # MPCConfig validates its risk name against drmpc.risk.RULES
    from drmpc.config import MPCConfig

__all__ = ["RiskContext", "RiskInputs", "RiskRule", "by_level", "check_levels",
           "read_risk_inputs"]


@dataclass(frozen=True, eq=False)
class RiskInputs:
    """The contents of an ambiguity set that the constructions read.

    Attributes
    ----------
    residuals : numpy.ndarray or None
        One-step residual atoms ``rho_k``, shape ``(T, n)``, oldest first (state units);
        ``None``: a single zero atom (no set given).
    eps_hat : float
        One-step type-1 Wasserstein radius (state units); 0 without a set.
    sigma : float or None
        Sub-Gaussian parameter of each component of the one-step additive noise (state
        units; the learner's ``sigma``, an upper bound of its standard deviation); ``None``:
        unknown (the constructions then use the residuals' largest per-component standard
        deviation, a plug-in estimate); NaN or infinite: a faulty source (the controllers
        fall back).
    parameter_confidence : ParameterSet or None
        A confidence set of the true weights (:class:`drmpc.ambiguity.ParameterSet`:
        ``support(g)``, ``max g . (alpha* - alpha)`` over the set, and ``with_delta(delta)``,
        the set at another confidence; ``learning.ParameterConfidence``); ``None``: no
        model-error term (a source that knows alpha*, or the learner's paper mode, which
        offers no valid set).
    """

    residuals: np.ndarray | None
    eps_hat: float
    sigma: float | None = None
    parameter_confidence: ParameterSet | None = None
    change_history: ChangeHistoryLike | None = None
    """The source's record of detected changes (``learning.ChangeHistory``: ``t``, ``times``,
    ``jumps``), read by ``MPCConfig.jump_reserve`` (:mod:`drmpc.risk.jumps`); ``None``: none."""

    def noise_scale(self) -> float:
        """Return ``sigma``, or the plug-in estimate from the residuals when it is unknown.

        Returns
        -------
        float
            State units; 0 when neither is available (no noise term).
        """
        if self.sigma is not None:
            return self.sigma
        if self.residuals is None or self.residuals.shape[0] < 2:
            return 0.0
        return float(np.max(np.std(self.residuals, axis=0, ddof=1)))


def _optional_sigma(value: object) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigurationError(f"ambiguity.sigma must be a real number (state units) or "
                                 f"None, got {value!r}")
    sigma = float(value)
    if sigma < 0:   # NaN and inf pass: a faulty source, answered by the fallback
        raise ConfigurationError(f"ambiguity.sigma must be >= 0, got {value!r}")
    return sigma


def read_risk_inputs(ambiguity: object, n: int) -> RiskInputs:
    """Validate an ambiguity set into :class:`RiskInputs`.

    Reads ``residuals`` and ``radius`` (the :class:`~drmpc.ambiguity.AmbiguityLike`
    protocol, :func:`drmpc.ambiguity.read_ambiguity`) and, for a
    :class:`~drmpc.ambiguity.CalibratedAmbiguity` (``learning.AmbiguitySet``,
    ``SimpleAmbiguity``), ``sigma`` and ``parameter_confidence``.

    Parameters
    ----------
    ambiguity : AmbiguityLike or None
        The set; ``None`` gives a single zero residual, radius 0, no sigma, no parameter set.
    n : int
        State dimension of the controller's model.

    Returns
    -------
    RiskInputs

    Raises
    ------
    ShapeError, ConfigurationError
        As :func:`drmpc.ambiguity.read_ambiguity`; also if ``sigma`` is not a number >= 0
        or ``parameter_confidence`` is not a ``ParameterSet``.
    """
    if ambiguity is None:
        return RiskInputs(residuals=None, eps_hat=0.0)
    residuals, radius = read_ambiguity(ambiguity, n)
    if not is_calibrated(ambiguity):
        return RiskInputs(residuals=residuals, eps_hat=radius)
    sigma = _optional_sigma(ambiguity.sigma)
    pc = ambiguity.parameter_confidence
    if pc is not None and not is_parameter_set(pc):
        raise ConfigurationError("ambiguity.parameter_confidence must be a ParameterSet with "
                                 "support(g) and with_delta(delta) methods "
                                 f"(learning.ParameterConfidence), got {type(pc).__name__}")
    return RiskInputs(residuals=residuals, eps_hat=radius, sigma=sigma,
                      parameter_confidence=pc,
                      change_history=change_history_of(ambiguity))


@dataclass(frozen=True, eq=False)
class RiskContext:
    """The data of one MPC call that a construction reads.

    Attributes
    ----------
    lin : Linearization
        The LTV model along the nominal plan (``A`` ``(N, n, n)``, ``G = dF/dalpha``
        ``(N, n, p)``).
    normals : numpy.ndarray
        Unit constraint normals ``a_jk``, shape ``(N, K, 2)``.
    inputs : RiskInputs
        The ambiguity set's contents.
    cfg : MPCConfig
        The controller's settings (``beta``, ``risk_share``, ``stage_margins``, ...).
    steps_per_period : int
        Plant steps ``m`` per MPC period.
    position_components : tuple of int
        The two state components of the position.
    heading_component : int or None
        The heading's state component (weighted by ``w_heading`` in the ancillary feedback of
        ``stage_margins = "feedback"``, :mod:`drmpc.risk.feedback`); ``None``: none.
    """

    lin: Linearization
    normals: np.ndarray
    inputs: RiskInputs
    cfg: MPCConfig
    steps_per_period: int
    position_components: tuple[int, int]
    heading_component: int | None = None
    beta_levels: np.ndarray | None = None
    """Per-constraint levels overriding ``cfg.beta`` (a run budget's allocation,
    :mod:`drmpc.risk.ledger`): shape ``(N, K)`` or ``(K,)`` (the same at every stage), each
    in (0, 1); ``None``: ``cfg.beta`` everywhere."""

    def __post_init__(self) -> None:
        if self.beta_levels is not None:
            object.__setattr__(self, "beta_levels",
                               check_levels(self.beta_levels, self.normals.shape[:2]))

    @property
    def beta(self) -> float:
        """Risk level: the admissible violation probability of each chance constraint.

        With per-constraint levels (``beta_levels``), their largest (use :attr:`levels`).
        """
        if self.beta_levels is None:
            return self.cfg.beta
        return float(np.max(self.beta_levels)) if self.beta_levels.size else self.cfg.beta

    @property
    def levels(self) -> float | np.ndarray:
        """The level of each stage constraint: ``cfg.beta`` (a float) or an ``(N, K)`` array."""
        return self.cfg.beta if self.beta_levels is None else self.beta_levels


def check_levels(levels: object, shape: tuple[int, int]) -> np.ndarray:
    """Validate per-constraint risk levels into an ``(N, K)`` array.

    Parameters
    ----------
    levels : array_like
        Shape ``(N, K)``, ``(K,)`` (broadcast over the stages) or a scalar, each in (0, 1).
    shape : tuple of int
        ``(N, K)``.

    Returns
    -------
    numpy.ndarray
        Shape ``(N, K)``, float.

    Raises
    ------
    ConfigurationError
        If the shape does not broadcast to ``(N, K)`` or a level is not in (0, 1).
    """
    arr = np.asarray(levels, dtype=float)
    if arr.ndim > 2 or (arr.ndim == 2 and arr.shape != tuple(shape)) or (
            arr.ndim == 1 and arr.shape[0] != shape[1]):
        raise ConfigurationError(f"beta levels must have shape (N, K) = {tuple(shape)} or "
                                 f"(K,) = ({shape[1]},), got {arr.shape}")
    if arr.size and not ((arr > 0.0) & (arr < 1.0)).all():
        raise ConfigurationError("every beta level must lie in (0, 1)")
    return np.array(np.broadcast_to(arr, shape), dtype=float)


def by_level(levels: float | np.ndarray, shape: tuple[int, int],
             margin: Callable[[float], np.ndarray]) -> np.ndarray:
    """Evaluate ``margin(beta) -> (N, K)`` once per distinct level and pick each entry's.

    Parameters
    ----------
    levels : float or numpy.ndarray
        A scalar level or an ``(N, K)`` array of them.
    shape : tuple of int
        ``(N, K)``.
    margin : callable
        ``margin(beta: float) -> numpy.ndarray`` of shape ``(N, K)``.

    Returns
    -------
    numpy.ndarray
        Shape ``(N, K)``: entry ``jk`` is ``margin(levels[jk])[jk]``.
    """
    if np.ndim(levels) == 0:
        return np.asarray(margin(float(levels)), dtype=float)
    out = np.empty(shape)
    arr = np.asarray(levels, dtype=np.float64)
    if arr.size and arr.min() == arr.max():   # one level (the common case): no np.unique
        out[...] = margin(float(arr.flat[0]))
        return out
    for value in np.unique(levels):
        mask = levels == value
        out[mask] = np.asarray(margin(float(value)), dtype=float)[mask]
    return out


class RiskRule(Protocol):
    """A construction of the margins from an ambiguity set."""

    @property
    def name(self) -> str:
        """Its name (the value of ``MPCConfig.risk``)."""
        ...

    @property
    def uses_atoms(self) -> bool:
        """Whether it builds the stage error atoms (:mod:`drmpc.horizon`), i.e. needs residuals."""
        ...

    def tightening(self, ctx: RiskContext) -> Tightening:
        """Return the margins ``tau`` ``(N, K)`` (m) and what they were made of."""
        ...
