"""The closed-form MPC QP assembled once for Clarabel, with data updated in place.

Same problem as :class:`drmpc.ltv_problem.CvxpyLTVProblem` (see ``docs/formulation.md``), in
Clarabel's standard form ``min 1/2 z'Pz + q'z  s.t.  A z + s = b, s in {0}^{3N} x R_+^M`` with
``z = (x_1..x_N, d_0..d_{N-1}, slack)``. The sparsity pattern is fixed at build time (the
Jacobian and normal blocks are stored dense, explicit zeros included) so that every solve only
overwrites ``q``, the non-zeros of ``A`` and ``b``; presolve is off, which Clarabel requires for
in-place updates.
"""

from __future__ import annotations

import time

import clarabel
import numpy as np
import scipy.sparse as sp

from drmpc.config import MPCConfig
from drmpc.ltv_problem import RawSolve, StepData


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

    def to_csc(self, shape: tuple[int, int]) -> tuple[sp.csc_matrix, np.ndarray, np.ndarray]:
        """CSC matrix keeping explicit zeros, the COO values and the COO->CSC permutation."""
        rows = np.concatenate(self.rows)
        cols = np.concatenate(self.cols)
        vals = np.concatenate(self.vals)
        order = np.lexsort((rows, cols))
        key = cols[order] * shape[0] + rows[order]
        if np.any(np.diff(key) == 0):
            raise RuntimeError("duplicate entries in the Clarabel matrix pattern")
        indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=shape[1]))])
        mat = sp.csc_matrix((vals[order], rows[order], indptr), shape=shape)
        return mat, vals, order


class ClarabelDirectQP:
    """Direct Clarabel path for the nominal, sample-average and closed-form DR problems.

    Parameters
    ----------
    cfg : MPCConfig
        Controller settings.
    n_constraints : int
        ``K`` half-space constraints per stage.
    """

    def __init__(self, cfg: MPCConfig, n_constraints: int) -> None:
        self.cfg = cfg
        N = self.N = cfg.horizon
        K = self.K = n_constraints
        self.nx, self.nd, self.ns = 3 * N, 2 * N, N * K
        self.n = self.nx + self.nd + self.ns
        self._build_P()
        self._build_A()
        self.q = np.zeros(self.n)
        self.q[self.nx + self.nd:] = cfg.slack_penalty
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.presolve_enable = False
        settings.max_iter = 0
        b0 = np.zeros(self.m_rows)
        b0[self.n_eq:] = 1.0
        self.solver = clarabel.DefaultSolver(self.P, self.q, self.A, b0, self.cones, settings)
        # Calibrate Clarabel's setup time (see CvxpyLTVProblem._calibrate).
        self.setup_time = float(self.solver.solve().solve_time)
        settings.max_iter = cfg.max_iter
        self.solver.update(settings=settings)
        self.last_solver_call_time = np.nan

    # ------------------------------------------------------------------ indices
    def ix(self, j: int) -> int:
        """Column of ``x_j`` (j = 1..N)."""
        return 3 * (j - 1)

    def idd(self, j: int) -> int:
        """Column of ``d_j`` (j = 0..N-1)."""
        return self.nx + 2 * j

    # ------------------------------------------------------------------ matrices
    def _build_P(self) -> None:
        cfg, N = self.cfg, self.N
        t = _Triplets()
        diag = np.zeros(self.n)
        for j in range(1, N + 1):
            diag[self.ix(j):self.ix(j) + 2] += 2 * cfg.w_track
        diag[self.ix(N):self.ix(N) + 2] += 2 * cfg.w_terminal
        diag[np.arange(N) * 3 + 2] += 2 * cfg.w_heading
        dcols = np.arange(self.nx, self.nx + self.nd)
        diag[dcols] += 2 * (cfg.w_effort + cfg.w_trust)
        diag[self.idd(0):self.idd(0) + 2] += 2 * cfg.w_smooth
        off_r, off_c = [], []
        for j in range(1, N):
            for i in range(2):
                diag[self.idd(j) + i] += 2 * cfg.w_smooth
                diag[self.idd(j - 1) + i] += 2 * cfg.w_smooth
                off_r.append(self.idd(j - 1) + i)
                off_c.append(self.idd(j) + i)
        nz = np.nonzero(diag)[0]
        t.add(nz, nz, diag[nz])
        if off_r:
            t.add(np.array(off_r), np.array(off_c), -2 * cfg.w_smooth)
        self.P, _, _ = t.to_csc((self.n, self.n))

    def _build_A(self) -> None:
        N, K = self.N, self.K
        t = _Triplets()
        row = 0
        # Dynamics (zero cone): x_{j+1} - A_j x_j - B_j d_j = c_j  (x_0 moved to b).
        t.add(np.arange(3 * N), np.arange(3 * N), 1.0)
        a_rows, a_cols, b_rows, b_cols = [], [], [], []
        for j in range(N):
            r = 3 * j + np.arange(3)
            if j >= 1:
                a_rows.append(np.repeat(r, 3))
                a_cols.append(np.tile(self.ix(j) + np.arange(3), 3))
            b_rows.append(np.repeat(r, 2))
            b_cols.append(np.tile(self.idd(j) + np.arange(2), 3))
        self._slc_A = (t.add(np.concatenate(a_rows), np.concatenate(a_cols), 1.0)
                       if N > 1 else slice(0, 0))
        self._slc_B = t.add(np.concatenate(b_rows), np.concatenate(b_cols), 1.0)
        row = self.n_eq = 3 * N
        # Stage constraints: G_jk . p_{j+1} - s_jk <= rhs_jk, and -s <= 0.
        if K:
            g_rows = row + np.repeat(np.arange(N * K), 2)
            g_cols = np.concatenate(
                [np.tile(self.ix(j + 1) + np.arange(2), K) for j in range(N)])
            self._slc_G = t.add(g_rows, g_cols, 1.0)
            t.add(row + np.arange(N * K), self.nx + self.nd + np.arange(N * K), -1.0)
            row += N * K
            t.add(row + np.arange(N * K), self.nx + self.nd + np.arange(N * K), -1.0)
            row += N * K
        self._row_state = self.n_eq
        # Bounds: d <= v_max, -d <= -v_min.
        dcols = self.nx + np.arange(self.nd)
        t.add(row + np.arange(self.nd), dcols, 1.0)
        row += self.nd
        t.add(row + np.arange(self.nd), dcols, -1.0)
        row += self.nd
        # Rates: d_0 - d_prev, d_j - d_{j-1} within +-dv_max.
        self._row_rate = row
        for sign in (1.0, -1.0):
            t.add(row + np.arange(self.nd), dcols, sign)
            if N > 1:
                t.add(row + 2 + np.arange(self.nd - 2), dcols[:-2], -sign)
            row += self.nd
        self.m_rows = row
        self.A, self._A_vals, self._A_order = t.to_csc((self.m_rows, self.n))
        self.cones = [clarabel.ZeroConeT(self.n_eq), clarabel.NonnegativeConeT(row - self.n_eq)]
        # Constant part of b.
        cfg = self.cfg
        b = np.zeros(self.m_rows)
        r = self.n_eq + 2 * N * K
        b[r:r + self.nd] = cfg.v_max
        b[r + self.nd:r + 2 * self.nd] = -cfg.vmin
        b[self._row_rate:self._row_rate + 2 * self.nd] = cfg.dv_max
        self._b_const = b

    # ------------------------------------------------------------------ solving
    def _update_data(self, data: StepData) -> float:
        cfg, N, K = self.cfg, self.N, self.K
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
            b[self.n_eq:self.n_eq + N * K] = (data.offsets - data.tightening).reshape(-1)
        r = self._row_rate
        b[r:r + 2] += data.d_prev
        b[r + self.nd:r + self.nd + 2] -= data.d_prev
        q = self.q
        ref = data.reference
        xs = np.arange(N) * 3
        q[:self.nx] = 0.0
        q[xs] = -2 * cfg.w_track * ref[:, 0]
        q[xs + 1] = -2 * cfg.w_track * ref[:, 1]
        q[xs + 2] = -2 * cfg.w_heading * data.heading
        q[self.ix(N):self.ix(N) + 2] += -2 * cfg.w_terminal * ref[-1]
        qd = -2 * cfg.w_trust * lin.d_nom.reshape(-1)
        qd[:2] += -2 * cfg.w_smooth * data.d_prev
        q[self.nx:self.nx + self.nd] = qd
        self.b = b
        const = (cfg.w_track * np.sum(ref**2) + cfg.w_terminal * np.sum(ref[-1] ** 2)
                 + cfg.w_heading * np.sum(data.heading**2)
                 + cfg.w_smooth * np.sum(data.d_prev**2) + cfg.w_trust * np.sum(lin.d_nom**2))
        self.solver.update(q=q, A=vals[self._A_order], b=b)
        return float(const)

    def solve(self, data: StepData) -> RawSolve:
        """Update the data in place and solve; never raises on solver failure."""
        const = self._update_data(data)
        t0 = time.perf_counter()
        sol = self.solver.solve()
        self.last_solver_call_time = time.perf_counter() - t0
        status = str(sol.status)
        solve_time = max(float(sol.solve_time) - self.setup_time, 0.0)
        if status not in ("Solved", "AlmostSolved"):
            return RawSolve(False, "failed", status, None, None, None, np.nan, solve_time,
                            int(sol.iterations))
        z = np.asarray(sol.x)
        N, K = self.N, self.K
        X = np.vstack([data.x0, z[:self.nx].reshape(N, 3)])
        D = z[self.nx:self.nx + self.nd].reshape(N, 2)
        slack = np.maximum(z[self.nx + self.nd:].reshape(N, K), 0.0)
        return RawSolve(
            ok=True,
            status="optimal" if status == "Solved" else "optimal_inaccurate",
            solver_status=status,
            X=X,
            D=D,
            slack=slack,
            cost=float(sol.obj_val) + const,
            solve_time=solve_time,
            iterations=int(sol.iterations),
        )
