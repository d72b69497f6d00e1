"""CPU time of the DR-MPC's step in each stage-margin mode, interleaved solve by solve.

The DR-MPC (split rule, N = 20, the upper and lower edges of calibration_riding and three
obstacles ahead) re-solves from a state that moves along the road; the modes of
``--modes`` alternate at every step, so that the load of the shared machine affects them
alike. Prints the median thread CPU time per solve (``MPCSolution.cpu_time``) and its ratio
to the first mode's.

Usage::

    nice -n 10 python benchmarks/bench_stage_margins.py [--steps 150]
        [--modes propagated,recovery,feedback,period]
"""

from __future__ import annotations

import argparse
import os

import numpy as np


def main() -> None:
    from drmpc import DRMPC, HalfSpace, MPCConfig, Obstacle, SimpleAmbiguity, UnicycleModel

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument("--modes", default="propagated,recovery,feedback,period")
    args = ap.parse_args()
    modes = args.modes.split(",")
    model = UnicycleModel()

    class Ellipsoid:
        def support(self, g):
            return np.linalg.norm(np.asarray(g) @ np.diag([0.01, 0.01, 0.005]), axis=-1)

        def with_delta(self, delta):
            return self

    edges = [HalfSpace(normal=(0.0, 1.0), offset=0.5), HalfSpace(normal=(0.0, -1.0), offset=0.5)]
    obstacles = [Obstacle(center=(3.0 + 2.0 * i, -0.35), radius=0.05) for i in range(3)]
    mpcs = {m: DRMPC(model, MPCConfig(horizon=20, beta=0.05, stage_margins=m, dv_max=10.0,
                                      w_track=1e3, cruise_speed=1.5), obstacles, edges)
            for m in modes}
    rng = np.random.default_rng(0)
    alpha = np.array([0.6, 0.4, 0.0])
    cpu = {m: [] for m in modes}
    x = np.array([0.0, 0.25, 0.0])
    d = np.array([8.0, 8.0])
    for step in range(args.steps):
        amb = SimpleAmbiguity(rng.normal(0.0, 5e-4, (300, 3)), 0.0, sigma=5e-4,
                              parameter_confidence=Ellipsoid())
        ref = np.column_stack([x[0] + np.linspace(0.0, 1.5, 21), np.full(21, 0.7)])
        order = modes if step % 2 == 0 else modes[::-1]
        sols = {}
        for m in order:
            sols[m] = mpcs[m].solve(x, alpha, reference=ref, ambiguity=amb, d_prev=d)
            if step:
                cpu[m].append(sols[m].cpu_time)
        d = np.asarray(sols[modes[0]].d, dtype=float)
        x = np.asarray(sols[modes[0]].plan_x[1], dtype=float) + rng.normal(0.0, 3e-3, 3) * [
            1.0, 1.0, 0.3]
    base = np.median(cpu[modes[0]])
    print(f"load {os.getloadavg()}; {args.steps - 1} solves per mode, interleaved")
    for m in modes:
        med = np.median(cpu[m])
        print(f"RESULT mode={m} cpu_ms={1e3 * med:.3f} ratio={med / base:.3f}")


if __name__ == "__main__":
    main()
