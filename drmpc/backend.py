"""The contract between the controllers and their solver backends.

A controller (:mod:`drmpc.controllers`) prepares one :class:`StepData` per call; a backend
(:class:`Backend`: the direct Clarabel QP, the cvxpy reference problems, the IPOPT NLP) turns
it into one :class:`RawSolve`. Both are keyword-only frozen dataclasses; the failed cases have
named constructors. The cost every backend minimizes is :class:`drmpc.cost.MPCCost`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from drmpc.horizon import StageAmbiguity
from drmpc.model import Linearization
from drmpc.warm_start import WarmStart

__all__ = ["Backend", "RawSolve", "StepData", "Tightening"]


@dataclass(frozen=True, kw_only=True)
class Tightening:
    """What a controller's risk layer gives the backend.

    Attributes
    ----------
    tau : numpy.ndarray
        Margins ``tau_jk`` (m) subtracted from the constraint offsets, shape ``(N, K)``.
    stage_ambiguity : StageAmbiguity or None
        The stage error atoms and radii the margins come from (``None`` for a controller
        without ambiguity set or a construction without atoms); a backend that reformulates
        the chance constraints itself (the conic form) reads them.
    parts : mapping of str to numpy.ndarray
        What the margins are made of, each ``(N, K)`` (m), e.g. ``{"model": r, "noise": q s}``
        for the split construction (:mod:`drmpc.risk`); empty when not split.
    """

    tau: np.ndarray
    stage_ambiguity: StageAmbiguity | None = None
    parts: Mapping[str, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True, kw_only=True)
class StepData:
    """Everything a backend needs for one solve.

    Attributes
    ----------
    x0 : numpy.ndarray
        Measured state, shape ``(n,)``.
    alpha : numpy.ndarray
        Weights of the model used, shape ``(p,)`` (the nonlinear backend's dynamics).
    lin : Linearization
        LTV model along the nominal plan (the convex backends' dynamics; the nonlinear
        backend's default initial guess).
    reference : numpy.ndarray
        Positions to track at stages 1..N (m), shape ``(N, 2)``.
    heading : numpy.ndarray or None
        Headings to track at stages 1..N (rad), shape ``(N,)``; ``None`` for a robot without
        heading.
    d_prev : numpy.ndarray
        Input applied in the last period, shape ``(n_input,)``.
    normals : numpy.ndarray
        Constraint normals, shape ``(N, K, 2)``.
    offsets : numpy.ndarray
        Untightened offsets (m), body radius included, shape ``(N, K)``.
    tightening : Tightening
        Margins; the backends impose the tightened constraints ``normals . p_j <= offsets -
        tau + s^t`` and the physical ones ``normals . p_j <= offsets + s^p``
        (:mod:`drmpc.layout`).
    warm_start : WarmStart or None
        An initial guess given by the caller (used by the nonlinear backend).
    """

    x0: np.ndarray
    alpha: np.ndarray
    lin: Linearization
    reference: np.ndarray
    heading: np.ndarray | None
    d_prev: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray
    tightening: Tightening
    warm_start: WarmStart | None = None

    @property
    def tau(self) -> np.ndarray:
        """Shortcut for ``tightening.tau`` (m), shape ``(N, K)``."""
        return self.tightening.tau


@dataclass(frozen=True, kw_only=True)
class RawSolve:
    """What a backend returns.

    Attributes
    ----------
    ok : bool
        Whether the plan is usable.
    status : str
        ``"optimal"`` or ``"optimal_inaccurate"`` when ``ok``; otherwise ``"failed"`` (the
        solver ran and did not solve), ``"solver_error"`` (the solver raised) or
        ``"not_called"`` (the data were not usable).
    solver_status : str
        The solver's own status string; empty when no solver status exists.
    reason : str
        Why no solver status exists: the data problem (``"not_called"``) or the error
        message (``"solver_error"``); empty otherwise.
    X : numpy.ndarray or None
        States ``x_0..x_N``, shape ``(N + 1, n)``.
    D : numpy.ndarray or None
        Inputs, shape ``(N, n_input)``.
    slack : numpy.ndarray or None
        Slacks ``s^t`` of the tightened constraints (m), shape ``(N, K)``.
    slack_physical : numpy.ndarray or None
        Slacks ``s^p`` of the physical constraints (m), shape ``(N, K)``.
    cost : float
        Objective value.
    solve_time : float
        Solver-only wall time (s): the solver's own figure where it is sound (IPOPT's
        ``t_wall_total``, Clarabel's ``solve_time`` of a freshly built solver), else the wall
        time measured around the solver call (a reused Clarabel solver, whose own
        ``solve_time`` grows from solve to solve, see ``docs/benchmarks.md``); ``nan`` if
        unavailable.
    iterations : int
        Solver iterations (``-1`` if unknown).
    solver_cpu_time : float
        CPU time of the calling thread in the solver call(s) of this solve (s,
        ``time.thread_time`` around the call, the data updates excluded); ``nan`` if no solver
        ran.
    """

    ok: bool
    status: str
    solver_status: str = ""
    reason: str = ""
    X: np.ndarray | None = None
    D: np.ndarray | None = None
    slack: np.ndarray | None = None
    slack_physical: np.ndarray | None = None
    cost: float = math.nan
    solve_time: float = math.nan
    iterations: int = -1
    solver_cpu_time: float = math.nan

    def plan(self) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(X, D)`` of a usable plan; raise ValueError if there is none (not ``ok``)."""
        if self.X is None or self.D is None:
            raise ValueError(f"the solve returned no plan (status {self.status!r})")
        return self.X, self.D

    @classmethod
    def solved(cls, *, accurate: bool, solver_status: str, X: np.ndarray, D: np.ndarray,
               slack: np.ndarray, slack_physical: np.ndarray, cost: float, solve_time: float,
               iterations: int, solver_cpu_time: float = math.nan) -> RawSolve:
        """Return a usable plan (``"optimal"``, or ``"optimal_inaccurate"``)."""
        return cls(ok=True, status="optimal" if accurate else "optimal_inaccurate",
                   solver_status=solver_status, X=X, D=D, slack=np.maximum(slack, 0.0),
                   slack_physical=np.maximum(slack_physical, 0.0), cost=float(cost),
                   solve_time=float(solve_time), iterations=int(iterations),
                   solver_cpu_time=float(solver_cpu_time))

    @classmethod
    def failed(cls, solver_status: str, *, solve_time: float = math.nan,
               iterations: int = -1, solver_cpu_time: float = math.nan) -> RawSolve:
        """Return the result of a solver that ran and returned no usable plan."""
        return cls(ok=False, status="failed", solver_status=solver_status,
                   solve_time=float(solve_time), iterations=int(iterations),
                   solver_cpu_time=float(solver_cpu_time))

    @classmethod
    def solver_error(cls, message: str) -> RawSolve:
        """Return the result of a solver that raised (``message``: what it said)."""
        return cls(ok=False, status="solver_error", reason=message)

    @classmethod
    def not_called(cls, reason: str) -> RawSolve:
        """Return the result of a step on which no solver was called (``reason``: why)."""
        return cls(ok=False, status="not_called", reason=reason)


@runtime_checkable
class Backend(Protocol):
    """A solver for the MPC problem of one controller (built once, re-solved every call)."""

    def solve(self, data: StepData) -> RawSolve:
        """Solve with this call's data; never raise on a solver failure (return it)."""
        ...

    def reset(self) -> None:
        """Forget what was kept from earlier solves (e.g. multipliers for a warm start)."""
        ...
