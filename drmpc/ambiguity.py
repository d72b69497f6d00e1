"""The interface through which ``drmpc`` takes a one-step ambiguity set from any source.

An ambiguity set is anything with ``residuals`` (T, n) and ``radius`` (the
:class:`AmbiguityLike` protocol): ``learning.AmbiguitySet`` satisfies it, and so does
:class:`SimpleAmbiguity` for residuals from elsewhere. A set that also has ``sigma`` (the
sub-Gaussian parameter of the one-step noise, ``None`` when unknown) and
``parameter_confidence`` (a :class:`ParameterSet`: a confidence set of the true weights with
``support(g)`` and ``with_delta(delta)``, or ``None``) is a :class:`CalibratedAmbiguity`, what
the calibrated risk constructions of :mod:`drmpc.risk` read; ``learning.AmbiguitySet`` and
:class:`SimpleAmbiguity` are both. The residuals are the one-step errors
``rho_k = x_{k+1} - sum_i alpha_i f^(i)_k`` of the learned model (state units, oldest first);
the ball of radius ``eps_hat`` around their empirical law is the learner's statement about
the next one-step error. :mod:`drmpc.horizon` carries both over the horizon.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from typing import Protocol, TypeGuard, runtime_checkable

import numpy as np

from drmpc.errors import ConfigurationError, ShapeError

__all__ = ["AmbiguityLike", "CalibratedAmbiguity", "ChangeHistoryLike", "ParameterSet",
           "SimpleAmbiguity", "change_history_of", "is_calibrated", "is_parameter_set",
           "read_ambiguity"]


@runtime_checkable
class AmbiguityLike(Protocol):
    """What :mod:`drmpc` reads from an ambiguity set (e.g. ``learning.AmbiguitySet``).

    Attributes
    ----------
    residuals : numpy.ndarray
        One-step residual atoms ``x_{k+1} - sum_i alpha_i f^(i)_k``, shape ``(T, n)``,
        oldest first, state units.
    radius : float
        One-step type-1 Wasserstein radius ``eps_hat`` (m), >= 0.
    """

    residuals: np.ndarray
    radius: float


@runtime_checkable
class ParameterSet(Protocol):
    """A confidence set of the true weights alpha* (e.g. ``learning.ParameterConfidence``)."""

    def support(self, g: np.ndarray) -> float | np.ndarray:
        """Largest ``g . (alpha* - alpha)`` over the set, for ``g`` ``(p,)`` or ``(K, p)``."""
        ...

    def with_delta(self, delta: float) -> ParameterSet:
        """Return the same set at failure probability ``delta`` (``self`` if it cannot move)."""
        ...


@runtime_checkable
class ChangeHistoryLike(Protocol):
    """The record of detected changes a source may carry (e.g. ``learning.ChangeHistory``).

    Attributes
    ----------
    t : int
        The source's time index (plant steps in the closed loop), >= 0.
    times : numpy.ndarray
        ``t`` right after each kept detection, shape ``(k,)``, ascending.
    jumps : numpy.ndarray
        The weights' jump at each kept detection, shape ``(k, p)``.
    """

    t: int
    times: np.ndarray
    jumps: np.ndarray


@runtime_checkable
class CalibratedAmbiguity(AmbiguityLike, Protocol):
    """An :class:`AmbiguityLike` that also states its noise scale and its parameter set.

    Attributes
    ----------
    sigma : float or None
        Sub-Gaussian parameter of each component of the one-step additive noise (state
        units); ``None``: unknown (the constructions then use a plug-in estimate from the
        residuals). A NaN or an infinity is a faulty source: the controllers fall back.
    parameter_confidence : ParameterSet or None
        Confidence set of the true weights; ``None``: no model-error term.

    A calibrated set may also carry ``change_history`` (a :class:`ChangeHistoryLike` or
    ``None``), read by ``MPCConfig.jump_reserve`` through :func:`change_history_of`; a set
    without the attribute has none.
    """

    sigma: float | None
    parameter_confidence: ParameterSet | None


def is_parameter_set(obj: object) -> TypeGuard[ParameterSet]:
    """Whether ``obj`` has the methods of :class:`ParameterSet` (``support``, ``with_delta``).

    A method test (``isinstance`` against the runtime Protocol costs ~15 us a call).
    """
    return (callable(getattr(obj, "support", None))
            and callable(getattr(obj, "with_delta", None)))


def is_calibrated(ambiguity: object) -> TypeGuard[CalibratedAmbiguity]:
    """Whether ``ambiguity`` has the attributes of :class:`CalibratedAmbiguity`.

    An attribute test (``isinstance`` against a runtime Protocol costs ~15 us a call); the
    types of the values are checked by :func:`drmpc.risk.read_risk_inputs`.
    """
    return hasattr(ambiguity, "sigma") and hasattr(ambiguity, "parameter_confidence")


def change_history_of(ambiguity: CalibratedAmbiguity) -> ChangeHistoryLike | None:
    """Return the optional ``change_history`` of a calibrated set (:class:`CalibratedAmbiguity`).

    ``None`` when the set has no such attribute (:class:`SimpleAmbiguity` built without one,
    a source of residuals that detects no changes); its content is checked where it is read
    (:func:`drmpc.risk.jumps.read_change_history`).
    """
    history: ChangeHistoryLike | None = getattr(ambiguity, "change_history", None)
    return history


def _radius(value: object, name: str) -> float:
    """Check a radius: a real number >= 0 (``inf`` and ``nan`` pass: a faulty source)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigurationError(f"{name} must be a real number (m), got {value!r}")
    radius = float(value)
    if radius < 0:
        raise ConfigurationError(f"{name} must be >= 0 (m), got {value!r}")
    return radius


def _residuals(value: object, name: str, n: int | None) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError(f"{name} must be numeric of shape (T, n), got "
                         f"{type(value).__name__}") from None
    if arr.ndim != 2 or arr.shape[0] < 1 or (n is not None and arr.shape[1] != n):
        want = "(T, n)" if n is None else f"(T, {n})"
        raise ShapeError(f"{name} must have shape {want}, T >= 1, got {arr.shape}")
    return arr


@dataclass(frozen=True)
class SimpleAmbiguity:
    """A minimal :class:`CalibratedAmbiguity` built from arrays (residuals from any source).

    Shapes and types are checked when built. Non-finite values are accepted on purpose: they
    model a faulty source, and the controllers answer them with their fallback (never with
    an exception), see ``docs/formulation.md`` section 7.

    Attributes
    ----------
    residuals : numpy.ndarray
        One-step residual atoms, shape ``(T, n)``, ``T >= 1`` (a 1-d array is one atom).
    radius : float
        One-step radius ``eps_hat`` (m), >= 0 (``inf`` or ``nan`` make the controllers fall
        back).
    sigma : float or None
        Sub-Gaussian parameter of each component of the one-step noise (m), ``None``:
        unknown (see :class:`drmpc.risk.RiskInputs`).
    parameter_confidence : ParameterSet or None
        Confidence set of the true weights (e.g. ``learning.ParameterConfidence``); ``None``:
        no model-error term (e.g. the weights given are the true ones).
    change_history : ChangeHistoryLike or None
        The source's detected changes (read by ``MPCConfig.jump_reserve``); ``None``: none.
    """

    residuals: np.ndarray
    radius: float
    sigma: float | None = None
    parameter_confidence: ParameterSet | None = None
    change_history: ChangeHistoryLike | None = None

    def __post_init__(self) -> None:
        res = self.residuals
        if np.ndim(res) == 1:
            res = np.asarray(res)[None, :]
        object.__setattr__(self, "residuals",
                           _residuals(res, "SimpleAmbiguity.residuals", None))
        object.__setattr__(self, "radius", _radius(self.radius, "SimpleAmbiguity.radius"))


def read_ambiguity(ambiguity: object, n: int) -> tuple[np.ndarray, float]:
    """Validate an ambiguity set and return its residuals and radius.

    Parameters
    ----------
    ambiguity : AmbiguityLike
        The set.
    n : int
        State dimension of the controller's model.

    Returns
    -------
    residuals : numpy.ndarray
        Shape ``(T, n)``.
    radius : float
        ``eps_hat`` (m), possibly ``inf`` or ``nan`` (the controllers then fall back).

    Raises
    ------
    ShapeError
        If ``ambiguity`` lacks ``residuals``/``radius`` or its residuals are not a numeric
        ``(T, n)`` array.
    ConfigurationError
        If its radius is not a real number or is negative.
    """
    if not (hasattr(ambiguity, "residuals") and hasattr(ambiguity, "radius")):
        # (not isinstance(.., AmbiguityLike): a runtime Protocol check costs ~15 us a call)
        raise ShapeError("ambiguity must have the attributes residuals (T, n) and radius (the "
                         f"AmbiguityLike protocol), got {type(ambiguity).__name__}")
    radius = _radius(ambiguity.radius, "ambiguity.radius")
    return _residuals(ambiguity.residuals, "ambiguity.residuals", n), radius

