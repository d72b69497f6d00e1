"""Stage margins of ``stage_margins = "recovery"``: reserve only what re-planning cannot undo.

The controller re-plans every period from the measured state. Stage ``j >= 2`` of the plan
becomes the stage-1 constraint ``j - 1`` periods later, and gets then the one-period margin
(``"period"``, ``tau^1_j = r_j + q s_j`` at its own linearization). What it needs *now* on top
of that is the room for the deviation it will meet when it is the stage-2 constraint: one
period after the next re-planning, the deviation ``e`` of the realized state from the plan
(a period's noise and model error, ``Q(A_{j-2})``, ``G_{j-2}``) has moved the constraint's
point by ``Y = a_j^T A_{j-1} e``, and the re-planning can take back part of it within one
period, at the rate limits: the correction ``delta d`` of the inputs moves the point by
``a_j^T B_{j-1} delta d``, at most::

    c_j = sum_i |a_j^T B_{j-1}[:, i]| h_i,
    h_i = headroom of input i in its helpful direction: RATE_SHARE * dv_max less what the
          nominal plan already changes there, and the room to the speed bound,

(:func:`correction_authority`). ``RATE_SHARE = 1/2``: a correction must leave the rate to
stop the turn it starts one period later (a lateral shift without a heading error left; the
closed loop of ``"period"`` took back about 4 mm in one period on calibration_riding where
the whole rate limit would give 6.9 mm and half of it 3.45 mm). A deviation larger than
``c_j`` plus the reserve makes the next stage-1 margin give way by the excess ``X = (Y - c_j -
R_j)_+``, which raises that instant's violation probability from ``T(q)`` (the noise budget
``beta_w``) to ``T(q - X / s_j)`` (``T`` the construction's tail). A give-way is not a
violation, so the reserve is not a quantile of ``Y``: it is the smallest ``R_j >= 0`` with::

    E[ T(q - (Y - c_j - R_j)_+ / s_j) ] <= (1 + RECOVERY_EXCESS) beta_w,
    Y = r_Y + s_Y Z,  Z ~ N(0, 1)

(``r_Y`` the support of the learner's parameter set along ``(A_{j-1} G_{j-2})^T a_j``, the
model error as a bounded translation; ``s_Y`` the standard deviation bound of
``a_j^T A_{j-1} e``). With ``t*`` the smallest ``t`` with ``E[T(q - rho (Z - t)_+)] <= (1 +
kappa) T(q)``, ``rho = s_Y / s_j`` (:func:`recovery_threshold`), ``R_j = (r_Y + t* s_Y -
c_j)_+``; ``tau_j = tau^1_j + R_j``. Stage 1 is untouched, bit for bit: its row is the
margin of every mode and the reserve's row 0 is zero.

What is exact: ``t*`` (a bisection on a quadrature of the expectation, tested against a
Monte Carlo) and ``c_j`` (a linear program over a box, closed form). What is a heuristic:
that the re-planning spends the authority on the correction (the cost, other constraints and
re-linearization decide), ``RATE_SHARE``, the Gaussian law of ``Y`` for every construction,
and ``RECOVERY_EXCESS``: stages 2..N carry no guarantee in any mode. ``docs/formulation.md``
section 4.10 derives it and reports what was measured.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from drmpc.risk.base import RiskContext, by_level
from drmpc.risk.model_error import model_error_margin
from drmpc.risk.noise import period_covariance, std_along

__all__ = ["Q_STEP", "RATE_SHARE", "RECOVERY_EXCESS", "RHO_STEP", "correction_authority",
           "excess_tail", "grid_threshold", "recovery_reserve", "recovery_threshold"]

RATE_SHARE = 0.5
"""Share of the rate limit ``dv_max`` a one-period correction may use (the rest stops the
turn it starts)."""

RECOVERY_EXCESS = 0.2
"""``kappa``: the expected violation probability of the next instant, after the correction,
may exceed the noise budget ``beta_w`` by ``kappa beta_w`` (a planning choice)."""

RHO_STEP = 0.02
"""Grid of ``rho = s_Y / s`` (rounded up to it: the excess grows with ``rho``, so the
rounding is conservative); keeps the cache of :func:`recovery_threshold` small."""

Q_STEP = 0.01
"""Grid of the noise factor ``q``: a level between two grid points gets the larger of their
thresholds (a run budget's levels vary continuously; the grid bounds the cache)."""

_ERFC = np.frompyfunc(math.erfc, 1, 1)    # numpy has no erfc; scipy costs 0.3 s to import
_GRID = np.linspace(0.0, 1.0, 241)         # Simpson nodes of excess_tail, scaled per call
_SIMPSON = np.ones(241)
_SIMPSON[1:-1:2], _SIMPSON[2:-1:2] = 4.0, 2.0
_Z_MAX = 9.0


def _survival(tail: str, x: np.ndarray) -> np.ndarray:
    """Return the tail ``T(x)`` of a construction: ``P(nu > x s) <= T(x)`` (1 for ``x <= 0``)."""
    x = np.asarray(x, dtype=float)
    if tail == "gaussian":
        return 0.5 * np.asarray(_ERFC(x / math.sqrt(2.0)), dtype=float)
    pos = np.maximum(x, 0.0)
    if tail == "subgaussian":
        return np.where(x > 0.0, np.exp(-0.5 * pos * pos), 1.0)
    if tail == "chebyshev":
        return np.where(x > 0.0, 1.0 / (1.0 + pos * pos), 1.0)
    raise ValueError(f"unknown tail {tail!r}")


def _normal_cdf(x: float) -> float:
    return 0.5 * math.erfc(-x / math.sqrt(2.0))


def excess_tail(t: float, q: float, rho: float, tail: str) -> float:
    """``E[T(q - rho (Z - t)_+)]`` for ``Z ~ N(0, 1)``: the next instant's violation bound.

    ``T(q) Phi(t)`` (no excess) plus ``int_t^inf T(q - rho (z - t)) phi(z) dz`` (Simpson's
    rule on ``z`` in ``[max(t, -9), 9]``, 241 points; the density beyond 9 is below 1e-18).

    Parameters
    ----------
    t : float
        ``(c + R - r_Y) / s_Y``: where the excess starts, in units of ``s_Y``.
    q : float
        The construction's noise factor at the level (``T(q) = beta_w``).
    rho : float
        ``s_Y / s``, >= 0.
    tail : {"gaussian", "subgaussian", "chebyshev"}
    """
    base = float(_survival(tail, np.array(q))) * _normal_cdf(t)
    lo = max(t, -_Z_MAX)
    if lo >= _Z_MAX:
        return base
    z = lo + (_Z_MAX - lo) * _GRID
    phi = np.exp(-0.5 * z * z) / math.sqrt(2.0 * math.pi)
    f = _survival(tail, q - rho * (z - t)) * phi
    step = (_Z_MAX - lo) / (_GRID.size - 1)
    return base + float(step / 3.0 * (_SIMPSON @ f))


@lru_cache(maxsize=512)
def recovery_threshold(tail: str, q: float, rho: float,
                       excess: float = RECOVERY_EXCESS) -> float:
    """Smallest ``t`` with ``E[T(q - rho (Z - t)_+)] <= (1 + excess) T(q)`` (bisection).

    The expectation decreases in ``t`` from 1 (``t -> -inf``) to ``T(q)`` (``t -> inf``), so
    the threshold exists for ``excess > 0``; returned to 1e-7 in ``t``. ``-inf`` when
    ``rho = 0`` (no deviation to recover).
    """
    if rho <= 0.0:
        return -math.inf
    goal = (1.0 + excess) * float(_survival(tail, np.array(q)))
    lo, hi = -12.0, 12.0
    if excess_tail(lo, q, rho, tail) <= goal:
        return lo
    while hi - lo > 1e-7:
        mid = 0.5 * (lo + hi)
        if excess_tail(mid, q, rho, tail) <= goal:
            hi = mid
        else:
            lo = mid
    return hi


def grid_threshold(tail: str, q: float, rho_cell: int) -> float:
    """Return the threshold on the grid of ``q`` and ``rho``.

    The larger of :func:`recovery_threshold` at the two grid points of ``q`` around it
    (``Q_STEP``), at ``rho = rho_cell RHO_STEP``.
    """
    cell = math.floor(q / Q_STEP + 1e-9)
    rho = rho_cell * RHO_STEP
    return max(recovery_threshold(tail, round(cell * Q_STEP, 10), rho),
               recovery_threshold(tail, round((cell + 1) * Q_STEP, 10), rho))


def correction_authority(normals: np.ndarray, B: np.ndarray, d_nom: np.ndarray,
                         dv_max: float, v_min: float, v_max: float,
                         position_components: tuple[int, int],
                         rate_share: float = RATE_SHARE) -> np.ndarray:
    """How far (m) one period's correction at the rate limits moves each constraint back.

    Row ``j - 1`` (stage ``j >= 2``): ``c_j = sum_i |g_i| h_i``, ``g = B_{j-1}^T a_j`` on the
    position components, ``h_i`` the headroom of input ``i`` in the direction that
    decreases ``a_j . p``: ``rate_share dv_max`` plus (or minus) the nominal plan's own change
    ``d_{j-1} - d_{j-2}`` in that direction, at least 0, at most the room from ``d_{j-1}`` to
    the speed bound. Row 0 is 0 (stage 1 is realized before any correction).

    Parameters
    ----------
    normals : numpy.ndarray
        Unit normals, shape ``(N, K, 2)``.
    B : numpy.ndarray
        Input Jacobians of the period map, shape ``(N, n, nu)``.
    d_nom : numpy.ndarray
        Nominal inputs ``d_0..d_{N-1}``, shape ``(N, nu)``.
    dv_max, v_min, v_max : float
        Rate limit per period and speed bounds of each input.
    position_components : tuple of int
    rate_share : float
        Share of ``dv_max`` available to the correction.

    Returns
    -------
    numpy.ndarray
        Shape ``(N, K)``, m, >= 0.
    """
    N, K = normals.shape[:2]
    out = np.zeros((N, K))
    if N < 2 or K == 0:
        return out
    i, k = position_components
    Bp = np.asarray(B, dtype=float)[1:, [i, k], :]                  # B_{j-1}, j = 2..N
    g = np.einsum("jka,jau->jku", normals[1:], Bp)                  # (N-1, K, nu)
    d = np.asarray(d_nom, dtype=float)
    change = (d[1:] - d[:-1])[:, None, :]                            # d_{j-1} - d_{j-2}
    down = g > 0.0                                                   # helpful: decrease input
    rate = np.where(down, rate_share * dv_max + change, rate_share * dv_max - change)
    room = np.where(down, d[1:, None, :] - v_min, v_max - d[1:, None, :])
    h = np.clip(np.minimum(rate, room), 0.0, None)
    out[1:] = np.sum(np.abs(g) * h, axis=-1)
    return out


def recovery_reserve(ctx: RiskContext, tail: str, q: float | np.ndarray,
                     std: np.ndarray, share: float) -> np.ndarray:
    """Return the reserve ``R_j`` (m) of every stage constraint, ``(N, K)``, row 0 zero.

    Parameters
    ----------
    ctx : RiskContext
        The call's data (``lin.A``, ``lin.B``, ``lin.G``, ``lin.d_nom``, the normals, the
        configuration's rate and speed limits, the set).
    tail : {"gaussian", "subgaussian", "chebyshev"}
        The construction's noise tail.
    q : float or numpy.ndarray
        Its noise factor at each constraint's level (scalar or ``(N, K)``).
    std : numpy.ndarray
        ``s_j``, the one-period noise standard deviation bound of each constraint, ``(N, K)``.
    share : float
        The model error's share of each level (0: no model-error term).
    """
    lin, cfg, normals = ctx.lin, ctx.cfg, ctx.normals
    N, K = normals.shape[:2]
    out = np.zeros((N, K))
    if N < 2 or K == 0 or lin.B is None:
        return out
    sigma = ctx.inputs.noise_scale()
    A = lin.A
    Q = period_covariance(A[:-1], sigma, ctx.steps_per_period)       # Q(A_{j-2}), j = 2..N
    A1 = A[1:]
    cov_Y = np.zeros_like(A)
    cov_Y[1:] = A1 @ Q @ np.swapaxes(A1, -1, -2)
    s_Y = std_along(cov_Y, normals, ctx.position_components)
    pc = ctx.inputs.parameter_confidence if share > 0.0 else None
    r_Y = np.zeros((N, K))
    if pc is not None and lin.G is not None:
        S = np.zeros_like(lin.G)
        S[1:] = A1 @ lin.G[:-1]

        def model_margin(beta: float) -> np.ndarray:
            return model_error_margin(S, normals, pc.with_delta(share * beta),
                                      ctx.position_components)

        r_Y = by_level(ctx.levels, (N, K), model_margin)
    v_min = -cfg.v_max if cfg.v_min is None else cfg.v_min     # MPCConfig sets it; for mypy
    c = correction_authority(normals, lin.B, lin.d_nom, cfg.dv_max, v_min, cfg.v_max,
                             ctx.position_components)
    s_Y1, std1 = s_Y[1:], std[1:]
    ratio = np.divide(s_Y1, std1, out=np.zeros_like(s_Y1), where=std1 > 0.0)
    cells = np.ceil(np.round(ratio / RHO_STEP, 9)).astype(np.int64).ravel()   # rho on the grid
    qs = np.broadcast_to(np.asarray(q, dtype=float), (N, K))[1:].ravel()
    q_values, q_index = np.unique(qs, return_inverse=True)
    width = int(cells.max()) + 1
    keys, inverse = np.unique(q_index * width + cells, return_inverse=True)
    found = np.array([grid_threshold(tail, float(q_values[key // width]), int(key % width))
                      for key in keys])
    t = np.zeros((N, K))
    t[1:] = found[np.ravel(inverse)].reshape(N - 1, K)
    t = np.where(np.isfinite(t), t, 0.0)
    out[1:] = np.maximum(r_Y[1:] + t[1:] * s_Y[1:] - c[1:], 0.0)
    return out
