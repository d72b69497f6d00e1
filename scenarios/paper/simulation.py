"""Simulation of the paper's open-loop example: one run with a learner recording every step.

The robot starts at x0 = 0 and executes the paper's wheel plan for ``seconds`` seconds on
the road of :func:`scenarios.sim.zones.paper_zone_map` with ``w`` the mixture of
:func:`scenarios.sim.noise.paper_noise`. A :class:`learning.PLearner` receives every measured
transition; after each update the weights, gamma, the radius and the confidence are
recorded.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from learning import PLearner, unicycle_predictors
from scenarios.errors import ScenarioError
from scenarios.sim.noise import paper_noise
from scenarios.sim.plant import UnicycleParams, UnicyclePlant, paper_wheel_plan
from scenarios.sim.zones import ZoneMap, paper_zone_map

__all__ = ["PaperConfig", "PaperRun", "confidence_sweep", "paper_trajectory", "run_paper"]


@dataclass(frozen=True)
class PaperConfig:
    """Parameters of the reproduction (defaults: the paper's values).

    Attributes
    ----------
    seconds : float
        Simulated time, s (10 s = 10,000 plant steps).
    seeds : tuple of int
        Noise seeds.
    modes : tuple of str
        Learner modes, among ``"default"`` and ``"paper"``.
    T0 : int
        Window length.
    beta, theta : float
        Confidence parameter and gamma slack.
    sigma_w : float
        Standard deviation and subGaussian parameter of w; the learner gets h * sigma_w.
    params : UnicycleParams
        h, r, R.
    T0_sweep : tuple of int
        Window lengths of the confidence figure (eq. "modgua" for several T0).
    sweep_every : int
        Steps between two recorded confidences of the sweep.
    """

    seconds: float = 10.0
    seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    modes: tuple[str, ...] = ("default", "paper")
    T0: int = 300
    beta: float = 0.05
    theta: float = 0.01
    sigma_w: float = 0.5
    params: UnicycleParams = field(default_factory=UnicycleParams)
    T0_sweep: tuple[int, ...] = (30, 100, 300, 1000, 3000)
    sweep_every: int = 10

    def __post_init__(self) -> None:
        if not self.seconds > 0:
            raise ScenarioError(f"seconds must be positive, got {self.seconds}")
        bad = [m for m in self.modes if m not in ("default", "paper")]
        if bad or not self.modes:
            raise ScenarioError(f"modes must be among 'default', 'paper'; got {self.modes}")
        if not self.seeds:
            raise ScenarioError("at least one seed is needed")

    @property
    def steps(self) -> int:
        """Number of plant steps K."""
        return int(round(self.seconds / self.params.h))

    @property
    def sigma(self) -> float:
        """Sigma passed to the learner: that of the additive term h * w."""
        return self.params.h * self.sigma_w


@dataclass(frozen=True, eq=False)
class PaperRun:
    """Record of one open-loop run with one learner.

    Attributes
    ----------
    mode : str
    seed : int
    T0 : int
        Window length of the learner.
    time : numpy.ndarray, shape (K,)
        Time of the recorded state x_{k+1}, s.
    X : numpy.ndarray, shape (K + 1, 3)
        States.
    D : numpy.ndarray, shape (K, 2)
        Wheel speeds, rad/s.
    zone : numpy.ndarray of str, shape (K,)
        Zone of the position x_k that generated transition k.
    alpha, alpha_star : numpy.ndarray, shape (K, 3)
        Learned weights after transition k, and alpha* of that transition's zone.
    gamma, eps, H, eps_hat, confidence : numpy.ndarray, shape (K,)
        Parts of the ambiguity set built after transition k for the next planned input.
    X_plan : numpy.ndarray, shape (K + 1, 3)
        Noise-free trajectory of the plan on a smooth road (the "path plan").
    """

    mode: str
    seed: int
    T0: int
    time: np.ndarray
    X: np.ndarray
    D: np.ndarray
    zone: np.ndarray
    alpha: np.ndarray
    alpha_star: np.ndarray
    gamma: np.ndarray
    eps: np.ndarray
    H: np.ndarray
    eps_hat: np.ndarray
    confidence: np.ndarray
    X_plan: np.ndarray

    @property
    def alpha_error(self) -> np.ndarray:
        """``||alpha - alpha*||_inf`` after each transition, shape (K,)."""
        return np.abs(self.alpha - self.alpha_star).max(axis=1)


def paper_trajectory(config: PaperConfig, seed: int, zones: ZoneMap
                     ) -> tuple[np.ndarray, np.ndarray]:
    """States and inputs of the open loop for ``seed``: ``X`` (K + 1, 3), ``D`` (K, 2).

    The plant's noise is drawn from ``default_rng(seed)``: the same seed gives every learner
    mode the same trajectory.
    """
    plant = UnicyclePlant(config.params, zones, paper_noise(config.sigma_w),
                          np.random.default_rng(seed))
    D = paper_wheel_plan(config.steps, config.params.h)
    return plant.simulate(np.zeros(3), D), D


def run_paper(config: PaperConfig, seed: int, mode: str) -> PaperRun:
    """Run the open-loop example once and record the learner after every transition.

    Parameters
    ----------
    config : PaperConfig
    seed : int
        Seed of the plant's noise (same seed, same trajectory for every mode).
    mode : {"default", "paper"}

    Returns
    -------
    PaperRun
    """
    p = config.params
    zones = paper_zone_map()
    pred = unicycle_predictors(p.h, p.r, p.R)
    X, D = paper_trajectory(config, seed, zones)
    K = D.shape[0]
    plan = UnicyclePlant(p, ZoneMap(()), paper_noise(0.0), np.random.default_rng(0))
    X_plan = np.empty_like(X)
    X_plan[0] = 0.0
    for k in range(K):
        X_plan[k + 1] = plan.mean_step(X_plan[k], D[k])
    learner = PLearner(pred, T0=config.T0, beta=config.beta, theta=config.theta,
                       sigma=config.sigma, mode=mode)
    names = np.empty(K, dtype=object)
    a_star_of = {}
    out = {key: np.empty(K) for key in ("gamma", "eps", "H", "eps_hat", "confidence")}
    alpha = np.empty((K, pred.p))
    alpha_star = np.empty((K, pred.p))
    for k in range(K):
        z = zones.zone_at(X[k, :2])
        name = z.name if z is not None else "outside"
        if name not in a_star_of:
            a_star_of[name] = pred.alpha_star(z.e if z is not None else zones.default_e)
        names[k] = name
        alpha_star[k] = a_star_of[name]
        learner.update(X[k], D[k], X[k + 1], t=k)
        amb = learner.ambiguity_set(D[min(k + 1, K - 1)], t=k + 1)
        alpha[k] = amb.alpha
        out["gamma"][k] = amb.gamma
        out["eps"][k] = amb.eps
        out["H"][k] = amb.H
        out["eps_hat"][k] = amb.radius
        out["confidence"][k] = amb.claimed_confidence
    return PaperRun(mode, seed, config.T0, p.h * np.arange(1, K + 1), X, D, names.astype(str),
                    alpha, alpha_star, X_plan=X_plan, **out)


def confidence_sweep(config: PaperConfig, seed: int, mode: str) -> dict[int, np.ndarray]:
    """Confidence over time for each window length of ``config.T0_sweep``.

    Returns
    -------
    dict
        ``{T0: array (K // sweep_every, 2)}`` of (time s, confidence).
    """
    p = config.params
    X, D = paper_trajectory(config, seed, paper_zone_map())
    pred = unicycle_predictors(p.h, p.r, p.R)
    K = D.shape[0]
    res = {}
    for T0 in config.T0_sweep:
        L = PLearner(pred, T0=T0, beta=config.beta, theta=config.theta, sigma=config.sigma,
                     mode=mode)
        rows = []
        for k in range(K):
            L.update(X[k], D[k], X[k + 1], t=k)
            if (k + 1) % config.sweep_every == 0:
                amb = L.ambiguity_set(D[min(k + 1, K - 1)], t=k + 1)
                rows.append((p.h * (k + 1), amb.claimed_confidence))
        res[T0] = np.array(rows)
    return res
