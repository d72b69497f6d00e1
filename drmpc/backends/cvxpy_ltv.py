"""The sequential convex MPC as a DPP cvxpy problem, built once and re-solved with Clarabel.

The reference backend: it states the problem in cvxpy's modelling language, which the direct
Clarabel path (:mod:`drmpc.backends.clarabel_qp`) must reproduce, and it is the only backend
of the general conic reformulation (:class:`CvxpyConicLTVProblem`). Decision variables:
states ``X`` (N+1, n), inputs ``D`` (N, n_input) and the two levels of constraint slacks
(:mod:`drmpc.layout`): ``normals . p_j <= offsets - tau + slack + slack_physical`` with
``0 <= slack <= tau`` (the margin gives way first) and ``slack_physical >= 0``.
Parameters: the LTV model along the nominal plan, the stage constraints' normals and
right-hand sides (tightening included) and the cost targets. The cost is
:class:`drmpc.cost.MPCCost`; see ``docs/formulation.md`` for the problem in full.
"""

from __future__ import annotations

import time
import warnings

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from drmpc.backend import RawSolve, StepData
from drmpc.config import MPCConfig
from drmpc.cost import MPCCost
from drmpc.errors import NotDPPError

__all__ = ["CvxpyConicLTVProblem", "CvxpyLTVProblem", "cvxpy_cost"]


def cvxpy_cost(cost: MPCCost, z: cp.Expression, g: cp.Expression) -> cp.Expression:
    """Return the cvxpy expression of the cost ``J(z) = ||G z - g||^2 + c^T z`` (DPP).

    Parameters
    ----------
    cost : MPCCost
        The cost's description (``G``, ``c``).
    z : cvxpy.Expression
        The decision vector of :mod:`drmpc.layout`, affine, shape ``(cost.layout.size,)``.
    g : cvxpy.Expression
        The targets, a Parameter of shape ``(cost.n_rows,)``.

    Returns
    -------
    cvxpy.Expression
        A scalar, in the units of the cost.
    """
    G = sp.csr_matrix((cost.G.vals, (cost.G.rows, cost.G.cols)), shape=cost.G.shape)
    return cp.sum_squares(G @ z - g) + cost.c @ z


def _clarabel_settings(cfg: MPCConfig, max_iter: int | None = None) -> dict:
    """Clarabel options through cvxpy (presolve off, as on the direct path)."""
    return {"presolve_enable": False, "verbose": False,
            "max_iter": cfg.max_iter if max_iter is None else max_iter}


def _raw_from_problem(problem: cp.Problem, X: cp.Variable, D: cp.Variable, slack: np.ndarray,
                      slack_physical: np.ndarray, solve_time: float, iterations: int,
                      solver_cpu_time: float) -> RawSolve:
    status = problem.status
    if status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or X.value is None:
        return RawSolve.failed(str(status), solve_time=solve_time, iterations=iterations,
                               solver_cpu_time=solver_cpu_time)
    return RawSolve.solved(accurate=status == cp.OPTIMAL, solver_status=str(status),
                           X=np.array(X.value), D=np.array(D.value), slack=np.array(slack),
                           slack_physical=np.array(slack_physical),
                           cost=float(problem.value), solve_time=solve_time,
                           iterations=iterations, solver_cpu_time=solver_cpu_time)


class CvxpyLTVProblem:
    """The nominal / sample-average / closed-form DR problem; only the tightening differs.

    Parameters
    ----------
    cfg : MPCConfig
        Controller settings.
    cost : MPCCost
        The cost (its layout gives ``N``, ``n``, ``n_input`` and ``K``).
    """

    def __init__(self, cfg: MPCConfig, cost: MPCCost) -> None:
        self.cfg, self.cost = cfg, cost
        L = cost.layout
        N, n, nu = L.horizon, L.n, L.n_input
        self.K = L.n_constraints
        i, k = cost.position_components
        self._pos = slice(i, k + 1) if k == i + 1 else [i, k]
        self.X = cp.Variable((N + 1, n), name="X")
        self.D = cp.Variable((N, nu), name="D")
        self.x0 = cp.Parameter(n, name="x0")
        # Stacked parameters (few Parameter objects keep cvxpy's per-solve overhead low).
        self.A = cp.Parameter((n * N, n), name="A")  # rows n j..n j+n-1: A_j
        self.B = cp.Parameter((n * N, nu), name="B")
        self.c = cp.Parameter((N, n), name="c")
        self.d_prev = cp.Parameter(nu, name="d_prev")
        self.g = cp.Parameter(cost.n_rows, name="g")  # the cost targets
        cons = [self.X[0] == self.x0]
        for j in range(N):
            A_j, B_j = self.A[n * j:n * j + n], self.B[n * j:n * j + n]
            cons.append(self.X[j + 1] == A_j @ self.X[j] + B_j @ self.D[j] + self.c[j])
        cons += self._input_constraints()
        self.slack = cp.Variable((N, self.K), nonneg=True, name="slack") if self.K else None
        self.slack_physical = (cp.Variable((N, self.K), nonneg=True, name="slack_physical")
                               if self.K else None)
        #: the stage constraints (their duals are the multipliers of the exact penalties)
        self.state_constraints = self._state_constraints() if self.K else []
        #: the caps ``slack <= tau`` of the first slack level
        self.slack_caps = self._slack_caps() if self.K else []
        cons += self.state_constraints + self.slack_caps
        self.problem = cp.Problem(cp.Minimize(self._cost()), cons)
        if not self.problem.is_dpp():
            raise NotDPPError(f"{type(self).__name__}: the cvxpy problem is not DPP")

    # ------------------------------------------------------------------ building blocks
    def _z(self) -> cp.Expression:
        """Return the decision vector of :mod:`drmpc.layout` as a cvxpy expression."""
        parts = [cp.vec(self.X[1:], order="C"), cp.vec(self.D, order="C")]
        if self.slack is not None and self.slack_physical is not None:   # both, or neither
            parts += [cp.vec(self.slack, order="C"), cp.vec(self.slack_physical, order="C")]
        return cp.hstack(parts)

    def _cost(self) -> cp.Expression:
        return cvxpy_cost(self.cost, self._z(), self.g)

    def _input_constraints(self) -> list[cp.Constraint]:
        cfg, D = self.cfg, self.D
        cons = [D <= cfg.v_max, D >= cfg.v_min,
                D[0] - self.d_prev <= cfg.dv_max, self.d_prev - D[0] <= cfg.dv_max]
        if cfg.horizon > 1:
            diff = D[1:] - D[:-1]
            cons += [diff <= cfg.dv_max, -diff <= cfg.dv_max]
        return cons

    def _slacks(self) -> tuple[cp.Variable, cp.Variable]:
        """Return the two slack levels ``(slack, slack_physical)`` (they exist when K > 0)."""
        if self.slack is None or self.slack_physical is None:
            raise RuntimeError("no slack variables without stage constraints (K = 0)")
        return self.slack, self.slack_physical

    def _state_constraints(self) -> list[cp.Constraint]:
        N, K = self.cfg.horizon, self.K
        slack, slack_physical = self._slacks()
        self.G = cp.Parameter((N * K, 2), name="G")  # rows jK..jK+K-1: normals of stage j+1
        self.rhs = cp.Parameter((N, K), name="rhs")
        return [self.G[j * K:(j + 1) * K] @ self.X[j + 1, self._pos]
                <= self.rhs[j] + slack[j] + slack_physical[j] for j in range(N)]

    def _slack_caps(self) -> list[cp.Constraint]:
        self.tau = cp.Parameter((self.cfg.horizon, self.K), nonneg=True, name="tau")
        return [self._slacks()[0] <= self.tau]

    # ------------------------------------------------------------------ solving
    def _set_parameters(self, data: StepData) -> None:
        lin = data.lin
        self.x0.value = data.x0
        self.A.value = lin.A.reshape(-1, lin.A.shape[2])
        self.B.value = lin.B.reshape(-1, lin.B.shape[2])
        self.c.value = lin.c
        self.d_prev.value = data.d_prev
        self.g.value = self.cost.targets(reference=data.reference, heading=data.heading,
                                         d_prev=data.d_prev, d_nom=lin.d_nom)
        if self.K:
            self.G.value = data.normals.reshape(-1, 2)
            self.rhs.value = data.offsets - data.tau
            self.tau.value = np.maximum(data.tau, 0.0)

    def reset(self) -> None:
        """Nothing to forget: every solve starts from Clarabel's own initial point."""

    def solve(self, data: StepData) -> RawSolve:
        """Set the parameters and solve; never raises on solver failure.

        ``solve_time`` and ``solver_cpu_time`` are the wall and thread CPU time of
        ``problem.solve`` (cvxpy's update of the problem data included): cvxpy re-solves
        one Clarabel solver in place, whose own ``solve_time`` grows from solve to solve
        (``docs/benchmarks.md``).
        """
        self._set_parameters(data)
        t0, c0 = time.perf_counter(), time.thread_time()
        try:
            with warnings.catch_warnings():
                # cvxpy warns on inaccurate solutions; the status carries that information
                warnings.simplefilter("ignore", UserWarning)
                self.problem.solve(solver=cp.CLARABEL, warm_start=True,
                                   **_clarabel_settings(self.cfg))
        except cp.error.SolverError as exc:
            return RawSolve.solver_error(str(exc))
        solver_cpu, solve_time = time.thread_time() - c0, time.perf_counter() - t0
        stats = self.problem.solver_stats
        iterations = -1
        if stats is not None and stats.num_iters is not None:
            iterations = int(stats.num_iters)
        return _raw_from_problem(self.problem, self.X, self.D, *self._slack_values(),
                                 solve_time, iterations, solver_cpu)

    def _slack_values(self) -> tuple[np.ndarray, np.ndarray]:
        zeros = np.zeros((self.cfg.horizon, self.K))
        if self.slack is None or self.slack_physical is None or self.slack.value is None:
            return zeros, zeros
        phys = self.slack_physical.value
        return self.slack.value, zeros if phys is None else phys


class CvxpyConicLTVProblem(CvxpyLTVProblem):
    """The DR-MPC with the general conic reformulation (Mohajerin Esfahani and Kuhn, Cor. 5.1).

    For every stage ``j`` and constraint ``k`` the soft chance constraint
    ``sup_Q CVaR_beta(a_jk . (pbar_j + e_j) - b_jk) <= slack_jk`` (the tightened level) is
    imposed through the variables ``t_jk``, ``lam_jk`` and ``s_jk in R^S``, from the stage
    atoms and radii carried by ``data.tightening.stage_ambiguity``, next to the physical
    constraints of the second level. Its optimum equals the closed-form problem's; it is the
    reference that tests it.

    The S-sized block is rebuilt with numeric data at every solve (``ignore_dpp``): as a DPP
    Parameter the atom block ``Z`` (N K S entries) makes cvxpy's compilation scale badly
    (measured 4.4 s at S = 30, 47 s at S = 100, out of memory at S = 300 on 2 cores), while a
    plain rebuild costs a fraction of a second. The rest of the problem keeps its Parameters.

    Parameters
    ----------
    cfg : MPCConfig
        Controller settings.
    cost : MPCCost
        The cost.
    n_atoms : int
        ``S``, fixed for this problem instance.
    """

    def __init__(self, cfg: MPCConfig, cost: MPCCost, n_atoms: int) -> None:
        self.S = n_atoms
        super().__init__(cfg, cost)

    def _state_constraints(self) -> list[cp.Constraint]:
        N, K = self.cfg.horizon, self.K
        self.G = cp.Parameter((N * K, 2), name="G")
        self.rhs = cp.Parameter((N, K), name="rhs")  # untightened: the risk is below
        return []

    def _conic_constraints(self, data: StepData) -> list[cp.Constraint]:
        N, K, S, beta = self.cfg.horizon, self.K, self.S, self.cfg.beta
        slack, slack_physical = self._slacks()
        sa = data.tightening.stage_ambiguity
        if sa is None or sa.n_atoms != S:
            raise ValueError("the conic problem needs the stage ambiguity of its S atoms")
        Z = np.matmul(data.normals, sa.atoms[..., self._pos].transpose(0, 2, 1))  # (N, K, S)
        t = cp.Variable((N, K), name="t")
        lam = cp.Variable((N, K), nonneg=True, name="lam")
        y = cp.Variable((N, K), name="y")  # y_jk = a_jk . pbar_j - b_jk - t_jk
        s = cp.Variable((N * K, S), nonneg=True, name="s")
        cons = []
        for j in range(N):
            cons.append(y[j] == data.normals[j] @ self.X[j + 1, self._pos]
                        - data.offsets[j] - t[j])
            cons.append(cp.norm(data.normals[j], 2, axis=1) <= lam[j])
        y_col = cp.reshape(cp.vec(y, order="C"), (N * K, 1), order="C")
        cons.append(s >= Z.reshape(N * K, S) + y_col @ np.ones((1, S)))
        eps_lam = cp.vec(cp.multiply(np.asarray(sa.eps)[:, None], lam), order="C")
        cons.append(cp.vec(t, order="C") + (eps_lam + cp.sum(s, axis=1) / S) / beta
                    <= cp.vec(slack + slack_physical, order="C"))
        return cons

    def _set_parameters(self, data: StepData) -> None:
        super()._set_parameters(data)
        if self.K:
            self.rhs.value = data.offsets

    def solve(self, data: StepData) -> RawSolve:
        """Build the conic block from the data, solve afresh; never raises on solver failure.

        ``solve_time`` is Clarabel's own ``solve_time`` of a freshly built solver (setup
        included); ``solver_cpu_time`` the thread CPU time of ``problem.solve`` (cvxpy's
        compilation included).
        """
        self._set_parameters(data)
        problem = cp.Problem(self.problem.objective,
                             self.problem.constraints + self._conic_constraints(data))
        c0 = time.thread_time()
        try:
            problem.solve(solver=cp.CLARABEL, ignore_dpp=True, **_clarabel_settings(self.cfg))
        except cp.error.SolverError as exc:
            return RawSolve.solver_error(str(exc))
        solver_cpu = time.thread_time() - c0
        stats = problem.solver_stats
        solve_time = (float(stats.solve_time) if stats is not None
                      and stats.solve_time is not None else np.nan)
        iterations = int(stats.num_iters) if stats is not None and stats.num_iters else -1
        return _raw_from_problem(problem, self.X, self.D, *self._slack_values(), solve_time,
                                 iterations, solver_cpu)
