"""Learning an obstacle's motion from its measured positions: a calibrated constant-velocity filter.

The robot measures each moving obstacle's position once per MPC period ``dt``, with noise,
and never its velocity or the law of its motion. :class:`MotionTracker` learns that motion
online in three layers:

1. **Model**: the continuous white-noise-acceleration model (a velocity random walk) per
   axis, state ``(p_x, p_y, v_x, v_y)``, sampled exactly at the period:
   ``x+ = F x + w``, ``F = [[I, dt I], [0, I]]``,
   ``Cov w = q [[dt^3/3 I, dt^2/2 I], [dt^2/2 I, dt I]]``, and measurements ``y = p + e``,
   ``Cov e = r^2 I``. A constant-velocity pedestrian is ``q = 0``.
2. **Noise levels** ``q`` (m^2/s^3) and ``r`` (m): method-of-moments estimates from the
   second differences ``u_k = y_{k+1} - 2 y_k + y_{k-1}`` of the last ``window``
   measurements. Under the model ``u_k`` is a stationary MA(1) process per axis with
   variance ``g_0 = 2/3 q dt^3 + 6 r^2`` and lag-1 autocovariance
   ``g_1 = 1/6 q dt^3 - 4 r^2`` (derivation in ``docs/formulation.md``, "Moving
   obstacles"), so ``r^2 = (g_0 - 4 g_1)/22``; ``q`` comes from the second differences
   at the lag of :data:`MOMENT_LAG_TIME` (:func:`moment_levels`), each clipped at a floor.
   Before ``min_history`` second differences the prior levels are used.
3. **Calibration** (split conformal prediction): each period's innovation, before the
   update, gives a score ``d_k = sqrt(nu_k^T S_k^{-1} nu_k)``; the next measured position
   lies in the ellipse ``{y: (y - yhat)^T S^{-1} (y - yhat) <= kappa^2}`` with
   ``kappa`` the ``ceil((n + 1) level)``-th smallest of the last ``n`` scores, with
   probability at least ``level`` when the scores are exchangeable (here they are only
   nearly so, and the quantile is taken at a higher level, :data:`CALIBRATION_MARGIN`)
   (Vovk et al. 2005; Lei et al. 2018, Thm 2.1) whatever the law. The filter's
   covariances are inflated by ``s^2``,
   ``s = max(1, kappa / sqrt(chi2_2(level)))``: the model's Gaussian ellipse of
   the inflated covariance at ``level`` then contains the conformal one. Before the scores
   are enough (``n < ceil(1/(1 - level)) - 1``) ``s`` is ``uncalibrated_inflation``.

The prediction of stage ``j`` (``j dt`` ahead) is the filter's ``F^j x`` with covariance
``s^2 (F^j P F^jT + q M_j + r^2 I)``, that of the measured position: the only one the
robot can check, and for Gaussian errors a superset of the true position's set at the same
level (:meth:`MotionTracker.forecast`). Scores are kept only once the noise levels are
estimated (those of the priors would not be exchangeable with later ones). The guarantee is
the one-period set's; later stages are planning margins that grow with the stage as the model says.

Why not the P-Learning machinery of :mod:`learning.learner`: its guarantee needs i.i.d.
additive noise around a mixture of fixed predictors, while a velocity random walk makes
the one-period residuals of any fixed constant-velocity predictor correlated and growing;
the Kalman filter is the exact predictor of that model and the conformal layer gives the
finite-sample level without trusting the model (``docs/decisions.md``).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from learning.errors import ConfigurationError, ShapeError

__all__ = ["CALIBRATION_MARGIN", "MOMENT_LAG_TIME", "MotionForecast", "MotionTracker",
           "conformal_quantile", "moment_levels"]

CALIBRATION_MARGIN = 0.25
"""Share of the claimed miss rate ``1 - level`` the conformal quantile keeps in reserve: it
is taken at ``level + CALIBRATION_MARGIN (1 - level)`` (0.925 for a claimed 0.9). Measured
(2000 seeds, ``q = 0.04``, ``r = 0.05``, 100 periods): without it the one-period coverage
of the measured position was 0.8905 for a claimed 0.9, the scores being only nearly
exchangeable while the noise levels are re-estimated."""

MOMENT_LAG_TIME = 0.5
"""Time (s) between the measurements of the second differences that estimate ``q``
(:func:`moment_levels`)."""


def conformal_quantile(scores: np.ndarray, level: float) -> float:
    """Return the split-conformal quantile: the ``ceil((n + 1) level)``-th smallest score.

    Parameters
    ----------
    scores : numpy.ndarray
        The ``n`` past scores, shape ``(n,)``.
    level : float
        Coverage in (0, 1).

    Returns
    -------
    float
        ``inf`` when ``ceil((n + 1) level) > n`` (too few scores for the level).
    """
    s = np.sort(np.asarray(scores, dtype=float))
    k = math.ceil((s.size + 1) * level)
    return float(s[k - 1]) if k <= s.size else math.inf


def moment_levels(y: np.ndarray, dt: float, lag: int = 1, q_floor: float = 1e-6,
                  r_floor: float = 1e-4) -> tuple[float, float]:
    """Method-of-moments estimates of ``q`` (m^2/s^3) and ``r`` (m) from measured positions.

    ``r`` from the second differences at lag 1 (``r^2 = (g_0 - 4 g_1)/22``); ``q`` from
    those at lag ``L = lag``, ``u_k = y_{k+L} - 2 y_k + y_{k-L}``, of variance
    ``2/3 q (L dt)^3 + 6 r^2`` (the lag-1 formula with the period ``L dt``): at one
    period, ``q dt^3`` is drowned by ``6 r^2`` for any pedestrian-like ``q``.

    Parameters
    ----------
    y : numpy.ndarray
        Measured positions, one per period, shape ``(T, 2)``, ``T >= 2 lag + 2``.
    dt : float
        Period (s).
    lag : int
        Lag ``L`` of the second differences of ``q``.
    q_floor, r_floor : float
        Lower bounds of the estimates.

    Returns
    -------
    (float, float)
        ``q`` and ``r`` pooled over both axes (see the module docstring).
    """
    y = np.asarray(y, dtype=float)
    u = y[2:] - 2.0 * y[1:-1] + y[:-2]                    # (T - 2, 2)
    g0 = float(np.mean(u * u))
    g1 = float(np.mean(u[1:] * u[:-1])) if len(u) > 1 else 0.0
    r2 = max((g0 - 4.0 * g1) / 22.0, r_floor ** 2)
    L = max(1, min(int(lag), (len(y) - 1) // 2))
    uL = y[2 * L:] - 2.0 * y[L:-L] + y[:-2 * L]
    gL = float(np.mean(uL * uL))
    q = 1.5 * (gL - 6.0 * r2) / (L * dt) ** 3
    return max(q, q_floor), math.sqrt(r2)


@dataclass(frozen=True, eq=False)
class MotionForecast:
    """The learned prediction of one obstacle over a horizon.

    Attributes
    ----------
    means : numpy.ndarray
        Predicted positions at stages ``1..N`` (m), shape ``(N, 2)``.
    covariances : numpy.ndarray
        Covariances (m^2) of the measured position at each stage, inflated by
        ``inflation^2``, ``(N, 2, 2)``: the filter's covariance of the true position plus
        the measurement noise ``r^2 I``. The one-period prediction set is ``{y: (y -
        means[0])^T C_1^{-1} (y - means[0]) <= chi2_2(level)}``; for Gaussian errors the
        true position (whose covariance is smaller by ``r^2 I``) is in it at least as
        often. The controllers take these covariances for the obstacle's centre.
    inflation : float
        ``s`` of the calibration (>= 1).
    calibrated : bool
        Whether ``s`` comes from enough scores (else ``uncalibrated_inflation``).
    q, r : float
        The noise levels used (m^2/s^3, m).
    """

    means: np.ndarray
    covariances: np.ndarray
    inflation: float
    calibrated: bool
    q: float
    r: float


class MotionTracker:
    """Constant-velocity Kalman filter with learned noise levels and conformal calibration.

    Parameters
    ----------
    dt : float
        Measurement period (s), the MPC period.
    horizon : int
        Stages ``N`` of :meth:`forecast`.
    level : float
        Claimed coverage of the one-period prediction set, in (0, 1) (default 0.95).
    window : int
        Measurements kept for the noise levels and scores kept for the calibration.
    min_history : int
        Second differences needed before the moment estimates replace the priors.
    prior_accel_std : float
        ``sqrt(q)`` used before ``min_history`` (m/s^2 as in the scenario schema).
    prior_measurement_std : float
        ``r`` used before ``min_history`` (m).
    initial_speed_std : float
        Standard deviation of each velocity component before any motion is seen (m/s).
    uncalibrated_inflation : float
        ``s`` while there are too few scores.
    """

    def __init__(self, dt: float, horizon: int, level: float = 0.95, window: int = 200,
                 min_history: int = 20, prior_accel_std: float = 1.0,
                 prior_measurement_std: float = 0.05, initial_speed_std: float = 2.0,
                 uncalibrated_inflation: float = 2.0) -> None:
        if not (dt > 0 and math.isfinite(dt)):
            raise ConfigurationError(f"dt must be > 0 (s), got {dt!r}")
        if not 0.0 < level < 1.0:
            raise ConfigurationError(f"level must lie in (0, 1), got {level!r}")
        if int(horizon) < 1 or int(window) < 4 or int(min_history) < 2:
            raise ConfigurationError("horizon must be >= 1, window >= 4, min_history >= 2")
        for name, v in (("prior_accel_std", prior_accel_std),
                        ("prior_measurement_std", prior_measurement_std),
                        ("initial_speed_std", initial_speed_std),
                        ("uncalibrated_inflation", uncalibrated_inflation)):
            if not (v >= 0 and math.isfinite(v)):
                raise ConfigurationError(f"{name} must be a finite number >= 0, got {v!r}")
        self.dt, self.horizon, self.level = float(dt), int(horizon), float(level)
        self.window, self.min_history = int(window), int(min_history)
        self.lag = max(1, round(MOMENT_LAG_TIME / self.dt))
        self.prior_q, self.prior_r = prior_accel_std ** 2, float(prior_measurement_std)
        self.initial_speed_std = float(initial_speed_std)
        self.uncalibrated_inflation = max(1.0, float(uncalibrated_inflation))
        self.chi2 = -2.0 * math.log(1.0 - self.level)          # chi-square(2) quantile
        # the scores are only nearly exchangeable (the noise levels are re-estimated every
        # period): the conformal quantile is taken a quarter of the miss rate higher
        self.calibration_level = self.level + CALIBRATION_MARGIN * (1.0 - self.level)
        d = self.dt
        eye = np.eye(2)
        self.F = np.block([[eye, d * eye], [np.zeros((2, 2)), eye]])
        self.Q1 = np.block([[d ** 3 / 3 * eye, d ** 2 / 2 * eye],
                            [d ** 2 / 2 * eye, d * eye]])    # Cov w for q = 1
        N = self.horizon
        self._Fj = np.empty((N, 4, 4))
        self._Mj = np.empty((N, 4, 4))                        # sum_{i<j} F^i Q1 F^iT
        Fj, Mj = np.eye(4), np.zeros((4, 4))
        for j in range(N):
            Mj = self.F @ Mj @ self.F.T + self.Q1
            Fj = self.F @ Fj
            self._Fj[j], self._Mj[j] = Fj, Mj
        self.reset()

    def reset(self) -> None:
        """Forget every measurement."""
        self.x: np.ndarray | None = None
        self.P = np.zeros((4, 4))
        self._y: deque = deque(maxlen=self.window)
        self._scores: deque = deque(maxlen=self.window)
        self.q, self.r = self.prior_q, self.prior_r
        self._estimated = False

    @property
    def n_measurements(self) -> int:
        """Measurements held (at most ``window``)."""
        return len(self._y)

    @property
    def scores(self) -> np.ndarray:
        """The calibration scores held, shape ``(n,)``."""
        return np.array(self._scores, dtype=float)

    def update(self, y: np.ndarray) -> None:
        """Take the position measured now (m), shape ``(2,)``.

        Raises
        ------
        ShapeError
            If ``y`` is not a finite ``(2,)`` array.
        """
        y = np.asarray(y, dtype=float)
        if y.shape != (2,) or not np.all(np.isfinite(y)):
            raise ShapeError(f"a measured position must be a finite (2,) array, got {y!r}")
        if self.x is None:
            r2 = self.r ** 2
            self.x = np.array([y[0], y[1], 0.0, 0.0])
            v2 = self.initial_speed_std ** 2
            self.P = np.diag([r2, r2, v2, v2])
            self._y.append(y)
            return
        x_pred = self.F @ self.x
        P_pred = self.F @ self.P @ self.F.T + self.q * self.Q1
        S = P_pred[:2, :2] + self.r ** 2 * np.eye(2)
        nu = y - x_pred[:2]
        S_inv = np.linalg.inv(S)
        if self._estimated:   # scores of the prior levels would not be exchangeable
            self._scores.append(math.sqrt(max(float(nu @ S_inv @ nu), 0.0)))
        gain = P_pred[:, :2] @ S_inv
        self.x = x_pred + gain @ nu
        P = P_pred - gain @ P_pred[:2, :]
        self.P = 0.5 * (P + P.T)
        self._y.append(y)
        if len(self._y) - 2 >= self.min_history:
            self.q, self.r = moment_levels(np.asarray(self._y), self.dt, self.lag)
            self._estimated = True

    def inflation(self) -> tuple[float, bool]:
        """Return ``(s, calibrated)`` of the calibration (module docstring, layer 3)."""
        kappa = conformal_quantile(self.scores, self.calibration_level)
        if not math.isfinite(kappa):
            return self.uncalibrated_inflation, False
        return max(1.0, kappa / math.sqrt(self.chi2)), True

    def forecast(self) -> MotionForecast:
        """Return the prediction of stages ``1..N`` from the last measurement.

        Raises
        ------
        ConfigurationError
            Before the first measurement.
        """
        if self.x is None:
            raise ConfigurationError("forecast needs at least one measurement")
        s, calibrated = self.inflation()
        means = self._Fj @ self.x                                     # (N, 4)
        P = np.einsum("jab,bc,jdc->jad", self._Fj, self.P, self._Fj) + self.q * self._Mj
        cov = (s * s) * (P[:, :2, :2] + self.r ** 2 * np.eye(2))
        cov = 0.5 * (cov + np.swapaxes(cov, -1, -2))
        return MotionForecast(means=means[:, :2], covariances=cov, inflation=s,
                              calibrated=calibrated, q=self.q, r=self.r)

    def contains(self, forecast: MotionForecast, y: np.ndarray) -> bool:
        """Whether a measured position ``y`` lies in the one-period set of ``forecast``."""
        d = np.asarray(y, dtype=float) - forecast.means[0]
        return float(d @ np.linalg.solve(forecast.covariances[0], d)) <= self.chi2
