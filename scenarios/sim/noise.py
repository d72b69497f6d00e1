"""Noise laws for the plant's disturbance w (NOT h * w): zero mean, independent components.

Every law is a frozen dataclass with ``sample(rng, size) -> (size, n)``, a valid
subGaussian parameter ``subgaussian_sigma`` (Assumption "subG": E exp(a^T w) <=
exp(||a||^2 sigma^2 / 2) for every a) and the per-component standard deviation ``std``.
Components are independent (Assumption "subG" (1)); for the mixture this means that each
component draws its own mixture label.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from scenarios.errors import ScenarioError

__all__ = ["Noise", "GaussianNoise", "UniformNoise", "MixtureNoise", "paper_noise"]


@runtime_checkable
class Noise(Protocol):
    """A zero-mean law on R^n with independent components."""

    n: int
    subgaussian_sigma: float
    std: float

    def sample(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """Draw ``size`` independent vectors, shape (size, n)."""
        ...


@dataclass(frozen=True)
class GaussianNoise:
    """Independent N(0, sigma^2) components; exactly sigma-subGaussian.

    Parameters
    ----------
    sigma : float
        Standard deviation of each component (units of w: m/s for positions, rad/s for
        the heading in the unicycle).
    n : int
        Dimension.
    """

    sigma: float
    n: int = 3

    def __post_init__(self) -> None:
        if not (self.sigma >= 0.0 and math.isfinite(self.sigma)) or self.n < 1:
            raise ScenarioError(f"GaussianNoise needs sigma >= 0 and n >= 1, got "
                                f"sigma={self.sigma}, n={self.n}")

    @property
    def subgaussian_sigma(self) -> float:
        """Sigma of Assumption "subG" (equal to the standard deviation)."""
        return float(self.sigma)

    @property
    def std(self) -> float:
        """Standard deviation of each component."""
        return float(self.sigma)

    def sample(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """Draw ``size`` vectors, shape (size, n)."""
        return self.sigma * rng.standard_normal((size, self.n))


@dataclass(frozen=True)
class UniformNoise:
    """Independent U(-half_width, half_width) components.

    The uniform law on [-a, a] is strictly subGaussian with variance proxy a^2 / 3:
    ``E exp(l X) = sinh(l a) / (l a) <= exp(l^2 a^2 / 6)`` (compare the series term by term:
    ``(la)^{2k} / (2k+1)! <= (la)^{2k} / (6^k k!)``). So ``subgaussian_sigma = std =
    a / sqrt(3)``.

    Parameters
    ----------
    half_width : float
        a, in the units of w.
    n : int
        Dimension.
    """

    half_width: float
    n: int = 3

    def __post_init__(self) -> None:
        if not (self.half_width >= 0.0 and math.isfinite(self.half_width)) or self.n < 1:
            raise ScenarioError(f"UniformNoise needs half_width >= 0 and n >= 1, got "
                                f"half_width={self.half_width}, n={self.n}")

    @property
    def subgaussian_sigma(self) -> float:
        """Sigma of Assumption "subG": ``a / sqrt(3)``."""
        return float(self.half_width) / math.sqrt(3.0)

    @property
    def std(self) -> float:
        """Standard deviation of each component: ``a / sqrt(3)``."""
        return float(self.half_width) / math.sqrt(3.0)

    def sample(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """Draw ``size`` vectors, shape (size, n)."""
        return rng.uniform(-self.half_width, self.half_width, (size, self.n))


@dataclass(frozen=True)
class MixtureNoise:
    """Component-wise mixture: each coordinate picks law j with probability weights[j].

    A mixture of zero-mean sigma_j-subGaussian laws is max_j sigma_j-subGaussian
    (``E exp(l X) = sum_j w_j E_j exp(l X) <= exp(l^2 max_j sigma_j^2 / 2)``), and with
    independent coordinates the vector is too. Its variance is ``sum_j w_j std_j^2``.

    Parameters
    ----------
    components : sequence of Noise
        Zero-mean laws of the same dimension n.
    weights : sequence of float
        Non-negative mixture weights summing to one.
    """

    components: tuple[Noise, ...]
    weights: tuple[float, ...]

    def __post_init__(self) -> None:
        comps = tuple(self.components)
        w = tuple(float(v) for v in self.weights)
        if not comps or len(comps) != len(w):
            raise ScenarioError("MixtureNoise needs as many weights as components (>= 1)")
        if any(v < 0 for v in w) or abs(sum(w) - 1.0) > 1e-12:
            raise ScenarioError(f"MixtureNoise weights must be >= 0 and sum to 1, got {w}")
        if len({c.n for c in comps}) != 1:
            raise ScenarioError("MixtureNoise components must have the same dimension n")
        object.__setattr__(self, "components", comps)
        object.__setattr__(self, "weights", w)

    @property
    def n(self) -> int:
        """Dimension."""
        return self.components[0].n

    @property
    def subgaussian_sigma(self) -> float:
        """Largest subGaussian parameter of the components."""
        return max(c.subgaussian_sigma for c in self.components)

    @property
    def std(self) -> float:
        """Standard deviation of each coordinate, ``sqrt(sum_j w_j std_j^2)``."""
        return math.sqrt(sum(w * c.std**2 for w, c in zip(self.weights, self.components,
                                                           strict=True)))

    def sample(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """Draw ``size`` vectors, shape (size, n).

        All components are drawn for every entry and one is selected per entry (so the
        number of draws from ``rng`` depends only on ``size``).
        """
        labels = rng.choice(len(self.weights), size=(size, self.n), p=self.weights)
        draws = np.stack([c.sample(rng, size) for c in self.components])  # (J, size, n)
        return np.take_along_axis(draws, labels[None], axis=0)[0]


def paper_noise(sigma: float = 0.5, n: int = 3) -> MixtureNoise:
    """Return the paper's "zero-mean mixture of Gaussian and uniform" with sigma = 0.5.

    ``1/2 N(0, sigma^2) + 1/2 U(-sigma sqrt 3, sigma sqrt 3)`` per coordinate: both
    components have standard deviation sigma and are sigma-subGaussian, so the mixture is
    exactly sigma-subGaussian with standard deviation sigma (the paper does not give the
    weights or widths; docs/learning.md).

    Parameters
    ----------
    sigma : float, default 0.5
        Standard deviation and subGaussian parameter of w (units of w).
    n : int, default 3
        Dimension.
    """
    return MixtureNoise((GaussianNoise(sigma, n), UniformNoise(sigma * math.sqrt(3.0), n)),
                        (0.5, 0.5))
