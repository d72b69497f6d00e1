"""Round trip run -> bag -> ``drmpc learn``: how far the learned alpha is from the run's.

``python benchmarks/logs_roundtrip.py [seeds]`` runs ``three_zones`` with the ``drmpc``
controller for each seed (default 5: seeds 0..4), writes the run's bag, learns from it
(``/drmpc/state`` by default, then ``/odom``) and prints the largest differences, at every
MPC instant, of alpha and of the radius from those the run recorded, and the CPU times.
"""

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from scenarios.bags import write_run_bag
from scenarios.logs import learn_from_log
from scenarios.loop.closed_loop import run_scenario
from scenarios.schema.library import library_path


def main(n_seeds: int = 5) -> None:
    robot = library_path("three_zones")
    print("seed  instants  alpha err (state)  radius err (state)  alpha err (odom)  "
          "cpu run / bag / learn (s)")
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(n_seeds):
            c0 = time.process_time()
            res = run_scenario("three_zones", "drmpc", seed)
            c1 = time.process_time()
            bag = write_run_bag(res, Path(tmp) / f"bag{seed}")
            c2 = time.process_time()
            state = learn_from_log(bag, robot)
            c3 = time.process_time()
            odom = learn_from_log(bag, robot, pose_topic="/odom")
            m, J = res.steps_per_period, len(res.d)
            rows = np.arange(1, J) * m - 1
            a_err = np.max(np.abs(state.alpha[rows] - res.alpha[1:]))
            ok = np.isfinite(res.eps_hat[1:])
            r_err = np.max(np.abs(state.radius[: J - 1][ok] - res.eps_hat[1:][ok]))
            o_err = np.max(np.abs(odom.alpha[rows] - res.alpha[1:]))
            print(f"{seed:4d}  {J:8d}  {a_err:17.3g}  {r_err:18.3g}  {o_err:16.3g}  "
                  f"{c1 - c0:.2f} / {c2 - c1:.2f} / {c3 - c2:.2f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
