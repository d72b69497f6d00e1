"""CPU and wall time of the reference planner on the library's maps and on harder ones.

For every map (the library scenarios' geometry read from their TOML files, goals as given,
drawn paths ignored; then hand-made maps: obstacles in a row, a gap 2 cm wider than the robot
plus its clearance, a slalom right after zone changes, a start at rest inside an obstacle's
clearance, a field of 25 random obstacles), one repetition times, interleaved:

- ``build``: ``Planner(PlanningMap(...))``, the visibility graph of the map;
- ``plan``: the first plan on that planner (joins the goal and the start, A*);
- ``replan``: ``Planner.replan`` from a position 0.3 m off the path (goal joins cached);
- ``check``: ``check_replan`` on the last 1 s of positions (21 at dt = 0.05 s);
- ``step``: what the MPC needs every period from the plan: ``plan_reference`` plus
  ``side_halfspaces`` for N = 20 stages (anchors: the projections of the linearization
  points);
- ``grid``: the contender, a cost grid of 5 cm cells searched by
  ``skimage.graph.MCP_Geometric`` then shortcut by shapely line-of-sight (only if
  scikit-image is installed; it is not a dependency of the project).

A hot loop on the default map then times the per-period functions with warm caches, next to
the MPC's own ``reference_positions`` and ``linearize_obstacles`` that they replace.

Medians over ``--reps`` repetitions (default 50) of ``time.thread_time`` (CPU) and
``time.perf_counter`` (wall), in milliseconds. The last table turns them into the planner's
share of a 12 s closed loop (240 periods of 50 ms), against the 0.5-1 s of CPU such a run
costs: planning proper (one build, one plan, ``--replans`` replans, a check every
``--check-every`` periods) and, separately, the per-period step.

Run: ``python benchmarks/bench_planner.py`` (about a minute).
"""

from __future__ import annotations

import argparse
import math
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely

from drmpc.geometry import Obstacle, linearize_obstacles
from drmpc.planning import (
    FinishLine,
    Planner,
    PlanningMap,
    check_replan,
    plan_reference,
    side_halfspaces,
)
from drmpc.reference import reference_positions

LIBRARY = Path(__file__).resolve().parents[1] / "scenarios" / "library"
BODY, CLEARANCE = 0.2, 0.1
DT, HORIZON, SPEED = 0.05, 20, 1.5


@dataclass
class Case:
    name: str
    world: PlanningMap
    start: np.ndarray
    goal: np.ndarray | FinishLine


def zone_polygon(z: dict) -> np.ndarray:
    if "rectangle" in z:
        x0, x1, y0, y1 = z["rectangle"]
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)
    return np.asarray(z["polygon"], dtype=float)


def library_cases() -> list[Case]:
    cases = []
    for path in sorted(LIBRARY.glob("*.toml")):
        spec = tomllib.loads(path.read_text())
        obstacles = [(o["center"], o["radius"]) for o in spec.get("obstacles", [])]
        edges = [(e["normal"], e["offset"]) for e in spec.get("road", {}).get("edges", [])]
        body = spec.get("robot", {}).get("body_radius", BODY)
        start = np.asarray(spec["start"]["pose"], dtype=float)[:2]
        g = spec["goal"]
        goal = (FinishLine(g["finish_x"]) if "finish_x" in g    # a finish-line scenario
                else np.asarray(g["position"], dtype=float))
        default_e = spec.get("road", {}).get("default_e", [0.0, 0.0])
        cases.append(Case(path.stem, PlanningMap(obstacles, edges, body_radius=body,
                                                 clearance=CLEARANCE), start, goal))
        # the same map preferring the default road: zones of another e cost 1.5
        zones = [(zone_polygon(z), 1.5) for z in spec.get("zones", [])
                 if list(z["e"]) != list(default_e)]
        if zones:
            cases.append(Case(path.stem + "+zones", PlanningMap(
                obstacles, edges, body_radius=body, clearance=CLEARANCE, zones=zones),
                start, goal))
    return cases


def hard_cases() -> list[Case]:
    road15 = [((0.0, 1.0), 1.5), ((0.0, -1.0), 1.5)]
    road2 = [((0.0, 1.0), 2.0), ((0.0, -1.0), 2.0)]
    cases = [Case("row", PlanningMap([((x, 0.0), 0.4) for x in (3.0, 5.0, 7.0, 9.0)], road15,
                                     body_radius=BODY, clearance=CLEARANCE),
                  np.zeros(2), np.array([12.0, 0.0]))]
    # a wall across the road with one gap 2 cm wider than 2 (body + clearance), off-centre
    gap = 2 * (BODY + CLEARANCE) + 0.02
    ys = [0.8 + 0.5 + gap / 2 + 0.9 * i for i in range(3)]
    ys += [0.8 - 0.5 - gap / 2 - 0.9 * i for i in range(5)]
    cases.append(Case("gap", PlanningMap([((5.0, y), 0.5) for y in ys], road2,
                                         body_radius=BODY, clearance=CLEARANCE),
                      np.zeros(2), FinishLine(10.0)))
    slalom = [((3.0, 0.5), 0.35), ((4.6, -0.5), 0.35), ((6.2, 0.5), 0.35), ((7.8, -0.5), 0.35)]
    zones = [(np.array([[2.8, -1.5], [4.4, -1.5], [4.4, 1.5], [2.8, 1.5]]), 1.5),
             (np.array([[4.4, -1.5], [6.0, -1.5], [6.0, 1.5], [4.4, 1.5]]), 2.0)]
    cases.append(Case("slalom+zones", PlanningMap(slalom, road15, body_radius=BODY,
                                                  clearance=CLEARANCE, zones=zones),
                      np.zeros(2), np.array([10.0, 0.0])))
    # at rest 0.05 m inside the clearance of an obstacle straight ahead
    close = 0.4 + BODY + 0.15 - 0.05
    cases.append(Case("start_close", PlanningMap([((3.0, 0.0), 0.4), ((5.0, 0.6), 0.4)],
                                                 road15, body_radius=BODY, clearance=0.15),
                      np.array([3.0 - close, 0.0]), np.array([8.0, 0.0])))
    rng = np.random.default_rng(1)
    field: list = []
    while len(field) < 25:
        c, r = rng.uniform([2.0, -2.8], [18.0, 2.8]), rng.uniform(0.2, 0.5)
        if all(np.linalg.norm(c - p) > 1.5 for p in (np.zeros(2), np.array([20.0, 0.0]))):
            field.append((c, r))
    cases.append(Case("field25", PlanningMap(field, [((0.0, 1.0), 3.0), ((0.0, -1.0), 3.0)],
                                             body_radius=BODY, clearance=CLEARANCE),
                      np.zeros(2), np.array([20.0, 0.0])))
    return cases


def probes(plan, world: PlanningMap, n: int = 10) -> list[np.ndarray]:
    """Positions 0.3 m beside the path, free of collision, spread along it."""
    line = shapely.LineString(plan.path)
    out = []
    for s in np.linspace(0.1, 0.9, n) * line.length:
        p = np.asarray(line.interpolate(s).coords[0])
        q = np.asarray(line.interpolate(min(s + 0.05, line.length)).coords[0])
        t = (q - p) / max(np.linalg.norm(q - p), 1e-12)
        cand = p + 0.3 * np.array([-t[1], t[0]])
        if np.all(np.linalg.norm(world.centers - cand, axis=1) > world.radii + world.body_radius):
            out.append(cand)
    return out or [plan.path[0]]


def grid_plan(world: PlanningMap, start: np.ndarray, goal, h: float = 0.05):
    """Contender: MCP_Geometric on 5 cm cells, then greedy line-of-sight shortcuts."""
    from skimage.graph import MCP_Geometric

    gx = goal.x if isinstance(goal, FinishLine) else goal[0]
    lo = np.minimum(start, [gx, goal[1] if not isinstance(goal, FinishLine) else start[1]])
    hi = np.maximum(start, [gx, goal[1] if not isinstance(goal, FinishLine) else start[1]])
    if world.n_obstacles:
        lo = np.minimum(lo, (world.centers - world.inflated_radii[:, None]).min(axis=0))
        hi = np.maximum(hi, (world.centers + world.inflated_radii[:, None]).max(axis=0))
    lo, hi = lo - 1.0, hi + 1.0
    xs = np.arange(lo[0], hi[0] + h, h)
    ys = np.arange(lo[1], hi[1] + h, h)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    costs = np.ones(X.shape)
    for poly, c in zip(world.zone_polygons, world.zone_costs, strict=True):
        inside = shapely.contains_xy(shapely.Polygon(poly), X, Y)
        costs[inside] = c
    for c, rho in zip(world.centers, world.inflated_radii, strict=True):
        costs[np.hypot(X - c[0], Y - c[1]) < rho + h] = np.inf
    for n, lim in zip(world.edge_normals, world.edge_limits, strict=True):
        costs[n[0] * X + n[1] * Y > lim] = np.inf

    def cell(p):
        return int(round((p[0] - xs[0]) / h)), int(round((p[1] - ys[0]) / h))

    s = cell(start)
    if not np.isfinite(costs[s]):
        return None
    mcp = MCP_Geometric(costs, sampling=(h, h))
    if isinstance(goal, FinishLine):
        cum, _ = mcp.find_costs([s])
        mask = (X >= goal.x) & np.isfinite(cum)
        if not mask.any():
            return None
        end = np.unravel_index(np.argmin(np.where(mask, cum, np.inf)), cum.shape)
    else:
        end = cell(goal)
        cum, _ = mcp.find_costs([s], [end])
        if not np.isfinite(cum[end]):
            return None
    idx = np.array(mcp.traceback(end))
    pts = np.column_stack([xs[idx[:, 0]], ys[idx[:, 1]]])
    pts[0] = start
    if not isinstance(goal, FinishLine):
        pts[-1] = goal
    disks = [shapely.Point(c).buffer(r / math.cos(math.pi / 64), quad_segs=16)
             for c, r in zip(world.centers, world.inflated_radii, strict=True)]
    tree = shapely.STRtree(disks) if disks else None
    out, i = [pts[0]], 0
    while i < len(pts) - 1:
        js = np.arange(i + 1, len(pts))
        lines = shapely.linestrings(np.stack([np.broadcast_to(pts[i], (js.size, 2)), pts[js]],
                                             axis=1))
        blocked = np.zeros(js.size, dtype=bool)
        if tree is not None:
            blocked[tree.query(lines, predicate="intersects")[0]] = True
        free = np.flatnonzero(~blocked)
        i = int(js[free.max()]) if free.size else i + 1
        out.append(pts[i])
    return np.array(out)


def timed(fn):
    c, w = time.thread_time(), time.perf_counter()
    out = fn()
    return out, time.thread_time() - c, time.perf_counter() - w


def run(cases: list[Case], reps: int, with_grid: bool):
    rows = []
    for case in cases:
        t = {k: ([], []) for k in ("build", "plan", "replan", "check", "step", "grid")}
        planner0 = Planner(case.world)
        plan0 = planner0.plan(case.start, case.goal)
        if not plan0.ok:
            rows.append((case, plan0, None, None, t))
            continue
        pr = probes(plan0, case.world)
        grid_path = None
        for k in range(reps):
            planner, c, w = timed(lambda cs=case: Planner(cs.world))
            t["build"][0].append(c)
            t["build"][1].append(w)
            plan, c, w = timed(lambda p=planner, cs=case: p.plan(cs.start, cs.goal))
            t["plan"][0].append(c)
            t["plan"][1].append(w)
            pos = pr[k % len(pr)]
            _, c, w = timed(lambda p=planner, q=pos, pl=plan: p.replan(pl, q))
            t["replan"][0].append(c)
            t["replan"][1].append(w)
            hist = pos + np.outer(np.linspace(-0.5, 0.0, 21), [1.0, 0.0])
            _, c, w = timed(lambda pl=plan, hh=hist, cs=case: check_replan(
                pl, hh, DT, cs.world.circles, cs.world.body_radius))
            t["check"][0].append(c)
            t["check"][1].append(w)

            def step(pl=plan, q=pos, cs=case):
                ref = plan_reference(pl, q, HORIZON, DT, SPEED, extend=pl.finish_line)
                lag = ref - 0.1      # stands for the shifted previous plan
                return side_halfspaces(lag, pl, cs.world.circles, cs.world.body_radius)

            _, c, w = timed(step)
            t["step"][0].append(c)
            t["step"][1].append(w)
            if with_grid:
                grid_path, c, w = timed(lambda cs=case: grid_plan(cs.world, cs.start, cs.goal))
                t["grid"][0].append(c)
                t["grid"][1].append(w)
        rows.append((case, plan0, planner0, grid_path, t))
    return rows


def hot_loop(cases: list[Case], calls: int = 2000) -> None:
    """Per-call CPU of the per-period functions in a tight loop (warm caches), default map."""
    case = next(c for c in cases if c.name == "three_zones")
    planner = Planner(case.world)
    plan = planner.plan(case.start, case.goal)
    pos = probes(plan, case.world)[0]
    hist = pos + np.outer(np.linspace(-0.5, 0.0, 21), [1.0, 0.0])
    ref = plan_reference(plan, pos, HORIZON, DT, SPEED)
    lag = ref - 0.1
    circles = case.world.circles
    obstacles = tuple(Obstacle(tuple(c), r) for c, r in circles)
    contenders = {
        "plan_reference(plan)": lambda: plan_reference(plan, pos, HORIZON, DT, SPEED),
        "side_halfspaces(plan)": lambda: side_halfspaces(lag, plan, circles, BODY),
        "side_halfspaces(anchors=ref)": lambda: side_halfspaces(lag, plan, circles, BODY,
                                                                anchors=ref),
        "check_replan": lambda: check_replan(plan, hist, DT, circles, BODY),
        "MPC's reference_positions": lambda: reference_positions(
            case.goal, pos, HORIZON, DT, SPEED),
        "MPC's linearize_obstacles": lambda: linearize_obstacles(lag, obstacles, BODY),
    }
    times = {k: [] for k in contenders}
    for _ in range(calls // 100):          # interleaved blocks of 100 calls
        for name, fn in contenders.items():
            c = time.thread_time()
            for _ in range(100):
                fn()
            times[name].append((time.thread_time() - c) / 100)
    print(f"\nhot loop on three_zones (N = {HORIZON}), us of CPU per call, median of "
          f"{calls // 100} blocks of 100:")
    for name, t in times.items():
        print(f"  {name:<32}{1e6 * float(np.median(t)):8.1f}")


def med(x):
    return 1e3 * float(np.median(x)) if x else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=50)
    ap.add_argument("--replans", type=int, default=5,
                    help="replans assumed per closed-loop run in the budget table")
    ap.add_argument("--check-every", type=int, default=5,
                    help="periods between two replan checks in the budget table")
    ap.add_argument("--no-grid", action="store_true", help="skip the grid contender")
    args = ap.parse_args()
    try:
        import skimage  # noqa: F401
        with_grid = not args.no_grid
    except ImportError:
        with_grid = False
        print("scikit-image not installed: the grid contender is skipped")
    rows = run(library_cases() + hard_cases(), args.reps, with_grid)
    print(f"\nmedians over {args.reps} repetitions, ms (CPU / wall); body {BODY} m, "
          f"clearance {CLEARANCE} m (start_close: 0.15 m); N = {HORIZON}, dt = {DT} s")
    head = (f"{'map':<22}{'nodes':>6}{'edges':>6}{'length':>8}{'grid len':>9}"
            + "".join(f"{k:>15}" for k in ("build", "plan", "replan", "check", "step", "grid")))
    print(head)
    print("-" * len(head))
    for case, plan, planner, grid_path, t in rows:
        if planner is None:
            print(f"{case.name:<22} planner: {plan.status.value}")
            continue
        glen = (float(np.linalg.norm(np.diff(grid_path, axis=0), axis=1).sum())
                if grid_path is not None else float("nan"))
        cells = "".join(f"{med(t[k][0]):>7.2f}/{med(t[k][1]):<7.2f}"
                        for k in ("build", "plan", "replan", "check", "step", "grid"))
        esc = " (escape)" if plan.escape_start else ""
        print(f"{case.name:<22}{planner.n_nodes:>6}{planner.n_edges:>6}{plan.length:>8.3f}"
              f"{glen:>9.3f}{cells}{esc}")
    hot_loop(library_cases())
    periods = int(round(12.0 / DT))
    every = args.check_every
    print(f"\nCPU in a 12 s closed loop ({periods} periods of {DT} s), ms. planning = build + "
          f"plan + {args.replans} replans + a check every {every} periods; steps = "
          f"{periods} x step (reference + half-spaces, in place of the MPC's own, hot loop above); "
          f"% of the 0.5-1 s such a run costs")
    print(f"{'map':<22}{'build+plan':>11}{'replans':>9}{'checks':>8}{'planning':>10}"
          f"{'% of 0.5 s':>11}{'% of 1 s':>9}{'steps':>8}{'% of 0.5 s':>11}{'% of 1 s':>9}")
    for case, _plan, planner, _, t in rows:
        if planner is None:
            continue
        first = med(t["build"][0]) + med(t["plan"][0])
        replans = args.replans * med(t["replan"][0])
        checks = periods // every * med(t["check"][0])
        planning = first + replans + checks
        steps = periods * med(t["step"][0])
        print(f"{case.name:<22}{first:>11.2f}{replans:>9.2f}{checks:>8.2f}{planning:>10.2f}"
              f"{planning / 5:>11.2f}{planning / 10:>9.2f}{steps:>8.1f}{steps / 5:>11.1f}"
              f"{steps / 10:>9.1f}")


if __name__ == "__main__":
    main()
