"""The ancillary feedback of ``stage_margins = "feedback"``: the gains the re-planning applies.

The controller re-plans every period from the measured state. To first order, and while no
constraint binds, re-planning is a linear feedback on the deviation ``e_j`` of the realized
state from the plan: the first input of the new plan differs from the old plan's by
``K_j e_j``, ``K_j`` the first gain of the Riccati recursion of the MPC's quadratic cost on
the linearized model (a receding horizon: at every period the MPC looks ahead again). The
gains here are that law with three simplifications, each a modelling choice and not a bound:

* the state weight ``Q_x`` is ``w_track`` on the position components and ``w_heading`` on
  the heading, the input weight ``R = (w_effort + w_smooth + w_trust) I`` (the price of
  moving an input away from the old plan at the first re-planning, when the previous
  deviation is zero; ``w_smooth`` couples later deviations, which this ignores), no terminal
  extra;
* each stage's gain is that of its own linearization frozen over the horizon (``A_j, B_j``
  repeated), computed for all stages at once by the doubling algorithm
  (:func:`ancillary_gains`), over ``2^k >= N`` stages (``N`` to ``2N - 1``);
* constraints, rate limits and re-linearization are not in the law.

Under that law the deviation obeys ``e_{j+1} = (A_j + B_j K_j) e_j + nu_j + G_j (alpha* -
alpha)`` (:mod:`drmpc.risk.noise`, :mod:`drmpc.risk.model_error`). Stage 1 has no feedback
(the first input is applied before any new measurement), so its margin is the one of the
other modes, bit for bit. ``docs/formulation.md`` section 4.6 says what is exact and what is
a heuristic, and what was measured.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # the annotations only: drmpc.config imports drmpc.risk (its RULES)
    from drmpc.config import MPCConfig

__all__ = ["ancillary_gains", "closed_loop_dynamics", "doubling_steps", "lqr_weights"]


def lqr_weights(cfg: MPCConfig, n: int, position_components: tuple[int, int],
                heading_component: int | None) -> tuple[np.ndarray, float]:
    """Return the state weight ``Q_x`` ``(n, n)`` and the input weight ``r`` (``R = r I``).

    ``Q_x`` holds ``w_track`` on the position components and ``w_heading`` on the heading
    (if any); ``r = w_effort + w_smooth + w_trust`` (floored at 1e-12 so that the recursion
    is defined when all three are zero).
    """
    Qx = np.zeros((n, n))
    for c in position_components:
        Qx[c, c] = cfg.w_track
    if heading_component is not None:
        Qx[heading_component, heading_component] = cfg.w_heading
    r = max(cfg.w_effort + cfg.w_smooth + cfg.w_trust, 1e-12)
    return Qx, r


def doubling_steps(horizon: int) -> int:
    """Doubling iterations ``k`` with ``2^k >= horizon`` (the Riccati horizon ``2^k``), >= 1."""
    return max(1, int(np.ceil(np.log2(max(int(horizon), 2)))))


def ancillary_gains(A: np.ndarray, B: np.ndarray, Qx: np.ndarray, r: float,
                    steps: int) -> np.ndarray:
    """Receding-horizon LQR gains ``K_j`` of each stage's frozen model (doubling algorithm).

    For every stage ``j`` at once, the structure-preserving doubling iteration on
    ``(A_j, B_j, Q_x, R = r I)``,

        W = (I + G H)^{-1},  A <- A W A,  G <- G + A W G A^T,  H <- H + A^T H W A,

    from ``A_0 = A_j``, ``G_0 = B_j R^{-1} B_j^T``, ``H_0 = Q_x``, gives after ``steps``
    iterations the Riccati cost-to-go ``P`` of a horizon of ``2^steps`` stages (the
    recursion ``P <- Q_x + A^T P A - A^T P B (R + B^T P B)^{-1} B^T P A`` applied
    ``2^steps - 1`` times to ``Q_x``; tested), and the gain is
    ``K_j = -(R + B_j^T P B_j)^{-1} B_j^T P A_j``. ``log2`` of the horizon in batched 3 x 3
    operations instead of a recursion per stage.

    Parameters
    ----------
    A : numpy.ndarray
        Period Jacobians ``dF/dx``, shape ``(N, n, n)``.
    B : numpy.ndarray
        Input Jacobians ``dF/dd``, shape ``(N, n, nu)``.
    Qx : numpy.ndarray
        State weight, shape ``(n, n)``, symmetric positive semidefinite.
    r : float
        Input weight (``R = r I``), > 0.
    steps : int
        Doubling iterations (horizon ``2^steps``), >= 1.

    Returns
    -------
    numpy.ndarray
        ``K_j``, shape ``(N, nu, n)`` (input units per state unit); ``u = K_j e``.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    n, nu = B.shape[-2:]
    eye = np.eye(n)
    Bt = np.swapaxes(B, -1, -2)
    Ak = A
    G = (B @ Bt) / r
    H = np.broadcast_to(Qx, A.shape)
    for _ in range(int(steps) - 1):
        W = np.linalg.inv(eye + G @ H)
        AW = Ak @ W
        AkT = np.swapaxes(Ak, -1, -2)
        Ak, G, H = AW @ Ak, G + AW @ G @ AkT, H + AkT @ H @ W @ Ak
    # the last iteration needs H only
    W = np.linalg.inv(eye + G @ H)
    P = H + np.swapaxes(Ak, -1, -2) @ H @ W @ Ak
    P = 0.5 * (P + np.swapaxes(P, -1, -2))
    BtP = Bt @ P
    return -np.linalg.solve(r * np.eye(nu) + BtP @ B, BtP @ A)


def closed_loop_dynamics(A: np.ndarray, B: np.ndarray | None, cfg: MPCConfig,
                         position_components: tuple[int, int],
                         heading_component: int | None) -> np.ndarray:
    """Return ``A_j + B_j K_j`` along the plan, shape ``(N, n, n)`` (``A`` if ``B`` is None)."""
    if B is None:
        return np.asarray(A, dtype=float)
    n = A.shape[-1]
    Qx, r = lqr_weights(cfg, n, position_components, heading_component)
    K = ancillary_gains(A, B, Qx, r, doubling_steps(A.shape[0]))
    return A + B @ K
