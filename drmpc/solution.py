"""The one result type of every controller's ``solve``."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

__all__ = ["CONSTRAINT_LEVELS", "MPCSolution", "SOLVED_STATUSES", "constraint_level"]

#: Statuses whose plan comes from the optimizer (the others come from :mod:`drmpc.fallback`).
SOLVED_STATUSES = ("optimal", "optimal_inaccurate", "soft")

#: Values of ``MPCSolution.constraint_level``, from best to worst (``"none"``: a fallback).
CONSTRAINT_LEVELS = ("tightened", "physical", "violated", "none")


def constraint_level(slack: np.ndarray, slack_physical: np.ndarray, tol: float) -> str:
    """Which level of the stage constraints a plan keeps.

    Parameters
    ----------
    slack : numpy.ndarray
        Slacks ``s^t`` of the tightened constraints (m), any shape.
    slack_physical : numpy.ndarray
        Slacks ``s^p`` of the physical constraints (m), same shape.
    tol : float
        A slack above this (m) counts as used (``MPCConfig.slack_tol``).

    Returns
    -------
    str
        ``"violated"`` if a physical slack exceeds ``tol``, else ``"physical"`` if a tightened
        slack does, else ``"tightened"``.
    """
    if slack_physical.size and float(slack_physical.max()) > tol:
        return "violated"
    if slack.size and float(slack.max()) > tol:
        return "physical"
    return "tightened"


@dataclass(frozen=True)
class MPCSolution:
    """Outcome of one controller call.

    Attributes
    ----------
    status : str
        ``"optimal"``: solved, all slacks zero; ``"optimal_inaccurate"``: solver reached
        reduced accuracy, slacks zero; ``"soft"``: solved but some constraint slack exceeds
        ``MPCConfig.slack_tol`` (the hard problem was infeasible or nearly so);
        ``"fallback_shift"``: solver failed (or the ambiguity set gave a non-finite
        tightening, e.g. an infinite radius), the previous plan shifted by one period is used;
        ``"fallback_brake"``: solver failed and no previous plan exists, wheel speeds move to
        zero within the rate limits.
    d : numpy.ndarray
        Input to apply now (wheel speeds, rad/s, for the unicycle), shape ``(n_input,)``.
    plan_x : numpy.ndarray
        Planned states ``x_0..x_N``, shape ``(N + 1, n)``.
    plan_d : numpy.ndarray
        Planned inputs ``d_0..d_{N-1}``, shape ``(N, n_input)``; a fallback plan respects the
        input bounds and the rate limit relative to the last input.
    cost : float
        Objective value of the convex (or nonlinear) problem; ``nan`` for a fallback.
    solve_time : float
        Solver-only wall time of this solve (s): the wall time of the Clarabel call(s), or
        IPOPT's ``t_wall_total`` (``RawSolve.solve_time``); ``nan`` if
        unavailable.
    iterations : int
        Solver iterations (``-1`` if unavailable).
    wall_time : float
        End-to-end time of ``solve`` (linearization, tightening, solve, extraction) (s).
    max_slack : float
        Largest constraint slack of either level (m); ``nan`` for a fallback.
    fallback : str or None
        ``None``, ``"shift"`` or ``"brake"``.
    tightening : numpy.ndarray
        Margins ``tau_jk`` subtracted from the constraint offsets (m), shape ``(N, K)``.
    stage1_normals : numpy.ndarray
        Unit normals of the stage-1 constraints, shape ``(K, 2)``: the obstacles' tangent
        half-spaces at the linearization point, then the road edges.
    stage1_offsets : numpy.ndarray
        Offsets (m) of the constraints imposed on the planned (mean) robot centre at the next
        MPC instant, ``normal . pbar_1 <= offset``, body radius and tightening included, shape
        ``(K,)``. The chance constraint on the realized centre ``p_1`` is
        ``P(normal . p_1 <= offset + tightening[0]) >= 1 - beta``, so the closed loop counts
        ``normal . p_1 > stage1_offsets + tightening[0]`` as a violation (for
        :class:`~drmpc.NominalMPC` the tightening is zero).
    solver_status : str
        The solver's own status string (e.g. Clarabel's ``"Solved"``); empty when no solver
        ran (a non-finite linearization or tightening) or the solver raised.
    message : str
        Why a fallback happened (empty otherwise): ``"solver returned '<status>'"``,
        ``"solver raised: <error>"`` or ``"solver not called: <reason>"``.
    cpu_time : float
        CPU time of the calling thread spent in ``solve`` (s, ``time.thread_time``), immune
        to descheduling on a loaded machine, unlike ``wall_time``.
    scp_solves : int
        Convex solves of this call (``MPCConfig.scp_iterations`` bounds it; 1 for the
        nonlinear controller); ``solve_time`` and ``iterations`` are their sums.
    constraint_level : str
        Which level of the stage constraints the whole plan keeps (:data:`CONSTRAINT_LEVELS`):
        ``"tightened"`` (every risk-tightened constraint holds), ``"physical"`` (a margin gave
        way, every untightened constraint holds), ``"violated"`` (an untightened constraint
        gave way: the least violation the model allows) or ``"none"`` (a fallback plan).
    stage1_level : str
        The same for the stage-1 constraints only (the ones the plant tests next).
    slack : numpy.ndarray
        Slacks ``s^t`` of the first level (how much of each margin gave way, at most
        ``tightening``) (m), shape ``(N, K)`` (NaN for a fallback).
    slack_physical : numpy.ndarray
        Slacks ``s^p`` of the second level (how far beyond the physical bound) (m), shape
        ``(N, K)``.
    tightening_parts : mapping of str to numpy.ndarray
        What ``tightening`` is made of, each ``(N, K)`` (m): ``"model"`` and ``"noise"`` for
        the split constructions of :mod:`drmpc.risk` (and ``"noise_std"``, the standard
        deviation bound ``s`` they multiply); empty otherwise.
    solver_cpu_time : float
        CPU time of the calling thread in the solver call(s) of this solve (s,
        ``time.thread_time`` around each call; summed over the SCP solves): the part of
        ``cpu_time`` the solver takes. ``nan`` if no solver ran.
    ledger : mapping of str to float or None
        With a run budget (``MPCConfig.run_risk``), the risk ledger at this instant
        (:meth:`drmpc.DRMPC.ledger_record`): ``rate``, ``beta_min``, ``beta_max`` (stage-1
        levels), ``in_reach`` (stage-1 constraints within reach), ``charge`` (what this
        instant risked), ``remaining``, ``spent``, ``instants_left``, ``exhausted`` (0 or
        1); ``None`` in the per-step mode.
    """

    status: str
    d: np.ndarray
    plan_x: np.ndarray
    plan_d: np.ndarray
    cost: float
    solve_time: float
    iterations: int
    wall_time: float
    max_slack: float
    fallback: str | None
    tightening: np.ndarray
    stage1_normals: np.ndarray
    stage1_offsets: np.ndarray
    solver_status: str = ""
    message: str = ""
    cpu_time: float = math.nan
    scp_solves: int = 1
    constraint_level: str = "none"
    stage1_level: str = "none"
    slack: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    slack_physical: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    tightening_parts: Mapping[str, np.ndarray] = field(default_factory=dict)
    solver_cpu_time: float = math.nan
    ledger: Mapping[str, float] | None = None

    @property
    def solved(self) -> bool:
        """Whether the plan comes from the optimizer rather than a fallback."""
        return self.status in SOLVED_STATUSES
