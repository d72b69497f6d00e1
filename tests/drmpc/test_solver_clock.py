"""The solver clock the controllers report (issue 22): no drift over re-solves.

Clarabel 0.11.1's own ``solve_time`` on a solver re-solved in place includes the
construction's setup and grows by about 1 us per solve against the CPU time of the
``solve()`` call, even with no data update in between (0.8 ms too much after 1000 solves:
``docs/benchmarks.md``, "The solver clock"). The figures drmpc reports are measured around
the call instead: ``solver_cpu_time`` (thread CPU) and ``solve_time`` (wall).

These tests assert no timing of drmpc's code, only two properties of the reported figures:

* nesting: the solver call is inside ``solve``, measured on the same clocks, so its CPU and
  wall times cannot exceed ``solve``'s own (``cpu_time``, ``wall_time``); both clocks have
  nanosecond resolution on Linux, so this has no false alarm;
* no cumulative trend: the solver's share of ``solve``'s CPU, median of the first 100 of
  1000 re-solves against the median of the last 100, within a factor of 2. Both parts of the
  ratio are CPU times of the same call, so the host's speed (which drifts by up to 1.8x
  within a minute on the shared machine) cancels out; a false alarm needs the solver's share
  alone to change twofold between the first and the last 100 solves, e.g. a co-tenant
  evicting the caches for one of the two parts only over a hundred consecutive solves (not
  seen on the loaded machine). Clarabel's own figure fails both checks: in this loop it
  exceeded ``solve``'s CPU time in 45 % of the calls, and its share grew from 0.56 to 1.41
  (2.5x) between the first and the last 100 solves, while the share of ``solver_cpu_time``
  stayed at 0.35-0.36 (measured on the development machine, 2026-12-25).
"""

from __future__ import annotations

import numpy as np

from drmpc import HalfSpace, MPCConfig, NominalMPC

SOLVES = 1000


def test_reported_solver_time_is_nested_in_the_call_and_does_not_drift(model):
    cfg = MPCConfig(horizon=5, beta=0.1, body_radius=0.2, v_max=20.0, dv_max=4.0)
    ctrl = NominalMPC(model, cfg, edges=[HalfSpace((0.0, 1.0), 1.0)])
    x0, alpha, goal, d0 = np.array([0.0, 0.0, 0.05]), np.array([1.0, 0, 0]), (3.0, 0.0), (8, 8)
    cpu, wall, solver_cpu, solver_wall = (np.empty(SOLVES) for _ in range(4))
    for k in range(SOLVES):
        sol = ctrl.solve(x0, alpha, None, goal, d0)
        assert sol.status == "optimal"
        cpu[k], wall[k] = sol.cpu_time, sol.wall_time
        solver_cpu[k], solver_wall[k] = sol.solver_cpu_time, sol.solve_time
        ctrl.reset()
    assert np.all(solver_cpu > 0) and np.all(solver_cpu <= cpu)
    assert np.all(solver_wall > 0) and np.all(solver_wall <= wall)
    share = solver_cpu / cpu
    first, last = np.median(share[:100]), np.median(share[-100:])
    assert 0.5 < last / first < 2.0, (first, last)


def test_solver_cpu_time_sums_the_scp_solves(model):
    cfg = MPCConfig(horizon=5, beta=0.1, body_radius=0.2, v_max=20.0, dv_max=4.0,
                    scp_iterations=3, scp_tol=0.0)
    sol = NominalMPC(model, cfg).solve(np.zeros(3), np.array([1.0, 0, 0]), None, (3.0, 0.5),
                                       (0.0, 0.0))
    assert sol.scp_solves > 1
    assert 0 < sol.solver_cpu_time <= sol.cpu_time and 0 < sol.solve_time <= sol.wall_time
