"""Feeds: what gives a controller its weights ``alpha`` and its ambiguity set.

A feed is chosen once, when the controller is built (:mod:`scenarios.loop.controllers`), and is
the same for every seed. At each MPC instant the closed loop asks it for ``alpha`` and, once
the warm-up period is over, for the ambiguity set; ``learns`` says whether the learner must
see the plant's transitions at all. A feed reads the run's :class:`Sources` (the learner, the
predictors and, for oracles, the true noise) and the :class:`~scenarios.loop.instant.Instant`.

================== ======================== ============================== ======
feed               alpha                    ambiguity set                  learns
================== ======================== ============================== ======
LearnedMeanFeed    the learner's            none (certainty equivalent)    yes
FixedMeanFeed      fixed (smooth road)      none                           no
LearnedSetFeed     the learner's            the learner's, for ``d_held``  yes
OracleFeed         ``alpha*`` of the zone   atoms of the true noise,       no
                                            radius eps(T0, beta) of the
                                            Lemma, the noise's standard
                                            deviation, no parameter set
================== ======================== ============================== ======

A new feed is any object with the three members of :class:`Feed`; give it a
``for_scenario(scenario)`` constructor and name it in a :class:`ControllerSpec
<scenarios.loop.controllers.ControllerSpec>`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Protocol

import numpy as np

from drmpc.ambiguity import SimpleAmbiguity
from learning.radius import eps_lemma
from scenarios.loop.build import build_noise, learner_sigma
from scenarios.loop.instant import Instant
from scenarios.schema.robot_kinds import robot_of

if TYPE_CHECKING:
    from scenarios.schema.config import Scenario

__all__ = ["SMOOTH_ROAD_ALPHA", "Feed", "FixedMeanFeed", "LearnedMeanFeed", "LearnedSetFeed",
           "OracleFeed", "Sources", "Truth", "set_residuals"]

SMOOTH_ROAD_ALPHA = (1.0, 0.0, 0.0)
"""Weights of the smooth-road model ``f^(1)`` (``e^(1) = (0, 0)``) among the paper's three."""


@dataclass(frozen=True)
class Truth:
    """What only the simulation knows: the law of the noise, and a generator to draw it.

    Attributes
    ----------
    noise : scenarios.sim.noise.Noise
        Law of ``w`` (the plant adds ``h * w``).
    rng : numpy.random.Generator
        The oracle's own stream (``scenarios.loop.build.oracle_rng``), independent of the
        plant's noise, so that feeding an oracle does not change the realization.
    h : float
        Plant step, seconds.
    """

    noise: Any
    rng: np.random.Generator
    h: float

    def residuals(self, T: int) -> np.ndarray:
        """Draw ``T`` one-step residuals ``h * w`` of the true law, shape ``(T, n)``, m."""
        return self.h * np.asarray(self.noise.sample(self.rng, T), dtype=float)


@dataclass(frozen=True)
class Sources:
    """What a feed may read during one run (built by the loop for each run).

    Attributes
    ----------
    learner : learning.PLearner
        The run's learner (updated only if the feed ``learns``).
    predictors : learning.PredictorSet
        The predictors ``f^(i)`` of the learner.
    truth : Truth
    """

    learner: Any
    predictors: Any
    truth: Truth


class Feed(Protocol):
    """Where a controller's ``alpha`` and ambiguity set come from."""

    learns: bool
    """Whether the learner is updated with every plant transition of the run."""

    def alpha(self, now: Instant, run: Sources) -> np.ndarray:
        """Weights ``alpha`` of the model given to the controller, shape ``(p,)``."""
        ...

    def ambiguity(self, now: Instant, run: Sources) -> Any:
        """Ambiguity set given to the controller (``drmpc.AmbiguityLike``), or None."""
        ...


@dataclass(frozen=True)
class LearnedMeanFeed:
    """The learner's ``alpha``, no ambiguity set: a certainty-equivalent controller."""

    learns: ClassVar[bool] = True

    @classmethod
    def for_scenario(cls, scenario: Scenario) -> LearnedMeanFeed:
        """Return the feed (it has no setting)."""
        return cls()

    def alpha(self, now: Instant, run: Sources) -> np.ndarray:
        """Return the learner's current weights."""
        return run.learner.alpha

    def ambiguity(self, now: Instant, run: Sources) -> None:
        """Return None."""
        return None


@dataclass(frozen=True)
class FixedMeanFeed:
    """A fixed ``alpha``, no ambiguity set, no learning (the only fixed alpha of the loop).

    Attributes
    ----------
    weights : tuple of float
        The ``alpha`` given at every instant (default: the smooth-road model).
    """

    weights: tuple[float, ...] = SMOOTH_ROAD_ALPHA
    learns: ClassVar[bool] = False

    @classmethod
    def for_scenario(cls, scenario: Scenario) -> FixedMeanFeed:
        """Return the smooth-road feed, ``alpha = (1, 0, 0)``."""
        return cls()

    def alpha(self, now: Instant, run: Sources) -> np.ndarray:
        """Return ``weights`` as an array."""
        return np.array(self.weights, dtype=float)

    def ambiguity(self, now: Instant, run: Sources) -> None:
        """Return None."""
        return None


@dataclass(frozen=True)
class LearnedSetFeed:
    """The learner's ``alpha`` and its ambiguity set, built for the held input.

    The lag, a deliberate choice: the learner's radius ``eps_hat = eps + gamma H(d)``
    depends on the input ``d`` of the transition it describes, but the controller chooses
    that input only after it has been given the set. This feed asks for the set of the
    input held over the period that just ended, ``now.d_held`` (:meth:`set_input`), at the
    measured state ``now.x``. The residual atoms do not depend on ``d``; the centre does,
    but ``drmpc`` uses only the residuals and the radius. What the lag costs, measured on
    ``three_zones``, seed 0 (radius for ``d_held`` against the radius for the ``d`` then
    chosen, at every instant): nothing in the default mode, where ``H`` is built on
    differences of predictors, which for the unicycle do not depend on ``d`` (relative
    difference below 1e-12); in paper mode a median relative difference of 1e-4, at most
    3.1 % (240 instants). ``tests/scenarios/loop/test_closed_loop.py`` checks both.
    """

    learns: ClassVar[bool] = True

    @classmethod
    def for_scenario(cls, scenario: Scenario) -> LearnedSetFeed:
        """Return the feed (it has no setting)."""
        return cls()

    @staticmethod
    def set_input(now: Instant) -> np.ndarray:
        """Return the input the set is built for: the held one, ``now.d_held`` (see above)."""
        return now.d_held

    def alpha(self, now: Instant, run: Sources) -> np.ndarray:
        """Return the learner's current weights."""
        return run.learner.alpha

    def ambiguity(self, now: Instant, run: Sources) -> Any:
        """Return ``learner.ambiguity_set(d_held, x)``, a ``learning.AmbiguitySet``."""
        return run.learner.ambiguity_set(self.set_input(now), x=now.x)


@dataclass(frozen=True)
class OracleFeed:
    """``alpha*`` of the current zone and a set of atoms drawn from the true noise.

    The oracle knows the law of the noise and the true weights: its set carries the noise's
    per-component standard deviation as ``sigma`` (times ``h``: the plant adds ``h w``), so
    that the calibrated constructions of ``drmpc.risk`` use the true spread, and no
    parameter set (no model error).

    Attributes
    ----------
    T0 : int
        Number of atoms (the learner's window length, so the two sets are comparable).
    radius : float
        ``eps(T0, beta)`` of Lemma "perfectenv" for the noise's sub-Gaussian parameter, m.
    sigma : float or None
        ``h`` times the noise's per-component standard deviation, m (``None``: unknown).
    """

    T0: int
    radius: float
    sigma: float | None = None
    learns: ClassVar[bool] = False

    @classmethod
    def for_scenario(cls, scenario: Scenario) -> OracleFeed:
        """Return the feed with the learner's ``T0`` and the Lemma's radius for its beta, sigma."""
        T0, n = scenario.learner.T0, robot_of(scenario).n
        return cls(T0=T0, radius=eps_lemma(T0, scenario.learner.beta, learner_sigma(scenario),
                                           n),
                   sigma=scenario.timing.h * build_noise(scenario.noise, n).std)

    def alpha(self, now: Instant, run: Sources) -> np.ndarray:
        """Return ``alpha*`` of the zone the robot is in."""
        return now.alpha_star

    def ambiguity(self, now: Instant, run: Sources) -> Any:
        """Return ``T0`` residuals ``h * w`` of the true law, the Lemma's radius and ``sigma``."""
        return SimpleAmbiguity(residuals=run.truth.residuals(self.T0), radius=self.radius,
                               sigma=self.sigma)


def set_residuals(ambiguity: Any) -> np.ndarray:
    """Return the one-step residual atoms of an ambiguity set, shape ``(T, n)``, state units.

    ``rho_k = x_{k+1} - sum_i alpha_i f^(i)_k``: the set's ``residuals`` (the
    ``drmpc.AmbiguityLike`` seam).
    """
    return np.asarray(ambiguity.residuals, dtype=float)
