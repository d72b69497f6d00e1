"""The exact worst-case chance constraint over the paper's type-1 Wasserstein ball.

For the empirical law of atoms ``xi_1..xi_S`` and the ball ``B_eps`` (Euclidean ground
norm, support R^n), the individual chance constraint ``sup_{Q in B_eps} Q(a^T xi > s) <=
beta`` holds iff moving a mass ``beta`` of the atoms across the threshold ``s`` costs at
least ``eps``. The cheapest such move takes the upper ``beta``-tail of the losses
``l_i = a^T xi_i`` (the ``k = floor(beta S)`` largest atoms and the fraction
``beta S - k`` of the next one) straight to the threshold, each unit of mass paying
``(s - l_i)_+ / ||a||``:

    (1/S) [ sum_{i <= k} (s - l_(i))_+ + (beta S - k) (s - l_(k+1))_+ ] >= eps ||a||

(Chen, Kuhn and Wiesemann 2022, Thm 3 for the individual affine case; Xie 2021; the proof
in ``docs/formulation.md`` section 4.4). The margin is the smallest such ``s``. When
``s`` lies above every tail atom the left side is ``beta (s - CVaR_beta)``, and the margin is
the CVaR one, ``CVaR + eps ||a|| / beta``: the exact constraint differs from CVaR only when
``eps / beta`` is smaller than the spread of the tail, and keeps the ``1/beta`` multiplier
of the radius otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drmpc.backend import Tightening
from drmpc.errors import ConfigurationError
from drmpc.risk.base import RiskContext, by_level
from drmpc.risk.paper import paper_stage_ambiguity

__all__ = ["ExactW1Rule", "exact_w1_threshold"]


def exact_w1_threshold(losses: np.ndarray, budget: np.ndarray | float, beta: float
                       ) -> np.ndarray:
    """Smallest ``s`` at which moving mass ``beta`` beyond ``s`` costs ``budget`` (see above).

    Parameters
    ----------
    losses : numpy.ndarray
        ``l_i`` at the atoms, shape ``(..., S)``.
    budget : float or numpy.ndarray
        ``eps ||a||`` (loss units), broadcast against ``losses.shape[:-1]``, > 0.
    beta : float
        Tail probability in (0, 1).

    Returns
    -------
    numpy.ndarray
        Shape ``losses.shape[:-1]``.
    """
    losses = np.asarray(losses, dtype=float)
    budget = np.broadcast_to(np.asarray(budget, dtype=float), losses.shape[:-1])
    if np.any(budget <= 0):
        raise ConfigurationError("the exact W1 chance constraint needs a radius > 0")
    S = losses.shape[-1]
    mass = beta * S
    k = min(int(np.floor(mass + 1e-12)), S - 1)
    frac = mass - k
    top = np.partition(losses, S - k - 1, axis=-1)[..., S - k - 1:]   # the k + 1 largest
    top = -np.sort(-top, axis=-1)                                      # descending
    w = np.ones(k + 1)
    w[k] = frac
    # f(s) = (1/S) sum_t w_t (s - l_t)_+ at the breakpoints s = l_i (descending): the atoms
    # below l_i are t > i; suffix sums W_i = sum_{t > i} w_t, V_i = sum_{t > i} w_t l_t
    wl = w * top
    W = np.concatenate([np.cumsum(w[::-1])[::-1][1:], [0.0]])
    V = np.concatenate([np.cumsum(wl[..., ::-1], axis=-1)[..., ::-1][..., 1:],
                        np.zeros(top.shape[:-1] + (1,))], axis=-1)
    f_at = (top * W - V) / S                                           # non-increasing in i
    target = budget[..., None]
    # the first breakpoint (from the smallest) at which f reaches the target: s lies in
    # [l_{i+1}, l_i] with W_i, V_i; if f(l_1) < target, s > l_1 and every tail atom counts
    reached = f_at >= target                                           # (..., k+1)
    i = np.where(reached.any(axis=-1), (k - np.argmax(reached[..., ::-1], axis=-1)), -1)
    W_all, V_all = w.sum(), wl.sum(axis=-1)
    Wi = np.where(i >= 0, W[np.maximum(i, 0)], W_all)
    Vi = np.where(i >= 0, np.take_along_axis(V, np.maximum(i, 0)[..., None], -1)[..., 0],
                  V_all)
    return (budget * S + Vi) / Wi


@dataclass(frozen=True)
class ExactW1Rule:
    """The exact worst-case chance constraint over the paper's ball (see the module docstring).

    Attributes
    ----------
    name : str
        ``"exact-w1"``.
    """

    name: str = "exact-w1"
    uses_atoms: bool = True

    def tightening(self, ctx: RiskContext) -> Tightening:
        """Return the smallest threshold of each stage constraint (m), shape ``(N, K)``."""
        sa = paper_stage_ambiguity(ctx)
        i, k = ctx.position_components
        pos = sa.atoms[..., [i, k]]                                    # (N, S, 2)
        losses = np.matmul(ctx.normals, pos.transpose(0, 2, 1))        # (N, K, S)
        a_norm = np.linalg.norm(ctx.normals, axis=-1)
        budget = np.asarray(sa.eps)[:, None] * a_norm
        def threshold(beta: float) -> np.ndarray:
            if np.all(budget > 0):
                return exact_w1_threshold(losses, budget, beta)
            # radius 0 (or a zero normal): the empirical quantile (upper beta-quantile)
            S = losses.shape[-1]
            k = min(int(np.floor(beta * S + 1e-12)), S - 1)
            return np.partition(losses, S - k - 1, axis=-1)[..., S - k - 1]

        tau = by_level(ctx.levels, ctx.normals.shape[:2], threshold)
        return Tightening(tau=tau, stage_ambiguity=sa)
