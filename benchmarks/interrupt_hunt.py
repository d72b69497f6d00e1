"""Look for the places where a Ctrl-C is lost during a closed loop (issue 21), in process.

The single-run interrupt of ``tests/corpus/test_interrupts.py`` was lost once in about 45
tries: ``drmpc run`` drove its 900 s scenario to the end and exited 0. Starting a process
per try costs seconds; this script instead runs the same scenario and controller in one
process and sends it SIGINT (``os.kill`` from a helper thread) at random moments, many
times. Python's SIGINT handler is replaced by one that notes the stack it interrupted and
then raises ``KeyboardInterrupt`` as the default handler does. After every MPC period the
closed loop calls ``progress``; if the handler has run since the last interrupt that
reached this script, the KeyboardInterrupt was swallowed somewhere, and the script prints
the stack the handler saw (the place where it was raised). A signal whose handler never
ran within ``--lost-after`` seconds is counted as lost before Python saw it.

With ``--latch`` the command line's own handling is measured instead (the fix): the loop
runs inside :func:`scenarios.io.interrupts.latch` with its handler, and ``progress`` calls
:func:`scenarios.io.timeout.check` as ``drmpc run`` does. An interrupt then ends the loop
either directly or through the check after a swallow ("recovered"); one that lets the loop
go on for ``--lost-after`` seconds is counted as lost.

Usage::

    nice -n 10 python benchmarks/interrupt_hunt.py --tries 300 [--controller nominal] [--latch]
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import os
import random
import signal
import sys
import tempfile
import threading
import time
import traceback
from pathlib import Path

SCENARIO = """\
name = "long"
[start]
pose = [0.0, 0.0, 0.0]
[goal]
position = [2.0, 0.0]
[noise]
kind = "gaussian"
sigma = 0.5
[timing]
duration = 900.0
stop_at_goal = false
"""


class _State:
    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.sent = 0.0            # perf_counter of the last signal sent (0: none pending)
        self.handled = 0.0         # when the handler ran for it
        self.stack: list[str] = []


def main() -> None:
    """Send the interrupts and print what became of them."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tries", type=int, default=200)
    parser.add_argument("--controller", default="nominal")
    parser.add_argument("--max-delay", type=float, default=0.3,
                        help="seconds; each signal comes uniformly in [0, this] after the "
                             "loop (re)starts or after the last one was swallowed")
    parser.add_argument("--lost-after", type=float, default=3.0)
    parser.add_argument("--seed", type=int, default=20261225)
    parser.add_argument("--latch", action="store_true",
                        help="use the command line's latch and check (the fix)")
    args = parser.parse_args()

    import scenarios.loop.closed_loop as loop
    import scenarios.loop.controllers as controllers
    from scenarios.schema.config import load_scenario

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "long.toml"
        path.write_text(SCENARIO)
        sc = load_scenario(str(path))
    built = controllers.build_controller(args.controller, sc, seed=0)
    st = _State()
    rng = random.Random(args.seed)
    swallowed: collections.Counter[str] = collections.Counter()
    counts = collections.Counter()

    def handler(signum, frame):
        st.handled = time.perf_counter()
        st.stack = traceback.format_stack(frame)
        raise KeyboardInterrupt

    if args.latch:
        from scenarios.io import interrupts
        from scenarios.io.timeout import check
        return _with_latch(args, loop, sc, built, interrupts, check, rng)
    signal.signal(signal.SIGINT, handler)
    pid = os.getpid()
    go = threading.Event()

    def sender() -> None:
        while True:
            go.wait()
            go.clear()
            time.sleep(rng.uniform(0.0, args.max_delay))
            with st.lock:
                st.sent, st.handled = time.perf_counter(), 0.0
            os.kill(pid, signal.SIGINT)

    threading.Thread(target=sender, daemon=True).start()

    def progress(j: int, total: int) -> None:
        if st.handled:      # the handler ran, yet no KeyboardInterrupt reached us
            where = "".join(st.stack[-6:])
            swallowed[where] += 1
            counts["swallowed"] += 1
            print(f"SWALLOWED at period {j} (handler ran {time.perf_counter() - st.handled:.3f}"
                  f" s ago); the handler interrupted:\n{where}", flush=True)
            st.sent = st.handled = 0.0
            if counts["sent"] < args.tries:
                counts["sent"] += 1
                go.set()
        elif st.sent and time.perf_counter() - st.sent > args.lost_after:
            counts["lost before the handler"] += 1
            print(f"LOST: no handler {args.lost_after} s after the signal", flush=True)
            st.sent = 0.0
            if counts["sent"] < args.tries:
                counts["sent"] += 1
                go.set()

    t0, c0 = time.perf_counter(), time.process_time()
    load0 = os.getloadavg()[0]
    while counts["sent"] < args.tries or st.sent:
        if not st.sent:
            counts["sent"] += 1
            go.set()
        try:
            loop.closed_loop(sc, built, 0, progress=progress)
            counts["loop ended"] += 1
        except KeyboardInterrupt:
            counts["reached"] += 1
            st.sent = st.handled = 0.0
        except Exception as err:  # noqa: BLE001  (what an interrupt turned into)
            counts[f"{type(err).__name__}: {str(err)[:80]}"] += 1
            st.sent = st.handled = 0.0
    print(f"{args.tries} interrupts, controller {args.controller}: " + ", ".join(
        f"{k} {v}" for k, v in sorted(counts.items())))
    print(f"wall {time.perf_counter() - t0:.0f} s, CPU {time.process_time() - c0:.0f} s, "
          f"load {load0:.1f} before, {os.getloadavg()[0]:.1f} after")
    for where, n in swallowed.most_common():
        print(f"--- swallowed {n} times at:\n{where}")
    sys.exit(1 if swallowed or counts["lost before the handler"] else 0)


def _with_latch(args, loop, sc, built, interrupts, check, rng) -> None:
    """The fix measured: every interrupt must end the loop, directly or through the check."""
    counts: collections.Counter[str] = collections.Counter()
    sent = {"t": 0.0}
    pid = os.getpid()
    go = threading.Event()

    def sender() -> None:
        while True:
            go.wait()
            go.clear()
            time.sleep(rng.uniform(0.0, args.max_delay))
            sent["t"] = time.perf_counter()
            os.kill(pid, signal.SIGINT)

    threading.Thread(target=sender, daemon=True).start()
    via_check = {"n": False}

    def progress(j: int, total: int) -> None:
        if interrupts.pending():
            via_check["n"] = True
        check(j, total)     # raises KeyboardInterrupt while a Ctrl-C is pending
        if sent["t"] and time.perf_counter() - sent["t"] > args.lost_after:
            counts["lost"] += 1
            print(f"LOST: the loop went on {args.lost_after} s after the signal", flush=True)
            sent["t"] = 0.0
            go.set()

    t0, c0, load0 = time.perf_counter(), time.process_time(), os.getloadavg()[0]
    for _ in range(args.tries):
        via_check["n"] = False
        with contextlib.suppress(KeyboardInterrupt), interrupts.latch():
            go.set()
            try:
                loop.closed_loop(sc, built, 0, progress=progress)
                counts["loop ended"] += 1
            except KeyboardInterrupt:
                counts["recovered by the check" if via_check["n"] else "reached"] += 1
                raise
            except Exception as err:  # noqa: BLE001  (what an interrupt turned into)
                counts[f"{type(err).__name__} (pending: {interrupts.pending()})"] += 1
        sent["t"] = 0.0
    print(f"{args.tries} interrupts with the latch, controller {args.controller}: " + ", ".join(
        f"{k} {v}" for k, v in sorted(counts.items())))
    print(f"wall {time.perf_counter() - t0:.0f} s, CPU {time.process_time() - c0:.0f} s, "
          f"load {load0:.1f} before, {os.getloadavg()[0]:.1f} after")
    sys.exit(1 if counts["lost"] or counts["loop ended"] else 0)


if __name__ == "__main__":
    main()
