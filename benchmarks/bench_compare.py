"""Wall and CPU time of ``drmpc compare`` with its defaults, as a user runs it.

Target (issue 10): ``drmpc compare`` with its defaults, after installation, <= 20 s on 2
cores (10 seeds x 5 controllers on ``three_zones``, a local Dask cluster of 2 workers,
report.md, report.html and the figures written).

Each repetition runs ``/usr/bin/time -v drmpc compare --out <fresh folder>`` (GNU time: the
wall clock, and the user + system CPU of the command and every process it waited for, the
Dask workers included) and reads the command's own line "50 runs done in X s" (the campaign
phase: cluster start and runs). It checks that report.md, report.html and the figures were
written. Medians over the repetitions.

Usage::

    python benchmarks/bench_compare.py [--runs 3] [--keep DIR] [-- extra compare arguments]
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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--keep", type=Path, default=None,
                    help="keep the last campaign folder here (default: deleted)")
    ap.add_argument("extra", nargs="*", help="arguments added to `drmpc compare`")
    args = ap.parse_args()
    drmpc = shutil.which("drmpc")
    if drmpc is None or not Path("/usr/bin/time").exists():
        print("needs the drmpc command (pip install -e .) and GNU time (/usr/bin/time)")
        return 2
    print(f"machine: {platform.platform()} | {platform.processor() or platform.machine()} | "
          f"cpu_count={os.cpu_count()} | python {platform.python_version()} | load average "
          f"{os.getloadavg()[0]:.2f} at start")
    rows = []
    for k in range(args.runs):
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "compare"
            cmd = ["/usr/bin/time", "-v", drmpc, "compare", "--out", str(out), *args.extra]
            load = os.getloadavg()[0]
            proc = subprocess.run(cmd, capture_output=True, text=True)
            t = _gnu_time(proc.stderr)
            m = re.search(r"(\d+) runs done in ([\d.]+) s", proc.stdout + proc.stderr)
            written = all((out / f).is_file() for f in ("report.md", "report.html",
                                                        "figures/three_zones/map.png"))
            if proc.returncode != 0 or "wall" not in t or not written:
                print(proc.stdout[-2000:], proc.stderr[-2000:], sep="\n")
                print(f"run {k + 1}: FAILED (exit {proc.returncode}, outputs written: {written})")
                return 1
            t["campaign"] = float(m.group(2)) if m else float("nan")
            t["cpu"] = t["user"] + t["sys"]
            t["load"] = load
            rows.append(t)
            print(f"run {k + 1}: wall {t['wall']:.1f} s, CPU {t['cpu']:.1f} s (user "
                  f"{t['user']:.1f} + sys {t['sys']:.1f}), campaign phase {t['campaign']:.1f} s, "
                  f"after it {t['wall'] - t['campaign']:.1f} s, peak RSS "
                  f"{t['rss_kb'] / 1024:.0f} MB, load average {load:.2f} before", flush=True)
            if args.keep is not None and k == args.runs - 1:
                shutil.rmtree(args.keep, ignore_errors=True)
                shutil.copytree(out, args.keep)
    med = {key: float(np.median([r[key] for r in rows])) for key in ("wall", "cpu", "campaign")}
    print(f"median over {len(rows)} runs: wall {med['wall']:.1f} s, CPU {med['cpu']:.1f} s, "
          f"campaign phase {med['campaign']:.1f} s; TARGET wall <= 20 s: "
          f"{'met' if med['wall'] <= 20.0 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
