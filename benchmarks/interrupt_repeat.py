"""Run tests/corpus/test_interrupts.py many times, in the foreground and as a background job.

A background job of a non-interactive shell (``pytest ... &``) has SIGINT ignored, and its
children inherit that (issue 21); the interrupt tests must pass both ways and on a loaded
machine. This script runs the file ``--repeat`` times each way and prints the counts, the
wall and CPU time and the load average before and after. Each run of the file starts its
own CPU hog (the tests' fixture); ``--hogs`` adds more for the whole script.

Usage::

    nice -n 10 python benchmarks/interrupt_repeat.py --repeat 5 [--hogs 2]
"""

from __future__ import annotations

import argparse
import os
import resource
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TEST = "tests/corpus/test_interrupts.py"


def run_once(background: bool) -> tuple[bool, float, str]:
    """Run the test file once; return (passed, wall seconds, last line of its output)."""
    pytest = f"{shlex.quote(sys.executable)} -m pytest {TEST} -q -p no:cacheprovider -x"
    # `cmd & wait` in a non-interactive bash: the job starts with SIGINT and SIGQUIT ignored
    command = f"{pytest} & wait $!" if background else pytest
    start = time.perf_counter()
    # the foreground job gets SIGINT at its default, as a terminal's foreground job has it,
    # even when this script itself runs detached (nohup, setsid, &: SIGINT ignored here)
    done = subprocess.run(["bash", "-c", command], cwd=ROOT, capture_output=True, text=True,
                          timeout=1800, preexec_fn=None if background else _default_sigint)
    lines = [line for line in done.stdout.splitlines() if line.strip()]
    summary = lines[-1] if lines else ""
    if done.returncode != 0:   # which test and why: the assertion lines and the short summary
        why = [line for line in lines if line.startswith(("E ", "FAILED", "ERROR"))]
        summary += "\n      " + "\n      ".join(why[-12:])
    return done.returncode == 0, time.perf_counter() - start, summary


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _disposition(background: bool) -> str:
    """The SIGINT disposition a pytest started this way has (``default`` or ``ignored``)."""
    probe = (f"{shlex.quote(sys.executable)} -c 'import signal; print(\"ignored\" if "
             "signal.getsignal(signal.SIGINT) is signal.SIG_IGN else \"default\")'")
    command = f"{probe} & wait $!" if background else probe
    done = subprocess.run(["bash", "-c", command], capture_output=True, text=True, timeout=60,
                          preexec_fn=None if background else _default_sigint)
    return done.stdout.strip()


def main() -> None:
    """Run the repetitions and print what was measured."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs of the file each way")
    parser.add_argument("--hogs", type=int, default=0, help="extra CPU hogs for the script")
    parser.add_argument("--modes", default="foreground,background",
                        help="comma-separated: foreground, background")
    args = parser.parse_args()
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
            for _ in range(args.hogs)]
    counts = {False: [0, 0], True: [0, 0]}
    load_before = os.getloadavg()
    modes = [m.strip() for m in args.modes.split(",")]
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    own = "ignored" if signal.getsignal(signal.SIGINT) is signal.SIG_IGN else "default"
    print(f"commit {commit}; this script's SIGINT: {own}", flush=True)
    for mode in modes:
        print(f"{mode}: pytest starts with SIGINT {_disposition(mode == 'background')}",
              flush=True)
    t0 = time.perf_counter()
    try:
        for i in range(args.repeat):
            for background in [m == "background" for m in modes]:   # interleaved
                ok, wall, last = run_once(background)
                counts[background][0 if ok else 1] += 1
                print(f"{i + 1:3d} {'background' if background else 'foreground'}: "
                      f"{'pass' if ok else 'FAIL'} in {wall:.0f} s (load "
                      f"{os.getloadavg()[0]:.1f}): {last}", flush=True)
    finally:
        for hog in hogs:
            hog.kill()
    cpu = resource.getrusage(resource.RUSAGE_CHILDREN)
    print(f"foreground: {counts[False][0]} of {sum(counts[False])} passed; background job: "
          f"{counts[True][0]} of {sum(counts[True])} passed")
    print(f"wall {time.perf_counter() - t0:.0f} s, CPU of the children "
          f"{cpu.ru_utime + cpu.ru_stime:.0f} s (the hogs' included), load average "
          f"{load_before[0]:.1f} before, {os.getloadavg()[0]:.1f} after")


if __name__ == "__main__":
    main()
