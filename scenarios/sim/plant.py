"""The plant: any robot model on a zoned road with additive noise (the paper's unicycle fast).

``x+ = f_e(x, d) + h w`` with ``f`` the robot's step (:class:`robots.RobotModel`, e.g. eq.
"unicycle"), ``e`` the road parameter of the zone at the robot's position and ``w`` drawn
from the plant's noise law. Angles are NOT wrapped (the heading is a real number), so that
every quantity computed from consecutive states is continuous.

Noise reproducibility: the plant draws w from its own generator in pre-drawn blocks of
``noise_block`` steps (``noise.sample(rng, noise_block)``) and consumes one row per step,
whichever of :meth:`Plant.step` and :meth:`Plant.simulate` is called. Same seed and same
``noise_block`` therefore give the same noise realization w_0, w_1, ... for every
controller, however the calls are interleaved.

:class:`Plant` steps any robot with ``robot.step(x, d, e, PYMATH)``.
:class:`UnicyclePlant` is its fast path for the unicycle (selected by type in
:func:`scenarios.loop.build.build_plant`): :meth:`UnicyclePlant.simulate` (what the closed loop
calls once per MPC period) computes the same steps on Python floats, in the same operations
in the same order, so its states are bit-identical to repeated ``step`` calls and to the
generic plant (``tests/scenarios/sim/test_plant.py`` checks both) at about a quarter of the cost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from robots.errors import ConfigurationError
from robots.model import RobotModel
from robots.namespace import PYMATH
from robots.unicycle import Unicycle
from scenarios.errors import ScenarioError
from scenarios.sim.noise import Noise
from scenarios.sim.zones import ZoneMap

__all__ = ["Plant", "UnicycleParams", "UnicyclePlant", "paper_wheel_plan"]


@dataclass(frozen=True)
class UnicycleParams:
    """Physical parameters of the differential-drive robot.

    Parameters
    ----------
    h : float
        Plant step, seconds.
    r : float
        Wheel radius, metres.
    R : float
        Distance between the wheels, metres.
    """

    h: float = 1e-3
    r: float = 0.15
    R: float = 0.4
    robot: Unicycle = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "robot", Unicycle(h=self.h, r=self.r, R=self.R))
        except ConfigurationError as exc:
            raise ScenarioError(f"UnicycleParams must be positive, got {self}: {exc}"
                                ) from None


def unicycle_mean_step(params: UnicycleParams, x: np.ndarray, d: np.ndarray,
                       e: np.ndarray) -> np.ndarray:
    """Noise-free step ``f_e(x, d)`` of eq. "unicycle" (:class:`robots.Unicycle`).

    Parameters
    ----------
    params : UnicycleParams
    x : numpy.ndarray, shape (3,)
        State (p_x m, p_y m, theta rad).
    d : numpy.ndarray, shape (2,)
        Wheel speeds (v_l, v_r), rad/s.
    e : numpy.ndarray, shape (2,)
        Road parameter, rad/s.

    Returns
    -------
    numpy.ndarray, shape (3,)
    """
    return params.robot.step(x, d, e, PYMATH)


def paper_wheel_plan(K: int, h: float = 1e-3) -> np.ndarray:
    """Return the paper's wheel plan ``v_l = 10 - 0.5 sin(20 h pi t)``, ``v_r = 10 + ...``.

    Parameters
    ----------
    K : int
        Number of plant steps.
    h : float
        Plant step, seconds.

    Returns
    -------
    numpy.ndarray, shape (K, 2)
        Wheel speeds (v_l, v_r) in rad/s at steps t = 0..K-1.
    """
    s = 0.5 * np.sin(20.0 * h * np.pi * np.arange(K))
    return np.column_stack([10.0 - s, 10.0 + s])


class Plant:
    """Any robot model on a zoned road with additive noise ``h * w``.

    Parameters
    ----------
    robot : robots.RobotModel
        The physical model; :meth:`step` is ``robot.step(x, d, e, PYMATH) + h w``.
    zones : ZoneMap
        Road parameter e as a function of the position ``x[robot.position_components]``.
    noise : Noise
        Law of w (``n = robot.n``); the additive term of a step is ``h * w``.
    rng : numpy.random.Generator
        Source of the noise; the plant is its only consumer.
    noise_block : int, default 1024
        Steps of noise pre-drawn at once (part of the reproducibility contract).
    """

    def __init__(self, robot: RobotModel, zones: ZoneMap, noise: Noise,
                 rng: np.random.Generator, noise_block: int = 1024) -> None:
        if noise.n != robot.n:
            raise ScenarioError(f"the {type(robot).__name__.lower()} needs {robot.n}-dimensional "
                                f"noise, got n={noise.n}")
        if noise_block < 1:
            raise ScenarioError(f"noise_block must be >= 1, got {noise_block}")
        self.robot = robot
        self.h = float(robot.h)
        self.zones = zones
        self.noise = noise
        self.rng = rng
        self.noise_block = int(noise_block)
        self._positions = list(robot.position_components)
        self._block = np.empty((0, robot.n))
        self._rows: list[list[float]] | None = []   # the block as floats (None: not float64)
        self._pos = 0
        self.steps_taken = 0

    def _refill(self) -> None:
        """Draw the next block of noise (the reproducibility contract: one draw per block)."""
        self._block = self.noise.sample(self.rng, self.noise_block)
        self._pos = 0
        # the float rows serve simulate(); h * w of another dtype would round differently
        # from the float64 product, so such a block is left to step()
        is_f64 = isinstance(self._block, np.ndarray) and self._block.dtype == np.float64
        self._rows = self._block.tolist() if is_f64 else None

    def next_noise(self) -> np.ndarray:
        """Return the next w of the realization (advances it), shape ``(n,)``."""
        if self._pos >= self._block.shape[0]:
            self._refill()
        w = self._block[self._pos]
        self._pos += 1
        return w

    def e_at(self, x: np.ndarray) -> np.ndarray:
        """Road parameter at the position of x, shape ``(n_road,)``."""
        return self.zones.e_at(np.asarray(x)[self._positions])

    def mean_step(self, x: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Noise-free next state f(t, x, d) with e of the zone at x's position, ``(n,)``."""
        x = np.asarray(x, dtype=float)
        return self.robot.step(x, np.asarray(d, dtype=float), self.e_at(x), PYMATH)

    def step(self, x: np.ndarray, d: np.ndarray) -> np.ndarray:
        """One plant step ``mean_step(x, d) + h * w``, shape ``(n,)``."""
        self.steps_taken += 1
        return self.mean_step(x, d) + self.h * self.next_noise()

    def simulate(self, x0: np.ndarray, D: np.ndarray) -> np.ndarray:
        """Apply the inputs D step by step from x0.

        Parameters
        ----------
        x0 : numpy.ndarray, shape (n,)
        D : numpy.ndarray, shape (K, n_input)
            Inputs at steps 0..K-1 (wheel speeds, rad/s, for the unicycle).

        Returns
        -------
        numpy.ndarray, shape (K + 1, n)
            States; row 0 is x0.
        """
        D = np.asarray(D, dtype=float)
        n_input = self.robot.n_input
        if D.ndim != 2 or D.shape[1] != n_input:
            raise ScenarioError(f"D must have shape (K, {n_input}), got {D.shape}")
        X = np.empty((D.shape[0] + 1, self.robot.n))
        X[0] = x0
        if D.shape[0]:
            X[1:] = self._steps(X[0].tolist(), D.tolist())
        return X

    def _steps(self, x: list[float], D: list[list[float]]) -> list:
        """Return the states after each input of D from x (:meth:`step`, one by one)."""
        out = []
        state = np.array(x)
        for d in D:
            state = self.step(state, np.array(d))
            out.append(state)
        return out


class UnicyclePlant(Plant):
    """The differential-drive plant on a zoned road: :class:`Plant`'s fast path.

    Parameters
    ----------
    params : UnicycleParams
    zones : ZoneMap
        Road parameter e as a function of position.
    noise : Noise
        Law of w (n = 3); the additive term of a step is ``h * w``.
    rng : numpy.random.Generator
        Source of the noise; the plant is its only consumer.
    noise_block : int, default 1024
        Steps of noise pre-drawn at once (part of the reproducibility contract).
    """

    def __init__(self, params: UnicycleParams, zones: ZoneMap, noise: Noise,
                 rng: np.random.Generator, noise_block: int = 1024) -> None:
        super().__init__(params.robot, zones, noise, rng, noise_block)
        self.params = params
        self.h = params.h

    def e_at(self, x: np.ndarray) -> np.ndarray:
        """Road parameter at the position of x, shape (2,)."""
        return self.zones.e_at(x[:2])

    def mean_step(self, x: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Noise-free next state f(t, x, d) with e of the zone at x[:2], shape (3,)."""
        x = np.asarray(x, dtype=float)
        return unicycle_mean_step(self.params, x, np.asarray(d, dtype=float), self.e_at(x))

    def _steps(self, x: list[float], D: list[list[float]]) -> list[tuple[float, float, float]]:
        """Return the states after each input of D from x: :meth:`step` on Python floats.

        The same floating-point operations as :meth:`step` (``robots.Unicycle.step`` with
        ``ns = PYMATH``, the zone lookup, then ``+ h * w``) in the same order, so the same
        bits, without numpy temporaries. Advances the noise realization by ``len(D)`` rows.
        """
        robot = self.params.robot
        h, r, R = robot.h, robot.r, robot.R
        k1 = 0.5 * r           # body_speeds: u1 = 0.5 r (v_l + v_r + e1)
        k2 = 0.5 * r / R       #              u2 = 0.5 r / R (v_l - v_r + e2)
        hw = self.params.h
        e_xy = self.zones.e_xy
        cos, sin = math.cos, math.sin
        px, py, th = x
        out = []
        for d0, d1 in D:
            if self._pos >= self._block.shape[0]:
                self._refill()
            rows = self._rows
            if rows is None:   # noise of another dtype: the definition, step by step
                nxt = self.step(np.array((px, py, th)), np.array((d0, d1))).tolist()
                px, py, th = nxt
                out.append((px, py, th))
                continue
            w0, w1, w2 = rows[self._pos]
            self._pos += 1
            self.steps_taken += 1
            e0, e1 = e_xy(px, py)
            u1 = k1 * (d0 + d1 + e0)
            u2 = k2 * (d0 - d1 + e1)
            px, py, th = (px + h * cos(th) * u1 + hw * w0, py + h * sin(th) * u1 + hw * w1,
                          th - h * u2 + hw * w2)
            out.append((px, py, th))
        return out
