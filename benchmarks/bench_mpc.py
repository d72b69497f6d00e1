"""Solve-time benchmark of the drmpc controllers (N = 20 stages, 3 obstacles, S = 300 atoms).

Each controller runs its own closed loop on the learned model (alpha fixed, small additive
noise) for ``--steps`` MPC periods, the four fast controllers interleaved period by period so
that the load of the shared machine affects them alike; every step changes the data: the
measured state, the previous input, the linearization and a fresh set of T = S + m - 1
one-step residual atoms (so that the m-block sums give S period atoms). The first solve
(cvxpy compilation, solver construction) is excluded; medians and 90 % quantiles are over the
remaining re-solves.

Times:
- ``wall``: end-to-end ``solve`` (linearization, stage atoms, tightening, solve, extraction);
- ``clarabel``: Clarabel's own solve time (its ``solve_time`` minus the setup time measured
  once by a zero-iteration solve, because after an in-place update Clarabel's ``solve_time``
  still contains the construction's setup);
- ``qp_e2e`` (direct path only): data update + ``solver.solve()`` + extraction, i.e. the
  end-to-end time of the QP path without linearization and tightening;
- ``wall of solver.solve()`` (direct path only): the Python wall time around Clarabel's solve
  call, an upper bound of Clarabel's own time (the ``clarabel`` figure is a slight lower bound:
  the zero-iteration calibration solve also pays for the initial factorization).

Run: ``python benchmarks/bench_mpc.py`` (about 1-3 minutes on 2 cores).
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from drmpc import (
    DRMPC,
    HalfSpace,
    MPCConfig,
    NominalMPC,
    Obstacle,
    SimpleAmbiguity,
    UnicycleModel,
)

ALPHA = np.array([0.6, 0.4, 0.0])
OBSTACLES = [Obstacle((3.0, 0.6), 0.4), Obstacle((5.0, -0.6), 0.4), Obstacle((7.0, 0.6), 0.4)]
EDGES = [HalfSpace((0, 1), 2.0), HalfSpace((0, -1), 2.0)]
GOAL = np.array([9.0, 0.0])


def ambiguity_stream(n_atoms: int, m: int, steps: int, seed: int):
    """A seeded sequence of ambiguity sets whose residual statistics drift slowly."""
    rng = np.random.default_rng(seed)
    T = n_atoms + m - 1
    for k in range(steps):
        scale = 5e-4 * (1.0 + 0.3 * np.sin(0.1 * k))
        center = np.array([0.05 * k, 0.0, 0.0])
        atoms = center + scale * rng.standard_normal((T, 3))
        yield SimpleAmbiguity(atoms=atoms, center=center, radius=1e-4 * (1 + 0.2 * rng.random()))


class _Loop:
    """One controller's own closed loop, advanced one MPC period at a time."""

    def __init__(self, ctrl, model, seed: int, qp_timer=None):
        self.ctrl, self.model, self.qp_timer = ctrl, model, qp_timer
        self.rng = np.random.default_rng(seed + 1)
        self.x, self.d = np.zeros(3), np.zeros(2)
        self.walls, self.clar, self.qp, self.statuses = [], [], [], []

    def step(self, amb, record: bool) -> None:
        sol = self.ctrl.solve(self.x, ALPHA, amb, GOAL, self.d)
        if record:
            self.walls.append(sol.wall_time)
            self.clar.append(sol.solve_time)
            self.statuses.append(sol.status)
            if self.qp_timer is not None:
                self.qp.append(self.qp_timer())
        self.d = sol.d
        self.x = self.model.period_map(self.x, self.d, ALPHA) + 1e-3 * self.rng.standard_normal(3)


def run_interleaved(loops, model, n_atoms: int, steps: int, seed: int = 0):
    """Advance every loop by one period in turn (so machine load hits all of them alike).

    All loops see the same ambiguity sets; the first solve of each is not recorded.
    """
    for k, amb in enumerate(ambiguity_stream(n_atoms, model.m, steps + 1, seed)):
        for loop in loops:
            loop.step(amb, record=k > 0)
    return [(np.array(lp.walls), np.array(lp.clar), np.array(lp.qp), lp.statuses)
            for lp in loops]


def run(ctrl, model, n_atoms: int, steps: int, seed: int = 0):
    return run_interleaved([_Loop(ctrl, model, seed)], model, n_atoms, steps, seed)[0]


def summary(name, walls, clar, statuses, extra=""):
    counts = {s: statuses.count(s) for s in sorted(set(statuses))}
    print(f"{name:<34} n={walls.size:3d}  wall median {1e3 * np.median(walls):7.2f} ms "
          f"(p90 {1e3 * np.quantile(walls, 0.9):7.2f})  clarabel median "
          f"{1e3 * np.nanmedian(clar):7.2f} ms {extra} {counts}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=60, help="re-solves per controller")
    parser.add_argument("--conic-steps", type=int, default=50,
                        help="re-solves of the general conic form per S")
    parser.add_argument("--atoms", type=int, default=300)
    args = parser.parse_args()

    print(f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, "
          f"cpu_count={os.cpu_count()}, python {platform.python_version()}")
    model = UnicycleModel()
    N, S = 20, args.atoms
    cfg = MPCConfig(horizon=N, beta=0.05)
    cfg_cl = MPCConfig(horizon=N, beta=0.05, backend="clarabel")
    print(f"N={N}, obstacles={len(OBSTACLES)}, edges={len(EDGES)}, S={S} atoms, "
          f"m={model.m}, steps={args.steps}")

    ctrl_dr_cl = DRMPC(model, cfg_cl, OBSTACLES, EDGES)
    backend = ctrl_dr_cl._backend
    orig_solve = backend.solve
    last, call = {}, []

    def timed_solve(data):
        t0 = time.perf_counter()
        raw = orig_solve(data)
        last["t"] = time.perf_counter() - t0
        call.append(backend.last_solver_call_time)
        return raw

    backend.solve = timed_solve
    names = ["nominal  cvxpy", "dr closed-form  cvxpy", "nominal  direct clarabel",
             "dr closed-form  direct clarabel"]
    loops = [_Loop(NominalMPC(model, cfg, OBSTACLES, EDGES), model, 0),
             _Loop(DRMPC(model, cfg, OBSTACLES, EDGES), model, 0),
             _Loop(NominalMPC(model, cfg_cl, OBSTACLES, EDGES), model, 0),
             _Loop(ctrl_dr_cl, model, 0, qp_timer=lambda: last["t"])]
    out = run_interleaved(loops, model, S, args.steps)
    results = dict(zip(names, out, strict=True))
    for name in names[:3]:
        walls, clar, _, st = results[name]
        summary(name, walls, clar, st)
    walls, clar, qp, st = results[names[3]]
    summary(names[3], walls, clar, st,
            extra=f" qp_e2e median {1e3 * np.median(qp):6.2f} ms, wall of solver.solve() "
                  f"median {1e3 * np.median(call[1:]):6.2f} ms")

    w_nom, w_dr = results[names[0]][0], results[names[1]][0]
    print(f"\nTARGET dr/nominal through cvxpy: ratio of wall medians "
          f"{np.median(w_dr) / np.median(w_nom):.3f}, median of paired per-step ratios "
          f"{np.median(w_dr / w_nom):.3f}  (<= 1.3)")
    clar_med = np.median(clar)
    print(f"TARGET direct path QP end-to-end / clarabel: {np.median(qp) / clar_med:.3f}  (<= 2)")
    print(f"       direct path full solve() wall / clarabel: {np.median(walls) / clar_med:.3f}")

    print("\ngeneral conic reformulation (cvxpy + Clarabel) vs closed form, per S:")
    for s_atoms in (30, 100, 300):
        cf = DRMPC(model, cfg, OBSTACLES, EDGES)
        w_cf, c_cf, _, st_cf = run(cf, model, s_atoms, args.conic_steps)
        co = DRMPC(model, cfg, OBSTACLES, EDGES, reformulation="conic")
        t0 = time.perf_counter()
        w_co, c_co, _, st_co = run(co, model, s_atoms, args.conic_steps)
        total = time.perf_counter() - t0
        print(f"S={s_atoms:4d}  conic wall median {1e3 * np.median(w_co):8.1f} ms, clarabel "
              f"{1e3 * np.nanmedian(c_co):8.1f} ms  |  closed form wall "
              f"{1e3 * np.median(w_cf):6.2f} ms, clarabel {1e3 * np.nanmedian(c_cf):6.2f} ms  "
              f"(n={w_co.size}, loop {total:.1f} s; statuses conic {sorted(set(st_co))})")


if __name__ == "__main__":
    main()
