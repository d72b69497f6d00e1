"""The sequential convex MPC as a DPP cvxpy problem, built once and re-solved with Clarabel.

Decision variables: states ``X`` (N+1, 3), wheel speeds ``D`` (N, 2) and constraint slacks
``Sl`` (N, K) >= 0. Parameters: the LTV model along the nominal plan, the stage constraints'
normals and right-hand sides (tightening included) and the reference. See
``docs/formulation.md`` for the problem in full.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from drmpc.config import MPCConfig
from drmpc.errors import NotDPPError
from drmpc.model import Linearization


@dataclass(frozen=True)
class StepData:
    """Numbers that change from one solve to the next.

    Attributes
    ----------
    x0 : numpy.ndarray
        Measured state, shape ``(3,)``.
    lin : Linearization
        LTV model along the nominal plan.
    reference : numpy.ndarray
        Positions to track at stages 1..N, shape ``(N, 2)``.
    heading : numpy.ndarray
        Headings to track at stages 1..N (rad), shape ``(N,)``.
    d_prev : numpy.ndarray
        Wheel speeds applied in the last period, shape ``(2,)``.
    normals : numpy.ndarray
        Constraint normals, shape ``(N, K, 2)``.
    offsets : numpy.ndarray
        Untightened offsets (m), shape ``(N, K)``.
    tightening : numpy.ndarray
        Margins ``tau`` (m), shape ``(N, K)``; the problem imposes
        ``normals . p_j <= offsets - tightening + slack``.
    """

    x0: np.ndarray
    lin: Linearization
    reference: np.ndarray
    heading: np.ndarray
    d_prev: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray
    tightening: np.ndarray


@dataclass(frozen=True)
class RawSolve:
    """What a backend returns (internal).

    Attributes
    ----------
    ok : bool
        Whether the plan is usable.
    status : str
        ``"optimal"`` or ``"optimal_inaccurate"`` when ``ok``; otherwise ``"failed"``,
        ``"solver_error"`` or ``"not_called"`` (the data were not finite).
    solver_status : str
        Raw solver status.
    X : numpy.ndarray or None
        Shape ``(N + 1, 3)``.
    D : numpy.ndarray or None
        Shape ``(N, 2)``.
    slack : numpy.ndarray or None
        Shape ``(N, K)``.
    cost : float
        Objective value.
    solve_time : float
        Solver-only time (s).
    iterations : int
        Solver iterations.
    """

    ok: bool
    status: str
    solver_status: str
    X: np.ndarray | None
    D: np.ndarray | None
    slack: np.ndarray | None
    cost: float
    solve_time: float
    iterations: int


def clarabel_settings(cfg: MPCConfig, max_iter: int | None = None) -> dict:
    """Clarabel options used by every path (presolve off so data can be updated in place)."""
    return {
        "presolve_enable": False,
        "max_iter": cfg.max_iter if max_iter is None else max_iter,
        "verbose": False,
    }


class CvxpyLTVProblem:
    """The nominal / sample-average / closed-form DR problem; only the tightening differs.

    Parameters
    ----------
    cfg : MPCConfig
        Controller settings.
    n_constraints : int
        ``K``, the number of half-space constraints per stage.
    """

    def __init__(self, cfg: MPCConfig, n_constraints: int) -> None:
        self.cfg = cfg
        self.K = n_constraints
        N = cfg.horizon
        self.X = cp.Variable((N + 1, 3), name="X")
        self.D = cp.Variable((N, 2), name="D")
        self.x0 = cp.Parameter(3, name="x0")
        # Stacked parameters (few Parameter objects keep cvxpy's per-solve overhead low).
        self.A = cp.Parameter((3 * N, 3), name="A")  # rows 3j..3j+2: A_j
        self.B = cp.Parameter((3 * N, 2), name="B")
        self.c = cp.Parameter((N, 3), name="c")
        self.ref = cp.Parameter((N, 2), name="ref")
        self.theta_ref = cp.Parameter(N, name="theta_ref")
        self.d_prev = cp.Parameter(2, name="d_prev")
        self.d_nom = cp.Parameter((N, 2), name="d_nom")
        cons = [self.X[0] == self.x0]
        for j in range(N):
            A_j, B_j = self.A[3 * j:3 * j + 3], self.B[3 * j:3 * j + 3]
            cons.append(self.X[j + 1] == A_j @ self.X[j] + B_j @ self.D[j] + self.c[j])
        cons += self._input_constraints()
        cost = self._tracking_cost()
        self.slack = None
        if self.K:
            self.slack = cp.Variable((N, self.K), nonneg=True, name="slack")
            cons_state, extra_cost = self._state_constraints()
            cons += cons_state
            cost = cost + extra_cost + cfg.slack_penalty * cp.sum(self.slack)
        self.problem = cp.Problem(cp.Minimize(cost), cons)
        if not self.problem.is_dpp():
            raise NotDPPError(f"{type(self).__name__}: the cvxpy problem is not DPP")
        self._setup_time: float | None = None

    # ------------------------------------------------------------------ building blocks
    def _input_constraints(self) -> list[cp.Constraint]:
        cfg, D = self.cfg, self.D
        cons = [D <= cfg.v_max, D >= cfg.vmin,
                D[0] - self.d_prev <= cfg.dv_max, self.d_prev - D[0] <= cfg.dv_max]
        if cfg.horizon > 1:
            diff = D[1:] - D[:-1]
            cons += [diff <= cfg.dv_max, -diff <= cfg.dv_max]
        return cons

    def _tracking_cost(self) -> cp.Expression:
        cfg, X, D = self.cfg, self.X, self.D
        cost = cfg.w_track * cp.sum_squares(X[1:, :2] - self.ref)
        cost += cfg.w_terminal * cp.sum_squares(X[-1, :2] - self.ref[-1])
        cost += cfg.w_effort * cp.sum_squares(D)
        cost += cfg.w_smooth * cp.sum_squares(D[0] - self.d_prev)
        if cfg.horizon > 1:
            cost += cfg.w_smooth * cp.sum_squares(D[1:] - D[:-1])
        cost += cfg.w_heading * cp.sum_squares(X[1:, 2] - self.theta_ref)
        cost += cfg.w_trust * cp.sum_squares(D - self.d_nom)
        return cost

    def _state_constraints(self) -> tuple[list[cp.Constraint], cp.Expression]:
        N, K = self.cfg.horizon, self.K
        self.G = cp.Parameter((N * K, 2), name="G")  # rows jK..jK+K-1: normals of stage j+1
        self.rhs = cp.Parameter((N, K), name="rhs")
        cons = [self.G[j * K:(j + 1) * K] @ self.X[j + 1, :2] <= self.rhs[j] + self.slack[j]
                for j in range(N)]
        return cons, 0.0

    # ------------------------------------------------------------------ solving
    def _set_parameters(self, data: StepData) -> None:
        lin = data.lin
        self.x0.value = data.x0
        self.A.value = lin.A.reshape(-1, 3)
        self.B.value = lin.B.reshape(-1, 2)
        self.c.value = lin.c
        self.ref.value = data.reference
        self.theta_ref.value = data.heading
        self.d_prev.value = data.d_prev
        self.d_nom.value = lin.d_nom
        if self.K:
            self.G.value = data.normals.reshape(-1, 2)
            self._set_state_parameters(data)

    def _set_state_parameters(self, data: StepData) -> None:
        self.rhs.value = data.offsets - data.tightening

    def _calibrate(self) -> None:
        """Measure Clarabel's setup time once (a zero-iteration solve builds the solver).

        Clarabel's ``solve_time`` after an in-place update still includes the setup time of the
        solver's construction; subtracting the zero-iteration figure leaves the solve itself.
        The zero-iteration solve also pays for the initial point (one factorization), so the
        difference slightly under-states the solve time.
        """
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                self.problem.solve(solver=cp.CLARABEL, warm_start=True,
                                   **clarabel_settings(self.cfg, max_iter=0))
            except cp.error.SolverError:
                pass
        stats = self.problem.solver_stats
        self._setup_time = float(stats.solve_time) if stats is not None else 0.0

    def solve(self, data: StepData) -> RawSolve:
        """Set the parameters and solve; never raises on solver failure."""
        self._set_parameters(data)
        if self._setup_time is None:
            self._calibrate()
        try:
            with warnings.catch_warnings():
                # cvxpy warns on inaccurate solutions; the status carries that information
                warnings.simplefilter("ignore", UserWarning)
                self.problem.solve(solver=cp.CLARABEL, warm_start=True,
                                   **clarabel_settings(self.cfg))
        except cp.error.SolverError as exc:
            return RawSolve(False, "solver_error", str(exc), None, None, None, np.nan, np.nan, -1)
        status = self.problem.status
        stats = self.problem.solver_stats
        solve_time = np.nan
        iterations = -1
        if stats is not None:
            solve_time = max(float(stats.solve_time) - self._setup_time, 0.0)
            iterations = int(stats.num_iters) if stats.num_iters is not None else -1
        if status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or self.X.value is None:
            return RawSolve(False, "failed", str(status), None, None, None, np.nan,
                            solve_time, iterations)
        slack = self.slack.value if self.slack is not None else np.zeros((self.cfg.horizon, 0))
        return RawSolve(
            ok=True,
            status="optimal" if status == cp.OPTIMAL else "optimal_inaccurate",
            solver_status=str(status),
            X=np.array(self.X.value),
            D=np.array(self.D.value),
            slack=np.maximum(np.array(slack), 0.0),
            cost=float(self.problem.value),
            solve_time=solve_time,
            iterations=iterations,
        )


class CvxpyConicLTVProblem(CvxpyLTVProblem):
    """The DR-MPC with the general conic reformulation (Mohajerin Esfahani and Kuhn, Cor. 5.1).

    For every stage ``j`` and constraint ``k`` the soft chance constraint
    ``sup_Q CVaR_beta(a_jk . (pbar_j + e_j) - b_jk) <= slack_jk`` is imposed through the
    variables ``t_jk``, ``lam_jk`` and ``s_jk in R^S``. Its optimum equals the closed-form
    problem's; it is the reference that tests it.

    The S-sized block is rebuilt with numeric data at every solve (``ignore_dpp``): as a DPP
    Parameter the atom block ``Z`` (N K S entries) makes cvxpy's compilation scale badly
    (measured 4.4 s at S = 30, 47 s at S = 100, out of memory at S = 300 on 2 cores), while a
    plain rebuild costs a fraction of a second. The rest of the problem keeps its Parameters.

    Parameters
    ----------
    cfg : MPCConfig
        Controller settings.
    n_constraints : int
        ``K``.
    n_atoms : int
        ``S``, fixed for this problem instance.
    """

    def __init__(self, cfg: MPCConfig, n_constraints: int, n_atoms: int) -> None:
        self.S = n_atoms
        super().__init__(cfg, n_constraints)

    def _state_constraints(self) -> tuple[list[cp.Constraint], cp.Expression]:
        N, K = self.cfg.horizon, self.K
        self.G = cp.Parameter((N * K, 2), name="G")
        self.offset = cp.Parameter((N, K), name="offset")
        return [], 0.0

    def _conic_constraints(self, data: StepData) -> list[cp.Constraint]:
        N, K, S, beta = self.cfg.horizon, self.K, self.S, self.cfg.beta
        Z = np.matmul(data.normals, self._stage_atoms[..., :2].transpose(0, 2, 1))  # (N, K, S)
        t = cp.Variable((N, K), name="t")
        lam = cp.Variable((N, K), nonneg=True, name="lam")
        y = cp.Variable((N, K), name="y")  # y_jk = a_jk . pbar_j - b_jk - t_jk
        s = cp.Variable((N * K, S), nonneg=True, name="s")
        cons = []
        for j in range(N):
            cons.append(y[j] == data.normals[j] @ self.X[j + 1, :2] - data.offsets[j] - t[j])
            cons.append(cp.norm(data.normals[j], 2, axis=1) <= lam[j])
        y_col = cp.reshape(cp.vec(y, order="C"), (N * K, 1), order="C")
        cons.append(s >= Z.reshape(N * K, S) + y_col @ np.ones((1, S)))
        eps_lam = cp.vec(cp.multiply(np.asarray(self._eps)[:, None], lam), order="C")
        cons.append(cp.vec(t, order="C") + (eps_lam + cp.sum(s, axis=1) / S) / beta
                    <= cp.vec(self.slack, order="C"))
        return cons

    def set_atoms(self, stage_atoms: np.ndarray, eps: np.ndarray) -> None:
        """Store the stage error atoms ``(N, S, 3)`` and radii ``(N,)`` for the next solve."""
        self._stage_atoms = stage_atoms
        self._eps = eps

    def _set_state_parameters(self, data: StepData) -> None:
        self.offset.value = data.offsets

    def solve(self, data: StepData) -> RawSolve:
        """Build the conic block from the data, solve afresh; never raises on solver failure.

        ``solve_time`` is Clarabel's own ``solve_time`` of a freshly built solver (setup
        included).
        """
        self._set_parameters(data)
        problem = cp.Problem(self.problem.objective,
                             self.problem.constraints + self._conic_constraints(data))
        try:
            problem.solve(solver=cp.CLARABEL, ignore_dpp=True, **clarabel_settings(self.cfg))
        except cp.error.SolverError as exc:
            return RawSolve(False, "solver_error", str(exc), None, None, None, np.nan, np.nan, -1)
        stats = problem.solver_stats
        solve_time = float(stats.solve_time) if stats is not None else np.nan
        iterations = int(stats.num_iters) if stats is not None and stats.num_iters else -1
        if problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or self.X.value is None:
            return RawSolve(False, "failed", str(problem.status), None, None, None, np.nan,
                            solve_time, iterations)
        return RawSolve(
            ok=True,
            status="optimal" if problem.status == cp.OPTIMAL else "optimal_inaccurate",
            solver_status=str(problem.status),
            X=np.array(self.X.value),
            D=np.array(self.D.value),
            slack=np.maximum(np.array(self.slack.value), 0.0),
            cost=float(problem.value),
            solve_time=solve_time,
            iterations=iterations,
        )
