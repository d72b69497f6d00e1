"""Clarabel settings on the DR-MPC's own QPs: CPU of the solve, distance to the default's optimum.

Issue 22 asks for the solver's settings "tuned with accuracy checked". This script captures
the one-level QPs (:class:`drmpc.backends.ClarabelQP`) that the DR-MPC solves in one closed
loop of a scenario (default ``three_zones``, 10 s, seed 0), then re-solves them in place, as
drmpc does, with each variant of the settings, the variants interleaved QP by QP. The capture
goes through Clarabel's public API only: while the controller is built, ``clarabel.DefaultSolver``
is a recorder that keeps the data each solver is made with (``P, q, A, b, cones``) and every
``update`` (drmpc's own attributes are not read); the one-level problem is the smaller of the
two the backend builds. Per variant it prints the median and total
thread CPU of ``solve()``, the iterations, the statuses and the largest distance of the
optimum to the default settings' (``max |x - x_default|`` over the QPs, in the units of the
decision vector: m, rad and rad/s for states and inputs, m for slacks; states and inputs
also apart), of the objective (absolute and relative) and Clarabel's primal residual.

Usage: ``python benchmarks/clarabel_settings.py [--scenario three_zones] [--seed 0]``
"""

from __future__ import annotations

import argparse
import os
import time

import clarabel
import numpy as np

VARIANTS = {
    "default": {},
    "no iterative refinement": {"iterative_refinement_enable": False},
    "refinement max_iter 2": {"iterative_refinement_max_iter": 2},
    "tolerances 1e-7": {"tol_gap_abs": 1e-7, "tol_gap_rel": 1e-7, "tol_feas": 1e-7},
    "tolerances 1e-6": {"tol_gap_abs": 1e-6, "tol_gap_rel": 1e-6, "tol_feas": 1e-6},
    "max_step_fraction 0.995": {"max_step_fraction": 0.995},
}


class _Recorder:
    """Stands in for a Clarabel solver: records its data and every update, forwards every call."""

    def __init__(self, P, q, A, b, cones, settings):
        self.data = (P, np.array(q), A, np.array(b), list(cones))
        self.updates: list[dict] = []
        self._s = _SOLVER(P, q, A, b, cones, settings)

    def update(self, **kw):
        self.updates.append({k: (v[0].copy(), np.array(v[1])) if isinstance(v, tuple)
                             else np.array(v) for k, v in kw.items()})
        return self._s.update(**kw)

    def solve(self):
        return self._s.solve()

    def __getattr__(self, name):
        return getattr(self._s, name)


_SOLVER = clarabel.DefaultSolver


def capture(scenario: str, seed: int):
    """The one-level QP of the scenario's DR-MPC, its updates in one closed loop, the controller."""
    from scenarios.loop.closed_loop import closed_loop
    from scenarios.loop.controllers import build_controller
    from scenarios.schema.config import load_scenario

    base = load_scenario(scenario)
    data = base.model_dump()
    data["timing"].update(duration=10.0, stop_at_goal=False)
    sc = type(base).model_validate(data)
    made: list[_Recorder] = []

    def recorder(*args):
        made.append(_Recorder(*args))
        return made[-1]

    clarabel.DefaultSolver = recorder       # Clarabel's public constructor, while building
    try:
        built = build_controller("drmpc", sc)
    finally:
        clarabel.DefaultSolver = _SOLVER
    one = min(made, key=lambda r: r.data[1].size)   # the one-level problem: fewer variables
    closed_loop(sc, built, seed)
    return one, built.policy.controller


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="three_zones")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    one, ctrl = capture(args.scenario, args.seed)
    P, q0, A, b0, cones = one.data
    log = one.updates
    solvers = {}
    for name, extra in VARIANTS.items():
        s = clarabel.DefaultSettings()
        s.verbose = False
        s.presolve_enable = False
        s.max_iter = ctrl.cfg.max_iter
        for key, value in extra.items():
            setattr(s, key, value)
        solvers[name] = clarabel.DefaultSolver(P, q0.copy(), A, b0.copy(), cones, s)
    rec = {name: {"cpu": [], "x": [], "obj": [], "it": [], "status": []} for name in VARIANTS}
    viol: dict[str, list[float]] = {name: [] for name in VARIANTS}
    for kw in log:
        for name, solver in solvers.items():       # interleaved QP by QP
            solver.update(**kw)
            c0 = time.thread_time()
            sol = solver.solve()
            rec[name]["cpu"].append(time.thread_time() - c0)
            rec[name]["x"].append(np.array(sol.x))
            rec[name]["obj"].append(sol.obj_val)
            rec[name]["it"].append(sol.iterations)
            rec[name]["status"].append(str(sol.status))
            viol[name].append(float(sol.r_prim))
    ref = rec["default"]
    L = ctrl.layout                        # the order of the decision vector (drmpc.layout)

    print(f"load average {os.getloadavg()[0]:.2f}; {args.scenario}, seed {args.seed}: "
          f"{len(log)} QPs of {q0.size} variables and {A.shape[0]} rows, re-solved "
          "in place per variant, interleaved")
    for name, r in rec.items():
        cpu = np.array(r["cpu"])
        dx = max(float(np.max(np.abs(a - b))) for a, b in zip(r["x"], ref["x"], strict=True))
        dobj = max(abs(a - b) for a, b in zip(r["obj"], ref["obj"], strict=True))
        statuses = {s: r["status"].count(s) for s in sorted(set(r["status"]))}
        dxs = max(float(np.max(np.abs(a[:L.n_x] - b[:L.n_x])))
                  for a, b in zip(r["x"], ref["x"], strict=True))
        dxd = max(float(np.max(np.abs(a[L.n_x:L.slack0] - b[L.n_x:L.slack0])))
                  for a, b in zip(r["x"], ref["x"], strict=True))
        rel = max(abs(a - b) / max(abs(b), 1e-12)
                  for a, b in zip(r["obj"], ref["obj"], strict=True))
        print(f"  {name:26} solve CPU median {1e3 * np.median(cpu):6.3f} ms (ratio to default "
              f"{np.median(cpu) / np.median(ref['cpu']):5.3f}), total {np.sum(cpu):.3f} s; "
              f"iterations median {np.median(r['it']):4.1f}; max |x - x_default| {dx:.2e}, "
              f"|obj - obj_default| {dobj:.2e}; {statuses}")
        print(f"  {'':26} states {dxs:.2e}, inputs {dxd:.2e} (max |diff|); objective relative "
              f"{rel:.2e}; Clarabel's primal residual max {max(viol[name]):.2e}")


if __name__ == "__main__":
    main()
