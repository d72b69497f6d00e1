"""Random goal-only scenarios of the library's class, run with the nominal MPC and the DR-MPC.

Issue 8 asks that, from a map and a goal alone, the DR-MPC and the nominal MPC reach the goal
in >= 95 % of runs, the DR-MPC never collides and a deadlocked run counts as ``stalled``.
The library's goal-only scenarios meet that; this script asks whether the planner and the
controllers generalize to *other* maps of the same class. Each map is drawn from its own
seed (``MAP_SEEDS``, fixed before the first run) and is:

* a straight road between two edges (width 2.4-4.4 m, not centred on the start),
* 1-6 circular obstacles (radius 0.25-0.6 m) in "stations" 1-3 m apart: a single obstacle
  (head on or off the straight line, a side passage left) or a *gap* between two obstacles
  (0.02-0.6 m wider than the body plus the planner's clearance on both sides),
* zones across the road (slippery ``e = (4, 0)``, sandy ``e = (-6, 0)``, smooth elsewhere,
  as in the library), some of whose borders lie 0.2-1.0 m before an obstacle's surface,
* a start at the origin, sometimes at rest facing an obstacle 0.5-1.2 m ahead (optionally on
  a slippery zone and with wheels that cannot reverse, as ``rest_near_obstacle``), or beside
  one, 3-30 cm from its surface (inside the planner's clearance: the path escapes first),
* a goal point or a finish line, a horizon of 10 or 20, a cruise speed of 1 or 1.5 m/s, and a
  duration of 1.6 times a generous path length at the cruise speed plus 3 s.

These are the ranges of the ``library`` tier (``--tier library``). The default ``wide`` tier
pushes them to what a reviewer may write (``TIERS``): roads down to 2.0 m, stations 0.6 m
apart, gaps from exactly the body plus the clearance, obstacles over an edge or in
overlapping clusters, starts facing an obstacle from 0.3 m or facing anywhere (even away from
the goal), goals 2-25 cm beside an obstacle, obstacles across the finish line. The ``tight``
tier makes every gap 2-8 cm per side narrower than the planner's clearance (the body still
fits: ``gap_after_change``'s 7.5 cm per side in goal-only form). ``--holdout`` draws other
maps (``HOLDOUT_SEEDS``), on which nothing was fixed.

Every map is valid (it goes through :func:`scenarios.schema.config.parse_scenario`, the schema the
TOML files go through) and solvable by construction, checked independently of the planner
under test with shapely: the free space at the planner's clearance (the road shrunk by the
body and the edge clearance, minus the obstacles inflated by body and clearance) holds a
connected piece that contains the goal (or reaches the finish line) and comes within the
clearance of the start (2 cm of clearance for the ``tight`` tier). A drawn map that fails
the check is drawn again (the count is printed); no map is ever dropped because a controller
failed on it.

Each map is run with ``nominal`` and ``drmpc`` on paired seeds (``--seeds``, default 5)
through :func:`scenarios.run_scenario` and :func:`scenarios.run_metrics`; per map and overall
the script prints: goal reached, collisions, stalled runs, replans, the median time to goal,
planner failures (plans whose status was not ``ok``) and exceptions, and the machine. With
``--out`` it writes every run's metrics (and the generated scenarios) as JSON. Usage::

    python benchmarks/goal_only_stress.py [--tier wide|library|tight] [--holdout]
        [--maps 30] [--seeds 5] [--workers 1] [--only 3,17] [--out DIR] [--dump 3]

About 230 s of CPU for the default 300 runs (2 shared cores: 330 s wall with --workers 2).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import traceback
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import shapely

BODY = 0.2
CLEARANCE = 0.1            # the planner's default (scenarios.schema.config.PlannerSettings)
MAP_SEED_BASE = 8_2024     # fixed before the first run
MAP_SEEDS = tuple(range(30))
#: Seeds of maps no fix was made on (``--holdout``): drawn only after the fixes, to check
#: that they generalize.
HOLDOUT_SEEDS = tuple(range(1000, 1030))
#: Ranges of the tiers (module docstring). ``library`` was the first version of this script
#: (its first run: 300/300 runs fine), ``wide`` the default.
TIERS = {
    "library": {"half_width": (1.2, 2.2), "length": (7.0, 13.0), "spacing": (1.0, 3.0),
                "gap_extra": (0.02, 0.6), "passage_extra": (0.05, 0.8),
                "facing_gap": (0.5, 1.2), "theta_wide": 0.0, "cluster": 0.0,
                "goal_near": 0.0, "edge_obstacle": 0.0},
    "wide": {"half_width": (1.0, 2.2), "length": (6.0, 14.0), "spacing": (0.6, 3.0),
             "gap_extra": (0.0, 0.6), "passage_extra": (0.0, 0.8),
             "facing_gap": (0.3, 1.2), "theta_wide": 0.2, "cluster": 0.2,
             "goal_near": 0.3, "edge_obstacle": 0.2},
}
#: ``tight``: the wide tier with every gap 2-8 cm per side narrower than the planner's
#: clearance (a passage the body fits with 2-8 cm per side, as ``gap_after_change``'s 7.5 cm
#: in goal-only form) and more gaps; solvable is checked with 2 cm of clearance only.
TIERS["tight"] = {**TIERS["wide"], "gap_extra": (-0.16, -0.04), "gap_share": 0.8,
                  "check_clearance": 0.02}

CONTROLLERS = ("nominal", "drmpc")
ZONE_E = {"slippery": (4.0, 0.0), "sandy": (-6.0, 0.0)}
NOISE = {"kind": "mixture", "weights": [0.5, 0.5],
         "components": [{"kind": "gaussian", "sigma": 0.5},
                        {"kind": "uniform", "half_width": 0.8660254}]}


# ----------------------------------------------------------------------------- the maps
def _free_region(top: float, bottom: float, x_lo: float, x_hi: float,
                 obstacles: list[tuple[tuple[float, float], float]],
                 clearance: float = CLEARANCE) -> shapely.Geometry:
    """Free space for the robot centre at ``clearance`` (independent of the planner)."""
    m = BODY + clearance
    region = shapely.box(x_lo, -bottom + m, x_hi, top - m)
    if obstacles:
        disks = [shapely.Point(c).buffer(r + m, quad_segs=32) for c, r in obstacles]
        region = shapely.difference(region, shapely.union_all(disks))
    return region


def solvable(sc: dict, clearance: float = CLEARANCE) -> bool:
    """Whether a connected piece of the free space holds the goal and nears the start."""
    top = sc["road"]["edges"][0]["offset"]
    bottom = sc["road"]["edges"][1]["offset"]
    obstacles = [(tuple(o["center"]), o["radius"]) for o in sc["obstacles"]]
    start = np.array(sc["start"]["pose"][:2])
    g = sc["goal"]
    x_goal = g.get("finish_x", g.get("position", [0.0])[0])
    region = _free_region(top, bottom, start[0] - 2.0, x_goal + 3.0, obstacles, clearance)
    parts = list(shapely.get_parts(region))
    sp = shapely.Point(start)
    for part in parts:
        if "finish_x" in g:
            beyond = shapely.box(g["finish_x"], -bottom, g["finish_x"] + 3.0, top)
            has_goal = part.intersects(beyond)
        else:
            has_goal = part.contains(shapely.Point(g["position"]))
        if has_goal and part.distance(sp) <= clearance + 1e-9:
            return True
    return False


def _single(rng: np.random.Generator, x: float, top: float, bottom: float, y_line: float,
            t: dict) -> list[tuple[tuple[float, float], float]]:
    """One obstacle leaving a passage of room for the body plus clearance on one side.

    With probability ``t["edge_obstacle"]`` it sits over the far road edge; with
    ``t["cluster"]`` a second, overlapping obstacle makes it a blob.
    """
    r = float(rng.uniform(0.25, 0.6))
    passage = 2 * BODY + 2 * CLEARANCE + float(rng.uniform(*t["passage_extra"]))
    above = rng.random() < 0.5
    if above:                       # passage above: cy + r <= top - passage
        lo, hi = -bottom, top - passage - r
    else:                           # passage below: cy - r >= -bottom + passage
        lo, hi = -bottom + passage + r, top
    if lo > hi:
        return []
    u = rng.random()
    if u < t["edge_obstacle"]:
        cy = lo if above else hi    # over the edge away from the passage
    elif u < 0.5 + t["edge_obstacle"] / 2:
        cy = float(np.clip(y_line + rng.uniform(-0.15, 0.15), lo, hi))
    else:
        cy = float(rng.uniform(lo, hi))
    out = [((x, cy), r)]
    if rng.random() < t["cluster"]:  # a second obstacle overlapping the first
        r2 = float(rng.uniform(0.2, 0.45))
        ang = float(rng.uniform(0.0, 2 * np.pi))
        c2 = (x + 0.8 * (r + r2) * np.cos(ang), cy + 0.8 * (r + r2) * np.sin(ang))
        # keep the passage: the second one may not reach into it
        if (above and c2[1] + r2 <= top - passage) or (not above and c2[1] - r2 >= -bottom
                                                       + passage):
            out.append(((float(c2[0]), float(c2[1])), r2))
    return out


def _gap(rng: np.random.Generator, x: float, top: float, bottom: float, t: dict
         ) -> list[tuple[tuple[float, float], float]]:
    """Two obstacles with a gap ``gap_extra`` wider than the body plus clearance per side."""
    r1, r2 = float(rng.uniform(0.3, 0.6)), float(rng.uniform(0.3, 0.6))
    width = 2 * (BODY + CLEARANCE) + float(rng.uniform(*t["gap_extra"]))
    lo, hi = -bottom + BODY + CLEARANCE, top - BODY - CLEARANCE
    y_gap = float(rng.uniform(lo + width / 2 - 0.3, hi - width / 2 + 0.3))
    y_gap = float(np.clip(y_gap, lo + width / 2, hi - width / 2))
    dx = float(rng.uniform(-0.15, 0.15))
    return [((x + dx, y_gap + width / 2 + r1), r1), ((x - dx, y_gap - width / 2 - r2), r2)]


def draw_map(index: int, seed: int, tier: str = "wide") -> tuple[dict, int]:
    """Return the scenario dict of map ``index`` and the number of redraws it took."""
    rng = np.random.default_rng([MAP_SEED_BASE, seed, list(TIERS).index(tier)])
    for attempt in range(500):
        sc = _draw(rng, index, TIERS[tier], tier)
        if sc is not None and solvable(sc, TIERS[tier].get("check_clearance", CLEARANCE)):
            return sc, attempt
    raise RuntimeError(f"map {index}: no solvable draw in 500 attempts")


def _draw(rng: np.random.Generator, index: int, t: dict, tier: str) -> dict | None:
    top, bottom = float(rng.uniform(*t["half_width"])), float(rng.uniform(*t["half_width"]))
    length = float(rng.uniform(*t["length"]))
    theta0 = float(rng.uniform(-0.4, 0.4))
    if rng.random() < t["theta_wide"]:
        theta0 = float(rng.uniform(-np.pi, np.pi))       # facing anywhere, even backwards
    start = np.array([0.0, 0.0])
    start_kind = str(rng.choice(["plain", "rest_facing", "rest_beside"], p=[0.5, 0.25, 0.25]))
    finish = bool(rng.random() < 0.4)
    y_goal = 0.0 if finish else float(rng.uniform(-bottom + 0.5, top - 0.5))
    n_target = int(rng.integers(1, 7))
    obstacles: list[tuple[tuple[float, float], float]] = []
    kinds: list[str] = []
    wheel_min = None
    zone_first = None
    if start_kind == "rest_facing":
        r = float(rng.uniform(0.3, 0.6))
        ahead = BODY + float(rng.uniform(*t["facing_gap"])) + r
        c = start + ahead * np.array([np.cos(theta0), np.sin(theta0)])
        obstacles.append(((float(c[0]), float(c[1])), r))
        kinds.append("facing")
        if rng.random() < 0.5:
            wheel_min = 0.0
        if rng.random() < 0.5:
            zone_first = "slippery"
    elif start_kind == "rest_beside":
        r = float(rng.uniform(0.25, 0.5))
        side = 1.0 if rng.random() < 0.5 else -1.0
        lateral = BODY + r + float(rng.uniform(0.03, 0.3))
        c = (float(rng.uniform(-0.2, 0.6)), side * lateral)
        obstacles.append((c, r))
        kinds.append("beside")
    x = (max(max(o[0][0] + o[1] for o in obstacles), 0.0) if obstacles else 0.0) + float(
        rng.uniform(1.2, 2.5))
    borders_before: list[float] = []
    x_end = length + (0.3 if finish else -1.2)        # a finish line may cut an obstacle
    while len(obstacles) < n_target and x < x_end:
        y_line = y_goal * x / length
        if n_target - len(obstacles) >= 2 and rng.random() < t.get("gap_share", 0.4):
            new, kind = _gap(rng, x, top, bottom, t), "gap"
        else:
            new, kind = _single(rng, x, top, bottom, y_line, t), "single"
        if new:
            obstacles.extend(new)
            kinds.append(kind if len(new) < 2 or kind == "gap" else "cluster")
            if rng.random() < 0.5:   # a zone border just before the obstacle's surface
                left = min(c[0] - r for c, r in new)
                borders_before.append(left - float(rng.uniform(0.2, 1.0)))
            x += float(rng.uniform(*t["spacing"])) + max(r for _, r in new)
        else:
            x += 0.5
    goal: dict = {"tolerance": 0.2}
    if finish:
        goal["finish_x"] = length
        # the point that marks the line on the maps (default: at the start's p_y) must fit
        # the body: the free one nearest to it if an obstacle straddles the line there
        for y in sorted(np.linspace(-bottom + BODY + 0.01, top - BODY - 0.01, 41), key=abs):
            if all(np.hypot(length - c[0], y - c[1]) >= r + BODY + 1e-3 for c, r in obstacles):
                if y != 0.0 and any(np.hypot(length - c[0], c[1]) < r + BODY + 1e-3
                                    for c, r in obstacles):
                    goal["position"] = [length, float(y)]
                break
    else:
        if rng.random() < t["goal_near"]:   # the goal 2-25 cm beyond the body from an obstacle
            r = float(rng.uniform(0.25, 0.5))
            ang = float(rng.uniform(0.0, 2 * np.pi))
            dist = BODY + r + float(rng.uniform(0.02, 0.25))
            obstacles.append(((float(length + dist * np.cos(ang)),
                               float(y_goal + dist * np.sin(ang))), r))
            kinds.append("at_goal")
        goal["position"] = [length, y_goal]
        if any(np.hypot(length - c[0], y_goal - c[1]) < r + BODY + 1e-3
               for c, r in obstacles):
            return None
        if y_goal > top - BODY - 1e-3 or y_goal < -bottom + BODY + 1e-3:
            return None
    if len(obstacles) > 8:
        return None
    # zones: borders before obstacles plus a few random ones, each interval a different kind
    borders = sorted({round(b, 3) for b in borders_before if 0.3 < b < length + 1.0}
                     | {round(float(b), 3) for b in rng.uniform(0.5, length, rng.integers(0, 3))})
    cuts = [-1.0, *borders, length + 2.0]
    zones = []
    prev = zone_first if zone_first else "smooth"
    for k, (a, b) in enumerate(zip(cuts[:-1], cuts[1:], strict=True)):
        if b - a < 0.2:
            continue
        if k == 0:
            kind = zone_first or "smooth"
        else:
            kind = str(rng.choice([z for z in ("smooth", "slippery", "sandy") if z != prev]))
        prev = kind
        if kind != "smooth":
            zones.append({"name": kind, "e": list(ZONE_E[kind]),
                          "rectangle": [a, b, -bottom, top]})
    cruise = float(rng.choice([1.0, 1.5]))
    horizon = int(rng.choice([10, 20]))
    rough = float(np.hypot(length, y_goal)) + 0.6 * len(obstacles) + 1.0
    duration = float(np.ceil((1.0 + 1.6 * rough / cruise + 3.0) * 2.0) / 2.0)
    robot: dict = {"body_radius": BODY, "wheel_speed_max": 20.0}
    if wheel_min is not None:
        robot["wheel_speed_min"] = wheel_min
    start_spec: dict = {"pose": [0.0, 0.0, theta0]}
    if start_kind != "plain":
        start_spec["d0"] = [0.0, 0.0]
    desc = (f"stress map {index} ({tier}): road +{top:.2f}/-{bottom:.2f} m, "
            f"{len(obstacles)} obstacles ({', '.join(kinds) or 'none'}), {len(zones)} zones, "
            f"start {start_kind} at {theta0:+.2f} rad"
            f"{', no reversing' if wheel_min is not None else ''}, "
            f"{'finish line' if finish else 'goal point'} at x = {length:.2f}")
    return {
        "name": f"stress_{tier}_{index:02d}",
        "description": desc,
        "road": {"edges": [{"normal": [0.0, 1.0], "offset": top},
                           {"normal": [0.0, -1.0], "offset": bottom}],
                 "default_e": [0.0, 0.0]},
        "zones": zones,
        "obstacles": [{"center": list(c), "radius": r} for c, r in obstacles],
        "start": start_spec,
        "goal": goal,
        "robot": robot,
        "noise": NOISE,
        "timing": {"h": 0.001, "mpc_period": 0.05, "duration": duration},
        "controller": {"horizon": horizon, "beta": 0.05, "cruise_speed": cruise},
    }

# ----------------------------------------------------------------------------- the runs
def _run(task: tuple[int, dict, str, int]) -> dict:
    """One closed loop; every failure comes back as a value."""
    index, data, controller, seed = task
    from scenarios import run_metrics, run_scenario
    from scenarios.schema.config import parse_scenario

    c0, w0 = time.process_time(), time.perf_counter()
    out = {"map": index, "controller": controller, "seed": seed}
    try:
        sc = parse_scenario(data, origin=data["name"])
        result = run_scenario(sc, controller, seed=seed)
        m = run_metrics(result)
        plans = (result.info.get("planner") or {}).get("plans", [])
        out.update({k: m.get(k) for k in ("reached_goal", "collision", "stalled",
                                          "stalled_at", "replans", "time_to_goal",
                                          "min_clearance", "fallback_count", "plan_cpu_time",
                                          "progress", "duration")})
        out["plan_failures"] = sum(1 for p in plans if p.get("status") != "ok")
        out["replan_reasons"] = [p.get("reason") for p in plans[1:]]
        out["exception"] = None
    except Exception:  # noqa: BLE001 - reported, counted
        out["exception"] = traceback.format_exc(limit=6)
    out["cpu"] = time.process_time() - c0
    out["wall"] = time.perf_counter() - w0
    return out


def _machine() -> str:
    model = "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg() if hasattr(os, "getloadavg") else ("?",)
    return (f"{platform.platform()}, Python {platform.python_version()}, {os.cpu_count()} CPUs "
            f"({model}), load average {' '.join(f'{v:.2f}' for v in load)}")


def _fmt(v: float | None, spec: str = ".2f") -> str:
    return "–" if v is None or not np.isfinite(v) else format(v, spec)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--maps", type=int, default=len(MAP_SEEDS),
                        help="the first MAPS maps of MAP_SEEDS (default all 30)")
    parser.add_argument("--only", default="", help="comma-separated map indices")
    parser.add_argument("--seeds", type=int, default=5, help="paired seeds 0..SEEDS-1")
    parser.add_argument("--controllers", default=",".join(CONTROLLERS))
    parser.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    parser.add_argument("--out", default="", help="write runs.json and maps.json here")
    parser.add_argument("--holdout", action="store_true",
                        help="the maps of HOLDOUT_SEEDS instead of MAP_SEEDS")
    parser.add_argument("--tier", choices=sorted(TIERS), default="wide",
                        help="ranges of the maps (default wide; see TIERS)")
    parser.add_argument("--dump", type=int, default=None,
                        help="print the scenario dict of this map as JSON and exit")
    args = parser.parse_args(argv)
    from scenarios.schema.config import parse_scenario

    map_seeds = HOLDOUT_SEEDS if args.holdout else MAP_SEEDS
    if args.dump is not None:
        data, _ = draw_map(args.dump, map_seeds[args.dump], args.tier)
        print(json.dumps(data, indent=1))
        return 0
    indices = ([int(s) for s in args.only.split(",") if s.strip()] if args.only
               else list(range(min(args.maps, len(map_seeds)))))
    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    maps, redraws = {}, 0
    for i in indices:
        data, tries = draw_map(i, map_seeds[i], args.tier)
        parse_scenario(data, origin=data["name"])        # valid: raises otherwise
        maps[i] = data
        redraws += tries
    print(f"machine: {_machine()}")
    seeds = [map_seeds[i] for i in indices]
    print(f"{len(maps)} maps of tier {args.tier!r} (map seeds {MAP_SEED_BASE}/{seeds}, "
          f"{redraws} unsolvable draws redrawn), controllers {controllers}, seeds "
          f"0..{args.seeds - 1}, {args.workers} process(es)")
    for i, data in maps.items():
        print(f"  map {i:2d}: {data['description']}; horizon {data['controller']['horizon']}, "
              f"cruise {data['controller']['cruise_speed']} m/s, "
              f"{data['timing']['duration']} s")
    tasks = [(i, maps[i], c, s) for i in indices for c in controllers for s in range(args.seeds)]
    wall0, cpu0 = time.perf_counter(), time.process_time()
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            runs = list(pool.map(_run, tasks, chunksize=1))
    else:
        runs = [_run(t) for t in tasks]
    wall = time.perf_counter() - wall0
    cpu_runs = sum(r["cpu"] for r in runs)
    print(f"\n{len(runs)} runs: wall {wall:.0f} s, CPU of the runs {cpu_runs:.0f} s "
          f"(this process {time.process_time() - cpu0:.0f} s)\n")
    print("| map | controller | reached | collisions | stalled | replans | median time to "
          "goal (s) | min clearance (cm) | planner failures | exceptions |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    failures = []
    total: dict[str, dict[str, int]] = {c: {"n": 0, "reached": 0, "coll": 0, "stalled": 0,
                                            "replans": 0, "pfail": 0, "exc": 0}
                                        for c in controllers}
    for i in indices:
        for c in controllers:
            g = [r for r in runs if r["map"] == i and r["controller"] == c]
            ok = [r for r in g if r["exception"] is None]
            reached = sum(bool(r["reached_goal"]) for r in ok)
            coll = sum(bool(r["collision"]) for r in ok)
            stalled = sum(bool(r["stalled"]) for r in ok)
            replans = sum(int(r["replans"]) for r in ok)
            pfail = sum(int(r["plan_failures"]) for r in ok)
            exc = len(g) - len(ok)
            ttg = [r["time_to_goal"] for r in ok if r["time_to_goal"] is not None]
            clear = [r["min_clearance"] for r in ok if r["min_clearance"] is not None]
            t = total[c]
            for k, v in (("n", len(g)), ("reached", reached), ("coll", coll),
                         ("stalled", stalled), ("replans", replans), ("pfail", pfail),
                         ("exc", exc)):
                t[k] += v
            print(f"| {i} | {c} | {reached}/{len(g)} | {coll} | {stalled} | {replans} | "
                  f"{_fmt(float(np.median(ttg)) if ttg else None)} | "
                  f"{_fmt(100 * min(clear) if clear else None, '.1f')} | {pfail} | {exc} |")
            for r in g:
                bad = (r["exception"] is not None or not r["reached_goal"] or r["collision"]
                       or r["stalled"] or r["plan_failures"])
                if bad:
                    failures.append(r)
    print("\noverall:")
    for c, t in total.items():
        n = max(t["n"], 1)
        print(f"  {c}: reached {t['reached']}/{t['n']} ({100 * t['reached'] / n:.1f} %), "
              f"collisions {t['coll']}, stalled {t['stalled']}, replans {t['replans']}, "
              f"planner failures {t['pfail']}, exceptions {t['exc']}")
    if failures:
        print("\nfailed runs:")
        for r in failures:
            what = ("exception: " + r["exception"].strip().splitlines()[-1]
                    if r["exception"] else
                    f"reached={r['reached_goal']} collision={r['collision']} "
                    f"stalled={r['stalled']} (at {_fmt(r['stalled_at'])} s) "
                    f"progress={_fmt(r['progress'])} "
                    f"min_clearance={_fmt(r['min_clearance'], '.3f')} "
                    f"plan_failures={r['plan_failures']} replans={r['replan_reasons']}")
            print(f"  map {r['map']} {r['controller']} seed {r['seed']}: {what}")
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "runs.json").write_text(json.dumps(runs, indent=1))
        (out / "maps.json").write_text(json.dumps(maps, indent=1))
        print(f"\nwritten: {out / 'runs.json'}, {out / 'maps.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
