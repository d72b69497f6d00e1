"""Peer benchmark: drmpc's NonlinearMPC against the same NMPC built in do-mpc.

Both controllers solve the same nonlinear program with IPOPT (same options): the unicycle's
exact closed-form period map (``sum(alpha) = 1``; the same CasADi expression from
``drmpc.UnicycleModel.period_map_expr``) with the predictor weights as a parameter, N = 20
stages, 3 obstacles as exact disks and 2 road edges, each as a soft constraint with one slack
per stage and an L1 penalty, input bounds, rate limits relative to the last input, and the
tracking / heading / effort / smoothness cost of ``drmpc.cost.MPCCost`` (no trust term).

do-mpc has no rate limits on the input, so the last input is appended to its state
(``u_prev+ = u``) and ``|u - u_prev| <= dv_max`` is an ``nl_cons``; its ``nl_cons`` and stage
costs act on ``x_k`` for ``k = 0..N-1``, so the constraints are written on the next state
``F(x_k, u_k)`` and the cost on ``x_1..x_N`` through ``lterm`` (``x_0`` is fixed: a constant)
and ``mterm``. The two NLPs have the same minimizers.

Contenders (IPOPT 3.14 with MUMPS in both; the same options ``tol = 1e-6``,
``acceptable_tol = 1e-4``, ``max_iter = 200``):

* drmpc ``NonlinearMPC`` as shipped: primal and dual warm start from the previous solution
  shifted by one period, with ``drmpc.backends.ipopt_nlp.WARM_START_OPTIONS``;
* drmpc ``NonlinearMPC(warm_start_duals=False)``: primal warm start only;
* do-mpc as a practitioner builds it (its own warm start: the previous primal and dual
  solution, unshifted, with IPOPT's default initialization);
* do-mpc given drmpc's warm-start options too (it passes the previous multipliers, so IPOPT
  then uses them).

The closed loop is driven by drmpc's controller; at every state all contenders are called
with the same state, last input and reference, interleaved, and timed by the CPU time of the
calling thread (``time.thread_time``) next to the wall time. The first call of each is left
out. Agreement: a second pass with IPOPT's ``tol = 1e-10`` compares the plans (inputs, rad/s)
and the cost of both plans under ``MPCCost``.

Run: ``pip install -e ".[peers]"`` then ``python benchmarks/peers/bench_nmpc_do_mpc.py``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
import warnings

import casadi as ca
import numpy as np

from drmpc import HalfSpace, MPCConfig, NonlinearMPC, Obstacle, UnicycleModel
from drmpc.backends.ipopt_nlp import WARM_START_OPTIONS
from drmpc.reference import reference_headings, reference_positions

with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # do-mpc warns about its optional features at import
    import do_mpc

# do-mpc calls numpy functions on CasADi values (CasADi 3.8 prints a notice once); its
# "rterm not set" warning is expected: the smoothness term is in lterm here
warnings.filterwarnings("ignore", message="rterm was not set")
try:
    ca.GlobalOptions.setNumpyMode(-1)
except AttributeError:
    pass

ALPHA = np.array([0.6, 0.4, 0.0])
OBSTACLES = [Obstacle((3.0, 0.6), 0.4), Obstacle((5.0, -0.6), 0.4), Obstacle((7.0, 0.6), 0.4)]
EDGES = [HalfSpace((0, 1), 2.0), HalfSpace((0, -1), 2.0)]
GOAL = np.array([9.0, 0.0])


def ipopt_options(cfg: MPCConfig, tol: float) -> dict:
    """IPOPT options shared by the contenders (drmpc's, with the given tolerance)."""
    return {"print_level": 0, "sb": "yes", "max_iter": cfg.max_iter, "tol": tol,
            "acceptable_tol": 1e-4 if tol >= 1e-6 else tol}


class DoMpcNMPC:
    """The same NMPC in do-mpc (discrete model, SX)."""

    def __init__(self, model: UnicycleModel, cfg: MPCConfig, tol: float,
                 extra_ipopt: dict | None = None) -> None:
        self.model, self.cfg = model, cfg
        N = cfg.horizon
        m = do_mpc.model.Model("discrete", "SX")
        p = m.set_variable("_x", "p", (2, 1))
        th = m.set_variable("_x", "theta", (1, 1))
        up = m.set_variable("_x", "u_prev", (2, 1))
        u = m.set_variable("_u", "d", (2, 1))
        ref = m.set_variable("_tvp", "ref", (2, 1))
        th_ref = m.set_variable("_tvp", "theta_ref", (1, 1))
        alpha = m.set_variable("_tvp", "alpha", (model.p, 1))
        xn = model.period_map_expr(ca.vertcat(p, th), u, alpha, closed_form=True)
        m.set_rhs("p", xn[0:2])
        m.set_rhs("theta", xn[2])
        m.set_rhs("u_prev", u)
        m.setup()
        # after setup, expressions must be written in the model's own symbols
        p, th, up, u = m.x["p"], m.x["theta"], m.x["u_prev"], m.u["d"]
        ref, th_ref, alpha = m.tvp["ref"], m.tvp["theta_ref"], m.tvp["alpha"]
        xn = model.period_map_expr(ca.vertcat(p, th), u, alpha, closed_form=True)
        mpc = do_mpc.controller.MPC(m)
        mpc.settings.n_horizon = N
        mpc.settings.t_step = model.dt
        mpc.settings.n_robust = 0
        mpc.settings.store_full_solution = False
        mpc.settings.nlpsol_opts = {"print_time": False, "record_time": True,
                                    **{f"ipopt.{k}": v for k, v in
                                       {**(extra_ipopt or {}),
                                        **ipopt_options(cfg, tol)}.items()}}
        head = cfg.w_heading * (th - th_ref) ** 2
        lterm = (cfg.w_track * ca.sumsqr(p - ref) + head + cfg.w_effort * ca.sumsqr(u)
                 + cfg.w_smooth * ca.sumsqr(u - up))
        mterm = (cfg.w_track + cfg.w_terminal) * ca.sumsqr(p - ref) + head
        mpc.set_objective(lterm=lterm, mterm=mterm)
        mpc.bounds["lower", "_u", "d"] = cfg.v_min
        mpc.bounds["upper", "_u", "d"] = cfg.v_max
        pn = xn[0:2]  # the constraints act on the next state, as in drmpc
        for k, o in enumerate(OBSTACLES):
            rho = o.radius + cfg.body_radius
            mpc.set_nl_cons(f"obstacle{k}", rho - ca.sqrt(ca.sumsqr(pn - ca.DM(o.center))
                                                          + 1e-12),
                            ub=0.0, soft_constraint=True, penalty_term_cons=cfg.slack_penalty)
        for k, e in enumerate(EDGES):
            mpc.set_nl_cons(f"edge{k}", ca.dot(ca.DM(e.normal), pn)
                            - (e.offset - cfg.body_radius),
                            ub=0.0, soft_constraint=True, penalty_term_cons=cfg.slack_penalty)
        mpc.set_nl_cons("rate_up", u - up, ub=cfg.dv_max)
        mpc.set_nl_cons("rate_down", up - u, ub=cfg.dv_max)
        self._tvp = mpc.get_tvp_template()
        mpc.set_tvp_fun(lambda t_now: self._tvp)
        mpc.setup()
        self.mpc = mpc

    def start(self, x0: np.ndarray, d_prev: np.ndarray) -> None:
        """Initial guess: the state held, inputs zero (do-mpc warm-starts from then on)."""
        self.mpc.x0 = np.concatenate([x0, d_prev])
        self.mpc.u0 = np.asarray(d_prev, dtype=float)
        self.mpc.set_initial_guess()

    def make_step(self, x0, d_prev, reference, heading, alpha) -> np.ndarray:
        """One call: set the parameters, then do-mpc's ``make_step``."""
        for k in range(self.cfg.horizon + 1):
            j = max(k - 1, 0)  # tvp_0 enters only the constant stage cost of x_0
            self._tvp["_tvp", k, "ref"] = reference[j]
            self._tvp["_tvp", k, "theta_ref"] = heading[j]
            self._tvp["_tvp", k, "alpha"] = alpha
        self.mpc.u0 = np.asarray(d_prev, dtype=float)
        return self.mpc.make_step(np.concatenate([x0, d_prev])).ravel()

    def plan(self) -> np.ndarray:
        """Planned inputs ``(N, 2)`` of the last call."""
        return np.array([np.asarray(self.mpc.opt_x_num["_u", k, 0]).ravel()
                         for k in range(self.cfg.horizon)])

    def iterations(self) -> int:
        return int(self.mpc.solver_stats.get("iter_count", -1))


def run(model, cfg, steps: int, seed: int, tol: float):
    """Closed loop driven by drmpc's default controller; every contender called per state."""
    opts = ipopt_options(cfg, tol)
    ours = {"drmpc": NonlinearMPC(model, cfg, OBSTACLES, EDGES, ipopt_options=opts),
            "drmpc cold duals": NonlinearMPC(model, cfg, OBSTACLES, EDGES, ipopt_options=opts,
                                             warm_start_duals=False)}
    peers = {"do-mpc": DoMpcNMPC(model, cfg, tol),
             "do-mpc + warm options": DoMpcNMPC(model, cfg, tol, WARM_START_OPTIONS)}
    names = [*ours, *peers]
    rng = np.random.default_rng(seed)
    x, d = np.zeros(3), np.zeros(2)
    for peer in peers.values():
        peer.start(x, d)
    rec = {name: {k: [] for k in ("cpu", "wall", "iters", "du", "dcost")} for name in names}
    for k in range(steps + 1):
        ref = reference_positions(GOAL, x[:2], cfg.horizon, model.dt, cfg.cruise_speed)
        heading = reference_headings(ref, x[:2], x[2])
        plans, costs = {}, {}
        for name in names:
            c0, w0 = time.thread_time(), time.perf_counter()
            if name in ours:
                sol = ours[name].solve(x, ALPHA, None, GOAL, d)
                c1, w1 = time.thread_time(), time.perf_counter()
                assert sol.solved, sol.message
                plans[name], costs[name], iters = sol.plan_d, sol.cost, sol.iterations
            else:
                peers[name].make_step(x, d, ref, heading, ALPHA)
                c1, w1 = time.thread_time(), time.perf_counter()
                plans[name], iters = peers[name].plan(), peers[name].iterations()
                costs[name] = _cost_of(ours["drmpc"], x, d, ref, heading, plans[name])
            if k > 0:
                r = rec[name]
                r["cpu"].append(c1 - c0)
                r["wall"].append(w1 - w0)
                r["iters"].append(iters)
        if k > 0:
            for name in names:
                rec[name]["du"].append(float(np.abs(plans[name] - plans["drmpc"]).max()))
                rec[name]["dcost"].append(abs(costs[name] - costs["drmpc"])
                                          / max(abs(costs["drmpc"]), 1e-12))
        d = plans["drmpc"][0]
        x = model.period_map(x, d, ALPHA) + 1e-3 * rng.standard_normal(3)
    return {name: {k: np.array(v) for k, v in r.items()} for name, r in rec.items()}


def _cost_of(ctrl, x0, d_prev, ref, heading, plan_d) -> float:
    """drmpc's cost (MPCCost, slacks at their smallest admissible values) of a plan."""
    from drmpc.cost import MPCCost

    cfg, model = ctrl.cfg, ctrl.model
    X = model.rollout(x0, plan_d, ALPHA)[1:]
    P = X[:, :2]
    slack = np.zeros((cfg.horizon, len(OBSTACLES) + len(EDGES)))
    for i, o in enumerate(OBSTACLES):
        slack[:, i] = np.maximum(o.radius + cfg.body_radius
                                 - np.linalg.norm(P - np.array(o.center), axis=1), 0.0)
    for i, e in enumerate(EDGES):
        slack[:, len(OBSTACLES) + i] = np.maximum(P @ np.array(e.normal) - e.offset
                                                  + cfg.body_radius, 0.0)
    cost = MPCCost(cfg, ctrl.layout, (0, 1), 2, trust=False)
    g = cost.targets(reference=ref, heading=heading, d_prev=d_prev, d_nom=plan_d)
    return cost.value(ctrl.layout.stack(X, plan_d, slack), g)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=60, help="timed calls per run")
    ap.add_argument("--runs", type=int, default=2)
    args = ap.parse_args()
    print(f"machine: {platform.platform()} | cpu_count={os.cpu_count()} | python "
          f"{platform.python_version()} | casadi {ca.__version__} | do-mpc "
          f"{do_mpc.__version__} | numpy {np.__version__}")
    model = UnicycleModel()
    cfg = MPCConfig(horizon=20, beta=0.05)
    print(f"N = {cfg.horizon}, {len(OBSTACLES)} obstacles, {len(EDGES)} edges, "
          f"steps_per_period = {model.steps_per_period}, alpha = {ALPHA}; medians over "
          f"{args.steps} calls per run (ms)")
    for r in range(args.runs):
        res = run(model, cfg, args.steps, seed=r, tol=1e-6)
        print(f"run {r + 1}:")
        base = np.median(res["drmpc"]["cpu"])
        for name, v in res.items():
            cpu = np.median(v["cpu"])
            print(f"  {name:<22} cpu {1e3 * cpu:6.2f}  wall {1e3 * np.median(v['wall']):6.2f}"
                  f"  iters {np.median(v['iters']):4.1f}  cpu / drmpc's {cpu / base:5.2f}  "
                  f"plan vs drmpc's <= {v['du'].max():.1e} rad/s")
        print(f"  TARGET do-mpc / drmpc CPU {np.median(res['do-mpc']['cpu']) / base:.2f} "
              f"(>= 2); with drmpc's warm-start options "
              f"{np.median(res['do-mpc + warm options']['cpu']) / base:.2f}")
    res = run(model, cfg, 30, seed=7, tol=1e-10)
    for name in ("drmpc cold duals", "do-mpc", "do-mpc + warm options"):
        print(f"agreement at IPOPT tol = 1e-10 over {res[name]['du'].size} states, {name} vs "
              f"drmpc: largest input difference {res[name]['du'].max():.1e} rad/s, largest "
              f"relative cost difference {res[name]['dcost'].max():.1e}  (target <= 1e-6)")


if __name__ == "__main__":
    main()
