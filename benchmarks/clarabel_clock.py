"""Clarabel's own ``solve_time`` on a re-solved solver against the CPU time of the call.

Issue 22: on a Clarabel 0.11.1 solver solved again and again (in place, as drmpc's direct
path and cvxpy do), the ``solve_time`` Clarabel reports includes the construction's setup and
grows from solve to solve against the thread CPU time of the ``solve()`` call, with or without
a data update in between. That is why drmpc reports the time measured around the call
(``MPCSolution.solver_cpu_time``, ``solve_time``) instead. This script shows it on the
yardstick QP (``_yardstick.py``): ``--solves`` re-solves of one solver, with and without an
update of ``q`` in between, printing the medians of Clarabel's figure, of the call's thread
CPU and of their difference over the first and the last 100 solves, and the slope of the
difference (least squares, us per solve).

Usage: ``python benchmarks/clarabel_clock.py [--solves 1000]``
"""

from __future__ import annotations

import argparse
import time

import clarabel
import numpy as np
from _yardstick import yardstick_problem


def run(solves: int, update: bool) -> None:
    P, q, A, b, cones = yardstick_problem()
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.presolve_enable = False      # in-place updates need it off
    solver = clarabel.DefaultSolver(P, q, A, b, cones, settings)
    own, call = np.empty(solves), np.empty(solves)
    rng = np.random.default_rng(0)
    for k in range(solves):
        if update:
            solver.update(q=q * (1.0 + 0.01 * rng.standard_normal()))
        c0 = time.thread_time()
        sol = solver.solve()
        call[k] = time.thread_time() - c0
        own[k] = sol.solve_time
    diff = own - call
    slope = np.polyfit(np.arange(solves), diff, 1)[0]
    label = "with an update of q" if update else "no update"
    print(f"{label}: Clarabel's solve_time first/last 100 medians "
          f"{1e3 * np.median(own[:100]):.3f} / {1e3 * np.median(own[-100:]):.3f} ms; call CPU "
          f"{1e3 * np.median(call[:100]):.3f} / {1e3 * np.median(call[-100:]):.3f} ms; "
          f"difference {1e3 * np.median(diff[:100]):.3f} / {1e3 * np.median(diff[-100:]):.3f} "
          f"ms; slope {1e6 * slope:.2f} us per solve")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--solves", type=int, default=1000)
    args = ap.parse_args()
    print(f"clarabel {clarabel.__version__}")
    for update in (False, True):
        run(args.solves, update)


if __name__ == "__main__":
    main()
