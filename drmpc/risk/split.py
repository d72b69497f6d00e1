"""The split construction: model error in a type-infinity ball plus a period-noise quantile.

The stage-1 error along a unit normal ``a`` is ``zeta = mu_a + nu_a``: ``mu_a`` the model error
of the period (a translation of its law, bounded by ``r_a`` with probability ``>= 1 - delta``,
:mod:`drmpc.risk.model_error`) and ``nu_a`` the period noise (zero mean, independent of the
past, ``s_a``-sub-Gaussian, :mod:`drmpc.risk.noise`). With the union bound over the two
failure events, ``beta = delta + beta_w`` (``delta = share beta``,
``MPCConfig.risk_share``),

    a . pbar_1 + r_a + q_{1 - beta_w} s_a <= b   implies   P(a . p_1 > b) <= beta,

where ``q`` is a tail factor of the noise (``tail``):

* ``"gaussian"`` (rule ``split``): ``q = z_{1-beta_w}``, the standard normal quantile. Exact
  if ``nu_a`` is Gaussian with standard deviation ``s_a``; for the sum of ``m = 50``
  independent non-Gaussian terms it is the central-limit approximation, the one step that
  is not proven (its error is measured in ``docs/formulation.md``);
* ``"subgaussian"`` (rule ``subgaussian``): ``q = sqrt(2 ln(1/beta_w))``, the Chernoff bound
  of a sub-Gaussian variable: proven, about 1.4x the Gaussian factor at these levels.

Rule ``noise-quantile`` drops the model error (``share = 0``, ``r = 0``): with the true weights
and the true noise scale it is the margin a controller with perfect knowledge needs, the
oracle of the calibration benchmark.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from statistics import NormalDist

import numpy as np

from drmpc.backend import Tightening
from drmpc.errors import ConfigurationError
from drmpc.risk.base import RiskContext, by_level
from drmpc.risk.feedback import closed_loop_dynamics
from drmpc.risk.model_error import model_error_margin, stage_sensitivities
from drmpc.risk.noise import stage_covariances, std_along
from drmpc.risk.recovery import recovery_reserve

__all__ = ["SplitRule", "noise_and_model_margins", "normal_isf", "stage_tightening",
           "tail_factor", "tail_factors"]


@lru_cache(maxsize=64)
def tail_factor(tail: str, level: float) -> float:
    """Factor ``q`` with ``P(nu > q s) <= level`` for the noise model ``tail``.

    Parameters
    ----------
    tail : {"gaussian", "subgaussian", "chebyshev"}
        ``"gaussian"``: ``z_{1-level}``; ``"subgaussian"``: ``sqrt(2 ln(1/level))``;
        ``"chebyshev"``: ``sqrt((1 - level)/level)`` (Cantelli, any law of variance ``s^2``;
        also the worst-case CVaR factor over a mean-covariance set).
    level : float
        Tail probability in (0, 1).

    Returns
    -------
    float
    """
    if not 0.0 < level < 1.0:
        raise ConfigurationError(f"the tail probability must lie in (0, 1), got {level}")
    if tail == "gaussian":
        return normal_isf(level)
    if tail == "subgaussian":
        return math.sqrt(2.0 * math.log(1.0 / level))
    if tail == "chebyshev":
        return math.sqrt((1.0 - level) / level)
    raise ConfigurationError(f"unknown tail {tail!r}")


def normal_isf(level: float) -> float:
    """Upper ``level`` quantile ``z`` of the standard normal law, ``P(Z > z) = level``.

    The standard library's quantile (Wichura's AS 241) polished by one Newton step on
    ``erfc``: within 1e-15 relative of ``scipy.special.ndtri(1 - level)`` (tested), without
    importing scipy (0.3-0.5 s of CPU in every process).
    """
    z = -NormalDist().inv_cdf(level)
    density = math.exp(-0.5 * z * z) / math.sqrt(2.0 * math.pi)
    return z + (0.5 * math.erfc(z / math.sqrt(2.0)) - level) / density


def tail_factors(tail: str, levels: float | np.ndarray) -> float | np.ndarray:
    """:func:`tail_factor` of a scalar level, or of each entry of an array of levels.

    An array is evaluated once per distinct level (a run budget's allocation repeats few
    values), without scipy.
    """
    if np.ndim(levels) == 0:
        return tail_factor(tail, float(levels))
    levels = np.asarray(levels, dtype=float)
    if levels.size and not ((levels > 0.0) & (levels < 1.0)).all():
        raise ConfigurationError("the tail probabilities must lie in (0, 1)")
    if levels.size and levels.min() == levels.max():   # one level (common): no np.unique
        return np.full(levels.shape, tail_factor(tail, float(levels.flat[0])))
    values, inverse = np.unique(levels, return_inverse=True)
    factors = np.array([tail_factor(tail, float(v)) for v in values])
    return factors[inverse].reshape(levels.shape)


def noise_and_model_margins(ctx: RiskContext, tail: str, model_error: bool,
                            with_std: bool = False):
    """Return ``(r, q s)``, each ``(N, K)`` (m): the model-error and the noise margins.

    ``delta = risk_share * beta`` goes to the model error (``0`` and no model term when
    ``model_error`` is False), ``beta_w = beta - delta`` to the noise; ``beta`` is
    ``ctx.levels``, one level or one per stage constraint (a run budget's allocation). With
    ``with_std`` the standard deviation bounds ``s`` ``(N, K)`` are returned third.
    """
    cfg, lin = ctx.cfg, ctx.lin
    share = cfg.risk_share if model_error else 0.0
    levels = ctx.levels
    beta_w = (1.0 - share) * levels
    sigma = ctx.inputs.noise_scale()
    A_cl = None
    if cfg.stage_margins == "feedback":
        A_cl = closed_loop_dynamics(lin.A, lin.B, cfg, ctx.position_components,
                                    ctx.heading_component)
    mode = "period" if cfg.stage_margins == "recovery" else cfg.stage_margins
    cov = stage_covariances(lin.A, sigma, ctx.steps_per_period, mode, A_cl)
    std = std_along(cov, ctx.normals, ctx.position_components)
    noise = tail_factors(tail, beta_w) * std
    pc = ctx.inputs.parameter_confidence if model_error else None
    if pc is None:
        return (noise * 0.0, noise, std) if with_std else (noise * 0.0, noise)
    if lin.G is None:
        raise ConfigurationError("the model-error margin needs the sensitivities dF/dalpha "
                                 "of the linearization (Linearization.G)")
    S = stage_sensitivities(lin.G, lin.A, mode, A_cl)

    def model_margin(beta: float) -> np.ndarray:
        return model_error_margin(S, ctx.normals, pc.with_delta(share * beta),
                                  ctx.position_components)

    r = by_level(levels, ctx.normals.shape[:2], model_margin)
    return (r, noise, std) if with_std else (r, noise)


@dataclass(frozen=True)
class SplitRule:
    """Model error in a type-infinity ball (support of the parameter set) + noise quantile.

    Attributes
    ----------
    name : str
        Registered name.
    tail : {"gaussian", "subgaussian"}
        Tail factor of the noise (:func:`tail_factor`).
    model_error : bool
        Whether the model-error term (and its share of beta) is included.
    """

    name: str
    tail: str = "gaussian"
    model_error: bool = True
    uses_atoms: bool = False

    def tightening(self, ctx: RiskContext) -> Tightening:
        """Return ``tau = r + q s`` for every stage and constraint (see the module docstring)."""
        return stage_tightening(ctx, self.tail, self.model_error)


def stage_tightening(ctx: RiskContext, tail: str, model_error: bool) -> Tightening:
    """Return ``tau = r + q s`` (+ the recovery reserve of ``stage_margins = "recovery"``).

    The parts are ``"model"`` (``r``), ``"noise"`` (``q s``), ``"noise_std"`` (``s``) and,
    in the recovery mode, ``"recovery"`` (:func:`drmpc.risk.recovery.recovery_reserve`, zero
    at stage 1).
    """
    r, noise, std = noise_and_model_margins(ctx, tail, model_error, True)
    parts = {"model": r, "noise": noise, "noise_std": std}
    if ctx.cfg.stage_margins != "recovery":
        return Tightening(tau=r + noise, parts=parts)
    share = ctx.cfg.risk_share if model_error else 0.0
    q = tail_factors(tail, (1.0 - share) * ctx.levels)
    reserve = recovery_reserve(ctx, tail, q, std, share)
    parts["recovery"] = reserve
    return Tightening(tau=r + noise + reserve, parts=parts)
