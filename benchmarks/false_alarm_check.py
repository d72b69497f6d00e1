"""Run every statistical test over many disjoint seed sets and check its false-alarm rate.

Usage: python benchmarks/false_alarm_check.py [PATHS ...] [--offsets 30] [--first 0]
                                              [--workers 2] [--level 0.01] [--timeout 1800]

Selects the tests marked ``@pytest.mark.statistical(false_alarm=P)`` under PATHS (default:
``tests``, the whole repository, so that every package's statistical tests are included as
they appear) and runs them once per seed offset ``k = first, ..., first + offsets - 1``
(``DRMPC_TEST_SEED_OFFSET=k python -m pytest -m statistical -q -p no:cacheprovider PATHS``;
``tests/conftest.py`` turns the offset into disjoint seed sets), ``--workers`` runs at a
time. A small plugin records, per test, its stated P and its outcome.

For each test with n runs and f failures (a failed call, or an error in setup/teardown, counts
as a failure) the script prints the one-sided binomial p-value ``P(Binom(n, P) >= f)``: the
probability of at least that many failures if the test fails with its stated probability P.
A test is flagged ``EXCEEDS`` when the p-value is below ``--level`` (default 0.01, per test);
the column ``Bonferroni`` repeats the verdict at ``level / number of tests``, which bounds the
chance of flagging any right test. Exit status 1 if a test is flagged at the per-test level.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from _timing import Clock, children_cpu
from scipy.stats import binom

ROOT = Path(__file__).resolve().parents[1]

PLUGIN = '''
"""Records the stated false-alarm probability and the outcome of every statistical test."""
import json
import os

_stated = {}
_outcome = {}


def pytest_collection_modifyitems(config, items):
    for item in items:
        m = item.get_closest_marker("statistical")
        if m is not None:
            _stated[item.nodeid] = m.kwargs.get("false_alarm")


def pytest_runtest_logreport(report):
    if report.nodeid not in _stated:
        return
    if report.failed:
        _outcome[report.nodeid] = "failed" if report.when == "call" else "error"
    elif report.when == "call":
        _outcome.setdefault(report.nodeid, "skipped" if report.skipped else "passed")
    elif report.skipped:
        _outcome.setdefault(report.nodeid, "skipped")


def pytest_sessionfinish(session, exitstatus):
    with open(os.environ["DRMPC_FA_OUT"], "w") as fh:
        json.dump({"stated": _stated, "outcome": _outcome}, fh)
'''


def _run_offset(args: tuple[int, list[str], str, int]) -> dict:
    offset, paths, plugin_dir, timeout = args
    out = Path(plugin_dir) / f"offset_{offset}.json"
    env = dict(os.environ, DRMPC_TEST_SEED_OFFSET=str(offset), DRMPC_FA_OUT=str(out),
               PYTHONPATH=os.pathsep.join(p for p in (plugin_dir, os.environ.get("PYTHONPATH"))
                                          if p))
    cmd = [sys.executable, "-m", "pytest", "-m", "statistical", "-q", "-p", "no:cacheprovider",
           "-p", "_drmpc_fa_plugin", "--no-header", "-rN", *paths]
    t0, c0 = time.perf_counter(), children_cpu()
    try:
        proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True,
                              timeout=timeout)
        code, tail = proc.returncode, proc.stdout.strip().splitlines()[-1:] or [""]
    except subprocess.TimeoutExpired:
        code, tail = -1, [f"timed out after {timeout} s"]
    wall, cpu = time.perf_counter() - t0, children_cpu() - c0   # the pytest process
    data = json.loads(out.read_text()) if out.exists() else {"stated": {}, "outcome": {}}
    return {"offset": offset, "code": code, "tail": tail[0], "wall": wall, "cpu": cpu, **data}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("paths", nargs="*", default=["tests"])
    ap.add_argument("--offsets", type=int, default=30)
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--level", type=float, default=0.01)
    ap.add_argument("--timeout", type=int, default=1800, help="seconds per pytest run")
    args = ap.parse_args()
    print(f"machine: {platform.platform()} | cpu_count={os.cpu_count()} | python "
          f"{platform.python_version()} | load avg {os.getloadavg()[0]:.2f}")
    print(f"paths {args.paths}, offsets {args.first}..{args.first + args.offsets - 1}, "
          f"{args.workers} workers, per-test level {args.level}", flush=True)
    clock = Clock()
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "_drmpc_fa_plugin.py").write_text(PLUGIN)
        jobs = [(k, args.paths, tmp, args.timeout)
                for k in range(args.first, args.first + args.offsets)]
        runs = []
        with ProcessPoolExecutor(max_workers=args.workers) as pool:
            for fut in as_completed([pool.submit(_run_offset, job) for job in jobs]):
                r = fut.result()
                runs.append(r)
                print(f"  offset {r['offset']:3d}: exit {r['code']}, {r['wall']:.0f} s wall, "
                      f"{r['cpu']:.0f} s CPU, "
                      f"{r['tail']}", flush=True)
    stated: dict[str, float] = {}
    counts: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
    for r in runs:
        stated.update(r["stated"])
        for node, outcome in r["outcome"].items():
            counts[node][outcome] += 1
    if not stated:
        print("no statistical test collected")
        return 0
    m = len(stated)
    width = max(len(n) for n in stated)
    print(f"\n{'test':{width}s} {'P stated':>9s} {'runs':>5s} {'fail':>5s} {'expected':>9s} "
          f"{'p-value':>9s} {'verdict':>8s} {'Bonferroni':>10s}")
    flagged = 0
    for node in sorted(stated):
        P = float(stated[node])
        c = counts[node]
        n = c["passed"] + c["failed"] + c["error"]
        f = c["failed"] + c["error"]
        pval = float(binom.sf(f - 1, n, P)) if n else float("nan")
        bad = n > 0 and pval < args.level
        flagged += bad
        verdict = "EXCEEDS" if bad else "ok"
        bonf = "EXCEEDS" if n > 0 and pval < args.level / m else "ok"
        extra = f"  ({c['error']} errors)" if c["error"] else ""
        extra += f"  ({c['skipped']} skipped)" if c["skipped"] else ""
        print(f"{node:{width}s} {P:9.1e} {n:5d} {f:5d} {n * P:9.2e} {pval:9.2e} {verdict:>8s} "
              f"{bonf:>10s}{extra}")
    print(f"\n{m} statistical tests, {flagged} above their stated rate at level {args.level}; "
          f"{clock} (CPU: this process and the pytest processes)")
    return 1 if flagged else 0


if __name__ == "__main__":
    sys.exit(main())
