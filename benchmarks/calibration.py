"""Calibration of the DR-MPC: violation rate when binding against beta (issue 7), table and figure.

Two library scenarios ride the road edge ``y <= 0.5`` with the reference 0.2 m beyond it, so
that the stage-1 edge constraint binds at many instants (``scenarios/library/``):

* ``calibration_riding``: one slippery road, for the **steady state** (instants at least T0
  plant steps after the start);
* ``calibration_zones``: yaw-slip zones e2 = -10 / +10 every 0.6 m, whose model error acts
  along the edge normal, for the **T0 plant steps after each zone change** (class
  ``after``); the period that crosses a border is shown apart (``straddle``).

For each beta and controller, the closed loop runs ``--seeds`` seeds (``--seeds-default`` for
the default ``drmpc``), and every instant is classified (:mod:`scenarios.campaigns.calibration`).
The
event is :func:`scenarios.analysis.evaluation.binding_kept`: the plan kept its stage-1 margins and
its
stage-1 position lies within 1 mm of the tightened bound. Printed per (scenario, class,
controller, beta): binding instants, violations, the rate with its Wilson 95 % interval, the
median stage-1 margin and its ratio to the oracle-needed margin (the true (1 - beta)-quantile
of the period error along the normal, Monte Carlo of the plant), the instants whose margin
gave way and their violations, the violation rate over all instants, and the runs with a
collision. Then the targets of issue 7 for the default DR-MPC, and the figure.

Usage::

    python benchmarks/calibration.py [--seeds 3] [--seeds-default 40] [--seeds-default-zones 40]
        [--seeds-oracle 6] [--workers 2]
        [--betas 0.02,0.05,0.1,0.2] [--figure results/calibration.png] [--controllers ...]

About 5 minutes on 2 cores with the defaults (354 runs). How tight the intervals are: at a
rate ``k beta`` an interval whose upper end lies below beta needs about
``3.84 k / ((1 - k)^2 beta)`` binding instants (about 1,000 at beta = 0.02 and k = 0.65,
115 at beta = 0.05 and k = 0.45); calibration_riding gives about 75 binding instants per
seed, calibration_zones about 25 after changes.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time
from pathlib import Path

import numpy as np

from scenarios.campaigns.calibration import calibration_rows, oracle_margin, summarize
from scenarios.schema.config import load_scenario

DEFAULT_CONTROLLERS = ("nominal", "sample-average", "drmpc", "drmpc-subgaussian",
                       "drmpc-gelbrich", "drmpc-paper", "drmpc-exact-w1", "oracle-quantile")
SCENARIOS = {"calibration_riding": ("steady",), "calibration_zones": ("after", "straddle",
                                                                       "steady")}
FIGURE_CLASSES = (("calibration_riding", "steady"), ("calibration_zones", "after"))


def default_seeds(base: int, beta: float) -> int:
    """Seeds of the default DR-MPC at ``beta``: ``base`` at 0.02, fewer above (at least 8).

    An interval whose upper end lies below beta at a rate of ``k beta`` needs about
    ``3.84 k / ((1 - k)^2 beta)`` binding instants: fewer seeds at larger beta, but ``k``
    measured larger at 0.02 (0.5-0.65) than above (0.4-0.6), hence ``(0.02 / beta)^0.6``.
    """
    return max(8, math.ceil(base * (0.02 / beta) ** 0.6))


def _jobs(controllers, betas, seeds, seeds_default, seeds_oracle):
    for name in SCENARIOS:
        for controller in controllers:
            # the nominal MPC has no margin: its runs do not depend on beta
            for beta in (betas[:1] if controller == "nominal" else betas):
                n = (default_seeds(seeds_default[name], beta) if controller == "drmpc"
                     else seeds_oracle if controller == "oracle-quantile" else seeds)
                for seed in range(n):
                    yield name, controller, beta, seed


def _expand_nominal(lines, betas):
    out = []
    for line in lines:
        if line["controller"] == "nominal":
            out += [{**line, "beta": b} for b in betas]
        else:
            out.append(line)
    return out


def print_table(lines, oracle) -> None:
    """Print one row per (scenario, class, controller, beta)."""
    head = (f"{'scenario':<19} {'class':<8} {'controller':<18} {'beta':>5} {'bind':>5} "
            f"{'viol':>4} {'rate':>6} {'Wilson 95 %':>15} {'margin':>7} {'oracle':>6} "
            f"{'ratio':>5} {'model':>6} {'gave way':>9} {'all':>6} {'coll':>4}")
    print(head)
    for scenario, classes in SCENARIOS.items():
        for cls in classes:
            for line in lines:
                if line["scenario"] != scenario or line["cls"] != cls:
                    continue
                q = oracle[(scenario, line["beta"])]
                print(f"{scenario:<19} {cls:<8} {line['controller']:<18} {line['beta']:>5.2f} "
                      f"{line['binding']:>5d} {line['violations']:>4d} {line['rate']:>6.3f} "
                      f"[{line['wilson_low']:.3f}, {line['wilson_high']:.3f}] "
                      f"{1e3 * line['margin_median']:>6.2f}m {1e3 * q:>5.2f}m "
                      f"{line['ratio']:>5.2f} {1e3 * line['model_median']:>5.2f}m "
                      f"{line['gave_way']:>4d}/{line['gave_way_violations']:<4d} "
                      f"{line['all_rate']:>6.3f} {line['collisions']:>4d}")
    print("(margins in mm; 'gave way': instants whose stage-1 margin gave way / those followed "
          "by a violation; 'all': violation rate over every instant of the class; 'coll': "
          "runs with a collision, of the seeds run)")


def check_targets(lines, betas) -> bool:
    """Print the targets of issue 7 for the default DR-MPC; return whether all hold."""
    ok_all = True
    print("\nTargets (default DR-MPC 'drmpc'):")
    for scenario, cls in FIGURE_CLASSES:
        for beta in betas:
            line = next((x for x in lines if x["scenario"] == scenario and x["cls"] == cls
                         and x["controller"] == "drmpc" and x["beta"] == beta), None)
            if line is None:
                continue
            checks = [("Wilson upper <= beta", line["wilson_high"] <= beta)]
            if cls == "steady":
                checks.append(("rate >= beta/5", line["rate"] >= beta / 5))
            checks.append(("median margin <= 3 x oracle", line["ratio"] <= 3.0))
            text = ", ".join(f"{name}: {'met' if ok else 'NOT met'}" for name, ok in checks)
            ok_all &= all(ok for _, ok in checks)
            print(f"  {scenario} {cls} beta={beta:.2f}: {line['violations']}/{line['binding']}"
                  f" = {line['rate']:.4f} [{line['wilson_low']:.4f}, {line['wilson_high']:.4f}],"
                  f" ratio {line['ratio']:.2f}: {text}")
    return ok_all


def plot(lines, betas, path: Path) -> None:
    """Violation rate when binding (Wilson 95 %) and margin ratio against beta."""
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    controllers = list(dict.fromkeys(x["controller"] for x in lines))
    fig, axes = plt.subplots(2, 2, figsize=(11, 8), sharex=True)
    b = np.array(betas)
    for col, (scenario, cls) in enumerate(FIGURE_CLASSES):
        ax, ax2 = axes[0, col], axes[1, col]
        for i, c in enumerate(controllers):
            rows = sorted((x for x in lines if x["scenario"] == scenario and x["cls"] == cls
                           and x["controller"] == c and x["binding"] > 0),
                          key=lambda x: x["beta"])
            if not rows:
                continue
            x = np.array([r["beta"] for r in rows]) * (1 + 0.03 * (i - len(controllers) / 2))
            y = np.array([r["rate"] for r in rows])
            err = np.array([[r["rate"] - r["wilson_low"], r["wilson_high"] - r["rate"]]
                            for r in rows]).T
            style = {"lw": 2.2, "zorder": 5} if c == "drmpc" else {"lw": 1.0}
            floor = 1.5e-4   # a zero rate is drawn at the bottom, its bar up to Wilson's bound
            shown = np.maximum(y, floor)
            err[0] = np.minimum(err[0], shown - 1e-4)
            line = ax.errorbar(x, shown, yerr=err, marker="o", ms=4, capsize=2, label=c,
                               **style)
            zero = y == 0
            if zero.any():
                ax.plot(x[zero], shown[zero], "v", ms=6, mfc="white",
                        color=line[0].get_color())
            ax2.plot(x, [r["ratio"] for r in rows], marker="o", ms=4, label=c, **style)
        ax.plot(b, b, "k--", lw=1, label="beta")
        ax.plot(b, b / 5, "k:", lw=1, label="beta / 5")
        ax.set(xscale="log", yscale="log", ylim=(1e-4, 1.0), ylabel="violation rate when binding",
               title=f"{scenario}: {cls} instants")
        ax2.axhline(1.0, color="k", lw=0.8)
        ax2.axhline(3.0, color="k", ls=":", lw=1)
        ax2.set(xscale="log", yscale="log", xlabel="beta",
                ylabel="median stage-1 margin / oracle-needed margin")
        ax2.set_xticks(b, [f"{v:g}" for v in b])
        ax2.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    axes[0, 0].legend(fontsize=7, ncol=2)
    fig.suptitle("Stage-1 chance constraints when binding: violation rate (Wilson 95 %; open "
                 "triangles: none observed) and margin ratio")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f"\nfigure: {path}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3, help="seeds per (controller, beta)")
    ap.add_argument("--seeds-default", type=int, default=40,
                    help="seeds of the default DR-MPC at beta = 0.02 on calibration_riding "
                         "(fewer at larger beta, see default_seeds)")
    ap.add_argument("--seeds-default-zones", type=int, default=40,
                    help="the same on calibration_zones (fewer binding instants per run)")
    ap.add_argument("--seeds-oracle", type=int, default=6,
                    help="seeds per beta of oracle-quantile (the reference)")
    ap.add_argument("--betas", default="0.02,0.05,0.1,0.2")
    ap.add_argument("--controllers", default=",".join(DEFAULT_CONTROLLERS))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--figure", default="results/calibration.png")
    args = ap.parse_args()
    betas = [float(b) for b in args.betas.split(",")]
    controllers = [c for c in args.controllers.split(",") if c]
    print(f"machine: {platform.platform()}, cpu_count={os.cpu_count()}, python "
          f"{platform.python_version()}; workers={args.workers}")
    t0 = time.perf_counter()
    oracle = {}
    for name in SCENARIOS:
        q = oracle_margin(load_scenario(name), betas)
        oracle.update({(name, b): v for b, v in q.items()})
    seeds_default = {"calibration_riding": args.seeds_default,
                     "calibration_zones": args.seeds_default_zones}
    jobs = list(_jobs(controllers, betas, args.seeds, seeds_default, args.seeds_oracle))
    print(f"{len(jobs)} closed-loop runs (seeds: {args.seeds}; default DR-MPC: "
          + ", ".join(f"{n} {[default_seeds(b, x) for x in betas]}"
                      for n, b in seeds_default.items()) + f"); betas {betas}")
    rows = calibration_rows(jobs, workers=args.workers)
    lines = _expand_nominal(summarize(rows, oracle), betas)
    for line in lines:
        q = oracle[(line["scenario"], line["beta"])]
        line["ratio"] = line["margin_median"] / q
    print_table(lines, oracle)
    check_targets(lines, betas)
    plot(lines, betas, Path(args.figure))
    print(f"wall time {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
