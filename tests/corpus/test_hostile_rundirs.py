"""Third hostile corpus, class "run folders and outputs" of a received campaign.

Two kinds of tampering, written from the attacker's side (issue 21):

* damage inside a run's regular files (``metrics.json`` values out of range, of the wrong
  type, repeated keys, a BOM, ...): the run is quarantined inside the campaign with a warning
  naming the file and the field, and left out of every table; the other runs are reported.
  All the damages are made at once, each in its own run of one campaign, and read with one
  call (the cheap path of ``drmpc report``), then one real ``drmpc report`` checks the table;
* traps among the outputs (pipes, devices, symlinks and hard links to the user's files, at
  the top and inside ``figures/<scenario>/``): exit code 2, one line naming the path, and
  the user's files unchanged. Regressions of this pass: ``figures/<scenario>/map.png`` as a
  symlink to a user's file, and ``summary.csv`` or a figure as a hard link to one, had the
  user's file overwritten; a negative ``time_to_goal`` or ``progress`` and a
  ``violation_rates`` list of the wrong length were counted.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hostile_kit import (  # noqa: E402
    a_run,
    app,
    assert_refused,
    build_campaign,
    fingerprint,
    make_victim,
    remove,
    runner,
    write_text,
)

SEEDS = 13


@pytest.fixture(scope="module")
def pristine(tmp_path_factory):
    return build_campaign(tmp_path_factory.mktemp("rundirs"), seeds=SEEDS, report=False)


@pytest.fixture
def received(pristine, tmp_path):
    out = tmp_path / "received"
    shutil.copytree(pristine, out, symlinks=True)
    return out, make_victim(tmp_path)


def metric(field, value):
    def tamper(path):
        data = json.loads(path.read_text())
        data[field] = value
        path.write_text(json.dumps(data))
    return tamper


def edit(old, new):
    def tamper(path):
        text = path.read_text()
        assert old in text, old
        path.write_text(text.replace(old, new, 1))
    return tamper


def content(data):
    return lambda path: path.write_bytes(data(path) if callable(data) else data)


# (id, tamper of metrics.json, word the warning must hold)
DAMAGES = [
    ("min-clearance-nan", edit('"min_clearance": ', '"min_clearance": NaN, "x": '),
     "min_clearance"),
    ("time-to-goal-infinity", metric("time_to_goal", float("inf")), "time_to_goal"),
    ("time-to-goal-negative", metric("time_to_goal", -1.0), "time_to_goal"),
    ("progress-negative", metric("progress", -0.5), "progress"),
    ("progress-above-one", metric("progress", 3.0), "progress"),
    ("path-length-negative", metric("path_length", -2.0), "path_length"),
    ("solve-time-negative", metric("solve_time_median", -1e-3), "solve_time_median"),
    ("violation-rates-1000-long", metric("violation_rates", [0.0] * 1000), "violation_rates"),
    ("violation-rate-above-one", metric("violation_rates", [0.0, 2.0, 0.0]),
     "violation_rates"),
    ("count-negative", metric("violation_count", -3), "violation_count"),
    ("count-above-trials", metric("violation_count", 10**6), "violation_count"),
    ("rate-seven", metric("max_violation_rate", 7.0), "max_violation_rate"),
    ("collision-string", metric("collision", "false"), "collision"),
    ("collision-zero", metric("collision", 0), "collision"),
    ("n-solves-fraction", metric("n_solves", 30.5), "n_solves"),
    ("status-count-negative", metric("status_counts", {"optimal": -29}), "status_counts"),
    ("nested-nan", edit('"tightened": ', '"tightened": NaN, "y": '), "constraint_level_counts"),
    ("clearance-1e300", metric("min_clearance", 1e300), "min_clearance"),
    ("scenario-trailing-newline", metric("scenario", "tiny\n"), "scenario"),
    ("controller-trailing-newline", metric("controller", "nominal\n"), "controller"),
    ("collision-given-twice", edit('"collision": false', '"collision": false, "collision": true'),
     "twice"),
    ("byte-order-mark", content(lambda p: b"\xef\xbb\xbf" + p.read_bytes()), "BOM"),
    ("a-list", content(b"[]"), "metrics.json"),
]
assert len(DAMAGES) <= 2 * SEEDS - 2


def damage_every_run(out):
    """Damage run i (of the 2 x SEEDS) with DAMAGES[i]; return {run folder: (id, word)}."""
    runs = [a_run(out, c, s) for s in range(SEEDS) for c in ("nominal", "drmpc")]
    damaged = {}
    for (case, tamper, word), run in zip(DAMAGES, runs, strict=False):
        tamper(run / "metrics.json")
        damaged[run.relative_to(out)] = (case, word)
    return damaged, runs[len(DAMAGES):]


def test_every_damaged_run_is_quarantined_by_file_and_field(received, caplog):
    from scenarios.campaigns.campaign import load_run_metrics

    out, victim = received
    damaged, intact = damage_every_run(out)
    before = fingerprint(victim)
    with caplog.at_level("WARNING", logger="scenarios"):
        rows = load_run_metrics(out)
    assert len(rows) == len(intact)
    keys = {(r["controller"], r["seed"]) for r in rows}
    assert keys == {(p.parent.name, int(p.name.removeprefix("seed_"))) for p in intact}
    warnings = [r.getMessage() for r in caplog.records if "quarantined" in r.getMessage()]
    missing = []
    for run, (case, word) in damaged.items():
        said = [w for w in warnings if str(run) in w]
        if not said or word not in said[0]:
            missing.append((case, word, said))
    assert not missing, missing
    assert fingerprint(victim) == before
    for run in damaged:
        assert not (out / run).exists()      # moved into the campaign's quarantine/
    assert len(list((out / "quarantine").rglob("metrics.json"))) == len(damaged)


def test_the_report_of_damaged_runs_counts_only_the_intact_ones(received):
    import pandas as pd

    out, victim = received
    damaged, intact = damage_every_run(out)
    result = runner.invoke(app, ["report", str(out)])
    assert result.exit_code == 0, result.output
    assert "Traceback" not in result.output
    summary = pd.read_csv(out / "summary.csv")
    assert len(summary) == len(intact)
    assert summary["time_to_goal"].dropna().ge(0).all()


def link_to_victim(name):
    def tamper(out, victim):
        remove(out / name)
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).symlink_to(victim / "precious.txt")
    return tamper


def hard_link_to_victim(name):
    def tamper(out, victim):
        remove(out / name)
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        os.link(victim / "precious.txt", out / name)
    return tamper


def kind(name, what):
    def tamper(out, victim):
        remove(out / name)
        if what == "fifo":
            os.mkfifo(out / name)
        elif what == "folder":
            (out / name).mkdir()
        elif what == "file":
            (out / name).write_text("a file where a folder belongs")
        else:
            (out / name).symlink_to(what)
    return tamper


def figures_folder_to_victim(out, victim):
    (out / "figures").mkdir(exist_ok=True)
    remove(out / "figures" / "tiny")
    (out / "figures" / "tiny").symlink_to(victim / "notes")


# (id, tamper, words of the error line)
TRAPS = [
    ("map-png-links-to-a-users-file", link_to_victim("figures/tiny/map.png"),
     ["map.png", "outside"]),
    ("clearance-png-links-to-a-users-file", link_to_victim("figures/tiny/clearance.png"),
     ["clearance.png", "outside"]),
    ("map-png-hard-link-to-a-users-file", hard_link_to_victim("figures/tiny/map.png"),
     ["map.png", "hard link"]),
    ("summary-csv-hard-link-to-a-users-file", hard_link_to_victim("summary.csv"),
     ["summary.csv", "hard link"]),
    ("report-html-hard-link-to-a-users-file", hard_link_to_victim("report.html"),
     ["report.html", "hard link"]),
    ("run-frontier-png-links-to-a-users-file", link_to_victim("run_frontier_tiny.png"),
     ["run_frontier_tiny.png", "outside"]),
    ("ledger-png-links-to-a-users-file", link_to_victim("ledger.png"),
     ["ledger.png", "outside"]),
    ("scenario-figures-folder-links-out", figures_folder_to_victim, ["figures/tiny", "outside"]),
    ("summary-csv-a-pipe", kind("summary.csv", "fifo"), ["summary.csv", "pipe"]),
    ("report-html-a-pipe", kind("report.html", "fifo"), ["report.html", "pipe"]),
    ("report-md-to-dev-full", kind("report.md", "/dev/full"), ["report.md", "outside"]),
    ("comparison-csv-a-folder", kind("comparison.csv", "folder"), ["comparison.csv", "folder"]),
    ("figures-a-file", kind("figures", "file"), ["figures", "folder"]),
    ("quarantine-a-file", lambda o, v: (write_text(a_run(o) / "metrics.json", "{broken"),
                                        kind("quarantine", "file")(o, v)), ["quarantine"]),
    ("lock-a-pipe", kind(".lock", "fifo"), [".lock", "pipe"]),
]


@pytest.mark.parametrize(("tamper", "needles"), [c[1:] for c in TRAPS],
                         ids=[c[0] for c in TRAPS])
def test_a_trap_among_the_outputs_is_refused_and_the_users_files_stay(received, tamper,
                                                                      needles):
    out, victim = received
    tamper(out, victim)
    before = fingerprint(out), fingerprint(victim)
    result = runner.invoke(app, ["report", str(out)])
    assert_refused(result, needles, "drmpc report")
    assert (fingerprint(out), fingerprint(victim)) == before
    assert (victim / "precious.txt").read_text() == "mine\n"


def test_a_hard_linked_run_file_is_read_and_never_written(received):
    """A run's own files may be hard links (``cp -al``): they are only read or renamed."""
    out, victim = received
    run = a_run(out, "drmpc", 1)
    (victim / "bad.json").write_text("{broken")
    remove(run / "metrics.json")
    os.link(victim / "bad.json", run / "metrics.json")
    before = fingerprint(victim)
    from scenarios.campaigns.campaign import load_run_metrics

    assert len(load_run_metrics(out)) == 2 * SEEDS - 1
    assert fingerprint(victim) == before and (victim / "bad.json").read_text() == "{broken"
    assert list((out / "quarantine").rglob("metrics.json"))
