"""The closed-form MPC QP assembled once for Clarabel, with data updated in place (default).

Same problem as :class:`drmpc.backends.cvxpy_ltv.CvxpyLTVProblem` (see
``docs/formulation.md``), in Clarabel's standard form
``min 1/2 z'Pz + q'z  s.t.  A z + s = b, s in {0}^{nN} x R_+^M`` with ``z`` ordered as in
:mod:`drmpc.layout`. ``P`` comes from :meth:`drmpc.cost.MPCCost.clarabel_P` and is fixed;
the sparsity pattern of ``A`` is fixed at build time (the Jacobian and normal blocks are
stored dense, explicit zeros included) so that every solve only overwrites ``q``, the
non-zeros of ``A`` and ``b``; presolve is off, which Clarabel requires for in-place updates.
"""

from __future__ import annotations

import time
from dataclasses import replace

import clarabel
import numpy as np

from drmpc.backend import RawSolve, StepData
from drmpc.config import MPCConfig
from drmpc.cost import MPCCost
from drmpc.sparse import CSCMatrix, csc_from_triplets

__all__ = ["ClarabelQP"]


class _Triplets:
    """Accumulates COO entries block by block and remembers where each block lives."""

    def __init__(self) -> None:
        self.rows: list[np.ndarray] = []
        self.cols: list[np.ndarray] = []
        self.vals: list[np.ndarray] = []
        self.size = 0

    def add(self, rows: np.ndarray, cols: np.ndarray, vals: np.ndarray | float) -> slice:
        rows = np.asarray(rows, dtype=np.int64).ravel()
        cols = np.asarray(cols, dtype=np.int64).ravel()
        vals = np.broadcast_to(np.asarray(vals, dtype=float), rows.shape).ravel()
        self.rows.append(rows)
        self.cols.append(cols)
        self.vals.append(vals.copy())
        start = self.size
        self.size += rows.size
        return slice(start, self.size)

    def to_csc(self, shape: tuple[int, int]) -> tuple[CSCMatrix, np.ndarray, np.ndarray]:
        """CSC matrix keeping explicit zeros, the COO values and the COO->CSC permutation."""
        vals = np.concatenate(self.vals)
        try:
            mat, order = csc_from_triplets(np.concatenate(self.rows), np.concatenate(self.cols),
                                           vals, shape)
        except ValueError:
            raise RuntimeError("duplicate entries in the Clarabel matrix pattern") from None
        return mat, vals, order


class ClarabelQP:
    """Direct Clarabel path for the nominal, sample-average and closed-form DR problems.

    Two problems are assembled: the two-level one of :mod:`drmpc.layout` and, when
    ``cost.layout`` has two levels, the same problem with one uncapped slack level
    (``a . p_j <= b - tau + s^t``, ``s^t >= 0``), about 30 % cheaper for Clarabel. Each
    solve runs the one-level problem first; if its slacks are all zero (within
    ``cfg.slack_tol``) the tightened problem was feasible, its optimum is the two-level
    problem's too (both penalties are exact there: ``docs/formulation.md`` section 7), and it
    is returned. Otherwise a margin gives way, and the two-level problem is solved for the
    priority of the physical bound. The result is the same as always solving the two-level
    problem (tested); the second solve is paid only where a margin gives way.

    Parameters
    ----------
    cfg : MPCConfig
        Controller settings.
    cost : MPCCost
        The cost (its layout gives ``N``, ``n``, ``n_input``, ``K`` and the levels).
    """

    def __init__(self, cfg: MPCConfig, cost: MPCCost) -> None:
        self.cfg, self.cost = cfg, cost
        self.layout = cost.layout
        self.two = _ClarabelProblem(cfg, cost)
        self.one = (None if cost.layout.levels == 1 or cost.layout.n_constraints == 0 else
                    _ClarabelProblem(cfg, cost.with_layout(replace(cost.layout, levels=1))))
        self.last_levels_solved = 0

    def reset(self) -> None:
        """Nothing to forget: every solve starts from Clarabel's own initial point."""

    def solve(self, data: StepData) -> RawSolve:
        """Solve (the one-level problem first, see the class docstring); never raises.

        ``solve_time`` and ``solver_cpu_time`` of the result are the sums over the problems
        solved (one or two).
        """
        first = None
        if self.one is not None:
            first = self.one.solve(data)
            self.last_levels_solved = 1
            slack = first.slack                          # an array when first.ok
            if first.ok and slack is not None and float(slack.max()) <= self.cfg.slack_tol:
                return first
        raw = self.two.solve(data)
        self.last_levels_solved = 2
        if first is None:
            return raw
        return replace(raw, solve_time=raw.solve_time + first.solve_time,
                       solver_cpu_time=raw.solver_cpu_time + first.solver_cpu_time)


class _ClarabelProblem:
    """One assembled Clarabel problem of the layout of ``cost`` (one or two slack levels)."""

    def __init__(self, cfg: MPCConfig, cost: MPCCost) -> None:
        self.cfg, self.cost = cfg, cost
        self.layout = cost.layout
        i, k = cost.position_components
        self._pos = np.array([i, k])
        self.P = cost.clarabel_P()
        self._build_A()
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.presolve_enable = False
        settings.max_iter = cfg.max_iter
        settings.iterative_refinement_enable = cfg.iterative_refinement
        b0 = np.zeros(self.m_rows)
        b0[self.n_eq:] = 1.0
        self.solver = clarabel.DefaultSolver(self.P, cost.c.copy(), self.A, b0, self.cones,
                                             settings)

    # ------------------------------------------------------------------ matrices
    def _build_A(self) -> None:
        L = self.layout
        N, n, K = L.horizon, L.n, L.n_constraints
        nd = L.n_d
        t = _Triplets()
        # Dynamics (zero cone): x_{j+1} - A_j x_j - B_j d_j = c_j  (x_0 moved to b).
        t.add(np.arange(L.n_x), np.arange(L.n_x), 1.0)
        a_rows, a_cols, b_rows, b_cols = [], [], [], []
        for j in range(N):
            r = n * j + np.arange(n)
            if j >= 1:
                a_rows.append(np.repeat(r, n))
                a_cols.append(np.tile(L.x(j) + np.arange(n), n))
            b_rows.append(np.repeat(r, L.n_input))
            b_cols.append(np.tile(L.d(j) + np.arange(L.n_input), n))
        self._slc_A = (t.add(np.concatenate(a_rows), np.concatenate(a_cols), 1.0)
                       if N > 1 else slice(0, 0))
        self._slc_B = t.add(np.concatenate(b_rows), np.concatenate(b_cols), 1.0)
        row = self.n_eq = L.n_x
        # Stage constraints, two slack levels: G_jk . p_{j+1} - s^t_jk - s^p_jk <= b_jk - tau_jk
        # with 0 <= s^t_jk <= tau_jk (the margin gives way first) and s^p_jk >= 0; one level:
        # G_jk . p_{j+1} - s^t_jk <= b_jk - tau_jk, s^t_jk >= 0.
        self._row_slack_cap = None
        if K:
            g_rows = row + np.repeat(np.arange(N * K), 2)
            g_cols = np.concatenate(
                [np.tile(L.x(j + 1) + self._pos, K) for j in range(N)])
            self._row_stage = row
            self._slc_G = t.add(g_rows, g_cols, 1.0)
            for level in range(L.levels):
                t.add(row + np.arange(N * K), L.slack0 + level * N * K + np.arange(N * K), -1.0)
            row += N * K
            t.add(row + np.arange(L.n_slack), L.slack0 + np.arange(L.n_slack), -1.0)
            row += L.n_slack
            if L.levels == 2:
                self._row_slack_cap = row            # s^t <= tau
                t.add(row + np.arange(N * K), L.slack0 + np.arange(N * K), 1.0)
                row += N * K
        # Bounds: d <= v_max, -d <= -v_min.
        dcols = L.n_x + np.arange(nd)
        self._row_bounds = row
        t.add(row + np.arange(nd), dcols, 1.0)
        row += nd
        t.add(row + np.arange(nd), dcols, -1.0)
        row += nd
        # Rates: d_0 - d_prev, d_j - d_{j-1} within +-dv_max.
        self._row_rate = row
        nu = L.n_input
        for sign in (1.0, -1.0):
            t.add(row + np.arange(nd), dcols, sign)
            if N > 1:
                t.add(row + nu + np.arange(nd - nu), dcols[:-nu], -sign)
            row += nd
        self.m_rows = row
        self.A, self._A_vals, self._A_order = t.to_csc((self.m_rows, L.size))
        # the entries that change from one solve to the next (Jacobians and normals), and
        # where they sit in the CSC values: every solve updates only these (partial update)
        changing = [np.arange(sl.start, sl.stop) for sl in (self._slc_A, self._slc_B)]
        if K:
            changing.append(np.arange(self._slc_G.start, self._slc_G.stop))
        coo = np.concatenate(changing)
        csc_of_coo = np.empty_like(self._A_order)
        csc_of_coo[self._A_order] = np.arange(self._A_order.size)
        order = np.argsort(csc_of_coo[coo])
        self._changing_coo = coo[order]
        self._changing_csc = csc_of_coo[coo][order].astype(np.uint64)
        self.cones = [clarabel.ZeroConeT(self.n_eq), clarabel.NonnegativeConeT(row - self.n_eq)]
        # Constant part of b.
        cfg = self.cfg
        b = np.zeros(self.m_rows)
        rb = self._row_bounds
        b[rb:rb + nd] = cfg.v_max
        b[rb + nd:rb + 2 * nd] = -cfg.v_min
        b[self._row_rate:self._row_rate + 2 * nd] = cfg.dv_max
        self._b_const = b

    # ------------------------------------------------------------------ solving
    def _update_data(self, data: StepData) -> float:
        L = self.layout
        N, K, nd, nu = L.horizon, L.n_constraints, L.n_d, L.n_input
        lin = data.lin
        vals = self._A_vals
        if N > 1:
            vals[self._slc_A] = -lin.A[1:].reshape(-1)
        vals[self._slc_B] = -lin.B.reshape(-1)
        if K:
            vals[self._slc_G] = data.normals.reshape(-1)
        b = self._b_const.copy()
        c = lin.c.copy()
        c[0] += lin.A[0] @ data.x0
        b[:self.n_eq] = c.reshape(-1)
        if K:
            r = self._row_stage
            b[r:r + N * K] = (data.offsets - data.tau).reshape(-1)
            cap = self._row_slack_cap
            if cap is not None:
                b[cap:cap + N * K] = np.maximum(data.tau, 0.0).reshape(-1)
        r = self._row_rate
        b[r:r + nu] += data.d_prev
        b[r + nd:r + nd + nu] -= data.d_prev
        g = self.cost.targets(reference=data.reference, heading=data.heading,
                              d_prev=data.d_prev, d_nom=lin.d_nom)
        q, const = self.cost.clarabel_q(g)
        self.solver.update(q=q, A=(self._changing_csc, vals[self._changing_coo]), b=b)
        return const

    def solve(self, data: StepData) -> RawSolve:
        """Update the data in place and solve; never raises on solver failure.

        The times are measured around the solver call: ``solver_cpu_time`` its thread CPU
        time, ``solve_time`` its wall time. Clarabel's own ``solve_time`` is not used: on a
        solver re-solved in place (0.11.1) it includes the construction's setup and grows by
        about 1 us per solve against the call's CPU time (``docs/benchmarks.md``).
        """
        const = self._update_data(data)
        t0, c0 = time.perf_counter(), time.thread_time()
        sol = self.solver.solve()
        solver_cpu = time.thread_time() - c0
        solve_time = time.perf_counter() - t0
        status = str(sol.status)
        if status not in ("Solved", "AlmostSolved"):
            return RawSolve.failed(status, solve_time=solve_time, iterations=sol.iterations,
                                   solver_cpu_time=solver_cpu)
        X, D, slack, slack_p = self.layout.split(sol.x)
        return RawSolve.solved(accurate=status == "Solved", solver_status=status,
                               X=np.concatenate((data.x0.reshape(1, -1), X)), D=D, slack=slack,
                               slack_physical=slack_p,
                               cost=float(sol.obj_val) + const, solve_time=solve_time,
                               iterations=sol.iterations, solver_cpu_time=solver_cpu)
