"""A run's risk ledger: a budget ``delta`` for a whole run, spent where a constraint can bind.

A user states "at most ``delta`` of the runs with any violation"; the chance constraints of
the MPC are per instant and per constraint. The union bound turns one into the other: if at
instant ``t`` the stage-1 constraint ``k`` is violated with probability at most
``c_{t,k}`` given the past, then

    P(some violation at some period end of the run) <= E[ sum_t sum_k c_{t,k} ],

so a run whose *charges* ``c_t = sum_k c_{t,k}`` never sum to more than ``delta`` keeps the
promise at the instants the constraints are imposed (``docs/formulation.md`` section 4.9 says
what that covers and what it does not). The ledger is the bookkeeping of that sum, in the
line of risk allocation (Ono and Williams 2008; Blackmore, Ono and Williams 2011) done online
with a remaining-risk recursion (as in Wang and Gros 2021):

* **Allocation** (:meth:`RiskLedger.allocate`): the per-instant rate is the remaining risk
  over the instants still expected to need it, ``rate_t = R_t / max(n_t, reserve * n, 1)``;
  ``n`` is the number of instants at which a stage-1 constraint is expected within reach
  (``instants``), ``n_t`` what is left of it. At stage ``j`` the rate is shared by the
  constraints within reach of the plan there (gap at the linearization point at most
  ``reach``): ``beta_jk = max(rate_t / k_j, floor)``, ``k_j >= 1`` their number. A constraint
  out of reach gets the same level (it cannot bind; its charge is what its gap implies,
  about zero). Every level is in ``[floor, cap]``: never 0, so no margin is infinite.
* **Charge** (:meth:`RiskLedger.charge`): after the solve, what the plan actually risks at
  stage 1 (for the split constructions, the tail probability at the plan's gap,
  :func:`charge_split`; a plan that rides a constraint is charged its level, one far from
  it about nothing, one whose margin gave way more than its level).
* **Recursion**: ``R_{t+1} = max(R_t - c_t, 0)``; ``n_{t+1} = n_t - 1`` if a stage-1
  constraint was within reach, else ``n_t``. What an instant did not spend stays in ``R``
  and raises the later rates (carry-over). Since ``rate_t <= R_t / (reserve n)``, an
  instant charged at most its allocation leaves ``R_{t+1} >= (1 - k / (reserve n)) R_t``:
  the budget decays geometrically and never reaches 0 by allocation alone, so every later
  instant has a positive level (recursive feasibility of the allocation).
* **Exhaustion**: a charge above the allocation (a margin that gave way) can use the budget
  up. When ``R_t <= floor`` the ledger is *exhausted*: every constraint gets ``floor``, the
  smallest per-step risk, for the rest of the run. Nothing becomes a hard constraint: the
  margins at ``floor`` give way before the physical constraints as always
  (``docs/formulation.md`` section 7), and the run's record says that its promise no longer
  holds (``overspent``).

The objects are immutable and do no I/O: :class:`RiskLedger` is the policy,
:class:`LedgerState` the state after each instant, :class:`Allocation` one instant's levels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from drmpc.errors import ConfigurationError
from robots.validation import integer, real

__all__ = ["DEFAULT_REACH", "DEFAULT_RESERVE", "Allocation", "LedgerState", "RiskLedger",
           "charge_split", "tail_probability"]

DEFAULT_REACH = 0.1
"""Gap (m) between a stage's linearization point and a constraint below which the constraint
counts as within reach (it may bind at that stage): an MPC period moves the robot 7.5 cm at
1.5 m/s, and a new plan's stage 1 lies within a few millimetres of the shifted previous
plan's (the rate limits)."""

DEFAULT_RESERVE = 0.25
"""Smallest fraction of the expected instants kept in the denominator of the rate: no
instant is given more than ``R_t / (reserve * instants)``."""


@dataclass(frozen=True)
class LedgerState:
    """The ledger after some instants of a run.

    Attributes
    ----------
    remaining : float
        Risk ``R_t`` not yet charged (probability).
    instants_left : int
        Instants with a constraint within reach still expected, ``n_t``.
    spent : float
        Total charged so far (may exceed ``delta``: see ``overspent``).
    instant : int
        Instants charged so far.
    exhausted : bool
        Whether ``remaining <= floor``: every level is ``floor`` from now on.
    """

    remaining: float
    instants_left: int
    spent: float = 0.0
    instant: int = 0
    exhausted: bool = False


@dataclass(frozen=True, eq=False)
class Allocation:
    """The levels of one instant.

    Attributes
    ----------
    beta : numpy.ndarray
        Level of each stage constraint, shape ``(N, K)``, in ``[floor, cap]``.
    in_reach : numpy.ndarray
        Whether each stage constraint is within reach, shape ``(N, K)`` (bool).
    rate : float
        The instant's rate ``rate_t`` before it is shared (probability).
    exhausted : bool
        Whether the levels are the floor because the budget is used up.
    """

    beta: np.ndarray
    in_reach: np.ndarray
    rate: float
    exhausted: bool

    @property
    def stage1_in_reach(self) -> int:
        """Number of stage-1 constraints within reach."""
        return int(np.count_nonzero(self.in_reach[0])) if self.in_reach.size else 0


@dataclass(frozen=True)
class RiskLedger:
    """The allocation policy of a run budget (see the module docstring).

    Attributes
    ----------
    delta : float
        Run budget: the admissible probability that a run has any violation, in (0, 1).
    instants : int
        Expected number of MPC instants of the run at which a stage-1 constraint is within
        reach (>= 1); an estimate (``scenarios.loop.run_instants.expected_instants`` counts them
        along the reference path). Too small: the budget is spent early and the later
        instants get less; too large: some of it is left unspent at the goal.
    reach : float
        Gap (m) below which a constraint counts as within reach (:data:`DEFAULT_REACH`).
    floor : float or None
        Smallest per-step level, in (0, delta]; ``None``: ``delta / 1000``.
    cap : float
        Largest per-step level, in (floor, 1) (default 0.5).
    reserve : float
        :data:`DEFAULT_RESERVE`, in (0, 1].
    """

    delta: float
    instants: int
    reach: float = DEFAULT_REACH
    floor: float | None = None
    cap: float = 0.5
    reserve: float = DEFAULT_RESERVE

    def __post_init__(self) -> None:
        real(self.delta, "run_risk", low=0.0, low_open=True, high=1.0)
        if self.delta >= 1.0:
            raise ConfigurationError(f"run_risk must lie in (0, 1), got {self.delta}")
        object.__setattr__(self, "instants", integer(self.instants, "run_instants", low=1))
        real(self.reach, "reach (m)", low=0.0)
        floor = self.delta / 1000.0 if self.floor is None else real(self.floor, "floor")
        if not 0.0 < floor <= self.delta:
            raise ConfigurationError(f"floor must lie in (0, run_risk], got {floor}")
        object.__setattr__(self, "floor", float(floor))
        real(self.cap, "cap", low=0.0, low_open=True, high=1.0)
        if not floor < self.cap < 1.0:
            raise ConfigurationError(f"cap must lie in (floor, 1), got {self.cap}")
        real(self.reserve, "reserve", low=0.0, low_open=True, high=1.0)

    @property
    def level_floor(self) -> float:
        """The smallest level handed out (``floor`` as built: a float)."""
        return float(self.floor if self.floor is not None else self.delta / 1000.0)

    def start(self) -> LedgerState:
        """Return the state before the first instant: ``R_0 = delta``, ``n_0 = instants``."""
        return LedgerState(remaining=float(self.delta), instants_left=int(self.instants))

    def rate(self, state: LedgerState) -> float:
        """Return ``R_t / max(n_t, reserve * instants, 1)`` within ``[floor, cap]``."""
        if state.exhausted:
            return self.level_floor
        denominator = max(float(state.instants_left), self.reserve * self.instants, 1.0)
        return float(min(max(state.remaining / denominator, self.level_floor), self.cap))

    def allocate(self, state: LedgerState, gaps: np.ndarray) -> Allocation:
        """Return the levels of every stage constraint at this instant.

        Parameters
        ----------
        state : LedgerState
        gaps : numpy.ndarray
            Gap ``b_jk - a_jk . p_j`` (m) of each stage constraint at the linearization
            point, shape ``(N, K)`` (negative: the point violates it).

        Returns
        -------
        Allocation
            Does not change ``state`` (an instant may be linearized several times).
        """
        gaps = np.asarray(gaps, dtype=float)
        if gaps.ndim != 2:
            raise ConfigurationError(f"gaps must have shape (N, K), got {gaps.shape}")
        in_reach = ~(gaps > self.reach)          # NaN counts as within reach
        rate = self.rate(state)
        if state.exhausted:
            beta = np.full(gaps.shape, self.level_floor)
        else:
            shared = np.maximum(np.count_nonzero(in_reach, axis=1), 1)[:, None]
            beta = np.clip(rate / shared, self.level_floor, self.cap) * np.ones(gaps.shape)
        return Allocation(beta=beta, in_reach=in_reach, rate=rate, exhausted=state.exhausted)

    def charge(self, state: LedgerState, allocation: Allocation, cost: float) -> LedgerState:
        """Return the state after an instant that risked ``cost``.

        Parameters
        ----------
        state : LedgerState
        allocation : Allocation
            The instant's allocation (its stage-1 reach decides whether ``n_t`` counts down).
        cost : float
            The instant's charge ``c_t`` (probability, >= 0; a non-finite charge counts as
            the sum of the stage-1 levels of the constraints within reach, or the rate).

        Returns
        -------
        LedgerState
        """
        cost = float(cost)
        if not math.isfinite(cost):
            within = allocation.beta[0][allocation.in_reach[0]]
            cost = float(within.sum()) if within.size else allocation.rate
        cost = min(max(cost, 0.0), 1.0)
        remaining = max(state.remaining - cost, 0.0)
        left = state.instants_left - (1 if allocation.stage1_in_reach else 0)
        return replace(state, remaining=remaining, instants_left=max(left, 0),
                       spent=state.spent + cost, instant=state.instant + 1,
                       exhausted=state.exhausted or remaining <= self.level_floor)

    def overspent(self, state: LedgerState) -> bool:
        """Whether the run has been charged more than ``delta`` (its promise is void)."""
        return state.spent > self.delta * (1.0 + 1e-12)


def tail_probability(tail: str, x: np.ndarray) -> np.ndarray:
    """Upper bound of ``P(nu > x s)`` for the noise model ``tail`` (inverse of ``tail_factor``).

    Parameters
    ----------
    tail : {"gaussian", "subgaussian", "chebyshev"}
        ``"gaussian"``: ``1 - Phi(x)``; ``"subgaussian"``: ``exp(-x^2/2)`` for ``x > 0``;
        ``"chebyshev"``: Cantelli's ``1/(1 + x^2)`` for ``x > 0``; 1 for ``x <= 0`` in the
        last two.
    x : numpy.ndarray
        Thresholds in units of the standard deviation bound ``s``.

    Returns
    -------
    numpy.ndarray
        In ``[0, 1]``, the shape of ``x``.
    """
    x = np.asarray(x, dtype=float)
    if tail == "gaussian":     # 1 - Phi(x) = erfc(x / sqrt 2) / 2, without importing scipy
        upper = [0.5 * math.erfc(v / math.sqrt(2.0)) for v in x.ravel().tolist()]
        return np.array(upper, dtype=float).reshape(x.shape)
    pos = np.maximum(x, 0.0)
    if tail == "subgaussian":
        return np.where(x > 0, np.exp(-0.5 * pos * pos), 1.0)
    if tail == "chebyshev":
        return np.where(x > 0, 1.0 / (1.0 + pos * pos), 1.0)
    raise ConfigurationError(f"unknown tail {tail!r}")


def charge_split(gaps: np.ndarray, model: np.ndarray, noise_std: np.ndarray,
                 model_levels: np.ndarray | float, tail: str) -> float:
    """Charge of one instant under a split construction (model-error set + noise tail).

    A violation of stage-1 constraint ``k`` needs the true weights outside the learner's
    ellipsoid at some level ``L`` or the period noise above the plan's gap less that
    ellipsoid's model margin, ``g_k - r_k(L)``: probability at most
    ``L + tail((g_k - r_k(L)) / s_k)`` for every ``L``. The ellipsoids of one set are nested
    (a smaller level, a larger ellipsoid), so with a level ``L_k`` chosen for each ``k`` the
    model events of all ``k`` are one event, the ellipsoid at the largest ``L_k`` failing:

        c_t = max_k L_k + sum_k tail((g_k - r_k(L_k)) / s_k),

    valid for any choice; each ``L_k`` is the candidate (of ``model_levels``) that makes its
    own term smallest. A plan that rides constraint ``k`` at its allocated level is charged
    about that level; one far from it (a small ``L`` covers it) about nothing.

    Parameters
    ----------
    gaps : numpy.ndarray
        Gap of the planned stage-1 position to each physical bound (m), shape ``(K,)``.
    model : numpy.ndarray
        Model-error margins ``r_k(L_i)`` (m) at each candidate level, shape ``(I, K)`` (or
        ``(K,)`` for one candidate).
    noise_std : numpy.ndarray
        Standard deviation bounds ``s_k`` of the period noise along each normal (m),
        shape ``(K,)``.
    model_levels : numpy.ndarray or float
        The candidate levels ``L_i``, shape ``(I,)`` (0 and zero margins: no model-error
        term, the oracle's rule).
    tail : str
        Noise tail of :func:`tail_probability`.

    Returns
    -------
    float
        ``c_t`` in ``[0, 1]`` (NaN if an input is NaN).
    """
    gaps = np.asarray(gaps, float)
    s = np.asarray(noise_std, float)
    levels = np.atleast_1d(np.asarray(model_levels, float))
    model = np.asarray(model, float).reshape(levels.size, -1)
    if gaps.size == 0:
        return 0.0
    excess = gaps[None, :] - model                                  # (I, K)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.where(s > 0, excess / np.where(s > 0, s, 1.0),
                     np.where(excess >= 0, np.inf, -np.inf))
    noise = tail_probability(tail, x)                               # (I, K)
    if np.isnan(noise).any():
        return math.nan
    best = np.argmin(levels[:, None] + noise, axis=0)               # (K,)
    k = np.arange(gaps.size)
    return float(min(np.max(levels[best]) + np.sum(noise[best, k]), 1.0))
