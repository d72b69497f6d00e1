"""CPU of the planner's plans on the library's goal-only maps, and their digests.

The plans are those of ``tests/scenarios/loop/planner_digest.py`` (the scenario's first plan and
replans from ``--points`` random positions and from beside the first path, per goal-only
library scenario), with one SHA-256 digest per scenario (``--digests``). CPU is
``time.thread_time`` around each call, in this process (one thread); each call is repeated
``--repeat`` times and the smallest time kept (the goal graph is cached after the first
call, as in a run). The lines ``RESULT key=value`` are what ``benchmarks/ab.py`` collects.

Usage::

    python benchmarks/planner_plans.py [--points 40] [--repeat 3] [--digests]
    python benchmarks/ab.py --against TREE --rounds 4 benchmarks/planner_plans.py
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "scenarios" / "loop"))
from planner_digest import goal_only_names, scenario_plans  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--points", type=int, default=40)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--digests", action="store_true", help="print each scenario's digest")
    args = parser.parse_args()
    total, plans, build = 0.0, 0, 0.0
    first_plans, replans = [], []
    for name in goal_only_names():
        digest, n, cpu, b = scenario_plans(name, args.points, args.repeat)
        total += sum(cpu)
        plans += n
        build += b
        first_plans.append(cpu[0])
        replans.extend(cpu[1:])
        if args.digests:
            print(f"{name}: {n} plans, digest {digest}, {1e3 * sum(cpu) / n:.3f} ms CPU "
                  f"per plan")
    print(f"RESULT plans={plans} plan_ms={1e3 * total / plans:.4f} "
          f"first_ms={1e3 * float(np.median(first_plans)):.4f} "
          f"replan_ms={1e3 * float(np.median(replans)):.4f} build_ms={1e3 * build:.2f}")


if __name__ == "__main__":
    main()
