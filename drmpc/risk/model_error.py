"""The model-error margin: a bounded translation of the period law (a type-infinity ball).

With the learned weights ``alpha`` and the true ones ``alpha*``, the period map's error at the
plan is ``F(x, d; alpha*) - F(x, d; alpha) ~ G (alpha* - alpha)``, ``G = dF/dalpha``
(``G`` of :class:`drmpc.Linearization`, one CasADi call with the linearization). It is the same
for every noise realization: it translates the law of the period error, and a translation by
at most ``r`` along ``a`` is a type-infinity Wasserstein ball of radius ``r`` for the 1-D law
of ``a^T e`` (every atom moves by at most ``r``), over which the worst-case VaR is ``VaR + r``
(``docs/formulation.md`` section 4). If ``alpha*`` lies in the learner's confidence ellipsoid
``E`` (probability ``>= 1 - delta``), the translation along the unit normal ``a`` is at most
the support function ``r_a = max_{alpha* in E} (G^T a) . (alpha* - alpha)``
(``learning.ParameterConfidence.support``).

Stages beyond the first (``MPCConfig.stage_margins``): ``"propagated"`` (default) the
sensitivity of the stage state to the weights along the plan, ``S_1 = G_0``,
``S_{j+1} = A_j S_j + G_j`` (the same error ``alpha* - alpha`` acting at every period);
``"period"`` the one-period sensitivity at each stage's linearization, ``S_j = G_{j-1}``;
``"feedback"`` the sensitivity under the re-planning's ancillary feedback
(:mod:`drmpc.risk.feedback`), ``S_{j+1} = (A_j + B_j K_j) S_j + G_j``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from drmpc.ambiguity import ParameterSet

__all__ = ["model_error_margin", "stage_sensitivities"]


def stage_sensitivities(G: np.ndarray, A: np.ndarray, mode: str,
                        A_cl: np.ndarray | None = None) -> np.ndarray:
    """Sensitivities of the stage states to the weights along the plan.

    Parameters
    ----------
    G : numpy.ndarray
        Period-map sensitivities ``dF/dalpha`` at stages 0..N-1, shape ``(N, n, p)``.
    A : numpy.ndarray
        Period Jacobians ``dF/dx``, shape ``(N, n, n)``.
    mode : {"period", "propagated", "feedback"}
        See the module docstring.
    A_cl : numpy.ndarray or None
        For ``"feedback"``: the closed-loop Jacobians ``A_j + B_j K_j``, shape ``(N, n, n)``;
        ignored otherwise.

    Returns
    -------
    numpy.ndarray
        ``S_j``, shape ``(N, n, p)``; row ``j - 1`` is stage ``j``. Row 0 is ``G_0`` in every
        mode.
    """
    if mode == "period":
        return G
    T = A_cl if mode == "feedback" else A
    if T is None:
        raise ValueError("stage_margins = 'feedback' needs the closed-loop Jacobians A_cl")
    out = np.empty_like(G)
    out[0] = G[0]
    for j in range(1, G.shape[0]):
        out[j] = T[j] @ out[j - 1] + G[j]
    return out


def model_error_margin(S: np.ndarray, normals: np.ndarray,
                       parameter_confidence: ParameterSet | None,
                       position_components: tuple[int, int]) -> np.ndarray:
    """Support ``r_jk`` of the confidence set in the direction ``S_j^T a_jk`` of each constraint.

    Parameters
    ----------
    S : numpy.ndarray
        Stage sensitivities, shape ``(N, n, p)``.
    normals : numpy.ndarray
        Unit normals on the position components, shape ``(N, K, 2)``.
    parameter_confidence : object or None
        Has ``support(g)`` for ``g`` of shape ``(M, p)`` (``learning.ParameterConfidence``);
        ``None`` gives zero margins.
    position_components : tuple of int

    Returns
    -------
    numpy.ndarray
        Shape ``(N, K)``, state units (``inf`` where the set is unbounded along ``g``).
    """
    N, K = normals.shape[:2]
    if parameter_confidence is None or K == 0:
        return np.zeros((N, K))
    i, k = position_components
    Sp = S[:, [i, k], :]                                   # (N, 2, p)
    g = np.einsum("jka,jap->jkp", normals, Sp)             # (N, K, p)
    support = np.asarray(parameter_confidence.support(g.reshape(N * K, -1)), dtype=float)
    return support.reshape(N, K)
