"""Wall and CPU time of ``drmpc compare`` with its defaults, as a user runs it.

Target (issue 10): ``drmpc compare`` with its defaults, after installation, <= 20 s on 2
cores (10 seeds x 5 controllers on ``three_zones``, a local Dask cluster of 2 workers,
report.md, report.html and the figures written).

Each repetition runs ``/usr/bin/time -v drmpc compare --out <fresh folder>`` (GNU time: the
wall clock, and the user + system CPU of the command and every process it waited for, the
Dask workers included) and reads the command's own line "50 runs done in X s" (the campaign
phase: cluster start and runs). It checks that report.md, report.html and the figures were
written. Medians over the repetitions.

With ``--against TREE`` (a source tree of drmpc, e.g. ``git archive <commit> | tar -x -C
TREE``) every repetition also runs the same command with ``PYTHONPATH=TREE``, so that its
packages (scenarios, drmpc, learning, robots) are those of TREE, in alternating order
(A/B, A/B, ... then B/A): on a shared machine the two are measured under the same load.

The yardstick (``_yardstick.py``) is measured in this script's process before the first and
after every repetition; CPU figures are also printed in yardsticks (the host's speed drifts,
issue 22), and with ``--against`` the per-repetition CPU ratios this install / TREE.

Usage::

    python benchmarks/bench_compare.py [--runs 3] [--keep DIR] [--against TREE]
                                       [-- extra compare arguments]
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from _yardstick import Yardstick


def _gnu_time(text: str) -> dict[str, float]:
    """Parse the report of ``/usr/bin/time -v``."""
    out = {}
    m = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (?:(\d+):)?(\d+):([\d.]+)",
                  text)
    if m:
        out["wall"] = int(m.group(1) or 0) * 3600 + int(m.group(2)) * 60 + float(m.group(3))
    for key, label in (("user", "User time (seconds)"), ("sys", "System time (seconds)"),
                       ("rss_kb", "Maximum resident set size (kbytes)")):
        m = re.search(re.escape(label) + r": ([\d.]+)", text)
        if m:
            out[key] = float(m.group(1))
    return out


def _one_run(drmpc: str, extra: list[str], env: dict[str, str],
             keep: Path | None) -> dict[str, float] | None:
    """Run ``drmpc compare`` once in a fresh folder; its times, or None if it failed."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "compare"
        cmd = ["/usr/bin/time", "-v", drmpc, "compare", "--out", str(out), *extra]
        load = os.getloadavg()[0]
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
        t = _gnu_time(proc.stderr)
        m = re.search(r"(\d+) runs done in ([\d.]+) s", proc.stdout + proc.stderr)
        written = all((out / f).is_file() for f in ("report.md", "report.html",
                                                    "figures/three_zones/map.png"))
        if proc.returncode != 0 or "wall" not in t or not written:
            print(proc.stdout[-2000:], proc.stderr[-2000:], sep="\n")
            print(f"exit {proc.returncode}, outputs written: {written}")
            return None
        t["campaign"] = float(m.group(2)) if m else float("nan")
        t["cpu"] = t["user"] + t["sys"]
        t["load"] = load
        if keep is not None:
            shutil.rmtree(keep, ignore_errors=True)
            shutil.copytree(out, keep)
        return t


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--keep", type=Path, default=None,
                    help="keep the last campaign folder here (default: deleted)")
    ap.add_argument("--against", type=Path, default=None,
                    help="also run each repetition with PYTHONPATH=AGAINST (another source "
                         "tree), interleaved")
    ap.add_argument("extra", nargs="*", help="arguments added to `drmpc compare`")
    args = ap.parse_args()
    drmpc = shutil.which("drmpc")
    if drmpc is None or not Path("/usr/bin/time").exists():
        print("needs the drmpc command (pip install -e .) and GNU time (/usr/bin/time)")
        return 2
    print(f"machine: {platform.platform()} | {platform.processor() or platform.machine()} | "
          f"cpu_count={os.cpu_count()} | python {platform.python_version()} | load average "
          f"{os.getloadavg()[0]:.2f} at start")
    labels = ["this install"] + ([f"PYTHONPATH={args.against}"] if args.against else [])
    rows: dict[str, list] = {label: [] for label in labels}
    yard = Yardstick()
    for k in range(args.runs):
        order = labels if k % 2 == 0 else labels[::-1]
        for label in order:
            env = dict(os.environ)
            if label != labels[0]:
                env["PYTHONPATH"] = str(args.against.resolve())
            t = _one_run(drmpc, args.extra, env, keep=args.keep if (
                k == args.runs - 1 and label == labels[0]) else None)
            if t is None:
                print(f"run {k + 1} ({label}): FAILED")
                return 1
            rows[label].append(t)
            print(f"run {k + 1} ({label}): wall {t['wall']:.1f} s, CPU {t['cpu']:.1f} s (user "
                  f"{t['user']:.1f} + sys {t['sys']:.1f}), campaign phase {t['campaign']:.1f} "
                  f"s, after it {t['wall'] - t['campaign']:.1f} s, peak RSS "
                  f"{t['rss_kb'] / 1024:.0f} MB, load average {t['load']:.2f} before",
                  flush=True)
        ys = yard.measure()
        for label in labels:
            rows[label][-1]["ys"] = rows[label][-1]["cpu"] / ys
        print(f"  yardstick {1e3 * ys:.3f} ms: CPU in yardsticks " + ", ".join(
            f"{label} {rows[label][-1]['ys']:.0f}" for label in labels), flush=True)
    print(yard.describe())
    if len(labels) == 2:
        ratio = [a["cpu"] / b["cpu"] for a, b in zip(*rows.values(), strict=True)]
        wall = [a["wall"] / b["wall"] for a, b in zip(*rows.values(), strict=True)]
        print(f"CPU this install / {labels[1]}: per repetition "
              f"{', '.join(f'{x:.3f}' for x in ratio)}, median {np.median(ratio):.3f} "
              f"(TARGET <= 0.70: {'met' if np.median(ratio) <= 0.7 else 'NOT met'}); wall "
              f"{', '.join(f'{x:.3f}' for x in wall)}, median {np.median(wall):.3f}")
    for label in labels:
        med = {key: float(np.median([r[key] for r in rows[label]]))
               for key in ("wall", "cpu", "campaign", "ys")}
        print(f"{label}: median over {len(rows[label])} runs: wall {med['wall']:.1f} s, CPU "
              f"{med['cpu']:.1f} s ({med['ys']:.0f} yardsticks), campaign phase "
              f"{med['campaign']:.1f} s, after it "
              f"{med['wall'] - med['campaign']:.1f} s; TARGET wall <= 20 s: "
              f"{'met' if med['wall'] <= 20.0 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
