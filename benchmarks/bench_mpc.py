"""Solve-time benchmark of the drmpc controllers (N = 20 stages, 3 obstacles + 2 edges, S = 300).

Each controller runs its own closed loop on the learned model (alpha fixed, small additive
noise) for ``--steps`` MPC periods, all contenders interleaved period by period so that the
load of the shared machine affects them alike; every step changes the data: the measured
state, the previous input, the linearization and a fresh set of T = S + steps_per_period - 1
one-step residuals (so that the block sums give S period atoms). The first solve (cvxpy
compilation, solver construction) is excluded; medians are over the remaining re-solves.

Times per call (medians):
- ``cpu``: CPU time of the calling thread in ``solve`` (``MPCSolution.cpu_time``,
  ``time.thread_time``): immune to descheduling on a loaded machine;
- ``wall``: end-to-end ``solve`` (``MPCSolution.wall_time``);
- ``solver``: thread CPU time of the solver call(s) (``MPCSolution.solver_cpu_time``; on the
  cvxpy path ``problem.solve``, cvxpy's data update included);
- ``cpu/solver``: the median over the steps of each step's ratio (issue 22's target: <= 1.3
  for the default DR-MPC, at N = 20 with 3 obstacles and at the shipped N = 10 with 2).

The host's speed drifts (issue 22), so the script measures a yardstick (``_yardstick.py``:
Clarabel on a fixed MPC-shaped QP, a fresh solver each solve) before and after, and prints
the CPU figures in yardsticks (``ys``) beside the absolute ones.

Contenders at N = 20, 3 obstacles: the DR-MPC and the nominal MPC on the direct Clarabel path
(the default) and on cvxpy (the reference; ``--no-cvxpy`` leaves them out), and the DR-MPC on
the direct path with weights that do not sum to one (``alpha = (0.6, 0.4, 1e-9)``: the
composed period map instead of the closed form). At N = 10 with the first 2 obstacles (the
shipped horizon of ``three_zones``): the DR-MPC and the nominal MPC, direct path.

Run: ``python benchmarks/bench_mpc.py`` (about 1 minute on 2 cores; ``--conic-steps 50`` adds
the general conic reformulation, several minutes). With ``PYTHONPATH=TREE`` it measures the
drmpc of another source tree (``benchmarks/ab.py`` interleaves two trees).
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import casadi
import clarabel
import cvxpy
import numpy as np
from _yardstick import Yardstick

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
ALPHA_COMPOSED = np.array([0.6, 0.4, 1e-9])  # sum != 1: the composed period map
OBSTACLES = [Obstacle((3.0, 0.6), 0.4), Obstacle((5.0, -0.6), 0.4), Obstacle((7.0, 0.6), 0.4)]
EDGES = [HalfSpace((0, 1), 2.0), HalfSpace((0, -1), 2.0)]
GOAL = np.array([9.0, 0.0])


def ambiguity_stream(n_atoms: int, steps_per_period: int, steps: int, seed: int):
    """A seeded sequence of ambiguity sets whose residual statistics drift slowly."""
    rng = np.random.default_rng(seed)
    T = n_atoms + steps_per_period - 1
    for k in range(steps):
        scale = 5e-4 * (1.0 + 0.3 * np.sin(0.1 * k))
        yield SimpleAmbiguity(residuals=scale * rng.standard_normal((T, 3)),
                              radius=1e-4 * (1 + 0.2 * rng.random()))


class _Loop:
    """One controller's own closed loop, advanced one MPC period at a time."""

    def __init__(self, name, ctrl, model, alpha, seed: int):
        self.name, self.ctrl, self.model, self.alpha = name, ctrl, model, alpha
        self.rng = np.random.default_rng(seed + 1)
        self.x, self.d = np.zeros(3), np.zeros(2)
        self.rec = {"cpu": [], "wall": [], "clarabel": [], "call_cpu": []}
        self.statuses: list[str] = []

    def step(self, amb, record: bool) -> None:
        sol = self.ctrl.solve(self.x, self.alpha, amb, GOAL, self.d)
        if record:
            self.rec["cpu"].append(sol.cpu_time)
            self.rec["wall"].append(sol.wall_time)
            self.rec["clarabel"].append(sol.solve_time)
            self.rec["call_cpu"].append(getattr(sol, "solver_cpu_time", np.nan))
            self.statuses.append(sol.status)
        self.d = sol.d
        self.x = self.model.period_map(self.x, self.d, self.alpha) \
            + 1e-3 * self.rng.standard_normal(3)
        if np.linalg.norm(self.x[:2] - GOAL) < 0.2:  # arrived: start again
            self.x, self.d = np.zeros(3), np.zeros(2)
            self.ctrl.reset()

    def medians(self) -> dict[str, float]:
        out = {k: float(np.nanmedian(v)) if v else np.nan for k, v in self.rec.items()}
        ratio = np.array(self.rec["cpu"]) / np.array(self.rec["call_cpu"])
        out["ratio"] = float(np.nanmedian(ratio)) if np.isfinite(ratio).any() else np.nan
        return out


def run_interleaved(loops, model, n_atoms: int, steps: int, seed: int = 0):
    """Advance every loop by one period in turn; the first solve of each is not recorded."""
    for k, amb in enumerate(ambiguity_stream(n_atoms, model.steps_per_period, steps + 1,
                                             seed)):
        for loop in loops:
            loop.step(amb, record=k > 0)
    return loops


def _print_loop(lp, ys: float) -> None:
    m = lp.medians()
    counts = {s: lp.statuses.count(s) for s in sorted(set(lp.statuses))}
    print(f"  {lp.name:<36} n={len(lp.rec['cpu']):3d}  cpu {1e3 * m['cpu']:6.2f} ms "
          f"({m['cpu'] / ys:5.2f} ys)  solver {1e3 * m['call_cpu']:5.2f} ms "
          f"({m['call_cpu'] / ys:5.2f} ys)  cpu/solver {m['ratio']:5.2f}  wall "
          f"{1e3 * m['wall']:6.2f} ms  {counts}")


def one_run(model, n_atoms: int, steps: int, seed: int, horizon: int, obstacles,
            cvxpy_too: bool) -> list:
    cfg_cl = MPCConfig(horizon=horizon, beta=0.05)  # backend "clarabel": the default
    cfg_cp = MPCConfig(horizon=horizon, beta=0.05, backend="cvxpy")
    loops = [
        _Loop("dr  direct clarabel (default)", DRMPC(model, cfg_cl, obstacles, EDGES), model,
              ALPHA, seed),
        _Loop("nominal  direct clarabel", NominalMPC(model, cfg_cl, obstacles, EDGES), model,
              ALPHA, seed),
    ]
    if horizon == 20:
        loops.insert(1, _Loop("dr  direct clarabel, composed map",
                              DRMPC(model, cfg_cl, obstacles, EDGES), model, ALPHA_COMPOSED,
                              seed))
    if cvxpy_too:
        loops += [_Loop("dr  cvxpy (reference)", DRMPC(model, cfg_cp, obstacles, EDGES),
                        model, ALPHA, seed),
                  _Loop("nominal  cvxpy", NominalMPC(model, cfg_cp, obstacles, EDGES), model,
                        ALPHA, seed)]
    run_interleaved(loops, model, n_atoms, steps, seed)
    return loops


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=60, help="re-solves per controller")
    parser.add_argument("--runs", type=int, default=2, help="independent repetitions")
    parser.add_argument("--atoms", type=int, default=300)
    parser.add_argument("--no-cvxpy", action="store_true", help="leave the cvxpy paths out")
    parser.add_argument("--conic-steps", type=int, default=0,
                        help="re-solves of the general conic form per S (0: skip)")
    args = parser.parse_args()

    print(f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, "
          f"cpu_count={os.cpu_count()}, load average {os.getloadavg()[0]:.2f}, python "
          f"{platform.python_version()}, numpy {np.__version__}, clarabel "
          f"{clarabel.__version__}, cvxpy {cvxpy.__version__}, casadi {casadi.__version__}")
    yard = Yardstick()
    model = UnicycleModel()
    print(f"S={args.atoms} atoms, edges={len(EDGES)}, steps_per_period="
          f"{model.steps_per_period}, {args.steps} re-solves per run; medians")
    results = {}
    for r in range(args.runs):
        for horizon, obstacles in ((20, OBSTACLES), (10, OBSTACLES[:2])):
            print(f"run {r + 1}, N={horizon}, obstacles={len(obstacles)}:")
            loops = one_run(model, args.atoms, args.steps, r, horizon, obstacles,
                            cvxpy_too=horizon == 20 and not args.no_cvxpy)
            ys = yard.measure()
            for lp in loops:
                _print_loop(lp, ys)
            dr = loops[0].medians()
            results.setdefault(horizon, []).append((dr, ys))
            print(f"  TARGET DR step CPU / its Clarabel call's CPU {dr['ratio']:.2f} (<= 1.3: "
                  f"{'met' if dr['ratio'] <= 1.3 else 'NOT met'}); step {1e3 * dr['cpu']:.2f} "
                  f"ms = {dr['cpu'] / ys:.2f} yardsticks (yardstick {1e3 * ys:.3f} ms)")
    print(yard.describe())
    for horizon, rows in results.items():
        ratios = [dr["ratio"] for dr, _ in rows]
        steps = [dr["cpu"] / ys for dr, ys in rows]
        ms = 1e3 * np.median([dr["cpu"] for dr, _ in rows])
        print(f"RESULT N={horizon} dr_step_over_solver={np.median(ratios):.3f} "
              f"dr_step_ys={np.median(steps):.3f} dr_step_ms={ms:.3f} "
              f"(runs: ratios {', '.join(f'{x:.2f}' for x in ratios)})")

    if args.conic_steps:
        print("\ngeneral conic reformulation (cvxpy + Clarabel) vs closed form, per S:")
        cfg = MPCConfig(horizon=20, beta=0.05, backend="cvxpy")
        for s_atoms in (30, 100, 300):
            cf = _Loop("closed form", DRMPC(model, cfg, OBSTACLES, EDGES), model, ALPHA, 0)
            co = _Loop("conic", DRMPC(model, cfg, OBSTACLES, EDGES, reformulation="conic"),
                       model, ALPHA, 0)
            t0, c0 = time.perf_counter(), time.thread_time()
            run_interleaved([cf, co], model, s_atoms, args.conic_steps)
            mf, mc = cf.medians(), co.medians()
            print(f"S={s_atoms:4d}  conic cpu {1e3 * mc['cpu']:8.1f} ms, clarabel "
                  f"{1e3 * mc['clarabel']:8.1f} ms  |  closed form cpu {1e3 * mf['cpu']:6.2f} "
                  f"ms, clarabel {1e3 * mf['clarabel']:6.2f} ms  (n={len(co.rec['cpu'])}, "
                  f"{time.perf_counter() - t0:.1f} s wall, {time.thread_time() - c0:.1f} s CPU; "
                  f"statuses conic {sorted(set(co.statuses))})")


if __name__ == "__main__":
    main()
