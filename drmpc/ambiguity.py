"""The interface through which ``drmpc`` takes an ambiguity set from any source.

An ambiguity set is anything with ``atoms`` (T, 3), ``center`` (3,) and ``radius`` (the
:class:`AmbiguityLike` protocol): ``learning.AmbiguitySet`` satisfies it, and so does
:class:`SimpleAmbiguity` for atoms from elsewhere. :func:`residuals` turns it into the one-step
residual atoms ``rho_k = atoms_k - center`` that :mod:`drmpc.horizon` carries over the horizon.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from drmpc.errors import ConfigurationError, DimensionError


@runtime_checkable
class AmbiguityLike(Protocol):
    """What :mod:`drmpc` reads from an ambiguity set (e.g. ``learning.AmbiguitySet``).

    Attributes
    ----------
    atoms : numpy.ndarray
        Empirical atoms of the next state, shape ``(T, 3)``, oldest window sample first.
    center : numpy.ndarray
        Learned mean prediction of the next state, shape ``(3,)``.
    radius : float
        One-step Wasserstein radius ``eps_hat`` (m).
    """

    atoms: np.ndarray
    center: np.ndarray
    radius: float


@dataclass(frozen=True)
class SimpleAmbiguity:
    """A minimal :class:`AmbiguityLike` built from arrays (atoms from any source).

    Shapes are checked when built. Non-finite values are accepted on purpose: they model a
    faulty source, and the controllers answer them with their fallback (never with an
    exception), see ``docs/formulation.md`` section 7.

    Attributes
    ----------
    atoms : numpy.ndarray
        Atoms, shape ``(T, 3)``, ``T >= 1``.
    center : numpy.ndarray
        Centre, shape ``(3,)``.
    radius : float
        One-step radius (m), >= 0 (``inf`` or ``nan`` make the controllers fall back).
    """

    atoms: np.ndarray
    center: np.ndarray
    radius: float

    def __post_init__(self) -> None:
        try:
            atoms = np.atleast_2d(np.asarray(self.atoms, dtype=float))
            center = np.asarray(self.center, dtype=float).reshape(-1)
            radius = float(self.radius)
        except (TypeError, ValueError):
            raise DimensionError("SimpleAmbiguity needs numeric atoms (T, 3), center (3,) and "
                                 "radius") from None
        if atoms.ndim != 2 or atoms.shape[1] != 3 or atoms.shape[0] < 1:
            raise DimensionError(f"atoms must have shape (T, 3), T >= 1, got {atoms.shape}")
        if center.shape != (3,):
            raise DimensionError(f"center must have shape (3,), got {center.shape}")
        if radius < 0:
            raise ConfigurationError(f"radius must be >= 0, got {self.radius}")
        object.__setattr__(self, "atoms", atoms)
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "radius", radius)


def residuals(ambiguity: AmbiguityLike) -> np.ndarray:
    """One-step residual atoms ``rho_k = atoms_k - center``, shape ``(T, 3)``."""
    if not all(hasattr(ambiguity, a) for a in ("atoms", "center", "radius")):
        # (not isinstance(.., AmbiguityLike): a runtime Protocol check costs ~15 us a call)
        raise DimensionError("ambiguity must have the attributes atoms (T, 3), center (3,) and "
                             f"radius (the AmbiguityLike protocol), got {type(ambiguity).__name__}")
    atoms = np.asarray(ambiguity.atoms, dtype=float)
    center = np.asarray(ambiguity.center, dtype=float).reshape(-1)
    if atoms.ndim != 2 or atoms.shape[1] != 3 or atoms.shape[0] < 1:
        raise DimensionError(f"ambiguity.atoms must have shape (T, 3), T >= 1, got {atoms.shape}")
    if center.shape != (3,):
        raise DimensionError(f"ambiguity.center must have shape (3,), got {center.shape}")
    return atoms - center
