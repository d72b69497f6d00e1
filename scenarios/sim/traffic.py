"""Moving obstacles of a run: their motion in the plant, the robot's measurements, the forecasts.

An obstacle of the scenario with a ``velocity`` moves (``[[obstacles]]``, the interface of
``scenarios/schema/config.py``). At every plant step ``h`` its state ``(p, v)`` follows, per axis,
the exact sampling of the continuous white-noise-acceleration model of intensity
``q = accel_std^2`` (m^2/s^3; a velocity random walk whose change over ``t`` seconds has the
standard deviation ``accel_std sqrt(t * 1 s)``)::

    p+ = p + h v + w_p,   v+ = v + w_v,   Cov (w_p, w_v) = q [[h^3/3, h^2/2], [h^2/2, h]]

so the law over any number of steps does not depend on ``h``. At every MPC instant the robot
measures each moving obstacle's position with independent Gaussian noise of
``measurement_std`` per axis, and its :class:`learning.motion.MotionTracker` (one per
obstacle, never told the velocity, ``accel_std`` or ``measurement_std``) updates and
forecasts the horizon: the :class:`drmpc.ObstacleForecast` of the controllers.

Reproducibility: the motion and the measurements draw from two children of the
``numpy.random.SeedSequence([seed, 2])`` (:func:`traffic_seeds`), a stream the robot's plant
(``[seed, 0]``) and the oracle (``[seed, 1]``) never touch: adding a moving obstacle does not
change the robot's noise draws, and the same seed gives every controller the same motion of
the obstacles (their motion does not depend on the robot).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc.obstacles import ObstacleForecast
from learning.motion import MotionTracker

if TYPE_CHECKING:
    from scenarios.schema.config import Scenario

__all__ = ["PREDICTION_LEVEL", "PRIOR_ACCEL_STD", "PRIOR_MEASUREMENT_STD", "Traffic",
           "build_traffic", "moving_indices", "traffic_seeds"]

_TRAFFIC_STREAM = 2

PREDICTION_LEVEL = 0.9
"""Claimed coverage of each obstacle's learned one-period prediction set (the trackers'
``level``)."""

PRIOR_ACCEL_STD = 1.0
"""The trackers' ``sqrt(q)`` (m/s^2) before they have estimated it (a brisk pedestrian)."""

PRIOR_MEASUREMENT_STD = 0.05
"""The trackers' measurement noise (m) before they have estimated it."""


def moving_indices(scenario: Scenario) -> list[int]:
    """Return the indices in ``scenario.obstacles`` of the obstacles that move."""
    return [i for i, o in enumerate(scenario.obstacles) if o.velocity is not None]


def traffic_seeds(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """Return the generators of the obstacles' motion and of the measurements for ``seed``."""
    motion, measurement = np.random.SeedSequence([int(seed), _TRAFFIC_STREAM]).spawn(2)
    return np.random.default_rng(motion), np.random.default_rng(measurement)


class Traffic:
    """The moving obstacles of one run: positions at every plant step, measurements, forecasts.

    Parameters
    ----------
    scenario : Scenario
        With at least one moving obstacle.
    seed : int
        The run's seed.
    """

    def __init__(self, scenario: Scenario, seed: int) -> None:
        t = scenario.timing
        self.index = moving_indices(scenario)
        obs = [scenario.obstacles[i] for i in self.index]
        self.h, self.m = t.h, t.steps_per_period
        self.radii = np.array([o.radius for o in obs], dtype=float)
        self.p = np.array([o.center for o in obs], dtype=float)            # (K, 2)
        self.v = np.array([o.velocity for o in obs], dtype=float)          # (K, 2)
        self.sqrt_q = np.array([o.accel_std for o in obs], dtype=float)    # (K,)
        self.meas_std = np.array([o.measurement_std for o in obs], dtype=float)
        h = self.h
        # Cholesky factor of [[h^3/3, h^2/2], [h^2/2, h]] (per axis, q = 1)
        l00 = math.sqrt(h ** 3 / 3.0)
        l10 = (h ** 2 / 2.0) / l00
        self._L = (l00, l10, math.sqrt(max(h - l10 * l10, 0.0)))
        self._motion, self._measure = traffic_seeds(seed)
        self.all_centers = np.array([o.center for o in scenario.obstacles],
                                    dtype=float).reshape(-1, 2)
        self._track = [self._frame()]
        self.trackers = [MotionTracker(t.mpc_period, scenario.controller.horizon,
                                       level=PREDICTION_LEVEL,
                                       prior_accel_std=PRIOR_ACCEL_STD,
                                       prior_measurement_std=PRIOR_MEASUREMENT_STD)
                         for _ in obs]
        self.last_measured = np.full_like(self.p, np.nan)

    @property
    def n_moving(self) -> int:
        """Moving obstacles ``K_m``."""
        return len(self.index)

    def _frame(self) -> np.ndarray:
        frame = self.all_centers.copy()
        frame[self.index] = self.p
        return frame

    def advance(self, steps: int) -> None:
        """Move the obstacles ``steps`` plant steps (the period's, after the robot's)."""
        l00, l10, l11 = self._L
        z = self._motion.standard_normal((steps, 2, self.n_moving, 2))
        s = self.sqrt_q[:, None]
        h = self.h
        for k in range(steps):
            z0, z1 = z[k, 0], z[k, 1]
            self.p = self.p + h * self.v + s * (l00 * z0)
            self.v = self.v + s * (l10 * z0 + l11 * z1)
            self._track.append(self._frame())

    def forecast(self) -> Any:
        """Measure every moving obstacle now, update its tracker, return the forecast.

        Returns
        -------
        drmpc.ObstacleForecast
            Centres ``(N, K_m, 2)``, radii ``(K_m,)`` and covariances ``(N, K_m, 2, 2)``
            of the trackers (:meth:`learning.motion.MotionTracker.forecast`).
        """
        noise = self._measure.standard_normal((self.n_moving, 2)) * self.meas_std[:, None]
        y = self.p + noise
        self.last_measured = y
        means, covs = [], []
        for tracker, yk in zip(self.trackers, y, strict=True):
            tracker.update(yk)
            f = tracker.forecast()
            means.append(f.means)
            covs.append(f.covariances)
        return ObstacleForecast(centers=np.stack(means, axis=1), radii=self.radii,
                                covariances=np.stack(covs, axis=1))

    def track(self) -> np.ndarray:
        """Return every obstacle's centre (static ones too) at every plant step so far.

        Shape ``(K + 1, M, 2)`` (m).
        """
        return np.array(self._track)


def build_traffic(scenario: Scenario, seed: int) -> Traffic | None:
    """Return the run's :class:`Traffic`, or None when no obstacle of ``scenario`` moves."""
    return Traffic(scenario, seed) if moving_indices(scenario) else None
