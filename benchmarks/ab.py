"""Interleaved A/B of a benchmark script on two source trees (this install and ``--against``).

Runs ``python SCRIPT ARGS`` in fresh processes, alternately with this install's packages and
with ``PYTHONPATH=TREE`` (e.g. ``git -C /work/main worktree add /tmp/base <commit>``), in the
order A/B, B/A, A/B, ... so that the shared machine's load and its drifting speed affect
both alike. Each run's lines ``RESULT key=value ...`` (printed by ``bench_mpc.py`` and
``bench_closed_loop.py``) are collected; the script prints every round and, per key, the
medians and the median of the per-round ratios A/B.

Usage::

    python benchmarks/ab.py --against TREE [--rounds 3] SCRIPT [-- script arguments]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

TAGS = ("N", "K")
"""Keys of a RESULT line that name the case (``N=20``, ``K=5``) rather than a figure."""


def _run(script: Path, extra: list[str], tree: Path | None) -> tuple[dict[str, float], float]:
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = str(tree.resolve())
    else:
        env.pop("PYTHONPATH", None)
    c0 = time.perf_counter()
    proc = subprocess.run([sys.executable, str(script), *extra], capture_output=True,
                          text=True, env=env)
    wall = time.perf_counter() - c0
    if proc.returncode != 0:
        print(proc.stdout[-3000:], proc.stderr[-3000:], sep="\n")
        raise SystemExit(f"{script} failed ({'PYTHONPATH=' + str(tree) if tree else 'A'})")
    out: dict[str, float] = {}
    for line in proc.stdout.splitlines():
        if not line.startswith("RESULT "):
            continue
        tag = ""
        for word in line.split()[1:]:
            key, sep, value = word.partition("=")
            if not sep:
                break                      # the rest of the line is a comment
            if key in TAGS:
                tag = f"{word} "
                continue
            try:
                out[tag + key] = float(value)
            except ValueError:
                break
    return out, wall


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", type=Path, required=True)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("script", type=Path)
    ap.add_argument("extra", nargs="*")
    args = ap.parse_args()
    print(f"A: this install; B: PYTHONPATH={args.against}; load average "
          f"{os.getloadavg()[0]:.2f} at start", flush=True)
    rows: dict[str, list[dict[str, float]]] = {"A": [], "B": []}
    for k in range(args.rounds):
        order = ("A", "B") if k % 2 == 0 else ("B", "A")
        for label in order:
            res, wall = _run(args.script, args.extra, None if label == "A" else args.against)
            rows[label].append(res)
            shown = ", ".join(f"{key} {v:.4g}" for key, v in res.items())
            print(f"round {k + 1} {label}: {shown} (wall {wall:.1f} s, load "
                  f"{os.getloadavg()[0]:.2f})", flush=True)
    keys = [key for key in rows["A"][0] if all(key in r for r in rows["A"] + rows["B"])]
    for key in keys:
        a = np.array([r[key] for r in rows["A"]])
        b = np.array([r[key] for r in rows["B"]])
        print(f"{key}: A median {np.median(a):.4g}, B median {np.median(b):.4g}; A/B per round "
              f"{', '.join(f'{x:.3f}' for x in a / b)}, median {np.median(a / b):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
