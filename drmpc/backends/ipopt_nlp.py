"""The nonlinear MPC as an SX NLP solved by IPOPT through CasADi's ``nlpsol``.

Multiple shooting on the decision vector ``z`` of :mod:`drmpc.layout`: equality constraints
``x_{j+1} = F(x_j, d_j; alpha)`` (``x_0`` the measured state), rate limits as constraints,
the input bounds and ``slack >= 0`` as variable bounds (``lbx``/``ubx``), obstacles as the
exact disks ``||p_j - c|| >= radius + body_radius - slack`` and road edges as half-spaces
``a . p_j <= b - body_radius + slack``. The cost is :class:`drmpc.cost.MPCCost` without the
trust-region term. The period map ``F`` is the robot's exact closed form when
``sum(alpha) = 1`` and the composition of plant steps otherwise
(:meth:`drmpc.model.ParametricModel.period_map_expr`): two NLPs, each built on first use.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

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
    """

    def __init__(self, model: ParametricModel, cfg: MPCConfig, cost: MPCCost,
                 obstacles: Sequence[Obstacle], edges: Sequence[HalfSpace],
                 closed_form: bool | None = None) -> None:
        self.model, self.cfg, self.cost = model, cfg, cost
        self.closed_form = closed_form
        self.obstacles, self.edges = tuple(obstacles), tuple(edges)
        self.layout = L = cost.layout
        self._solvers: dict[bool, ca.Function] = {}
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

    def _build(self, closed_form: bool) -> ca.Function:
        """Build the NLP solver; its parameters are ``(x0, alpha, d_prev, g)``."""
        L, cfg, model = self.layout, self.cfg, self.model
        N, n, nu, K = L.horizon, L.n, L.n_input, L.n_constraints
        z = ca.SX.sym("z", L.size)
        x0 = ca.SX.sym("x0", n)
        alpha = ca.SX.sym("alpha", model.p)
        d_prev = ca.SX.sym("d_prev", nu)
        g = ca.SX.sym("g", self.cost.n_rows)
        X = [x0] + [z[L.x(j):L.x(j) + n] for j in range(1, N + 1)]
        D = [z[L.d(j):L.d(j) + nu] for j in range(N)]
        Sl = [z[L.slack0 + j * K:L.slack0 + (j + 1) * K] for j in range(N)]
        dyn = [X[j + 1] - model.period_map_expr(X[j], D[j], alpha, closed_form)
               for j in range(N)]
        rates = [D[0] - d_prev] + [D[j] - D[j - 1] for j in range(1, N)]
        i, k = model.position_components
        stage = []
        for j in range(N):
            p = ca.vertcat(X[j + 1][i], X[j + 1][k])
            for m, o in enumerate(self.obstacles):
                stage.append(ca.sqrt(ca.sumsqr(p - ca.DM(o.center)) + 1e-12) + Sl[j][m])
            for m, e in enumerate(self.edges):
                stage.append(ca.dot(ca.DM(e.normal), p) - Sl[j][len(self.obstacles) + m])
        nlp = {"x": z, "p": ca.vertcat(x0, alpha, d_prev, g), "f": self.cost.casadi(z, g),
               "g": ca.vertcat(*dyn, *rates, *stage)}
        opts = {"expand": True, "print_time": False, "record_time": True,
                "error_on_fail": False,
                "ipopt": {"print_level": 0, "sb": "yes", "max_iter": cfg.max_iter,
                          "tol": 1e-6, "acceptable_tol": 1e-4}}
        return ca.nlpsol("drmpc_nmpc", "ipopt", nlp, opts)

    def solver(self, closed_form: bool) -> ca.Function:
        """Return the CasADi ``nlpsol`` of one period-map form (built on first use)."""
        if closed_form not in self._solvers:
            self._solvers[closed_form] = self._build(closed_form)
        return self._solvers[closed_form]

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
        return self.layout.stack(X[1:], D, np.zeros((self.layout.horizon,
                                                    self.layout.n_constraints)))

    def solve(self, data: StepData) -> RawSolve:
        """Solve the NLP; never raises on solver failure."""
        closed = (self.model.uses_closed_form(data.alpha) if self.closed_form is None
                  else self.closed_form)
        solver = self.solver(closed)
        g = self.cost.targets(reference=data.reference, heading=data.heading,
                              d_prev=data.d_prev, d_nom=data.lin.d_nom)
        params = np.concatenate([data.x0, data.alpha, data.d_prev, g])
        try:
            out = solver(x0=self.initial_guess(data), p=params, lbx=self._lbx, ubx=self._ubx,
                         lbg=self._lbg, ubg=self._ubg)
        except RuntimeError as exc:  # CasADi raises RuntimeError for IPOPT exceptions
            return RawSolve.solver_error(str(exc))
        stats = solver.stats()
        status = str(stats.get("return_status", ""))
        iters = int(stats.get("iter_count", -1))
        t_solver = float(stats.get("t_wall_total", math.nan))
        if status not in _IPOPT_OK:
            return RawSolve.failed(status, solve_time=t_solver, iterations=iters)
        X, D, slack = self.layout.split(np.asarray(out["x"]).reshape(-1))
        # IPOPT relaxes the bounds by ~1e-8: slacks of -1e-8 times the penalty would shift
        # its objective by ~1e-3; report the cost of the plan returned (slacks clipped at 0)
        slack = np.maximum(slack, 0.0)
        cost = self.cost.value(self.layout.stack(X, D, slack), g)
        return RawSolve.solved(accurate=status == "Solve_Succeeded", solver_status=status,
                               X=np.vstack([data.x0, X]), D=D, slack=slack, cost=cost,
                               solve_time=t_solver, iterations=iters)
