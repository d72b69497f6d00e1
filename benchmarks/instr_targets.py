"""Programs whose instruction counts ``docs/benchmarks.md`` reports (issue 22), for valgrind.

On a loaded shared machine the CPU time of one process swings by +-40 %; the instruction
count of a deterministic program does not. Run a mode under valgrind and difference two
lengths to remove start-up and build::

    valgrind --tool=cachegrind --cache-sim=no --cachegrind-out-file=/dev/null \\
        python benchmarks/instr_targets.py build            # start, imports, first build
    ... python benchmarks/instr_targets.py loop 5            # the same + 5 s of closed loop
    valgrind --tool=callgrind --callgrind-out-file=OUT \\
        python benchmarks/instr_targets.py dr 10 60          # 62 DR steps, N = 10
    callgrind_annotate --inclusive=yes OUT | grep -E "PROGRAM TOTALS|__pymethod_solve__"

(per step: the difference of ``dr N 60`` and ``dr N 10`` over 50; Clarabel's part: the
inclusive count of its ``solve`` method). ``PYTHONPATH=TREE`` measures another source tree.
Modes: ``build`` (``three_zones``, the DR-MPC), ``loop SECONDS`` (then one closed loop of
that length, seed 0, not stopping at the goal; ``loop SECONDS norefine`` with
``MPCConfig(iterative_refinement=False)``), ``dr N STEPS`` (the controller of
``bench_mpc.py``, N = 20 with 3 obstacles or N = 10 with 2, solved on ``STEPS + 2`` fixed
states along the road with changing ambiguity sets).
"""

from __future__ import annotations

import sys
from pathlib import Path


def main() -> None:
    mode = sys.argv[1]
    if mode in ("build", "loop"):
        from scenarios.loop.closed_loop import closed_loop
        from scenarios.loop.controllers import build_controller
        from scenarios.schema.config import load_scenario

        base = load_scenario("three_zones")
        data = base.model_dump()
        seconds = float(sys.argv[2]) if mode == "loop" else 1.0
        data["timing"].update(duration=seconds, stop_at_goal=False)
        sc = type(base).model_validate(data)
        if "norefine" in sys.argv[3:]:     # MPCConfig(iterative_refinement=False)
            from scenarios.loop.controllers import BuiltController, get_spec, mpc_policy

            spec = get_spec("drmpc")
            built = BuiltController(spec, mpc_policy("DRMPC", sc, 0, iterative_refinement=False),
                                    spec.feed(sc))
        else:
            built = build_controller("drmpc", sc)
        if mode == "loop":
            closed_loop(sc, built, 0)
        return
    if mode != "dr":
        raise SystemExit(f"unknown mode {mode!r}: build, loop SECONDS or dr N STEPS")
    sys.path.insert(0, str(Path(__file__).parent))
    import bench_mpc as bm
    import numpy as np

    from drmpc import DRMPC, MPCConfig, UnicycleModel

    N, steps = int(sys.argv[2]), int(sys.argv[3])
    obstacles = bm.OBSTACLES if N == 20 else bm.OBSTACLES[:2]
    ctrl = DRMPC(UnicycleModel(), MPCConfig(horizon=N, beta=0.05), obstacles, bm.EDGES)
    d = np.array([6.0, 6.0])
    for k, amb in enumerate(bm.ambiguity_stream(300, 50, steps + 2, 0)):
        x = np.array([0.06 * k, 0.1 * np.sin(0.1 * k), 0.05 * np.cos(0.07 * k)])
        d = ctrl.solve(x, bm.ALPHA, amb, bm.GOAL, d).d


if __name__ == "__main__":
    main()
