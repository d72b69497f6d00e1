"""Where one DR step's CPU goes: an exclusive thread-CPU split and a cProfile listing.

Cases (``--case``; default all three): ``n20`` (N = 20, 3 static obstacles + 2 edges, the
controller of ``bench_mpc.py``), ``n10`` (N = 10, 2 obstacles + 2 edges, ``three_zones``'
shipped horizon), ``moving`` (N = 20, 3 static + 2 edges + 5 moving obstacles, the setup of
``moving_obstacles.py speed``), each with and without a run budget (``--run-risk``).

The split is read from cProfile's caller graph (``pstats``, thread CPU as its clock), the
controller untouched: each part is a function of the step, found by its file and name, and
its *exclusive* time is its cumulative time without that of the other parts it calls (the
time of each caller-to-callee edge; a part called from a function that is no part is
charged to the nearest part above it). The parts: validation and reference (``_prepare``
without the linearization), the linearization (``ParametricModel.linearize``: one CasADi
call and its unpacking), the geometry (``constraint_geometry``), the risk margins
(``_tightening``; the ledger's allocation inside it is counted apart), the moving obstacles'
margins, the QP data assembly (the Clarabel problem's ``_update_data``), Clarabel's
``solve``, the solution's extraction (the rest of the problem's ``solve``), the backend's
glue (``ClarabelQP.solve``), the result (``_finish``) and the ledger's charge with the rest
of ``DRMPC.solve``. cProfile's own cost (about 1 us a call, some 500 calls a step) is in
the profiled figures, not in the plain step's median printed beside them. The cProfile
listing (``--cprofile``) shows the functions with the largest internal time.

``--loop SEEDS`` adds the same split of the DR-MPC inside ``three_zones``' closed loop (10 s,
its run budget, the learner's ambiguity sets, the drawn path as guide), with the ledger's
charge and the guided half-spaces apart.

Usage: ``python benchmarks/profile_step.py [--steps 200] [--case n20] [--cprofile 25]
[--loop 2]`` (``--case none`` with ``--loop`` for the loop alone)
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _yardstick import Yardstick  # noqa: E402

import drmpc  # noqa: E402

cpu = time.thread_time


def _parts(loop: bool) -> list[tuple[str, str, str, int | None]]:
    """``(key, file ending, function name, first line or None)`` of each part of a step."""
    qp = "drmpc/backends/clarabel_qp.py"
    glue = drmpc.backends.ClarabelQP.solve.__code__.co_firstlineno
    parts = [
        ("ledger charge, solve() glue", "drmpc/controllers/dr.py", "solve", None),
        ("ledger charge, solve() glue", "drmpc/controllers/base.py", "solve", None),
        ("validation + reference", "drmpc/controllers/base.py", "_prepare", None),
        ("linearization (CasADi + unpack)", "drmpc/model.py", "linearize", None),
        ("geometry (half-spaces)", "drmpc/controllers/base.py", "constraint_geometry", None),
        ("risk margins", "drmpc/controllers/dr.py", "_tightening", None),
        ("ledger allocation", "drmpc/controllers/dr.py", "_levels", None),
        ("moving margins", "drmpc/controllers/dr.py", "_moving_tightening", None),
        ("result (_finish)", "drmpc/controllers/base.py", "_finish", None),
        ("backend glue (one/two level)", qp, "solve", glue),
        ("QP data assembly + update", qp, "_update_data", None),
        ("solution extraction", qp, "solve", -glue),       # the other solve of the module
        ("Clarabel solve()", "~", "<method 'solve' of ", None),
    ]
    if loop:
        parts += [("guided half-spaces", "drmpc/planning/homotopy.py", "guided_halfspaces",
                   None),
                  ("ledger charge (_charge)", "drmpc/controllers/dr.py", "_charge", None)]
    return parts


def _part_of(func: tuple[str, int, str], parts) -> str | None:
    filename, line, name = func
    for key, ending, fname, first in parts:
        if ending == "~":
            if filename == "~" and name.startswith(fname) and "DefaultSolver" in name:
                return key
            continue
        if not filename.replace("\\", "/").endswith(ending) or name != fname:
            continue
        if first is None or (first > 0 and line == first) or (first < 0 and line != -first):
            return key
    return None


def exclusive_split(prof: cProfile.Profile, loop: bool = False) -> dict[str, float]:
    """Exclusive CPU seconds of each part, from the profile's caller graph."""
    stats = pstats.Stats(prof).stats           # func -> (cc, nc, tottime, cumtime, callers)
    parts = _parts(loop)
    part = {f: k for f in stats if (k := _part_of(f, parts)) is not None}
    above: dict = {}

    def nearest(func) -> str | None:
        """The part of ``func`` itself, else of the nearest caller that has one."""
        if func in part:
            return part[func]
        if func in above:
            return above[func]
        above[func] = None                     # a cycle of callers ends here
        seen, frontier = {func}, list(stats.get(func, (0, 0, 0, 0, {}))[4])
        while frontier:
            found = [part[c] for c in frontier if c in part]
            if found:
                above[func] = found[0]
                break
            nxt = []
            for c in frontier:
                if c not in seen:
                    seen.add(c)
                    nxt += list(stats.get(c, (0, 0, 0, 0, {}))[4])
            frontier = nxt
        return above[func]

    acc: dict[str, float] = defaultdict(float)
    for func, key in part.items():
        acc[key] += stats[func][3]                 # cumulative time (the first call has no
        for caller, edge in stats[func][4].items():  # caller: profiling began inside it)
            owner = nearest(caller)
            if owner is not None:                  # edge[3]: the time along this edge
                acc[owner] -= edge[3]              # (a call inside its own part: both)
    return dict(acc)


def build(case: str, run_risk: float | None):
    """Return ``(controller, model, alpha, goal, N, K_moving)`` of a case."""
    import bench_mpc as bm

    from learning import PAPER_E

    if case in ("n20", "n10"):      # bench_mpc.py's controller and data stream
        N = 20 if case == "n20" else 10
        obstacles = bm.OBSTACLES if N == 20 else bm.OBSTACLES[:2]
        model = drmpc.UnicycleModel()
        cfg = drmpc.MPCConfig(horizon=N, beta=0.05, run_risk=run_risk, run_instants=200)
        ctrl = drmpc.DRMPC(model, cfg, obstacles, bm.EDGES)
        return ctrl, model, bm.ALPHA, bm.GOAL, N, 0
    model = drmpc.UnicycleModel(h=1e-3, r=0.15, R=0.4,
                                e_list=tuple(tuple(float(v) for v in e) for e in PAPER_E),
                                steps_per_period=50)
    N, k = 20, 5                    # moving_obstacles.py speed's controller
    cfg = drmpc.MPCConfig(horizon=N, beta=0.05, body_radius=0.2, cruise_speed=1.2,
                          run_risk=run_risk, run_instants=200)
    static = [drmpc.Obstacle((3.0, 1.2), 0.4), drmpc.Obstacle((6.0, -1.2), 0.4),
              drmpc.Obstacle((9.0, 1.1), 0.4)]
    edges = [drmpc.HalfSpace((0.0, 1.0), 2.0), drmpc.HalfSpace((0.0, -1.0), 2.0)]
    ctrl = drmpc.DRMPC(model, cfg, static, edges, max_moving=k)
    return ctrl, model, np.array([1.0, 0.0, 0.0]), np.array([13.0, 0.0]), N, k


def forecast(N: int, k: int, t: float):
    """``moving_obstacles.py speed``'s crossers."""
    stages = np.arange(1, N + 1)[:, None]
    x = 2.0 + 10.0 * (np.arange(k) + 0.5) / k
    y0 = -1.5 + ((0.5 * t + 0.37 * np.arange(k)) % 3.0)
    centers = np.stack([np.broadcast_to(x, (N, k)), y0[None, :] + 0.5 * 0.05 * stages],
                       axis=-1)
    cov = (0.02 ** 2 + 0.01 ** 2 * stages)[:, :, None, None] * np.eye(2)
    return drmpc.ObstacleForecast(centers=centers, radii=np.full(k, 0.3),
                                  covariances=np.broadcast_to(cov[:, :1], (N, k, 2, 2)))


def run(case: str, steps: int, run_risk, prof: cProfile.Profile | None):
    import bench_mpc as bm

    ctrl, model, alpha, goal, N, k = build(case, run_risk)
    rng = np.random.default_rng(1)
    x, d = np.zeros(3), np.zeros(2)
    cpus, solver = [], []
    for i, amb in enumerate(bm.ambiguity_stream(300, model.steps_per_period, steps + 1, 0)):
        f = forecast(N, k, 0.05 * i) if k else None
        if prof is not None and i > 0:
            prof.enable()
        c0 = cpu()
        sol = ctrl.solve(x, alpha, amb, goal, d, obstacles=f)
        c = cpu() - c0
        if prof is not None:
            prof.disable()
        if i > 0:
            cpus.append(c)
            solver.append(sol.solver_cpu_time)
        d = sol.d
        x = model.period_map(x, d, alpha) + 1e-3 * rng.standard_normal(3)
        if np.linalg.norm(x[:2] - goal) < 0.2:
            x, d = np.zeros(3), np.zeros(2)
            ctrl.reset()
    return np.array(cpus), np.array(solver)


def loop(seeds: int, controller: str) -> None:
    """The inner split of the controller inside ``three_zones``' closed loop (10 s)."""
    from scenarios.loop.closed_loop import closed_loop
    from scenarios.loop.controllers import build_controller
    from scenarios.schema.config import load_scenario

    base = load_scenario("three_zones")
    data = base.model_dump()
    data["timing"].update(duration=10.0, stop_at_goal=False)
    sc = type(base).model_validate(data)
    built = build_controller(controller, sc)
    closed_loop(sc, built, 1000)                 # first-call costs
    prof = cProfile.Profile(timer=time.thread_time)
    solves = 0
    c0 = cpu()
    prof.enable()
    for seed in range(seeds):
        r = closed_loop(sc, built, seed)
        solves += r.n_solves
    prof.disable()
    total = cpu() - c0
    acc = exclusive_split(prof, loop=True)
    inside = sum(acc.values())
    print(f"\n== three_zones closed loop, {controller}, {seeds} x 10 s, {solves} solves: run CPU "
          f"{total / seeds:.3f} s per run (profiled), controller {1e3 * inside / solves:.3f} ms "
          f"per solve ({100 * inside / total:.0f} % of the run)")
    for key, v in sorted(acc.items(), key=lambda kv: -kv[1]):
        print(f"  {key:34} {1e3 * v / solves:7.3f} ms/solve  {100 * v / inside:5.1f} %")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--case", default="n20,n10,moving")
    ap.add_argument("--run-risk", type=float, default=None)
    ap.add_argument("--cprofile", type=int, default=0, help="rows of the cProfile listing")
    ap.add_argument("--loop", type=int, default=0,
                    help="also the closed loop of three_zones, this many seeds")
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f}")
    ys = Yardstick()
    if args.loop:
        loop(args.loop, "drmpc")
    for case in [c for c in args.case.split(",") if c != "none"]:
        c_plain, s_plain = run(case, args.steps, args.run_risk, None)
        prof = cProfile.Profile(timer=time.thread_time)
        c_split, _ = run(case, args.steps, args.run_risk, prof)
        acc = exclusive_split(prof)
        total = sum(acc.values())
        print(f"\n== {case} (run_risk {args.run_risk}), {args.steps} steps: step CPU median "
              f"{1e3 * np.median(c_plain):.3f} ms ({np.median(c_plain) / ys.value:.2f} ys), "
              f"solver calls {1e3 * np.median(s_plain):.3f} ms, ratio "
              f"{np.median(c_plain / s_plain):.2f}; profiled {1e3 * np.median(c_split):.3f}"
              f" ms")
        for key, v in sorted(acc.items(), key=lambda kv: -kv[1]):
            print(f"  {key:34} {1e3 * v / args.steps:7.3f} ms/step  {100 * v / total:5.1f} %")
        if args.cprofile:
            st = pstats.Stats(prof)
            st.sort_stats("tottime").print_stats(args.cprofile)
    ys.measure()
    print(ys.describe())


if __name__ == "__main__":
    main()
