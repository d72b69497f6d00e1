"""The nonlinear MPC as an SX NLP solved by IPOPT through CasADi's ``nlpsol``.

Multiple shooting on the decision vector ``z`` of :mod:`drmpc.layout`: equality constraints
``x_{j+1} = F(x_j, d_j; alpha)`` (``x_0`` the measured state), rate limits as constraints,
the input bounds and the slacks as variable bounds (``lbx``/``ubx``), obstacles as the exact
disks ``||p_j - c|| >= radius + body_radius + tau - s^t - s^p`` and road edges as half-spaces
``a . p_j <= b - body_radius - tau + s^t + s^p``, with the two slack levels of
:mod:`drmpc.layout`: ``0 <= s^t <= tau`` (the margin gives way first) and ``s^p >= 0``
(``tau`` a parameter of the NLP and the bound of ``s^t``; zero for the nominal controller,
which then has the physical level only). The cost is :class:`drmpc.cost.MPCCost` without the
trust-region term. The period map ``F`` is the robot's exact closed form when
``sum(alpha) = 1`` and the composition of plant steps otherwise
(:meth:`drmpc.model.ParametricModel.period_map_expr`).

Warm start: the primal guess is the caller's warm start or the nominal plan (the previous
plan shifted by one period); after a successful solve the multipliers are kept, shifted by
one period the same way, and the next solve starts from them with IPOPT's warm-start options
(:data:`WARM_START_OPTIONS`: ``warm_start_init_point``, a small initial barrier parameter).
Measured on the benchmark of ``benchmarks/peers``: 2-3 IPOPT iterations instead of 7-8. A
warm-started solve that fails is retried once cold. Each NLP (period-map form x cold/warm) is
built on first use.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np

from drmpc.backend import RawSolve, StepData
from drmpc.config import MPCConfig
from drmpc.cost import MPCCost
from drmpc.geometry import HalfSpace, Obstacle
from drmpc.model import ParametricModel
from drmpc.reference import reference_headings

__all__ = ["IpoptNLP"]

_IPOPT_OK = ("Solve_Succeeded", "Solved_To_Acceptable_Level")

#: IPOPT options of a solve started from the previous solution's shifted multipliers.
WARM_START_OPTIONS: dict[str, object] = {
    "warm_start_init_point": "yes", "mu_init": 1e-4, "warm_start_bound_push": 1e-6,
    "warm_start_mult_bound_push": 1e-6}


class IpoptNLP:
    """The nonlinear MPC problem of one controller, for IPOPT.

    Parameters
    ----------
    model : ParametricModel
        The learned model.
    cfg : MPCConfig
        Controller settings (``max_iter`` is IPOPT's iteration limit).
    cost : MPCCost
        The cost (built without the trust term).
    obstacles : sequence of Obstacle
        Static circular obstacles (exact disks).
    edges : sequence of HalfSpace
        Road edges.
    closed_form : bool or None
        Force the period map's form (``None``: the closed form exactly when
        ``model.uses_closed_form(alpha)``; ``False``: always the composition, e.g. to check
        the closed form against it).
    ipopt_options : mapping or None
        IPOPT options replacing the defaults (``print_level 0``, ``max_iter =
        cfg.max_iter``, ``tol 1e-6``, ``acceptable_tol 1e-4``; and, for warm-started solves,
        :data:`WARM_START_OPTIONS`).
    warm_start_duals : bool
        Whether to start from the previous solution's shifted multipliers (see above).
    """

    def __init__(self, model: ParametricModel, cfg: MPCConfig, cost: MPCCost,
                 obstacles: Sequence[Obstacle], edges: Sequence[HalfSpace],
                 closed_form: bool | None = None,
                 ipopt_options: Mapping[str, object] | None = None,
                 warm_start_duals: bool = True) -> None:
        self.model, self.cfg, self.cost = model, cfg, cost
        self.closed_form = closed_form
        self.ipopt_options = {"print_level": 0, "sb": "yes", "max_iter": cfg.max_iter,
                              "tol": 1e-6, "acceptable_tol": 1e-4, **(ipopt_options or {})}
        self.warm_start_duals = bool(warm_start_duals)
        self.obstacles, self.edges = tuple(obstacles), tuple(edges)
        self.layout = L = cost.layout
        self._solvers: dict[tuple[bool, bool], ca.Function] = {}
        self._duals: tuple[np.ndarray, np.ndarray] | None = None
        inf = math.inf
        lbx, ubx = np.full(L.size, -inf), np.full(L.size, inf)
        lbx[L.n_x:L.slack0], ubx[L.n_x:L.slack0] = cfg.v_min, cfg.v_max
        lbx[L.slack0:] = 0.0
        self._lbx, self._ubx = lbx, ubx
        N, nd = L.horizon, L.n_d
        n_o = len(self.obstacles)
        radii = np.array([o.radius + cfg.body_radius for o in self.obstacles])
        offsets = np.array([e.offset - cfg.body_radius for e in self.edges])
        lbg_stage = np.concatenate([radii, np.full(len(self.edges), -inf)])
        ubg_stage = np.concatenate([np.full(n_o, inf), offsets])
        self._lbg = np.concatenate([np.zeros(L.n_x), np.full(nd, -cfg.dv_max),
                                    np.tile(lbg_stage, N)])
        self._ubg = np.concatenate([np.zeros(L.n_x), np.full(nd, cfg.dv_max),
                                    np.tile(ubg_stage, N)])

    def _build(self, closed_form: bool, warm: bool) -> ca.Function:
        """Build the NLP solver; its parameters are ``(x0, alpha, d_prev, g, tau)``."""
        L, model = self.layout, self.model
        N, n, nu, K = L.horizon, L.n, L.n_input, L.n_constraints
        z = ca.SX.sym("z", L.size)
        x0 = ca.SX.sym("x0", n)
        alpha = ca.SX.sym("alpha", model.p)
        d_prev = ca.SX.sym("d_prev", nu)
        g = ca.SX.sym("g", self.cost.n_rows)
        tau = ca.SX.sym("tau", N * K)
        X = [x0] + [z[L.x(j):L.x(j) + n] for j in range(1, N + 1)]
        D = [z[L.d(j):L.d(j) + nu] for j in range(N)]
        St = [z[L.slack0 + j * K:L.slack0 + (j + 1) * K] for j in range(N)]
        Sp = [z[L.physical0 + j * K:L.physical0 + (j + 1) * K] for j in range(N)]
        dyn = [X[j + 1] - model.period_map_expr(X[j], D[j], alpha, closed_form)
               for j in range(N)]
        rates = [D[0] - d_prev] + [D[j] - D[j - 1] for j in range(1, N)]
        i, k = model.position_components
        stage = []
        n_o = len(self.obstacles)
        for j in range(N):
            p = ca.vertcat(X[j + 1][i], X[j + 1][k])
            dist = [ca.sqrt(ca.sumsqr(p - ca.DM(o.center)) + 1e-12) for o in self.obstacles]
            side = [ca.dot(ca.DM(e.normal), p) for e in self.edges]
            t_j = tau[j * K:(j + 1) * K]
            stage += [dist[m] + St[j][m] + Sp[j][m] - t_j[m] for m in range(n_o)]
            stage += [side[m] - St[j][n_o + m] - Sp[j][n_o + m] + t_j[n_o + m]
                      for m in range(len(side))]
        nlp = {"x": z, "p": ca.vertcat(x0, alpha, d_prev, g, tau),
               "f": self.cost.casadi(z, g),
               "g": ca.vertcat(*dyn, *rates, *stage)}
        ipopt = ({**WARM_START_OPTIONS, **self.ipopt_options} if warm
                 else dict(self.ipopt_options))
        opts: dict[str, Any] = {"expand": True, "print_time": False, "record_time": True,
                "error_on_fail": False, "ipopt": ipopt}
        return ca.nlpsol("drmpc_nmpc", "ipopt", nlp, opts)

    def solver(self, closed_form: bool, warm: bool = False) -> ca.Function:
        """Return the CasADi ``nlpsol`` of one period-map form, cold or warm (built once)."""
        key = (bool(closed_form), bool(warm))
        if key not in self._solvers:
            self._solvers[key] = self._build(*key)
        return self._solvers[key]

    def reset(self) -> None:
        """Forget the multipliers of the last solve (the next solve starts cold)."""
        self._duals = None

    def _shifted_duals(self, duals: tuple[np.ndarray, np.ndarray]
                       ) -> tuple[np.ndarray, np.ndarray]:
        """Shift the last solve's multipliers by one period (last stage repeated), by block."""
        L = self.layout

        def shift(v: np.ndarray, blocks: tuple[tuple[int, int], ...]) -> np.ndarray:
            out, start = np.empty_like(v), 0
            for size, width in blocks:
                block = v[start:start + size].reshape(L.horizon, width)
                out[start:start + size] = np.vstack([block[1:], block[-1:]]).ravel()
                start += size
            return out

        lam_x, lam_g = duals
        K = L.n_constraints
        return (shift(lam_x, ((L.n_x, L.n), (L.n_d, L.n_input), (L.n_level, K),
                              (L.n_level, K))),
                shift(lam_g, ((L.n_x, L.n), (L.n_d, L.n_input), (L.n_level, K))))

    def _call(self, closed: bool, duals: tuple[np.ndarray, np.ndarray] | None,
              args: dict) -> tuple[dict | None, str, int, float, float]:
        """One IPOPT run (warm if ``duals``).

        Returns the outputs or ``None``, the status, the iterations, IPOPT's wall time and the
        thread CPU time of the call.
        """
        solver = self.solver(closed, duals is not None)
        if duals is not None:
            args = {**args, "lam_x0": duals[0], "lam_g0": duals[1]}
        c0 = time.thread_time()
        try:
            out = solver(**args)
        except RuntimeError as exc:  # CasADi raises RuntimeError for IPOPT exceptions
            return None, str(exc), -1, math.nan, time.thread_time() - c0
        cpu = time.thread_time() - c0
        stats = solver.stats()
        return (out, str(stats.get("return_status", "")), int(stats.get("iter_count", -1)),
                float(stats.get("t_wall_total", math.nan)), cpu)

    def initial_guess(self, data: StepData) -> np.ndarray:
        """Return the ``z`` to start IPOPT from: the warm start if given, else the nominal."""
        X, D = np.array(data.lin.x_nom), np.array(data.lin.d_nom)
        ws = data.warm_start
        if ws is not None:
            if ws.inputs is not None:
                D = np.array(ws.inputs)
            if ws.states is not None:
                X = np.array(ws.states)
            elif ws.positions is not None:
                i, k = self.model.position_components
                X[:, i], X[:, k] = ws.positions[:, 0], ws.positions[:, 1]
                hc = self.model.heading_component
                if hc is not None:
                    X[1:, hc] = reference_headings(ws.positions[1:], ws.positions[0], X[0, hc])
        return self.layout.stack(X[1:], D)

    def solve(self, data: StepData) -> RawSolve:
        """Solve the NLP; never raises on solver failure."""
        closed = (self.model.uses_closed_form(data.alpha) if self.closed_form is None
                  else self.closed_form)
        g = self.cost.targets(reference=data.reference, heading=data.heading,
                              d_prev=data.d_prev, d_nom=data.lin.d_nom)
        L = self.layout
        ubx = self._ubx.copy()
        ubx[L.slack0:L.physical0] = np.maximum(np.ravel(data.tau), 0.0)   # s^t <= tau
        args = {"x0": self.initial_guess(data),
                "p": np.concatenate([data.x0, data.alpha, data.d_prev, g,
                                     np.ravel(data.tau)]),
                "lbx": self._lbx, "ubx": ubx, "lbg": self._lbg, "ubg": self._ubg}
        duals = (self._shifted_duals(self._duals)
                 if self.warm_start_duals and self._duals is not None
                 else None)
        self._duals = None
        out, status, iters, t_solver, cpu = self._call(closed, duals, args)
        if duals is not None and status not in _IPOPT_OK:  # retry cold once
            out, status, iters, t_cold, cpu_cold = self._call(closed, None, args)
            t_solver += t_cold
            cpu += cpu_cold
        if out is None:
            return RawSolve.solver_error(status)
        if status not in _IPOPT_OK:
            return RawSolve.failed(status, solve_time=t_solver, iterations=iters,
                                   solver_cpu_time=cpu)
        self._duals = (np.asarray(out["lam_x"]).reshape(-1),
                       np.asarray(out["lam_g"]).reshape(-1))
        X, D, slack, slack_p = self.layout.split(np.asarray(out["x"]).reshape(-1))
        # IPOPT relaxes the bounds by ~1e-8: slacks of -1e-8 times the penalty would shift
        # its objective by ~1e-3; report the cost of the plan returned (slacks clipped at 0)
        slack, slack_p = np.maximum(slack, 0.0), np.maximum(slack_p, 0.0)
        cost = self.cost.value(self.layout.stack(X, D, slack, slack_p), g)
        return RawSolve.solved(accurate=status == "Solve_Succeeded", solver_status=status,
                               X=np.vstack([data.x0, X]), D=D, slack=slack,
                               slack_physical=slack_p, cost=cost,
                               solve_time=t_solver, iterations=iters, solver_cpu_time=cpu)
