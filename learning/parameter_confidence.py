"""Confidence ellipsoid for the true weights alpha* (default mode), for a risk layer.

The default estimator solves the sum-to-one least squares ``M alpha_tail = v`` over the window
(:mod:`learning.estimators`). Its error ``e = alpha_tail - alpha*_tail = M^{-1} S``, with
``S = sum_k G_k^T w_k``, satisfies ``e^T (M V^{-1} M) e = ||S||^2_{V^{-1}}``, ``V = M + lam I``,
and the self-normalized bound of Abbasi-Yadkori, Pal and Szepesvari (2011, Theorem 1) gives
``||S||_{V^{-1}} <= r(delta)`` with probability at least ``1 - delta``. So alpha* lies in the
ellipsoid

    E = { alpha + B u : u^T W u <= r^2 },   W = M (M + lam I)^{-1} M,

where the columns of B (p x q) are ``e_{i+1} - e_1`` (the sum-to-one directions, in the tail
coordinates the estimator uses: ``u = alpha*_tail - alpha_tail``). docs/learning.md,
"Parameter confidence set", states the premises (alpha* constant over the window, sigma a
valid subGaussian parameter, lam fixed a priori) and the proof.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from learning.errors import ShapeError

__all__ = ["ParameterConfidence"]


def _owned_read_only(value: object) -> bool:
    """Whether ``value`` is a float array that owns its data and cannot be written.

    Such an array (the copy :class:`ParameterConfidence` makes of its inputs) can be shared
    without copying: no view of it is writable and it is no view of anything else.
    """
    return (isinstance(value, np.ndarray) and value.dtype == np.float64
            and value.base is None and not value.flags.writeable)


@dataclass(frozen=True, eq=False, kw_only=True)
class ParameterConfidence:
    """Ellipsoid that contains alpha* with probability at least ``1 - delta``.

    ``{alpha + basis @ u : u^T shape u <= radius^2}``: a set of weight vectors that sum to one.
    Built with keywords only; satisfies ``drmpc.ParameterSet`` (``support``, ``with_delta``).

    Attributes
    ----------
    alpha : numpy.ndarray, shape (p,)
        Centre: the learner's estimate (sums to one).
    basis : numpy.ndarray, shape (p, q)
        Sum-to-one directions, column i is ``e_{i+2} - e_1`` (q = p - 1): ``alpha* - alpha =
        basis @ u`` with ``u = alpha*[1:] - alpha[1:]``.
    shape : numpy.ndarray, shape (q, q)
        ``W = M (M + lam I)^{-1} M``, M the Gram matrix of the predictor differences over the
        window (squared state units; W as well, up to lam).
    radius : float
        ``r = sigma sqrt(2 (log det(I + M / lam) / 2 + log(1 / delta)))``, state units (the
        bound on ``||S||_{V^{-1}}``); ``u^T W u`` is in squared state units too, so the
        ellipsoid ``u^T W u <= r^2`` is in (dimensionless) weight units.
    delta : float
        Failure probability: ``P(alpha* not in the set) <= delta``.
    T : int
        Window samples the set was built from.
    identifiable : bool
        False when M is singular: the set is then the whole sum-to-one plane (every support
        value is infinite except along ``g = c 1``, where it is 0).
    sigma : float or None
        The sub-Gaussian parameter the radius was computed with (state units); it lets
        :meth:`with_delta` move the set to another confidence. ``None`` when unknown.
    shape_inverse : numpy.ndarray or None
        ``W^{-1} = M^{-1} + lam M^{-2}``, shape (q, q) (symmetrized). A constructor argument
        for a builder that has it in closed form (the learner, for q = 2); computed from
        ``shape`` at construction otherwise. ``None`` when not identifiable.
    """

    alpha: np.ndarray
    basis: np.ndarray
    shape: np.ndarray
    radius: float
    delta: float
    T: int
    identifiable: bool = True
    sigma: float | None = None
    shape_inverse: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        for name in ("alpha", "basis", "shape"):
            value = getattr(self, name)
            if _owned_read_only(value):     # e.g. with_delta's: already a frozen copy
                continue
            arr = np.array(value, dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        inverse = self.shape_inverse
        if not self.identifiable:
            inverse = None
        elif inverse is None:
            inverse = np.linalg.inv(self.shape)
            inverse = 0.5 * (inverse + inverse.T)
        else:
            if not _owned_read_only(inverse):   # with_delta's is shared, as the shape is
                inverse = np.array(inverse, dtype=float)
            if inverse.shape != self.shape.shape:
                raise ShapeError(f"shape_inverse must have the shape of shape, "
                                 f"{self.shape.shape}, got {inverse.shape}")
        if inverse is not None:
            inverse.setflags(write=False)
        object.__setattr__(self, "shape_inverse", inverse)

    @property
    def p(self) -> int:
        """Number of weights."""
        return int(self.alpha.shape[0])

    def with_delta(self, delta: float) -> ParameterConfidence:
        """Return the same ellipsoid at another failure probability.

        ``r(delta)^2 = 2 sigma^2 ((1/2) log det(I + M/lam) + log(1/delta))``, so
        ``r(delta')^2 = r(delta)^2 + 2 sigma^2 (log(1/delta') - log(1/delta))``; the shape does
        not depend on delta.

        Parameters
        ----------
        delta : float
            New failure probability in (0, 1).

        Returns
        -------
        ParameterConfidence
            ``self`` if ``delta`` is unchanged or the radius is 0 or infinite.

        Raises
        ------
        ValueError
            If ``delta`` is not in (0, 1), or the set does not know its ``sigma``.
        """
        radius = self.radius_at(delta)
        delta = float(delta)
        if delta == self.delta or self.radius == 0.0 or not math.isfinite(self.radius):
            return self
        # the shape is the same: so is its inverse
        return ParameterConfidence(alpha=self.alpha, basis=self.basis, shape=self.shape,
                                   radius=radius, delta=delta, T=self.T,
                                   identifiable=self.identifiable, sigma=self.sigma,
                                   shape_inverse=self.shape_inverse)

    def radius_at(self, delta: float) -> float:
        """Return the radius of the same ellipsoid at another failure probability.

        The radius of :meth:`with_delta` (the same float), without building the set: a
        controller's run budget asks for several levels per instant.

        Parameters
        ----------
        delta : float
            Failure probability in (0, 1).

        Returns
        -------
        float
            ``r(delta)`` (weight units); ``radius`` if ``delta`` is unchanged or the radius
            is 0 or infinite.

        Raises
        ------
        ValueError
            If ``delta`` is not in (0, 1), or the set does not know its ``sigma``.
        """
        delta = float(delta)
        if not 0.0 < delta < 1.0:
            raise ValueError(f"delta must lie in (0, 1), got {delta}")
        if delta == self.delta or self.radius == 0.0 or not math.isfinite(self.radius):
            return self.radius
        if self.sigma is None:
            raise ValueError("with_delta needs the sigma the set was built with")
        r2 = self.radius ** 2 + 2.0 * self.sigma ** 2 * (math.log(self.delta / delta))
        return math.sqrt(max(r2, 0.0))

    def _directions(self, g: object) -> tuple[np.ndarray, bool]:
        try:
            arr = np.asarray(g, dtype=float)
        except (TypeError, ValueError):
            raise ShapeError(f"g must be real numbers of shape ({self.p},) or (K, {self.p}), "
                             f"got {g!r}") from None
        single = arr.ndim == 1
        given = arr.shape                            # np.shape(g)
        arr = np.atleast_2d(arr)
        if arr.ndim != 2 or arr.shape[1] != self.p:
            raise ShapeError(f"g must have shape ({self.p},) or (K, {self.p}), got "
                             f"{given}")
        return arr, single

    def support(self, g: object) -> float | np.ndarray:
        """Largest value of ``g . (alpha* - alpha)`` over the ellipsoid.

        ``max_{u^T W u <= r^2} (B^T g) . u = r sqrt(h^T W^{-1} h)``, ``h = B^T g``
        (Cauchy-Schwarz in the W inner product). The ellipsoid is symmetric, so the smallest
        value is minus the support of g.

        Parameters
        ----------
        g : array_like, shape (p,) or (K, p)
            Sensitivity vector(s): the derivative of a quantity of interest with respect to
            alpha (for a constraint ``c(alpha)``, its gradient at alpha).

        Returns
        -------
        float or numpy.ndarray of shape (K,)
            Units of ``g`` (times dimensionless weights). Infinite when the set is not
            identifiable and ``B^T g != 0``.
        """
        G, single = self._directions(g)
        h = G @ self.basis                                    # (K, q)
        W_inv = self.shape_inverse                            # None iff not identifiable
        if W_inv is not None:
            quad = np.einsum("ka,ab,kb->k", h, W_inv, h)
            out = self.radius * np.sqrt(np.maximum(quad, 0.0))
        else:
            out = np.where(np.all(h == 0.0, axis=1), 0.0, math.inf)
        return float(out[0]) if single else out

    def distance(self, alpha_star: object) -> float:
        """``sqrt(u^T W u) / r`` for ``u = alpha_star[1:] - alpha[1:]`` (<= 1 inside).

        Parameters
        ----------
        alpha_star : array_like, shape (p,)
            Candidate weights; must sum to one (to 1e-9) to lie in the set at all.

        Returns
        -------
        float
            Dimensionless; ``inf`` if ``alpha_star`` does not sum to one, 0 for an
            identifiable-less set along the plane.
        """
        a, _ = self._directions(alpha_star)
        if a.shape[0] != 1:                          # a (K, p) array, K > 1: its own shape
            raise ShapeError(f"alpha_star must have shape ({self.p},), got {a.shape}")
        a = a[0]
        if abs(a.sum() - 1.0) > 1e-9:
            return math.inf
        if not self.identifiable or self.basis.shape[1] == 0:
            return 0.0
        u = a[1:] - self.alpha[1:]
        return float(math.sqrt(max(float(u @ self.shape @ u), 0.0)) / self.radius)

    def contains(self, alpha_star: object) -> bool:
        """Whether ``alpha_star`` lies in the ellipsoid."""
        return self.distance(alpha_star) <= 1.0
