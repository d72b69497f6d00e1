"""Nominal nonlinear MPC with CasADi and IPOPT: the baseline a practitioner writes first."""

from __future__ import annotations

import time
from collections.abc import Sequence

import casadi as ca
import numpy as np

from drmpc.ambiguity import AmbiguityLike
from drmpc.config import MPCConfig
from drmpc.controllers.base import BaseMPC, _is_finite, _not_solved
from drmpc.geometry import HalfSpace, Obstacle
from drmpc.ltv_problem import RawSolve, StepData
from drmpc.model import UnicycleModel
from drmpc.reference import Goal, reference_headings
from drmpc.solution import MPCSolution

_IPOPT_OK = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


class NonlinearMPC(BaseMPC):
    """Multiple-shooting nonlinear MPC with the exact (non-convex) obstacle constraints.

    The dynamics are the period map of :class:`~drmpc.UnicycleModel` with the learned
    ``alpha``; obstacles impose ``||p_j - c|| >= radius + body_radius - slack``, road edges
    ``a . p_j <= b - body_radius + slack``; the cost is the one of the convex controllers
    (tracking, heading, effort, smoothness, L1 slack penalty; no trust-region term). IPOPT is
    warm-started from the previous plan shifted by one period. No tightening: ``tightening`` is
    zero and ``stage1_*`` report the obstacles' tangent half-spaces at the planned stage-1
    position (the exact constraint is the disk, which the closed loop can check directly).

    Parameters
    ----------
    model : UnicycleModel
        The parameterized model.
    cfg : MPCConfig
        Controller settings (``max_iter`` is IPOPT's iteration limit).
    obstacles : sequence of Obstacle
        Static circular obstacles.
    edges : sequence of HalfSpace
        Road edges.
    """

    def __init__(
        self,
        model: UnicycleModel,
        cfg: MPCConfig,
        obstacles: Sequence[Obstacle] = (),
        edges: Sequence[HalfSpace] = (),
    ) -> None:
        super().__init__(model, cfg, obstacles, edges)
        self._build()

    def _build(self) -> None:
        cfg, N = self.cfg, self.cfg.horizon
        F = self.model.casadi_period_map
        opti = ca.Opti()
        X = opti.variable(3, N + 1)
        D = opti.variable(2, N)
        n_o, n_e = len(self.obstacles), len(self.edges)
        self._p_x0 = opti.parameter(3)
        self._p_alpha = opti.parameter(self.model.p)
        self._p_ref = opti.parameter(2, N)
        self._p_theta = opti.parameter(1, N)
        self._p_dprev = opti.parameter(2)
        opti.subject_to(X[:, 0] == self._p_x0)
        cost = 0
        for j in range(N):
            opti.subject_to(X[:, j + 1] == F(X[:, j], D[:, j], self._p_alpha))
            err = X[:2, j + 1] - self._p_ref[:, j]
            cost += cfg.w_track * ca.sumsqr(err)
            cost += cfg.w_heading * (X[2, j + 1] - self._p_theta[0, j]) ** 2
            cost += cfg.w_effort * ca.sumsqr(D[:, j])
            prev = self._p_dprev if j == 0 else D[:, j - 1]
            cost += cfg.w_smooth * ca.sumsqr(D[:, j] - prev)
            opti.subject_to(opti.bounded(-cfg.dv_max, D[:, j] - prev, cfg.dv_max))
        cost += cfg.w_terminal * ca.sumsqr(X[:2, N] - self._p_ref[:, N - 1])
        opti.subject_to(opti.bounded(cfg.vmin, ca.vec(D), cfg.v_max))
        self._slack = None
        if n_o + n_e:
            Sl = opti.variable(n_o + n_e, N)
            opti.subject_to(ca.vec(Sl) >= 0)
            cost += cfg.slack_penalty * ca.sum1(ca.sum2(Sl))
            for j in range(N):
                p = X[:2, j + 1]
                for k, o in enumerate(self.obstacles):
                    c = ca.DM(o.center)
                    dist = ca.sqrt(ca.sumsqr(p - c) + 1e-12)
                    opti.subject_to(dist >= o.radius + cfg.body_radius - Sl[k, j])
                for k, e in enumerate(self.edges):
                    a = ca.DM(e.normal)
                    opti.subject_to(ca.dot(a, p) <= e.offset - cfg.body_radius + Sl[n_o + k, j])
            self._slack = Sl
        opti.minimize(cost)
        opti.solver("ipopt", {"print_time": False, "error_on_fail": False},
                    {"print_level": 0, "sb": "yes", "max_iter": cfg.max_iter,
                     "tol": 1e-6, "acceptable_tol": 1e-4})
        self._opti, self._X, self._D = opti, X, D

    def solve(
        self,
        x0: np.ndarray,
        alpha: np.ndarray,
        ambiguity: AmbiguityLike | None = None,
        reference: Goal | np.ndarray | None = None,
        d_prev: np.ndarray | None = None,
    ) -> MPCSolution:
        """Solve the nonlinear program; same interface as the convex controllers.

        See :meth:`drmpc.controllers.base.BaseMPC.solve`; ``ambiguity`` is ignored.
        """
        t_start = time.perf_counter()
        N = self.cfg.horizon
        x0, alpha, d_prev, lin, ref = self._prepare(x0, alpha, reference, d_prev)
        heading = reference_headings(ref, x0)
        if not _is_finite(lin):
            positions = np.tile(x0[:2], (N, 1))
            raw = _not_solved("non-finite linearization (check alpha and x0)")
        else:
            opti = self._opti
            opti.set_value(self._p_x0, x0)
            opti.set_value(self._p_alpha, alpha)
            opti.set_value(self._p_ref, ref.T)
            opti.set_value(self._p_theta, heading[None, :])
            opti.set_value(self._p_dprev, d_prev)
            opti.set_initial(self._X, lin.x_nom.T)
            opti.set_initial(self._D, lin.d_nom.T)
            if self._slack is not None:
                opti.set_initial(self._slack, 0.0)
            raw = self._run(opti)
            positions = raw.X[1:, :2] if raw.ok else lin.x_nom[1:, :2]
        normals, offsets = self.constraint_geometry(positions)
        data = StepData(x0=x0, lin=lin, reference=ref, heading=heading,
                        d_prev=d_prev, normals=normals,
                        offsets=offsets, tightening=np.zeros((N, self.K)))
        return self._finish(raw, data, alpha, t_start)

    def _run(self, opti: ca.Opti) -> RawSolve:
        t0 = time.perf_counter()
        try:
            sol = opti.solve()
        except RuntimeError as exc:  # CasADi raises RuntimeError for IPOPT exceptions
            return RawSolve(False, "failed", str(exc), None, None, None, np.nan,
                            time.perf_counter() - t0, -1)
        # Opti's stats hold no total time: the solver time is the wall time of the IPOPT call.
        t_solver = time.perf_counter() - t0
        stats = opti.stats()
        status = str(stats.get("return_status", ""))
        iters = int(stats.get("iter_count", -1))
        if status not in _IPOPT_OK:
            return RawSolve(False, "failed", status, None, None, None, np.nan, t_solver, iters)
        X = np.asarray(sol.value(self._X)).reshape(3, -1).T
        D = np.asarray(sol.value(self._D)).reshape(2, -1).T
        if self._slack is not None:
            slack = np.maximum(np.asarray(sol.value(self._slack)).reshape(self.K, -1).T, 0.0)
        else:
            slack = np.zeros((self.cfg.horizon, 0))
        return RawSolve(
            ok=True,
            status="optimal" if status == "Solve_Succeeded" else "optimal_inaccurate",
            solver_status=status,
            X=X,
            D=D,
            slack=slack,
            cost=float(sol.value(opti.f)),
            solve_time=t_solver,
            iterations=iters,
        )
